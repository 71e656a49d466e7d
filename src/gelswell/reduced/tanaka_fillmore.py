"""Tanaka-Fillmore (TF) linear model of a swelling sphere (MODEL.md section 10, paper section 7.2).

A fitting model: the initial radius ``a0`` and the final radius ``a`` are inputs, the
kinetics (``D``, and for a membrane-constrained gel the membrane stiffness) are fitted.

Model (linear poroelasticity on the final-size sphere, ``0 < r < a``)
-------------------------------------------------------------------
``u(r, t)`` is the radial displacement measured from the final state, ``theta = div u =
du/dr + 2u/r``.  With bulk modulus ``K``, shear modulus ``mu_s`` and friction ``f``:

    f du/dt = (K + 4/3 mu_s) d(theta)/dr,   i.e.   du/dt = D d/dr( (1/r^2) d(r^2 u)/dr ),
    D = (K + 4/3 mu_s) / f,     u(0, t) = 0,     u(r, 0) = -(Delta a0) r / a,  Delta a0 = a - a0,
    sigma_rr = (K - 2/3 mu_s) theta + 2 mu_s du/dr = (K + 4/3 mu_s) theta - 4 mu_s u / r.

Surface condition (the choice made here)
---------------------------------------
A linear membrane of modulus ``E_m`` whose natural radius is the initial radius ``a0`` pushes
on the surface with the true radial stress ``-E_m (a + u(a) - a0)/a0 = -E_m (u(a) + Delta a0)/a0``.
The final state ``u = 0`` therefore already carries the stress ``sigma_f = -E_m Delta a0 / a0``
(the actuation stress): linearising about that pre-stressed final state, the stress *change*
``sigma_rr(u)`` (the formula above) obeys

    sigma_rr(u)(a) = -E_m u(a) / a0          (E_m = 0: free surface, sigma_rr(u)(a) = 0)

and the total surface stress is ``sigma_f + sigma_rr(u)(a) = -E_m (u(a) + Delta a0)/a0``:
zero at ``t = 0`` (membrane unstretched), ``sigma_f`` at the end.  This condition is linear
and makes ``u -> 0``, so the final radius is the given ``a``, as a fitting model requires.

The paper's eq. 25 (and MODEL.md section 10) prints ``sigma_rr(a) = -E_m (u - Delta a0)/a0``.
Taken literally, with ``sigma_rr`` the stress of ``u`` alone and ``u`` the displacement from
the final state, it has the wrong sign in front of ``Delta a0`` (the membrane strain is
``(u + Delta a0)/a0``) and, because ``sigma_rr(u) = 0`` at ``u = 0``, its steady state is not
``u = 0``: the uniform state ``u = c r`` (``sigma_rr = 3 K c``) gives
``u(a) = +Delta a0 e X/(3 + e X)`` (``e = E_m/K``, ``X = a/a0``), a gel ending *larger* than
the given final radius (with the sign corrected but still read as the stress of ``u`` alone:
``-Delta a0 e X/(3 + e X)``, smaller).  Read as the *total* stress with the sign corrected it
is exactly the condition used here.
The initial condition in eq. 25 (``(u - Delta a0 r)/a``) is garbled too; ``-Delta a0 r/a`` is
the uniform dilatation back to the initial size.

Non-dimensional form
--------------------
``rho = r/a``, ``v = u/Delta a0``, ``tau = D t / a^2``:

    v_tau = d/drho( (1/rho^2) d(rho^2 v)/drho ),   v(0) = 0,   v(rho, 0) = -rho,
    theta(1) + beta v(1) = 0,   beta = (E_m a/a0 - 4 mu_s) / (K + 4/3 mu_s)
                                     = (e a/a0 - 4 s) / (1 + 4 s/3),   s = mu_s/K,  e = E_m/K.

The shear modulus and the membrane enter *only* through ``beta`` (shear acts as a negative
surface spring): the kinetics cannot tell them apart, and only ``D`` and ``beta`` are
identifiable from a stretch history (``E_m/K`` follows once ``mu_s/K`` is fixed).  The surface
stretch is ``lambda(t) = (a + Delta a0 v(1, tau)) / a0``.  ``beta > -3`` always (``K > 0``).

Solutions
---------
* :func:`free_series_fraction`: the classic series for ``beta = 0`` (free, shear-free),
  ``(a(t) - a)/(a0 - a) = (6/pi^2) sum n^-2 exp(-n^2 t/tau_TF)``, ``tau_TF = a^2/(pi^2 D)``,
  to 1e-15 at every time (short-time ``ierfc`` form below ``D t/a^2 = 0.05``).
* :func:`surface_modes`: the exact eigenfunction expansion for any ``beta``
  (``v = sum c_n j1(x_n rho) exp(-x_n^2 tau)``, ``x j0(x) + beta j1(x) = 0``), with the slowly
  converging tail summed in closed form (Kummer).  Used by the fit.
* :func:`surface_numerical`: the numerical solver: P1 Galerkin in ``rho`` with the ``rho^2``
  weight integrated exactly (symmetric weak form ``(v_tau, w) + (theta(v), theta(w)) +
  beta v(1) w(1) = 0``), mesh graded toward the surface, Crank-Nicolson in time on steps
  graded as ``tau_k = tau_end (k/N)^4`` with the first 8 steps backward Euler (Rannacher
  start-up: the initial data do not satisfy the surface condition).  Second order in space and
  time; beyond the point where 1e-6 of the change is left the run continues with
  backward-Euler steps growing by 25 % (CN would make the slowest mode change sign).

Fitting: :func:`fit_tf` (least squares on the log of the stretch, ``log D`` and ``log(E_m/K)``
as parameters, standard errors from the Jacobian at the optimum).  CLI: ``gelswell linear``.
"""
from __future__ import annotations

import csv
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import solveh_banded
from scipy.optimize import brentq, least_squares
from scipy.special import erfcx, spherical_jn

from gelswell.errors import ParameterError
from gelswell.results import SwellingResult, jsonable

