"""``python -m gelswell.cli``: the same as the ``gelswell`` command."""
from gelswell.cli import main

raise SystemExit(main())
