"""``gelswell sweep`` (being split out of gelswell.studies.sweep)."""
from gelswell.studies.sweep import add_cli as add  # noqa: F401