#: Numerical solver defaults (see :func:`surface_numerical`): with them the surface
#: displacement matches the free series to a few 1e-7 of the change for tau >= 1e-3.
N_ELEMENTS = 800
N_STEPS = 1600
SPACE_GRADING = 2.0      # rho_j = 1 - (1 - j/N)^p, finer toward the surface
TIME_GRADING = 4.0       # tau_k = tau_end (k/N)^q (see docs/linear.md)
N_STARTUP = 8            # backward-Euler steps before Crank-Nicolson (Rannacher start-up)
TAIL_GROWTH = 1.25       # step growth of the backward-Euler continuation
#: Default end of a run: when this fraction of the change is left (first-mode estimate).
END_FRACTION = 1e-6
#: Below this tau the free series uses its short-time (ierfc) form.
SHORT_TIME_TAU = 0.05
#: Largest |beta| accepted (beyond, the membrane is rigid for all practical purposes).
BETA_MAX = 1e4

_SQRT_PI = math.sqrt(math.pi)


# ============================================================== parameters ====
def _check_positive(name: str, value, unit: str = "") -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be a number.") from None
    if not (math.isfinite(x) and x > 0):
        raise ParameterError(f"{name} = {value!r}{unit} is not allowed: it must be a positive "
                             "finite number.")
    return x


def _check_non_negative(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be a number.") from None
    if not (math.isfinite(x) and x >= 0):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be zero or a positive "
                             "finite number.")
    return x


def _check_radii(a0: float, a: float) -> None:
    if not a > a0:
        raise ParameterError(
            f"the final radius ({a!r}) must be larger than the initial radius ({a0!r}): the "
            "Tanaka-Fillmore model here describes swelling.")


@dataclass(frozen=True)
class TFParameters:
    """Inputs of the TF model.  Lengths in metres (or any unit L; ``D`` is then in L^2/s).

    ``shear_ratio = mu_s/K`` and ``membrane_ratio = E_m/K`` are all the kinetics needs;
    ``bulk_modulus`` (Pa) is only used to report stresses in Pa.
    """

    initial_radius: float
    final_radius: float
    D: float
    shear_ratio: float = 0.0
    membrane_ratio: float = 0.0
    bulk_modulus: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial_radius",
                           _check_positive("the initial radius", self.initial_radius))
        object.__setattr__(self, "final_radius",
                           _check_positive("the final radius", self.final_radius))
        _check_radii(self.initial_radius, self.final_radius)
        object.__setattr__(self, "D", _check_positive("D", self.D, " m^2/s"))
        object.__setattr__(self, "shear_ratio",
                           _check_non_negative("the shear ratio mu_s/K", self.shear_ratio))
        object.__setattr__(self, "membrane_ratio",
                           _check_non_negative("the membrane ratio E_m/K", self.membrane_ratio))
        if self.bulk_modulus is not None:
            object.__setattr__(self, "bulk_modulus",
                               _check_positive("the bulk modulus", self.bulk_modulus, " Pa"))
        if abs(self.beta) > BETA_MAX:
            raise ParameterError(
                f"the membrane is too stiff for this model: beta = E_m a/(K a0) ... = "
                f"{self.beta:.3g} exceeds {BETA_MAX:g} (the surface would be clamped at t = 0+).")

    @classmethod
    def from_moduli(cls, initial_radius: float, final_radius: float, D: float, *,
                    bulk_modulus: float, shear_modulus: float = 0.0,
                    membrane_modulus: float = 0.0) -> "TFParameters":
        """From moduli in Pa: ``K`` (bulk), ``mu_s`` (shear), ``E_m`` (membrane)."""
        K = _check_positive("the bulk modulus", bulk_modulus, " Pa")
        mu = _check_non_negative("the shear modulus", shear_modulus)
        Em = _check_non_negative("the membrane modulus", membrane_modulus)
        return cls(initial_radius, final_radius, D, shear_ratio=mu / K,
                   membrane_ratio=Em / K, bulk_modulus=K)

    # ---- derived ----
    @property
    def delta_a0(self) -> float:
        """a - a0."""
        return self.final_radius - self.initial_radius

    @property
    def beta(self) -> float:
        """The one surface number: (E_m a/a0 - 4 mu_s) / (K + 4/3 mu_s)."""
        return beta_of(self.membrane_ratio, self.shear_ratio,
                       self.final_radius / self.initial_radius)

    @property
    def final_stretch(self) -> float:
        return self.final_radius / self.initial_radius

    @property
    def seconds_per_tau(self) -> float:
        """a^2 / D: seconds per unit of tau = D t / a^2."""
        return self.final_radius**2 / self.D

    @property
    def tau_TF(self) -> float:
        """a^2 / (pi^2 D), s: the time constant of the free series."""
        return self.seconds_per_tau / math.pi**2

    @property
    def membrane_modulus(self) -> float:
        """E_m in Pa (NaN if the bulk modulus is not given and E_m > 0)."""
        if self.membrane_ratio == 0:
            return 0.0
        return self.membrane_ratio * self.bulk_modulus if self.bulk_modulus else math.nan

    @property
    def final_surface_stress(self) -> float:
        """-E_m Delta a0 / a0, Pa: the total radial stress of the final state."""
        return -self.membrane_modulus * self.delta_a0 / self.initial_radius + 0.0

    def surface_stress(self, v_surface) -> np.ndarray:
        """Total radial stress at the surface, Pa: -E_m (u(a) + Delta a0)/a0."""
        return -self.membrane_modulus * self.delta_a0 * (1.0 + np.asarray(v_surface)) \
            / self.initial_radius + 0.0

    def stretch(self, v_surface) -> np.ndarray:
        """lambda = (a + Delta a0 v(1)) / a0."""
        return (self.final_radius + self.delta_a0 * np.asarray(v_surface)) / self.initial_radius

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "Tanaka-Fillmore linear (gelswell.reduced.tanaka_fillmore)",
            "initial_radius_m": self.initial_radius,
            "final_radius_m": self.final_radius,
            "reference_radius_m": self.initial_radius,
            "stretch_definition": "radius / initial radius",
            "D_m2_s": self.D,
            "shear_ratio": self.shear_ratio,
            "membrane_ratio": self.membrane_ratio,
            "bulk_modulus_Pa": self.bulk_modulus,
            "membrane_modulus_Pa": self.membrane_modulus,
            "beta": self.beta,
            "tau_TF_s": self.tau_TF,
            "tau_definition": "D t / a^2 with a the final radius",
            "surface_condition": "sigma_rr(u)(a) = -E_m u(a)/a0 (u from the final state); total "
                                 "surface stress -E_m (u(a) + Delta a0)/a0",
        }


