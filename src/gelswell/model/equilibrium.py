"""The final homogeneous state (docs/model.md section 6), to machine precision.

At equilibrium ``lambda_r = lambda_t = lambda``, ``J = lambda^3`` and ``mu = 0``:

    mu_mix(lambda^3) + n (lambda^2 - 1)/lambda^3 + P_m(lambda) = 0

The root is bracketed by a log-spaced scan (first sign change above ``J = 1``), found by
Brent's method and polished by Newton's method with the exact derivative.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import EquilibriumError
from . import constitutive as cl
from . import membrane
from .parameters import Parameters


@dataclass(frozen=True)
class EquilibriumState:
    stretch: float                 # lambda = r/R at the surface (and everywhere)
    J: float                       # swelling ratio lambda^3
    fluid_fraction: float          # 1 - 1/J
    polymer_fraction: float        # 1/J
    surface_stress_Pa: float       # total true radial stress at the surface, -P_m (compressive < 0)
    membrane_pressure_Pa: float    # P_m(lambda)
    pore_pressure_Pa: float        # p = mu - mu_mix = -mu_mix(J)
    osmotic_pressure_Pa: float     # Pi = mu_mix(J) kT/Omega
    effective_stress_Pa: float     # sigma' = n (lambda^2 - 1)/J kT/Omega
    D_inf_m2_s: float              # D0 (J-1)/J J^beta (eq. 15, unshifted, as the paper quotes)
    residual: float                # of the scalar equation, in kT
    chi: float                     # chi(J_inf)

    def as_dict(self) -> dict:
        return asdict(self)


def residual(lam, c: cl.Coefficients):
    """mu at the surface of the homogeneous state of stretch lam (in kT); zero at equilibrium."""
    J = lam**3
    return cl.mu_mix(J, c) + c.n * (lam**2 - 1) / lam**3 + membrane.pressure(lam, c)


def residual_dlam(lam, c: cl.Coefficients):
    return (cl.dmu_mix_dJ(lam**3, c) * 3 * lam**2 + c.n * (-lam**-2 + 3 * lam**-4)
            + membrane.pressure_dlam(lam, c))


def equilibrium_stretch(c: cl.Coefficients, lam_max: float = 1e3) -> float:
    """The smallest root lambda > 1 of :func:`residual`."""
    lam_lo = (1.0 + 1e-14) ** (1.0 / 3.0)
    grid = np.concatenate([[lam_lo], np.geomspace(1.0 + 1e-9, lam_max, 4000)])
    with np.errstate(all="ignore"):
        vals = np.asarray(residual(grid, c), dtype=float)   # vectorised scan: ~1 ms
    sign_change = np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0]
    if sign_change.size == 0:
        raise EquilibriumError(
            "no equilibrium stretch between 1 and %g for these parameters" % lam_max)
    i = int(sign_change[0])
    lam = brentq(residual, grid[i], grid[i + 1], args=(c,), xtol=1e-15, rtol=1e-15, maxiter=500)
    for _ in range(3):  # Newton polish: quadratic, from an already ~1e-15 accurate root
        f = residual(lam, c)
        lam_new = lam - f / residual_dlam(lam, c)
        if abs(residual(lam_new, c)) < abs(f):
            lam = lam_new
    return float(lam)


def solve(params: Parameters) -> EquilibriumState:
    """The final homogeneous state of ``params``, SI units."""
    c = cl.Coefficients.from_parameters(params)
    lam = equilibrium_stretch(c)
    J = lam**3
    unit = params.material.stress_unit
    P_m = float(membrane.pressure(lam, c))
    mix = float(cl.mu_mix(J, c))
    return EquilibriumState(
        stretch=lam,
        J=J,
        fluid_fraction=1.0 - 1.0 / J,
        polymer_fraction=1.0 / J,
        surface_stress_Pa=-P_m * unit + 0.0,  # + 0.0: no "-0.0" for free swelling
        membrane_pressure_Pa=P_m * unit,
        pore_pressure_Pa=-mix * unit,
        osmotic_pressure_Pa=mix * unit,
        effective_stress_Pa=float(c.n * (lam**2 - 1) / J) * unit,
        D_inf_m2_s=params.material.D0 * float(cl.permeability_unshifted(J, c)),
        residual=float(residual(lam, c)),
        chi=float(cl.chi(J, c)),
    )
