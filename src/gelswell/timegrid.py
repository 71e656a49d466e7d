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
