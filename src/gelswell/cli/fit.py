"""``gelswell fit`` (being split out of gelswell.studies.fit)."""
from gelswell.studies.fit import add_cli as add  # noqa: F401
