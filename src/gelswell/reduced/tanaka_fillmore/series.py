"""The classic Tanaka-Fillmore series of a free, shear-free sphere (``beta = 0``) and its
short-time form (docs/linear.md section 2)."""
from __future__ import annotations

import math

import numpy as np
from scipy.special import erfcx

from gelswell.errors import ParameterError
from gelswell.reduced.tanaka_fillmore.params import TFParameters

#: Below this tau the free series uses its short-time (ierfc) form.
SHORT_TIME_TAU = 0.05

_SQRT_PI = math.sqrt(math.pi)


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
    return series_of_tau(x / math.pi**2)


def series_of_tau(tau: np.ndarray) -> np.ndarray:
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
