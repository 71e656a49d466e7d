"""Fig. 8: the Tanaka-Fillmore linear model fitted to the full-model histories (paper
section 7.2).

The initial and final radii are given, as in the paper; ``D`` (free gel) or ``D`` and the
membrane number ``beta`` (constrained gel) are fitted to the surface stretch sampled like a
measured curve.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from gelswell.errors import ParameterError
from gelswell.reduced.tanaka_fillmore import fit_n_modes, surface_modes
from gelswell.results import SwellingResult
from gelswell.studies.paper.cases import dry_radius
from gelswell.studies.paper.table import INTERPOLATION
from gelswell.studies.tf_fit import fit_tf

#: The TF model is fitted at this many equally spaced times over the run (including t = 0),
#: like a measured curve, with relative (log) residuals.
TF_FIT_POINTS = 81
#: The "known final radius" given to the TF fit: ``"root"`` (default; the exact equilibrium of
#: the full model) or ``"last"`` (the last computed radius, as an experimentalist would take
#: the last measurement).
TF_FINAL_RADIUS = "root"


def tf_fit(res: SwellingResult, *, final_radius: str = TF_FINAL_RADIUS,
           n_points: int = TF_FIT_POINTS, interpolation: str = INTERPOLATION):
    """Fit the Tanaka-Fillmore model (``fit_tf``) to a surface history.

    As in the paper (section 7.2) the initial and final radii are given: the initial radius is
    the computed one at t = 0 (``a_dry lambda(0)``, lambda(0) = J0^(1/3)), the final one the
    equilibrium root (``final_radius="root"``) or the last computed radius (``"last"``).
    The history is sampled at ``n_points`` equally spaced times (t = 0 included; by
    ``interpolation`` between the stored steps, :meth:`SwellingResult.series_at`: the cubic
    spline in log t, or 0.2.0's ``"linear"``), like a
    measured curve; residuals are relative (log).  A membrane case fits ``D`` and the
    membrane number ``E_m/K``; a free case ``D`` alone.  Lengths in m, ``D`` in m^2/s (the
    TF ``D`` lives on the final-size sphere: it is not the nonlinear ``D(J)``).
    """
    if final_radius not in ("root", "last"):
        raise ParameterError(f"unknown final radius {final_radius!r}: choose 'root' or 'last'.")
    a_dry = dry_radius(res)
    stretch = res.series["stretch"]
    lam0 = float(stretch[0])
    lam_f = (res.equilibrium_stretch if final_radius == "root"
             and math.isfinite(res.equilibrium_stretch) else float(stretch[-1]))
    t = np.linspace(0.0, float(res.time_s[-1]), n_points)
    lam = res.stretch_at(t, interpolation)
    constrained = res.parameters.get("membrane.law", "none") != "none"
    return fit_tf(t, lam / lam0, initial_radius=a_dry * lam0,
                  final_radius=a_dry * lam_f, constrained=constrained)


def tf_fits(results: Mapping[str, SwellingResult], **kwargs) -> dict:
    """:func:`tf_fit` of every case."""
    return {name: tf_fit(res, **kwargs) for name, res in results.items()}


def tf_stretch(fit, time_s, dry_radius: float) -> np.ndarray:
    """The fitted TF surface radius over ``dry_radius`` at ``time_s`` (exact modes)."""
    a0, a = fit.initial_radius, fit.final_radius
    modes = surface_modes(fit.beta, fit_n_modes(fit.beta))
    v = modes(fit.D * np.asarray(time_s, dtype=float) / a**2)
    return (a + (a - a0) * v) / dry_radius
