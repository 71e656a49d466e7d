"""The numerical solver of the surface displacement: P1 Galerkin in ``rho`` on a mesh graded
toward the surface, Crank-Nicolson on graded steps with a backward-Euler start-up and
continuation (docs/linear.md sections 2 and 3), and the study of its convergence orders."""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import solveh_banded

from gelswell.errors import ParameterError
from gelswell.reduced.tanaka_fillmore.modes import default_tau_end
from gelswell.reduced.tanaka_fillmore.series import series_of_tau

#: Numerical solver defaults (see :func:`surface_numerical`): with them the surface
#: displacement matches the free series to a few 1e-7 of the change for tau >= 1e-3.
N_ELEMENTS = 800
N_STEPS = 1600
SPACE_GRADING = 2.0      # rho_j = 1 - (1 - j/N)^p, finer toward the surface
TIME_GRADING = 4.0       # tau_k = tau_end (k/N)^q (see docs/linear.md)
N_STARTUP = 8            # backward-Euler steps before Crank-Nicolson (Rannacher start-up)
TAIL_GROWTH = 1.25       # step growth of the backward-Euler continuation
#: Check times as fractions k/N of the graded grid: nodes of every grid with N divisible by 8.
CHECK_FRACTIONS = (1 / 8, 1 / 4, 1 / 2, 3 / 4, 1.0)


def radial_mesh(n_elements: int, grading: float = SPACE_GRADING) -> np.ndarray:
    """Nodes rho_j = 1 - (1 - j/N)^p on [0, 1], finer toward the surface."""
    j = np.arange(n_elements + 1) / n_elements
    rho = 1.0 - (1.0 - j)**grading
    rho[0], rho[-1] = 0.0, 1.0
    return rho


def time_grid(tau_end: float, n_steps: int, grading: float = TIME_GRADING) -> np.ndarray:
    """tau_k = tau_end (k/N)^q, k = 0..N."""
    return tau_end * (np.arange(n_steps + 1) / n_steps)**grading


def assemble(rho: np.ndarray, beta: float):
    """Tridiagonal P1 mass and stiffness (node 0 removed: v(0) = 0), exact Gauss integration.

    Mass ``int v w rho^2``; stiffness ``int theta(v) theta(w) rho^2 + beta v(1) w(1)`` with
    ``theta(v) rho = v' rho + 2 v`` (polynomial integrands: 3 Gauss points are exact).
    Returns (mass diagonal, mass off-diagonal, stiffness diagonal, stiffness off-diagonal).
    """
    a, b = rho[:-1], rho[1:]
    h = b - a
    gx, gw = np.polynomial.legendre.leggauss(3)
    n = rho.size
    Md, Mo = np.zeros(n), np.zeros(n - 1)
    Ad, Ao = np.zeros(n), np.zeros(n - 1)
    for xq, wq in zip(gx, gw):
        r = 0.5 * (a + b) + 0.5 * h * xq
        W = 0.5 * h * wq
        p0, p1 = (b - r) / h, (r - a) / h
        t0, t1 = -r / h + 2 * p0, r / h + 2 * p1          # theta(phi) * rho
        Md[:-1] += W * p0 * p0 * r * r
        Md[1:] += W * p1 * p1 * r * r
        Mo += W * p0 * p1 * r * r
        Ad[:-1] += W * t0 * t0
        Ad[1:] += W * t1 * t1
        Ao += W * t0 * t1
    Ad[-1] += beta                                        # surface term (Robin)
    return Md[1:], Mo[1:], Ad[1:], Ao[1:]


def _tridiag_matvec(d, o, x):
    y = d * x
    y[:-1] += o * x[1:]
    y[1:] += o * x[:-1]
    return y


