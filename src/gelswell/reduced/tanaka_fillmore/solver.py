"""The surface history of the Tanaka-Fillmore model as a :class:`SwellingResult`
(:func:`solve_tf`, ``solver="linear"``; docs/linear.md section 4)."""
from __future__ import annotations

import numpy as np

from gelswell.errors import ParameterError
from gelswell.reduced.tanaka_fillmore.modes import default_tau_end, surface_modes
from gelswell.reduced.tanaka_fillmore.numerical import (
    N_ELEMENTS,
    N_STARTUP,
    N_STEPS,
    SPACE_GRADING,
    TIME_GRADING,
    step_sequence,
    surface_numerical,
)
from gelswell.reduced.tanaka_fillmore.params import TFParameters, check_positive
from gelswell.results.result import SwellingResult

METHODS = ("numerical", "modes")


def solve_tf(params: TFParameters, *, t_end: float | None = None, hours: float | None = None,
             tau_end: float | None = None, times_s=None, method: str = "numerical",
             n_elements: int = N_ELEMENTS, n_steps: int = N_STEPS) -> SwellingResult:
    """Surface history of the TF model as a :class:`SwellingResult` (``solver="linear"``).

    End time: one of ``t_end`` (s), ``hours``, ``tau_end`` (= D t/a^2); default: when
    ``END_FRACTION`` of the change is left.  ``times_s``: extra output times (s), computed
    exactly (merged into the steps).  ``method``: ``"numerical"`` (the FE/Crank-Nicolson
    solver) or ``"modes"`` (the eigen-expansion on the same time nodes).
    """
    _check_discretisation(method, n_elements, n_steps)
    spt = params.seconds_per_tau
    beta = params.beta
    tau_end = end_tau(params, t_end=t_end, hours=hours, tau_end=tau_end)
    extra = None
    if times_s is not None:
        extra = _output_taus(times_s, spt)
        if extra.size:
            tau_end = max(tau_end, float(extra.max()))
    taus, n_main = step_sequence(beta, tau_end, n_steps, extra_tau=extra)
    if method == "numerical":
        v = surface_numerical(beta, taus, n_elements=n_elements, n_crank_nicolson=n_main)
        scheme = (f"P1 Galerkin, {n_elements} elements graded (p = {SPACE_GRADING}) toward the "
                  f"surface; Crank-Nicolson on {n_steps} steps tau_k = tau_end (k/N)^"
                  f"{TIME_GRADING}, first {N_STARTUP} backward Euler; backward-Euler "
                  "continuation after 1e-6 of the change is left")
    else:
        v = surface_modes(beta)(taus)
        v[0] = -1.0
        scheme = "eigenfunction expansion (exact), Kummer-summed tail"
    time_s = taus * spt
    if extra is not None and extra.size:
        _put_exact_times(time_s, taus, extra, np.asarray(times_s, dtype=float))
    return _result(params, taus, time_s, v, method, scheme)


def end_tau(params: TFParameters, *, t_end: float | None = None, hours: float | None = None,
            tau_end: float | None = None) -> float:
    """The end of a run in tau = D t/a^2 from one of ``t_end`` (s), ``hours`` and ``tau_end``;
    none: when ``END_FRACTION`` of the change is left."""
    given = [x is not None for x in (t_end, hours, tau_end)]
    if sum(given) > 1:
        raise ParameterError("give only one of t_end (s), hours and tau_end.")
    spt = params.seconds_per_tau
    if t_end is not None:
        return check_positive("the end time", t_end, " s") / spt
    if hours is not None:
        return 3600.0 * check_positive("the end time", hours, " h") / spt
    if tau_end is not None:
        return check_positive("tau_end", tau_end)
    return default_tau_end(params.beta)


def _check_discretisation(method: str, n_elements, n_steps) -> None:
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}: choose 'numerical' or 'modes'.")
    for name, val in (("n_elements", n_elements), ("n_steps", n_steps)):
        if not (isinstance(val, (int, np.integer)) and not isinstance(val, bool) and val >= 8):
            raise ParameterError(f"{name} = {val!r} is not allowed: it must be an integer >= 8.")


def _output_taus(times_s, seconds_per_tau: float) -> np.ndarray:
    """The requested output times (s) in tau."""
    ts = np.asarray(times_s, dtype=float)
    if ts.size and (not np.all(np.isfinite(ts)) or np.any(ts < 0)):
        raise ParameterError("output times must be finite and non-negative.")
    return ts / seconds_per_tau


def _put_exact_times(time_s: np.ndarray, taus: np.ndarray, extra: np.ndarray,
                     requested: np.ndarray) -> None:
    """The requested times are nodes: report them exactly (no tau -> s round-off)."""
    idx = np.clip(np.searchsorted(taus, extra), 0, taus.size - 1)
    idx_lo = np.clip(idx - 1, 0, taus.size - 1)
    idx = np.where(np.abs(taus[idx_lo] - extra) < np.abs(taus[idx] - extra), idx_lo, idx)
    time_s[idx] = requested


def _result(params: TFParameters, taus: np.ndarray, time_s: np.ndarray, v: np.ndarray,
            method: str, scheme: str) -> SwellingResult:
    """The SwellingResult of the surface displacement ``v`` = u(a)/Delta a0 at ``taus``."""
    stretch = params.stretch(v)
    if params.membrane_ratio == 0:
        stress = np.zeros_like(v)          # free surface: sigma_rr(a) = 0 exactly
    else:
        stress = params.surface_stress(v)  # NaN without the bulk modulus in Pa
    uptake = stretch**3 - 1.0
    return SwellingResult(
        tau=taus, time_s=time_s,
        series={"stretch": stretch, "surface_stress_Pa": stress, "water_uptake": uptake,
                "flux_integral": uptake.copy()},
        solver="linear", time_scale="physical", seconds_per_tau=params.seconds_per_tau,
        equilibrium_stretch=params.final_stretch, parameters=params.to_dict(),
        complete=True, message="",
        stats={"method": method, "scheme": scheme, "beta": params.beta,
               "n_time_nodes": int(taus.size),
               "final_surface_stress_Pa": params.final_surface_stress,
               "water_uptake_definition": "stretch^3 - 1: water volume per initial volume",
               "flux_integral_note": "no independent flux in the TF model: equals water_uptake"})