def beta_of(membrane_ratio: float, shear_ratio: float, final_stretch: float) -> float:
    """beta = (e a/a0 - 4 s) / (1 + 4 s/3), e = E_m/K, s = mu_s/K, final_stretch = a/a0."""
    s = shear_ratio
    return (membrane_ratio * final_stretch - 4.0 * s) / (1.0 + 4.0 * s / 3.0)


def membrane_ratio_of(beta: float, shear_ratio: float, final_stretch: float) -> float:
    """Inverse of :func:`beta_of` for E_m/K."""
    s = shear_ratio
    return (beta * (1.0 + 4.0 * s / 3.0) + 4.0 * s) / final_stretch


# ============================================================ free series ====
def free_series_fraction(x) -> np.ndarray:
    """(a(t) - a)/(a0 - a) = (6/pi^2) sum_n n^-2 exp(-n^2 x), x = t/tau_TF = pi^2 D t/a^2.

    Accurate to about 1e-15 absolute for every ``x >= 0``: for ``D t/a^2 < 0.05`` the
    equivalent short-time form ``1 - 6 sqrt(tau) (1/sqrt(pi) + 2 sum ierfc(n/sqrt(tau))) + 3 tau``
    (Crank, The Mathematics of Diffusion, eq. 6.20) is used, where the exponential series would
    need millions of terms.
    """
    x = np.asarray(x, dtype=float)
    if np.any(x < 0) or not np.all(np.isfinite(x)):
        raise ParameterError("the series needs finite non-negative times.")
    return _series_of_tau(x / math.pi**2)


def _series_of_tau(tau: np.ndarray) -> np.ndarray:
    """S(tau) = (6/pi^2) sum n^-2 exp(-n^2 pi^2 tau), tau = D t / a^2 >= 0."""
    tau = np.asarray(tau, dtype=float)
    out = np.empty_like(tau)
    short = tau < SHORT_TIME_TAU
    ts = tau[short]
    s = np.sqrt(ts)
    acc = np.full_like(ts, 1.0 / _SQRT_PI)
    pos = ts > 0
    for n in range(1, 11):
        z = n / s[pos]
        # ierfc(z) = exp(-z^2)/sqrt(pi) - z erfc(z) = exp(-z^2) (1/sqrt(pi) - z erfcx(z))
        acc[pos] += 2.0 * np.exp(-z * z) * (1.0 / _SQRT_PI - z * erfcx(z))
    out[short] = 1.0 - 6.0 * s * acc + 3.0 * ts
    tl = tau[~short]
    n = np.arange(1, 41, dtype=float)[:, None]
    out[~short] = 6.0 / math.pi**2 * np.sum(np.exp(-n**2 * math.pi**2 * tl[None, :]) / n**2,
                                            axis=0)
    return out


def free_series_stretch(time_s, initial_radius: float, final_radius: float, D: float):
    """Surface stretch a(t)/a0 of the free, shear-free sphere (the classic TF series)."""
    p = TFParameters(initial_radius, final_radius, D)
    frac = free_series_fraction(np.asarray(time_s, dtype=float) / p.tau_TF)
    return (final_radius - p.delta_a0 * frac) / initial_radius


# ====================================================== eigen-expansion ====
def _g(x, beta):
    """x^2 (x j0(x) + beta j1(x)): zero at the eigenvalues."""
    return (x * x + beta) * np.sin(x) - beta * x * np.cos(x)