def step_sequence(beta: float, tau_end: float, n_steps: int, *,
                  time_grading: float = TIME_GRADING, extra_tau=None) -> tuple[np.ndarray, int]:
    """Time nodes of a run and the index where the backward-Euler continuation starts.

    Graded nodes up to ``min(tau_end, default_tau_end(beta))``; beyond, steps growing by
    ``TAIL_GROWTH``; ``extra_tau`` (output times) are merged in.
    """
    tau_main = min(tau_end, default_tau_end(beta))
    grid = time_grid(tau_main, n_steps, time_grading)
    n_main = grid.size - 1
    if tau_end > tau_main * (1 + 1e-12):
        tail = [grid[-1]]
        k = grid[-1] - grid[-2]
        while tail[-1] < tau_end:
            k *= TAIL_GROWTH
            tail.append(min(tail[-1] + k, tau_end))
        grid = np.concatenate([grid, tail[1:]])
    if extra_tau is not None and np.size(extra_tau):
        extra = np.asarray(extra_tau, dtype=float)
        grid = np.union1d(grid, extra[(extra > 0) & (extra <= grid[-1])])
        n_main = int(np.searchsorted(grid, tau_main, side="right") - 1)
    return grid, n_main


def surface_numerical(beta: float, taus: np.ndarray, *, n_elements: int = N_ELEMENTS,
                      space_grading: float = SPACE_GRADING, n_startup: int = N_STARTUP,
                      n_crank_nicolson: int | None = None) -> np.ndarray:
    """v(1, tau_k) = u(a)/Delta a0 at the given increasing nodes (``taus[0] = 0``).

    P1 Galerkin on :func:`radial_mesh`; steps ``k < n_startup`` and ``k >= n_crank_nicolson``
    backward Euler, the others Crank-Nicolson.
    """
    taus = np.asarray(taus, dtype=float)
    if taus[0] != 0.0 or np.any(np.diff(taus) <= 0):
        raise ValueError("taus must start at 0 and increase")
    rho = radial_mesh(n_elements, space_grading)
    Md, Mo, Ad, Ao = assemble(rho, beta)
    v = -rho[1:].copy()                       # u(r, 0) = -Delta a0 r/a (exact in P1)
    out = np.empty(taus.size)
    out[0] = v[-1]
    n_cn = taus.size - 1 if n_crank_nicolson is None else n_crank_nicolson
    ab = np.zeros((2, v.size))
    for k in range(taus.size - 1):
        dt = taus[k + 1] - taus[k]
        th = 1.0 if (k < n_startup or k >= n_cn) else 0.5
        ab[1] = Md + th * dt * Ad
        ab[0, 1:] = Mo + th * dt * Ao
        rhs = _tridiag_matvec(Md - (1 - th) * dt * Ad, Mo - (1 - th) * dt * Ao, v)
        v = solveh_banded(ab, rhs, check_finite=False)
        out[k + 1] = v[-1]
    return out



def convergence_study(kind: str, levels=None, *, tau_end: float = 1.0,
                      time_grading: float = TIME_GRADING) -> dict[str, Any]:
    """Errors of the free, shear-free surface displacement against the series.

    ``kind="time"``: ``n_steps`` in ``levels`` at 6400 elements (space error ~5e-9);
    ``kind="space"``: ``n_elements`` in ``levels`` at 6400 steps (time error ~1e-8).
    The error is the largest |v_h - v| (v = u(a)/Delta a0) at the nodes ``tau_end (k/N)^4``
    with ``k/N`` in :data:`CHECK_FRACTIONS`; ``orders[i] = log2(err[i]/err[i+1])`` for halved
    steps / elements.
    """
    if kind == "time":
        levels = list(levels or (100, 200, 400, 800, 1600))
    elif kind == "space":
        levels = list(levels or (25, 50, 100, 200, 400))
    else:
        raise ParameterError(f"unknown convergence study {kind!r}: choose 'time' or 'space'.")
    errs = []
    for L in levels:
        n_steps = L if kind == "time" else 6400
        n_el = 6400 if kind == "time" else L
        taus = time_grid(tau_end, n_steps, time_grading)
        v = surface_numerical(0.0, taus, n_elements=n_el)
        idx = [round(f * n_steps) for f in CHECK_FRACTIONS]
        exact = -series_of_tau(taus[idx])
        errs.append(float(np.max(np.abs(v[idx] - exact))))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    return {"kind": kind, "levels": levels, "errors": errs, "orders": orders,
            "check_tau": [tau_end * f**time_grading for f in CHECK_FRACTIONS]}
