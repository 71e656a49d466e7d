"""Seconds per unit of the dimensionless time tau = D0 t / a^2 (docs/model.md section 7).

The paper's figures use a case-dependent unit a^2 / D(J_inf) (``paper``); one permeability
law for all cases gives a^2 / D0 (``physical``).  The dimensionless solution is the same.
"""
from __future__ import annotations

from .equilibrium import solve
from .parameters import Parameters


def time_unit_s(params: Parameters, time_scale: str | None = None) -> float:
    """Seconds per unit of tau = D0 t / a^2 under the chosen time scale (docs/model.md section 7).

    ``paper``: a^2 / D(J_inf) (the paper's case-dependent unit); ``physical``: a^2 / D0.
    """
    scale = time_scale or params.numerics.time_scale
    a2 = params.geometry.a**2
    if scale == "physical":
        return a2 / params.material.D0
    if scale == "paper":
        return a2 / solve(params).D_inf_m2_s
    raise ValueError(f"unknown time scale {scale!r}")