def mode_roots(beta: float, n_modes: int) -> np.ndarray:
    """The first ``n_modes`` positive roots of x j0(x) + beta j1(x) = 0 (beta > -3).

    Each lies in a known bracket: beta = 0: n pi; beta > 0: (n pi, n pi + pi/2);
    -3 < beta < 0: (n pi - pi/2, n pi), the first in (0, pi).  Vectorised bisection to the
    last bit.
    """
    if not beta > -3.0:
        raise ParameterError(f"beta = {beta!r} is not allowed: it must exceed -3 (K > 0).")
    n = np.arange(1, n_modes + 1, dtype=float)
    if beta == 0.0:
        return n * math.pi
    if beta > 0:
        lo, hi = n * math.pi, n * math.pi + math.pi / 2
    else:
        lo, hi = n * math.pi - math.pi / 2, n * math.pi
        # g ~ x^3 (1 + beta/3) > 0 near 0: start just above 0
        lo[0] = 1e-3
        for _ in range(40):
            if _g(lo[0], beta) > 0:
                break
            lo[0] *= 0.5
        else:
            raise ParameterError(f"beta = {beta!r} is too close to -3 (K -> 0): the slowest "
                                 "mode cannot be resolved.")
    glo = _g(lo, beta)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if np.all((mid == lo) | (mid == hi)):
            break
        gm = _g(mid, beta)
        same = np.sign(gm) == np.sign(glo)
        lo = np.where(same, mid, lo)
        glo = np.where(same, gm, glo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def default_n_modes(beta: float) -> int:
    """Modes for ~1e-10 accuracy of :func:`surface_modes` (tail error ~ beta^2.7 / N^3)."""
    return int(min(200_000, max(1000, math.ceil(500 * abs(beta)))))


def fit_n_modes(beta: float) -> int:
    """Modes used by the fit: ~1e-8 accuracy, far below any measurement noise."""
    return int(min(40_000, max(400, math.ceil(100 * abs(beta)))))


@dataclass(frozen=True)
class Modes:
    """Surface displacement v(1, tau) = sum_n w_n exp(-x_n^2 tau) of the eigen-expansion."""

    beta: float
    x: np.ndarray          # eigenvalues (roots)
    w: np.ndarray          # surface weights c_n j1(x_n)

    def __call__(self, tau) -> np.ndarray:
        """v(1, tau) = u(a)/Delta a0 (from -1 at tau = 0 to 0), any tau >= 0."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        beta = self.beta
        n = np.arange(1, self.x.size + 1, dtype=float)
        # Kummer: w_n ~ -2 (3 + beta)/(n pi)^2 and x_n^2 ~ (n pi)^2 + 2 beta for large n;
        # that part is summed in closed form through the free series S(tau).
        w0 = -2.0 * (3.0 + beta) / (n * math.pi)**2
        lam0 = (n * math.pi)**2 + 2.0 * beta
        out = -(3.0 + beta) / 3.0 * np.exp(-2.0 * beta * tau) * _series_of_tau(tau)
        chunk = max(1, 4_000_000 // max(1, self.x.size))
        for i in range(0, tau.size, chunk):
            t = tau[i:i + chunk][None, :]
            out[i:i + chunk] += np.sum(self.w[:, None] * np.exp(-self.x[:, None]**2 * t)
                                       - w0[:, None] * np.exp(-lam0[:, None] * t), axis=0)
        return out

    @property
    def slowest_rate(self) -> float:
        return float(self.x[0]**2)


def surface_modes(beta: float, n_modes: int | None = None) -> Modes:
    """Eigen-expansion of the surface displacement for the surface number ``beta``.

    Modes ``j1(x_n rho)`` (``theta = x_n j0(x_n rho)``), orthogonal under ``int rho^2``;
    ``c_n = int(-rho) j1 rho^2 / int j1^2 rho^2 = -(j2(x_n)/x_n) / ((j1^2 - j0 j2)/2)``.
    """
    beta = float(beta)
    N = default_n_modes(beta) if n_modes is None else int(n_modes)
    x = mode_roots(beta, N)
    j0, j1, j2 = spherical_jn(0, x), spherical_jn(1, x), spherical_jn(2, x)
    c = -(j2 / x) / (0.5 * (j1 * j1 - j0 * j2))
    return Modes(beta=beta, x=x, w=c * j1)


def default_tau_end(beta: float, fraction: float = END_FRACTION) -> float:
    """tau at which ``fraction`` of the change is left (first mode; higher ones are gone)."""
    m = surface_modes(beta, 4)
    return float(math.log(abs(m.w[0]) / fraction) / m.slowest_rate)


# ====================================================== numerical solver ====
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


# ============================================================ the solver ====
def solve_tf(params: TFParameters, *, t_end: float | None = None, hours: float | None = None,
             tau_end: float | None = None, times_s=None, method: str = "numerical",
             n_elements: int = N_ELEMENTS, n_steps: int = N_STEPS) -> SwellingResult:
    """Surface history of the TF model as a :class:`SwellingResult` (``solver="linear"``).

    End time: one of ``t_end`` (s), ``hours``, ``tau_end`` (= D t/a^2); default: when
    ``END_FRACTION`` of the change is left.  ``times_s``: extra output times (s), computed
    exactly (merged into the steps).  ``method``: ``"numerical"`` (the FE/Crank-Nicolson
    solver) or ``"modes"`` (the eigen-expansion on the same time nodes).
    """
    if method not in ("numerical", "modes"):
        raise ParameterError(f"unknown method {method!r}: choose 'numerical' or 'modes'.")
    for name, val in (("n_elements", n_elements), ("n_steps", n_steps)):
        if not (isinstance(val, (int, np.integer)) and not isinstance(val, bool) and val >= 8):
            raise ParameterError(f"{name} = {val!r} is not allowed: it must be an integer >= 8.")
    given = [x is not None for x in (t_end, hours, tau_end)]
    if sum(given) > 1:
        raise ParameterError("give only one of t_end (s), hours and tau_end.")
    spt = params.seconds_per_tau
    beta = params.beta
    if t_end is not None:
        tau_end = _check_positive("the end time", t_end, " s") / spt
    elif hours is not None:
        tau_end = 3600.0 * _check_positive("the end time", hours, " h") / spt
    elif tau_end is not None:
        tau_end = _check_positive("tau_end", tau_end)
    else:
        tau_end = default_tau_end(beta)
    extra = None
    if times_s is not None:
        ts = np.asarray(times_s, dtype=float)
        if ts.size and (not np.all(np.isfinite(ts)) or np.any(ts < 0)):
            raise ParameterError("output times must be finite and non-negative.")
        extra = ts / spt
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
        # the requested times are nodes: report them exactly (no tau -> s round-off)
        idx = np.clip(np.searchsorted(taus, extra), 0, taus.size - 1)
        idx_lo = np.clip(idx - 1, 0, taus.size - 1)
        idx = np.where(np.abs(taus[idx_lo] - extra) < np.abs(taus[idx] - extra), idx_lo, idx)
        time_s[idx] = np.asarray(times_s, dtype=float)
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
        solver="linear", time_scale="physical", seconds_per_tau=spt,
        equilibrium_stretch=params.final_stretch, parameters=params.to_dict(),
        complete=True, message="",
        stats={"method": method, "scheme": scheme, "beta": beta, "n_time_nodes": int(taus.size),
               "final_surface_stress_Pa": params.final_surface_stress,
               "water_uptake_definition": "stretch^3 - 1: water volume per initial volume",
               "flux_integral_note": "no independent flux in the TF model: equals water_uptake"})


# ============================================================= fitting ====
@dataclass
class TFFit:
    """Result of :func:`fit_tf`.  Lengths in the unit of the radii given (D in unit^2/s)."""

    D: float
    D_stderr: float
    constrained: bool
    membrane_ratio: float
    membrane_ratio_stderr: float
    beta: float
    beta_stderr: float
    shear_ratio: float
    membrane_modulus: float              # Pa, NaN without bulk_modulus
    membrane_modulus_stderr: float
    initial_radius: float
    final_radius: float
    residual_norm: float                 # sqrt(RSS) of the (log) residuals
    rss: float
    n_points: int
    n_params: int
    s2: float                            # RSS / (m - p)
    covariance: np.ndarray               # of (D, E_m/K) (or D alone)
    correlation: float                   # of D and E_m/K (NaN if free)
    weighting: str
    success: bool
    message: str
    nfev: int
    time_s: np.ndarray
    stretch: np.ndarray
    fitted_stretch: np.ndarray
    params: TFParameters = field(repr=False, default=None)

    def history(self, **kwargs) -> SwellingResult:
        """The fitted model's history (numerical solver), including the data times."""
        kwargs.setdefault("times_s", self.time_s)
        if "hours" not in kwargs and "t_end" not in kwargs and "tau_end" not in kwargs:
            kwargs["t_end"] = max(float(self.time_s.max()), 1e-300)
        return solve_tf(self.params, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        return jsonable({
            "model": "Tanaka-Fillmore linear (gelswell.reduced.tanaka_fillmore.fit_tf)",
            "constrained": self.constrained,
            "D": self.D, "D_stderr": self.D_stderr,
            "membrane_ratio": self.membrane_ratio,
            "membrane_ratio_stderr": self.membrane_ratio_stderr,
            "beta": self.beta, "beta_stderr": self.beta_stderr,
            "shear_ratio": self.shear_ratio,
            "membrane_modulus_Pa": self.membrane_modulus,
            "membrane_modulus_stderr_Pa": self.membrane_modulus_stderr,
            "initial_radius": self.initial_radius, "final_radius": self.final_radius,
            "residual_norm": self.residual_norm, "rss": self.rss, "s2": self.s2,
            "n_points": self.n_points, "n_params": self.n_params,
            "covariance": self.covariance, "correlation_D_membrane": self.correlation,
            "weighting": self.weighting, "success": self.success, "message": self.message,
            "nfev": self.nfev,
            "standard_errors": "cov = s^2 (J^T J)^-1, s^2 = RSS/(m - p), J the Jacobian at the "
                               "optimum (of the natural parameters D and E_m/K)",
            "time_s": self.time_s, "stretch": self.stretch,
            "fitted_stretch": self.fitted_stretch,
        })


def _validate_series(time_s, stretch, n_params: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time_s, dtype=float).ravel()
    lam = np.asarray(stretch, dtype=float).ravel()
    if t.size != lam.size:
        raise ParameterError(f"time_s has {t.size} values but stretch has {lam.size}.")
    if t.size < n_params + 2:
        raise ParameterError(f"the fit needs at least {n_params + 2} data points, got {t.size}.")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(lam))):
        raise ParameterError("the times and stretches must be finite numbers.")
    if np.any(t < 0):
        raise ParameterError(f"time {t[t < 0][0]!r} s is negative: times must be >= 0.")
    d = np.diff(t)
    if np.any(d < 0):
        i = int(np.nonzero(d < 0)[0][0])
        raise ParameterError(f"the times are not sorted: {t[i + 1]!r} s comes after "
                             f"{t[i]!r} s (data point {i + 2}).")
    if not t[-1] > 0:
        raise ParameterError("all times are zero: the fit needs times after the start.")
    if np.any(lam <= 0):
        raise ParameterError("the stretches must be positive.")
    return t, lam


