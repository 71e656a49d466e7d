"""The constitutive law of the gel, written once (docs/model.md sections 3-5).

Dimensionless throughout: stresses and energy densities in units of ``kT/Omega``, the
chemical potential in units of ``kT``.  Every function works on NumPy values and on UFL
expressions alike (the backend is picked from the arguments), so the same code serves the
FEniCSx solver, the finite-difference solver, the equilibrium root and the tests.

The tensor form (``F`` a 3x3 deformation gradient) is the definition; the radial formulas
for ``F = diag(lambda_r, lambda_t, lambda_t)`` are given for the reduced solvers and are
checked against it in the tests.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gelswell.model import laws
from gelswell.model.backend import NUMPY_OPS, ops  # noqa: F401  (ops: the backend of the law)


# ------------------------------------------------------------ coefficients ----
@dataclass(frozen=True)
class Coefficients:
    """Dimensionless material groups.  Values may be floats or UFL constants."""

    n: Any          # N Omega
    alpha: Any
    chi0: Any
    chi1: Any
    beta: Any
    delta: Any
    g_m: Any = 0.0  # G_m Omega / kT
    h_over_a: Any = 0.0
    law: str = "none"
    #: if > 0, ln(x) for x < log_floor is continued by its quadratic Taylor polynomial at
    #: log_floor (UFL only).  Solvers use it so that a Newton iterate with J <= 1 gives a
    #: finite residual; converged states stay far above it (J >= J0), where it is exact.
    log_floor: float = 0.0
    #: D(J)/D0 (:mod:`gelswell.model.laws`; ``material.permeability``)
    permeability: laws.Permeability = laws.get("paper")
    #: chi(J) (:mod:`gelswell.model.laws`; ``material.mixing``)
    mixing: laws.Mixing = laws.get("paper", "mixing")
    #: W_net(I1, J) (:mod:`gelswell.model.laws`; ``material.network``)
    network: laws.Network = laws.get("neo-hookean", "network")

    @classmethod
    def from_parameters(cls, params) -> "Coefficients":
        m = params.material
        return cls(n=params.n, alpha=m.alpha, chi0=m.chi0, chi1=m.chi1, beta=m.beta,
                   delta=m.delta, g_m=params.g_m, h_over_a=params.h_over_a,
                   law=params.membrane.law, permeability=laws.get(m.permeability),
                   mixing=laws.get(m.mixing, "mixing"),
                   network=laws.get(m.network, "network"))


# ------------------------------------------------------------- mixing ----
def chi(J, c: Coefficients):
    """chi(J) of the law ``c.mixing`` (the paper's: chi0 + chi1 phi (1 - phi) with
    phi = 1/J, eq. 8)."""
    return c.mixing.chi(J, c)


def W_mix(J, c: Coefficients):
    """Flory-Huggins mixing energy per dry volume (eq. 7 with C = (J-1)/Omega)."""
    o = ops(J)
    return (J - 1) * o.ln((J - 1) / J) - o.ln(J) / c.alpha + chi(J, c) * (J - 1) / J


def _ln_guarded(x, floor):
    """ln(x), continued below ``floor`` (> 0) by its quadratic Taylor polynomial (UFL)."""
    import ufl
    y = (x - floor) / floor
    return ufl.conditional(ufl.gt(x, floor), ufl.ln(ufl.max_value(x, floor)),
                           math.log(floor) + y - y**2 / 2)


def mu_mix(J, c: Coefficients):
    """Mixing part of the chemical potential, dW_mix/dJ (eq. 11); also the osmotic pressure Pi."""
    o = ops(J)
    if c.log_floor > 0 and o is not NUMPY_OPS:
        log_term = _ln_guarded(J - 1, c.log_floor) - o.ln(J)
    else:
        log_term = o.ln((J - 1) / J)
    return c.mixing.mu_mix(log_term, J, c)


def dmu_mix_dJ(J, c: Coefficients):
    """d mu_mix / dJ."""
    return c.mixing.dmu_mix_dJ(J, c)


# ---------------------------------------------------- tensor form (any geometry) ----
def W_hat(F, mu, c: Coefficients):
    """Legendre-transformed energy W^(F, mu) = W_net(I1, J) + W_mix(J) - mu (J - 1)
    (the neo-Hookean network: W_net = n/2 (I1 - 3 - 2 ln J))."""
    o = ops(F, mu)
    J = o.det(F)
    I1 = o.inner(F, F)
    return c.network.energy(I1, J, c) + W_mix(J, c) - mu * (J - 1)


def pore_pressure(J, mu, c: Coefficients):
    """p = mu - mu_mix(J) (in kT/Omega)."""
    return mu - mu_mix(J, c)


def nominal_stress(F, mu, c: Coefficients):
    """s = dW^/dF = dW_net/dF - p J F^-T (neo-Hookean: n (F - F^-T) - p J F^-T)."""
    o = ops(F, mu)
    J = o.det(F)
    FinvT = o.transpose(o.inv(F))
    return c.network.nominal(F, c) - pore_pressure(J, mu, c) * J * FinvT


def effective_stress(F, c: Coefficients):
    """Elastic (effective) true stress sigma' (neo-Hookean: n (F F^T - I) / J)."""
    return c.network.tensor(F, c)


