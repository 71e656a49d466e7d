"""The exact eigenfunction expansion of the surface displacement for any surface number
``beta`` (:func:`surface_modes`), with its slowly converging tail summed in closed
form (docs/linear.md section 2)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import spherical_jn

from gelswell.errors import ParameterError
from gelswell.reduced.tanaka_fillmore.series import series_of_tau

#: Default end of a run: when this fraction of the change is left (first-mode estimate).
END_FRACTION = 1e-6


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
        out = -(3.0 + beta) / 3.0 * np.exp(-2.0 * beta * tau) * series_of_tau(tau)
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
