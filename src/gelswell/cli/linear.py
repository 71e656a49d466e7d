"""``gelswell linear`` (being split out of gelswell.reduced.tanaka_fillmore)."""
from gelswell.reduced.tanaka_fillmore import add_cli as add  # noqa: F401