def _half_time(t: np.ndarray, lam: np.ndarray, lam_final: float) -> float:
    """First time the data made half of the change 1 -> lam_final (linear interpolation)."""
    prog = (lam - 1.0) / (lam_final - 1.0)
    idx = np.nonzero(prog >= 0.5)[0]
    if idx.size == 0 or idx[0] == 0:
        return float(t[-1] if idx.size == 0 else max(t[idx[0]], t[-1] * 1e-3))
    i = int(idx[0])
    t0, t1, p0, p1 = t[i - 1], t[i], prog[i - 1], prog[i]
    return float(t0 + (0.5 - p0) * (t1 - t0) / (p1 - p0)) if p1 > p0 else float(t1)


def _tau_half(modes: Modes) -> float:
    """tau at which v(1) = -1/2."""
    f = lambda tau: float(modes(np.array([tau]))[0]) + 0.5  # noqa: E731
    hi = 1.0
    while f(hi) < 0:
        hi *= 4.0
    return brentq(f, 0.0, hi, xtol=1e-14)


def fit_tf(time_s, stretch, initial_radius: float | None = None,
           final_radius: float | None = None, constrained: bool = False, *,
           shear_ratio: float = 0.0, bulk_modulus: float | None = None,
           D_guess: float | None = None, membrane_ratio_guess: float | None = None,
           weighting: str = "relative") -> TFFit:
    """Least-squares fit of the TF model to a surface stretch history.

    ``stretch`` is radius / initial radius.  Radii: if neither is given the initial radius is
    1 (stretch units) and the final radius the last stretch; if one is given the other follows
    from the last stretch.  ``D`` is then in (radius unit)^2/s.

    Parameters: ``log D`` and, if ``constrained``, ``log(E_m/K)`` (``mu_s/K = shear_ratio`` held
    fixed: the kinetics only determine ``beta``, see the module docstring).  Residuals:
    ``weighting="relative"`` (default) ``ln(model) - ln(data)`` (right for multiplicative noise)
    or ``"absolute"`` ``model - data``.  Standard errors: ``cov = s^2 (J^T J)^-1``,
    ``s^2 = RSS/(m - p)``, ``J`` the Jacobian of the residuals in the natural parameters
    ``(D, E_m/K)`` at the optimum (central differences).  The model is the exact
    eigen-expansion (:func:`surface_modes`, :func:`fit_n_modes` modes: ~1e-8), which the
    numerical solver matches to ~1e-6.
    """
    if weighting not in ("relative", "absolute"):
        raise ParameterError(f"unknown weighting {weighting!r}: choose 'relative' or 'absolute'.")
    n_params = 2 if constrained else 1
    t, lam = _validate_series(time_s, stretch, n_params)
    shear_ratio = _check_non_negative("the shear ratio mu_s/K", shear_ratio)
    if initial_radius is None and final_radius is None:
        a0, a = 1.0, float(lam[-1])
    elif final_radius is None:
        a0 = _check_positive("the initial radius", initial_radius)
        a = a0 * float(lam[-1])
    elif initial_radius is None:
        a = _check_positive("the final radius", final_radius)
        a0 = a / float(lam[-1])
    else:
        a0 = _check_positive("the initial radius", initial_radius)
        a = _check_positive("the final radius", final_radius)
    _check_radii(a0, a)
    X = a / a0
    if bulk_modulus is not None:
        bulk_modulus = _check_positive("the bulk modulus", bulk_modulus, " Pa")

    def model(D: float, e: float) -> np.ndarray:
        beta = beta_of(e, shear_ratio, X)
        v = surface_modes(beta, fit_n_modes(beta))(D * t / a**2)
        return X + (X - 1.0) * v

    def resid_nat(D: float, e: float) -> np.ndarray:
        m = model(D, e)
        if weighting == "relative":
            return np.log(m) - np.log(lam)
        return m - lam

    t_half = _half_time(t, lam, X)
    # ---- starting point: D from the half-time of the data, for a few membrane values ----
    if constrained:
        if membrane_ratio_guess is not None:
            candidates = [_check_positive("the membrane-ratio guess", membrane_ratio_guess)]
        else:
            candidates = list(np.geomspace(3e-2, 30.0, 7))
    else:
        candidates = [0.0]
    best = None
    for e in candidates:
        beta = beta_of(e, shear_ratio, X)
        if not -3 < beta < BETA_MAX:
            continue
        D0 = D_guess if D_guess is not None else _tau_half(surface_modes(beta, 200)) * a**2 \
            / t_half
        D0 = _check_positive("the D guess", D0)
        cost = float(np.sum(resid_nat(D0, e)**2))
        if best is None or cost < best[0]:
            best = (cost, D0, e)
    _, D0, e0 = best
    x0 = [math.log(D0)] + ([math.log(e0)] if constrained else [])

    def fun(x):
        D = math.exp(x[0])
        e = math.exp(x[1]) if constrained else 0.0
        if not -3 < beta_of(e, shear_ratio, X) < BETA_MAX:
            return np.full(t.size, 1e3)
        return resid_nat(D, e)

    sol = least_squares(fun, x0, method="trf", jac="3-point", x_scale=1.0,
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=500)
    D = math.exp(sol.x[0])
    e = math.exp(sol.x[1]) if constrained else 0.0
    r = resid_nat(D, e)
    rss = float(r @ r)
    m, p = t.size, n_params
    s2 = rss / (m - p)
    # ---- Jacobian in the natural parameters at the optimum (central differences) ----
    nat = [D] + ([e] if constrained else [])
    J = np.empty((m, p))
    for j in range(p):
        h = 1e-5 * nat[j]
        up, dn = list(nat), list(nat)
        up[j] += h
        dn[j] -= h
        ru = resid_nat(up[0], up[1] if constrained else 0.0)
        rd = resid_nat(dn[0], dn[1] if constrained else 0.0)
        J[:, j] = (ru - rd) / (2 * h)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), math.nan)
    se = np.sqrt(np.abs(np.diag(cov)))
    beta = beta_of(e, shear_ratio, X)
    # d beta / d e = X / (1 + 4 s/3)
    dbeta = X / (1.0 + 4.0 * shear_ratio / 3.0)
    if constrained:
        corr = float(cov[0, 1] / (se[0] * se[1])) if se[0] > 0 and se[1] > 0 else math.nan
        e_se, beta_se = float(se[1]), float(se[1] * dbeta)
    else:
        corr, e_se, beta_se = math.nan, 0.0, 0.0
    Em = e * bulk_modulus if bulk_modulus else (0.0 if e == 0 else math.nan)
    Em_se = e_se * bulk_modulus if bulk_modulus else (0.0 if e == 0 else math.nan)
    params = TFParameters(a0, a, D, shear_ratio=shear_ratio, membrane_ratio=e,
                          bulk_modulus=bulk_modulus)
    return TFFit(
        D=D, D_stderr=float(se[0]), constrained=constrained, membrane_ratio=e,
        membrane_ratio_stderr=e_se, beta=beta, beta_stderr=beta_se, shear_ratio=shear_ratio,
        membrane_modulus=Em, membrane_modulus_stderr=Em_se, initial_radius=a0, final_radius=a,
        residual_norm=math.sqrt(rss), rss=rss, n_points=m, n_params=p, s2=s2, covariance=cov,
        correlation=corr, weighting=weighting, success=bool(sol.success),
        message=str(sol.message), nfev=int(sol.nfev), time_s=t, stretch=lam,
        fitted_stretch=model(D, e), params=params)


