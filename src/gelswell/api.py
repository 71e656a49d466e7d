"""Python API: one entry point for every solver.

    import gelswell
    params = gelswell.preset("membrane-2.24MPa")
    res = gelswell.simulate(params, solver="fem", hours=20)
    res.final_stretch, res.equilibrium_stretch
"""
from __future__ import annotations

import importlib
from pathlib import Path

from gelswell.errors import ParameterError
from gelswell.model import timescale
from gelswell.model.parameters import Parameters
from gelswell.results import SwellingResult

#: solver name -> module implementing ``solve(params, tau_end, *, seconds_per_tau, ...)``
SOLVERS = {"fem": "gelswell.fem.solver", "fd": "gelswell.reduced.fd"}


def end_tau(params: Parameters, *, t_end: float | None = None, hours: float | None = None,
            tau_end: float | None = None) -> tuple[float, float]:
    """(tau_end, seconds_per_tau) from exactly one of t_end (s), hours or tau_end."""
    given = [x is not None for x in (t_end, hours, tau_end)]
    if sum(given) > 1:
        raise ParameterError("give only one of t_end (s), hours and tau_end.")
    spt = timescale.time_unit_s(params)
    if tau_end is None:
        seconds = t_end if t_end is not None else 3600.0 * (20.0 if hours is None else hours)
        if not seconds > 0:
            raise ParameterError(f"the end time {seconds!r} s is not allowed: it must be positive.")
        tau_end = seconds / spt
    if not tau_end > 0:
        raise ParameterError(f"tau_end = {tau_end!r} is not allowed: it must be positive.")
    return float(tau_end), spt


def simulate(params: Parameters, solver: str = "fem", *, t_end: float | None = None,
             hours: float | None = None, tau_end: float | None = None,
             out_dir: str | Path | None = None, progress: bool = False, comm=None,
             **options) -> SwellingResult:
    """Run a swelling simulation to ``t_end`` seconds (or ``hours``, or ``tau_end``).

    Default end time: 20 h under the parameters' time scale (``numerics.time_scale``).
    ``out_dir``: where the solver keeps what it has computed (partial results on failure,
    the XDMF file of the FEM solver).  Returns a :class:`SwellingResult`.
    """
    if solver not in SOLVERS:
        raise ParameterError(
            f"unknown solver {solver!r}: choose one of " + ", ".join(SOLVERS) + ".")
    tau, spt = end_tau(params, t_end=t_end, hours=hours, tau_end=tau_end)
    module = importlib.import_module(SOLVERS[solver])
    return module.solve(params, tau, seconds_per_tau=spt, out_dir=out_dir, progress=progress,
                        comm=comm, **options)
