"""Geometrically growing time steps, shared by the transient solvers.

The grid is the image of a uniform grid s_k = k/N under the smooth map

    tau(s) = tau_end (exp(c s) - 1) / (exp(c) - 1),

so that steps grow geometrically (ratio exp(c/N)) from a tiny first step to the end time.
``c`` is solved so that tau_1 equals the requested first step.  Refining N at fixed ``c``
is a smooth refinement: every step halves, and the time-integration order is observable.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def growth_rate(tau_end: float, n_steps: int, first_step: float) -> float:
    """The ``c`` of the map for which tau_1 = first_step (0 for a uniform grid)."""
    if first_step >= tau_end / n_steps:
        return 0.0

    def f(c):
        return math.log(math.expm1(c / n_steps)) - math.log(math.expm1(c)) \
            - math.log(first_step / tau_end)

    hi = 1.0
    while f(hi) > 0:
        hi *= 2.0
    return brentq(f, 1e-12, hi, xtol=1e-14)


def time_grid_c(tau_end: float, n_steps: int, c: float) -> np.ndarray:
    """n_steps + 1 times from 0 to tau_end for the growth parameter ``c``."""
    s = np.arange(n_steps + 1) / n_steps
    if c == 0.0:
        return tau_end * s
    tau = tau_end * np.expm1(c * s) / math.expm1(c)
    tau[-1] = tau_end
    return tau


def time_grid(tau_end: float, n_steps: int, first_step: float) -> np.ndarray:
    """n_steps + 1 times from 0 to tau_end, the first step ``first_step``."""
    return time_grid_c(tau_end, n_steps, growth_rate(tau_end, n_steps, first_step))


def output_times(grid: np.ndarray, n: int) -> np.ndarray:
    """``n`` log-spaced output times from the first step (at least 1e-6 tau_end) to the end."""
    tau_end = float(grid[-1])
    return np.geomspace(max(grid[1], tau_end * 1e-6), tau_end, n)


# ------------------------------------------------------------------ ringing ----
#: stretch increments smaller than this are not counted as ringing (round-off, plateaus)
RINGING_TOL = 1e-6
#: ringing: this many successive stretch increments, each of the opposite sign to the last
RINGING_STEPS = 4


def ringing_amplitude(values, steps: int = RINGING_STEPS, tol: float = RINGING_TOL):
    """The largest of the last ``steps`` increments of ``values`` if they alternate in sign
    and each exceeds ``tol`` (the step-to-step oscillation of Crank-Nicolson on steps much
    longer than the local relaxation time), else None."""
    if len(values) < steps + 1:
        return None
    d = np.diff(np.asarray(values[-(steps + 1):], dtype=float))
    if np.all(np.abs(d) > tol) and np.all(d[1:] * d[:-1] < 0):
        return float(np.max(np.abs(d)))
    return None


# ------------------------------------------------------------- the step loop ----
class StepRejected(Exception):
    """Raised by a :func:`march` ``attempt``: the step failed and is to be halved."""


#: Returned by a :func:`march` ``attempt``: give up the current grid time and merge what is
#: left of its step into the next one (the FEM solver's first steps on coarse meshes).
MERGE = object()


def march(grid: np.ndarray, *, theta: float, n_startup: int, max_cutbacks: int, attempt,
          accept, give_up, stats: dict, outputs: np.ndarray, snapshot, at_grid_time=None,
          bar=None, checkpoint=None, start: dict | None = None) -> float:
    """Step from ``grid[0] = 0`` through every grid time to ``grid[-1]``; returns the end time.

    The theta-method weight is 1 (backward Euler, the Rannacher start-up) for the first
    ``n_startup`` grid steps and ``theta`` after.  A failed step is halved, up to
    ``max_cutbacks`` times in a row, and then the run stops.  Callbacks:

    * ``attempt(k, tau, dt, th)`` tries the step from ``tau`` to ``tau + dt`` toward grid time
      ``k``; returns None on success, :data:`MERGE`, or raises :class:`StepRejected`;
    * ``accept(tau)`` after each successful step (``tau`` the new time);
    * ``snapshot(tau)`` at ``tau = 0``, then once at the first grid time at or past each
      of the sorted output times ``outputs`` (once, however many it passes), and at the end
      if the last snapshot was earlier;
    * ``at_grid_time(tau)`` (optional) when grid time ``tau`` is reached;
    * ``give_up(tau, dt, reason)`` returns the message of the :class:`SolverFailure` raised
      after the last halving.

    ``stats`` counts ``steps``, ``rejected`` (failed attempts) and ``cutbacks`` (halvings).
    ``checkpoint(position)`` (optional) follows every snapshot after ``tau = 0``, with the
    loop's position (a dict); ``start=position`` continues from such a position (no snapshot
    at its time: it was made before the checkpoint).
    """
    if start is None:
        tau = 0.0
        snapshot(tau)
        last_snapshot, next_output, k0 = tau, 0, 1
    else:
        tau, last_snapshot = float(start["tau"]), float(start["last_snapshot"])
        next_output, k0 = int(start["next_output"]), int(start["k"]) + 1
        if bar is not None:
            bar.update(k0 - 1)
    for k in range(k0, len(grid)):
        th = 1.0 if k <= n_startup else theta
        tau, merged = _grid_step(grid, k, tau, th, attempt=attempt, accept=accept,
                                 give_up=give_up, stats=stats, max_cutbacks=max_cutbacks)
        if bar is not None:
            bar.update(1)
        if merged:
            continue
        if at_grid_time is not None:
            at_grid_time(tau)
        due = False
        while next_output < len(outputs) and tau >= outputs[next_output] * (1 - 1e-12):
            next_output += 1
            due = True
        if due:
            snapshot(tau)
            last_snapshot = tau
            if checkpoint is not None:
                checkpoint({"k": k, "tau": tau, "next_output": next_output,
                            "last_snapshot": last_snapshot})
    if last_snapshot < tau:
        snapshot(tau)
    return tau


def _grid_step(grid, k, tau, th, *, attempt, accept, give_up, stats, max_cutbacks):
    """The steps from ``tau`` to grid time ``k`` (halved on failure); (new tau, merged)."""
    from gelswell.errors import SolverFailure
    target = float(grid[k])
    halvings = 0
    while tau < target * (1 - 1e-14):
        dt = min(target - tau, (target - float(grid[k - 1])) / 2**halvings)
        try:
            outcome = attempt(k, tau, dt, th)
        except StepRejected as exc:
            stats["rejected"] += 1
            halvings += 1
            if halvings > max_cutbacks:
                raise SolverFailure(give_up(tau, dt, str(exc))) from None
            stats["cutbacks"] += 1
            continue
        if outcome is MERGE:
            stats["rejected"] += 1
            return tau, True
        tau += dt
        stats["steps"] += 1
        accept(tau)
    return tau, False