def principal_effective(li, stretches, J, c: Coefficients):
    """The principal effective true stress along ``li``, one of the principal ``stretches``
    (neo-Hookean: n (li^2 - 1)/J)."""
    return c.network.principal(li, stretches, J, c)


def true_stress(F, mu, c: Coefficients):
    """Total true stress sigma = sigma' - p I."""
    o = ops(F, mu)
    J = o.det(F)
    return effective_stress(F, c) - pore_pressure(J, mu, c) * o.identity(F)


def permeability(J, c: Coefficients):
    """D(J)/D0 of the law ``c.permeability`` (by default the paper's,
    (J - 1 + delta) J^(beta - 1): eq. 15 with the section 2.8 start-up shift)."""
    return c.permeability(J, c)


def permeability_unshifted(J, c: Coefficients):
    """D(J)/D0 behind the paper time scale (the paper's law: (J - 1)/J J^beta, eq. 15 as the
    paper quotes it)."""
    return c.permeability.unshifted(J, c)


def mobility(F, c: Coefficients):
    """Mobility tensor M = (D(J)/D0) (J - 1) C^-1, C = F^T F (reference-configuration Darcy,
    eq. 14)."""
    o = ops(F)
    J = o.det(F)
    Cinv = o.inv(o.dot(o.transpose(F), F))
    return permeability(J, c) * (J - 1) * Cinv


# ------------------------------------------------------ radial formulas ----
def radial_nominal_stresses(lam_r, lam_t, mu, c: Coefficients):
    """(s_r, s_t) for F = diag(lam_r, lam_t, lam_t) (docs/model.md section 3): J sigma_i /
    lambda_i (neo-Hookean: n (lambda_i - 1/lambda_i) - p J / lambda_i)."""
    J = lam_r * lam_t**2
    p = pore_pressure(J, mu, c)
    e_r, e_t = radial_effective_stresses(lam_r, lam_t, c)
    return J * e_r / lam_r - p * lam_t**2, J * e_t / lam_t - p * lam_r * lam_t


def radial_effective_stresses(lam_r, lam_t, c: Coefficients):
    """(sigma'_r, sigma'_t) (neo-Hookean: n (lambda_i^2 - 1)/J)."""
    J = lam_r * lam_t**2
    st = (lam_r, lam_t, lam_t)
    return principal_effective(lam_r, st, J, c), principal_effective(lam_t, st, J, c)


def radial_mobility(lam_r, lam_t, c: Coefficients):
    """m = (D(J)/D0) (J - 1) lambda_t^4 / J^2 (= M_rr)."""
    J = lam_r * lam_t**2
    return permeability(J, c) * (J - 1) * lam_t**4 / J**2


def initial_chemical_potential(J0, c: Coefficients):
    """Stress-free uniform state J0: mu0 = mu_mix(J0) + sigma'(lambda0) (neo-Hookean:
    n (lambda0^2 - 1)/J0; docs/model.md section 4)."""
    lam0 = J0 ** (1.0 / 3.0)
    return mu_mix(J0, c) + principal_effective(lam0, (lam0,) * 3, J0, c)
