"""Named parameter sets and the preset -> config file -> overrides chain.

The paper's three cases (free, G_m = 1.14 MPa, G_m = 2.24 MPa, docs/model.md section 2) and
their constant-chi variants of its Fig. 8 (chi1 = 0, alpha = 220).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ..errors import ParameterError
from .parameters import Parameters, apply_values, read_toml

# ---- presets (docs/model.md section 2; Fig. 8 constant-chi variant) ----
_CONSTANT_CHI = {"material.chi1": 0.0, "material.alpha": 220.0}
_PRESETS: dict[str, dict[str, Any]] = {
    "free": {"membrane.law": "none"},
    "membrane-1.14MPa": {"membrane.law": "paper", "membrane.G_m": 1.14e6},
    "membrane-2.24MPa": {"membrane.law": "paper", "membrane.G_m": 2.24e6},
}
for _name in list(_PRESETS):
    _PRESETS[f"{_name}-constant-chi"] = {**_PRESETS[_name], **_CONSTANT_CHI}
PRESETS: tuple[str, ...] = tuple(_PRESETS)
#: The paper's three cases, in the order of its figures.
PAPER_CASES: tuple[str, ...] = ("free", "membrane-1.14MPa", "membrane-2.24MPa")


def preset(name: str) -> Parameters:
    """One of :data:`PRESETS`."""
    if name not in _PRESETS:
        raise ParameterError(
            f"unknown preset {name!r}: choose one of " + ", ".join(PRESETS) + ".")
    return apply_values(Parameters(), _PRESETS[name], name=name)


def load(preset_name: str | None = "free", config: str | Path | None = None,
         overrides: Mapping[str, Any] | None = None) -> Parameters:
    """Preset, then the config file, then single overrides, in this order."""
    base = preset(preset_name) if preset_name else Parameters()
    values: dict[str, Any] = {}
    name = base.name
    if config is not None:
        values.update(read_toml(config))
        name = Path(config).stem if not preset_name else f"{base.name}+{Path(config).stem}"
    values.update(overrides or {})
    # Apply the file and the overrides together so that the membrane check sees both.
    return apply_values(base, values, name=name)


__all__ = ["PRESETS", "PAPER_CASES", "preset", "load"]
