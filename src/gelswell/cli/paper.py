"""``gelswell paper`` (being split out of gelswell.studies.paper)."""
from gelswell.studies.paper import add_cli as add  # noqa: F401