# ======================================================== reading data ====
def read_stretch_history(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``time_s`` and ``stretch`` columns of a history CSV (a folder means its history.csv).

    The format of :func:`gelswell.results.read_history_csv`: ``#`` lines and blank lines are
    skipped, the first other line is the header; other columns may hold anything.  Every
    problem is a :class:`ParameterError` naming the file and the line.  The third value is the
    metadata found next to the file: ``{"reference_radius_m": ...}`` from a ``summary.json``
    (``reference_radius_m`` written by this module, ``geometry.a`` by the nonlinear solvers).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "history.csv"
    if not p.is_file():
        raise ParameterError(f"the history file {str(p)!r} does not exist.")
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            raw = fh.readlines()
    except UnicodeDecodeError:
        raise ParameterError(f"{str(p)!r} is not a text CSV file.") from None
    lines = [(i + 1, ln) for i, ln in enumerate(raw)
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ParameterError(f"{str(p)!r} has no header line (it is empty).")
    header = [h.strip() for h in next(csv.reader([lines[0][1]]))]
    missing = [c for c in ("time_s", "stretch") if c not in header]
    if missing:
        raise ParameterError(
            f"{str(p)!r} has no {' and no '.join(repr(c) for c in missing)} column (its "
            f"columns: {', '.join(header)}); the fit needs 'time_s' (seconds) and 'stretch'.")
    it, il = header.index("time_s"), header.index("stretch")
    t, lam = [], []
    for (lineno, text), row in zip(lines[1:], csv.reader([ln for _, ln in lines[1:]])):
        if len(row) != len(header):
            raise ParameterError(f"line {lineno} of {str(p)!r} has {len(row)} fields but the "
                                 f"header has {len(header)}.")
        for col, idx, dest in (("time_s", it, t), ("stretch", il, lam)):
            field_text = row[idx].strip()
            try:
                x = float(field_text)
            except ValueError:
                raise ParameterError(f"line {lineno} of {str(p)!r}: the {col} field "
                                     f"{field_text!r} is not a number.") from None
            if not math.isfinite(x):
                raise ParameterError(f"line {lineno} of {str(p)!r}: the {col} field "
                                     f"{field_text!r} is not a finite number.")
            dest.append(x)
    if not t:
        raise ParameterError(f"{str(p)!r} has a header but no data rows.")
    t_arr, lam_arr = np.array(t), np.array(lam)
    if np.any(t_arr < 0):
        i = int(np.nonzero(t_arr < 0)[0][0])
        raise ParameterError(f"{str(p)!r}: time_s = {t_arr[i]!r} in data row {i + 1} is "
                             "negative; times must be >= 0.")
    d = np.diff(t_arr)
    if np.any(d < 0):
        i = int(np.nonzero(d < 0)[0][0])
        raise ParameterError(f"{str(p)!r}: the times are not sorted (data row {i + 2} has "
                             f"time_s = {t_arr[i + 1]!r} after {t_arr[i]!r}).")
    meta: dict[str, Any] = {"path": str(p)}
    summ = p.parent / "summary.json"
    if summ.is_file():
        try:
            pars = json.loads(summ.read_text()).get("parameters", {}) or {}
        except (ValueError, OSError, AttributeError):
            pars = {}
        for key in ("reference_radius_m", "geometry.a"):
            val = pars.get(key) if isinstance(pars, dict) else None
            if isinstance(val, (int, float)) and math.isfinite(val) and val > 0:
                meta["reference_radius_m"] = float(val)
                meta["reference_radius_source"] = f"{summ} ({key})"
                break
    return t_arr, lam_arr, meta


# ================================================== convergence study ====
#: Check times as fractions k/N of the graded grid: nodes of every grid with N divisible by 8.
CHECK_FRACTIONS = (1 / 8, 1 / 4, 1 / 2, 3 / 4, 1.0)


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
        exact = -_series_of_tau(taus[idx])
        errs.append(float(np.max(np.abs(v[idx] - exact))))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    return {"kind": kind, "levels": levels, "errors": errs, "orders": orders,
            "check_tau": [tau_end * f**time_grading for f in CHECK_FRACTIONS]}


# ================================================================= CLI ====
def add_cli(subparsers) -> None:
    """Register ``gelswell linear`` (called by :func:`gelswell.cli.build_parser`)."""
    q = subparsers.add_parser(
        "linear", help="Tanaka-Fillmore linear model: simulate or fit a history",
        description="Tanaka-Fillmore linear model of a swelling sphere (docs/linear.md). "
        "Simulate: --initial-radius, --final-radius and --D are required; writes "
        "history.csv and summary.json into --out. Fit: --fit FILE fits D (and with "
        "--constrained the membrane ratio E_m/K) to the time_s and stretch columns of FILE "
        "(stretch = radius / initial radius).")
    q.add_argument("--initial-radius", type=float, metavar="R0", help="initial radius a0 (m)")
    q.add_argument("--final-radius", type=float, metavar="R1", help="final radius a (m)")
    q.add_argument("--D", type=float, metavar="D",
                   help="TF diffusivity (K + 4/3 mu_s)/f (m^2/s); with --fit: starting guess")
    q.add_argument("--bulk-modulus", type=float, metavar="K",
                   help="bulk modulus K (Pa): needed for moduli in Pa and stresses in Pa")
    q.add_argument("--shear-modulus", type=float, metavar="MU", help="shear modulus (Pa)")
    q.add_argument("--shear-ratio", type=float, metavar="S", help="mu_s/K (default 0)")
    q.add_argument("--membrane-modulus", type=float, metavar="E",
                   help="membrane modulus E_m (Pa; needs --bulk-modulus)")
    q.add_argument("--membrane-ratio", type=float, metavar="E_K", help="E_m/K (default 0: free)")
    q.add_argument("--hours", type=float, metavar="H",
                   help="end time (h); default: when 1e-6 of the change is left")
    q.add_argument("--method", choices=["numerical", "modes"], default="numerical",
                   help="numerical: FE + Crank-Nicolson (default); modes: eigen-expansion")
    q.add_argument("--elements", type=int, default=N_ELEMENTS, metavar="N",
                   help=f"radial elements (default {N_ELEMENTS})")
    q.add_argument("--steps", type=int, default=N_STEPS, metavar="N",
                   help=f"time steps (default {N_STEPS})")
    q.add_argument("--fit", metavar="FILE", help="fit the model to FILE (a history.csv or a "
                   "CSV with columns time_s and stretch; a folder means its history.csv)")
    q.add_argument("--constrained", action="store_true",
                   help="with --fit: also fit the membrane ratio E_m/K")
    q.add_argument("--reference-radius", type=float, metavar="R",
                   help="with --fit and no radii: the radius (m) of stretch 1, to report D in "
                   "m^2/s (default: from summary.json next to FILE, if any)")
    q.add_argument("--weighting", choices=["relative", "absolute"], default="relative",
                   help="fit residuals: relative (log stretch, default) or absolute")
    q.add_argument("--convergence", action="store_true",
                   help="print the measured orders of the numerical solver and exit")
    q.add_argument("--out", metavar="DIR", help="output folder (simulate: default "
                   "results/linear; fit: fit.json is written only if given)")
    q.set_defaults(func=cmd_linear)
    # argparse takes "-1e-9" for an option name (its negative-number pattern has no exponent);
    # accept it as a number so that the value check can say what is wrong with it.
    q._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _modulus_or_ratio(kind: str, modulus, ratio, K) -> float:
    """The ratio to the bulk modulus from ``--KIND-modulus`` (Pa, needs K) or ``--KIND-ratio``."""
    if modulus is not None and ratio is not None:
        raise ParameterError(f"give --{kind}-modulus or --{kind}-ratio, not both.")
    if modulus is not None:
        if K is None:
            raise ParameterError(f"--{kind}-modulus (Pa) needs --bulk-modulus (Pa); or give "
                                 f"--{kind}-ratio.")
        return _check_non_negative(f"--{kind}-modulus", modulus) / K
    return _check_non_negative(f"--{kind}-ratio", 0.0 if ratio is None else ratio)


def _moduli_ratios(args) -> tuple[float, float, float | None]:
    """(shear ratio, membrane ratio, bulk modulus) from the CLI options."""
    K = args.bulk_modulus
    if K is not None:
        K = _check_positive("--bulk-modulus", K, " Pa")
    s = _modulus_or_ratio("shear", args.shear_modulus, args.shear_ratio, K)
    e = _modulus_or_ratio("membrane", args.membrane_modulus, args.membrane_ratio, K)
    return s, e, K


def cmd_linear(args) -> int:
    if args.convergence:
        return _cmd_convergence()
    if args.fit:
        return _cmd_fit(args)
    return _cmd_simulate(args)


def _cmd_convergence() -> int:
    for kind in ("time", "space"):
        st = convergence_study(kind)
        what = "time steps" if kind == "time" else "elements"
        print(f"{kind} refinement (free, shear-free sphere vs the series; max error at tau = "
              + ", ".join(f"{x:.4g}" for x in st["check_tau"]) + "):")
        for i, (L, e) in enumerate(zip(st["levels"], st["errors"])):
            order = f"   order {st['orders'][i - 1]:.3f}" if i else ""
            print(f"  {L:6d} {what:<11} error {e:.3e}{order}")
    return 0


def _cmd_simulate(args) -> int:
    for opt, name in ((args.constrained, "--constrained"),
                      (args.reference_radius is not None, "--reference-radius")):
        if opt:
            raise ParameterError(f"{name} only applies with --fit FILE.")
    missing = [o for o, v in (("--initial-radius", args.initial_radius),
                              ("--final-radius", args.final_radius), ("--D", args.D)) if v is None]
    if missing:
        raise ParameterError("a simulation needs " + ", ".join(missing)
                             + " (or use --fit FILE to fit a history).")
    s, e, K = _moduli_ratios(args)
    params = TFParameters(_check_positive("--initial-radius", args.initial_radius, " m"),
                          _check_positive("--final-radius", args.final_radius, " m"),
                          _check_positive("--D", args.D, " m^2/s"), shear_ratio=s,
                          membrane_ratio=e, bulk_modulus=K)
    res = solve_tf(params, hours=args.hours, method=args.method, n_elements=args.elements,
                   n_steps=args.steps)
    out = Path(args.out) if args.out else Path("results") / "linear"
    res.save(out)
    s95 = res.time_to_fraction(0.95)
    s95_txt = f"{s95 / 3600:.4g} h" if math.isfinite(s95) else "not reached by the end time"
    stress = params.final_surface_stress
    stress_txt = (f"{stress / 1e6:.4g} MPa" if math.isfinite(stress)
                  else "unknown (give --bulk-modulus in Pa)")
    print(f"TF linear model ({'free' if e == 0 else 'membrane'}, beta = {params.beta:.4g}): "
          f"stretch 1 -> {params.final_stretch:.6g}, D = {params.D:.4g} m^2/s, tau_TF = "
          f"{params.tau_TF / 3600:.4g} h; stretch {res.final_stretch:.6g} at "
          f"{res.time_h[-1]:.4g} h; 95 % of the change after {s95_txt}; final surface "
          f"stress {stress_txt}; outputs in {out}/")
    return 0


def _cmd_fit(args) -> int:
    if args.hours is not None:
        raise ParameterError("--hours does not apply with --fit (the data set the times).")
    for opt, name in ((args.membrane_modulus is not None, "--membrane-modulus"),
                      (args.membrane_ratio is not None, "--membrane-ratio")):
        if opt:
            raise ParameterError(f"{name} does not apply with --fit (the fit determines the "
                                 "membrane ratio with --constrained).")
    t, lam, meta = read_stretch_history(args.fit)
    s, _, K = _moduli_ratios(args)
    a0, a = args.initial_radius, args.final_radius
    unit = "m"
    if a0 is None and a is None:
        R = args.reference_radius
        if R is not None:
            R = _check_positive("--reference-radius", R, " m")
            src = "--reference-radius"
        else:
            R = meta.get("reference_radius_m")
            src = meta.get("reference_radius_source")
        if R is not None:
            a0, a = R, R * float(lam[-1])
            note = (f"radii from the stretch: initial 1, final {lam[-1]:.6g} (last stretch), "
                    f"with stretch 1 = {R:.6g} m from {src}")
        else:
            a0, a, unit = 1.0, float(lam[-1]), "a0"
            note = (f"radii from the stretch: initial 1, final {lam[-1]:.6g} (last stretch); "
                    "D in units of a0^2/s (give --initial-radius or --reference-radius for m^2/s)")
    else:
        if args.reference_radius is not None:
            raise ParameterError("--reference-radius cannot be combined with --initial-radius "
                                 "or --final-radius (the stretch is then radius/initial radius).")
        note = "stretch taken as radius / initial radius"
    fit = fit_tf(t, lam, a0, a, constrained=args.constrained, shear_ratio=s, bulk_modulus=K,
                 D_guess=None if args.D is None else _check_positive("--D", args.D, " m^2/s"),
                 weighting=args.weighting)
    dunit = "m^2/s" if unit == "m" else "a0^2/s"
    print(f"TF fit of {meta['path']} ({'constrained' if fit.constrained else 'free'}, "
          f"{fit.n_points} points, {fit.weighting} residuals; {note}):")
    print(f"  D        = {fit.D:.5e} +/- {fit.D_stderr:.2e} {dunit}")
    if fit.constrained:
        print(f"  E_m/K    = {fit.membrane_ratio:.5g} +/- {fit.membrane_ratio_stderr:.2g}   "
              f"(mu_s/K = {fit.shear_ratio:g} held fixed; correlation with D "
              f"{fit.correlation:+.3f})")
        if K is not None:
            print(f"  E_m      = {fit.membrane_modulus:.5g} +/- {fit.membrane_modulus_stderr:.2g}"
                  " Pa")
    print(f"  beta     = {fit.beta:.5g}" + (f" +/- {fit.beta_stderr:.2g}" if fit.constrained
                                           else ""))
    print(f"  initial radius {fit.initial_radius:.6g} {unit}, final radius "
          f"{fit.final_radius:.6g} {unit}")
    rms = fit.residual_norm / math.sqrt(fit.n_points)
    print(f"  residual norm {fit.residual_norm:.4g} (RMS {rms:.3g}"
          + (" in ln(stretch)" if fit.weighting == "relative" else "") + f"), {fit.nfev} "
          f"evaluations{'' if fit.success else '; the optimiser did not converge: ' + fit.message}")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        d = fit.to_dict()
        d.update({"source": meta["path"], "length_unit": unit, "D_unit": dunit, "radii": note})
        with open(out / "fit.json", "w") as fh:
            json.dump(jsonable(d), fh, indent=2)
        print(f"  fit written to {out / 'fit.json'}")
    return 0


__all__ = [
    "TFParameters", "TFFit", "Modes", "beta_of", "membrane_ratio_of", "free_series_fraction",
    "free_series_stretch", "surface_modes", "mode_roots", "surface_numerical", "solve_tf",
    "fit_tf", "read_stretch_history", "convergence_study", "default_tau_end", "add_cli",
]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_cmd_convergence())
