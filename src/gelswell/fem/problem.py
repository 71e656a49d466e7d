"""UFL residual of the mixed (u, mu) swelling problem (MODEL.md section 4).

Unknowns: radial displacement ``u`` (units of the dry radius) and chemical potential ``mu``
(units of kT) on the dry radius rho in [0, 1].  Stresses in kT/Omega, time tau = D0 t / a^2.

Mechanics at the new time level, for all v with v(0) = 0:
    int s(F, mu) : dF(v) rho^2 drho + lambda_t(1)^2 P_m(lambda_t(1)) v(1) = 0
Solvent, theta-method on the flux, for all q with q(1) = 0:
    int (J - J_n) q rho^2 drho + dt int [theta M grad mu . grad q + (1 - theta) M_n grad mu_n . grad q] rho^2 drho = 0
"""
from __future__ import annotations

from dataclasses import dataclass

import ufl
from dolfinx import fem
from petsc4py import PETSc

from gelswell.fem import compat
from gelswell.geometry.radial import Sphere, shape_of
from gelswell.model import constitutive as cl
from gelswell.model.parameters import Parameters

SURFACE, CENTRE = 1, 2


def constants(msh, params: Parameters) -> cl.Coefficients:
    """Material groups as dolfinx Constants (one compiled form serves any values)."""
    c = cl.Coefficients.from_parameters(params)

    def K(x):
        return fem.Constant(msh, PETSc.ScalarType(x))

    return cl.Coefficients(n=K(c.n), alpha=K(c.alpha), chi0=K(c.chi0), chi1=K(c.chi1),
                           beta=K(c.beta), delta=K(c.delta), g_m=K(c.g_m),
                           h_over_a=K(c.h_over_a), law=c.law,
                           log_floor=params.numerics.log_floor)


@dataclass
class MixedProblem:
    """The forms and functions of one run."""

    geom: Sphere
    W: fem.FunctionSpace
    w: fem.Function          # unknown at the new time level
    w_n: fem.Function        # previous time level
    w_trial: fem.Function    # scratch state for the Newton domain guard
    c: cl.Coefficients
    dt: fem.Constant
    theta: fem.Constant
    residual: ufl.Form
    residual_solvent: ufl.Form
    jacobian: ufl.Form
    dx: ufl.Measure
    ds: ufl.Measure


def build(msh, params: Parameters, facet_tags) -> MixedProblem:
    num = params.numerics
    geom = shape_of(params).bind(msh)
    W = compat.mixed_space(msh, num.degree_u, num.degree_mu)
    w, w_n = fem.Function(W), fem.Function(W)
    w.name = "state"
    u, mu = ufl.split(w)
    u_n, mu_n = ufl.split(w_n)
    v, q = ufl.TestFunctions(W)
    c = constants(msh, params)
    dt = fem.Constant(msh, PETSc.ScalarType(num.first_step))
    theta = fem.Constant(msh, PETSc.ScalarType(num.theta))

    md = {"quadrature_degree": num.quadrature_degree}
    dx = ufl.Measure("dx", domain=msh, metadata=md)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=facet_tags, metadata=md)
    wgt = geom.weight()

    F, F_n = geom.F(u), geom.F(u_n)
    J, J_n = ufl.det(F), ufl.det(F_n)

    # mechanics, MODEL.md section 4 (nominal stress of section 3, tensor form)
    s = cl.nominal_stress(F, mu, c)
    R_mech = ufl.inner(s, geom.dF(v)) * wgt * dx
    if c.law != "none":
        R_mech += geom.membrane_traction(u, c) * v * ds(SURFACE)  # Robin traction, section 5

    # solvent: Darcy flux with the mobility tensor M = (D/D0)(J-1) C^-1 (eq. 14-15)
    flux = ufl.dot(cl.mobility(F, c), geom.grad(mu))
    flux_n = ufl.dot(cl.mobility(F_n, c), geom.grad(mu_n))
    R_solv = ((J - J_n) * q
              + dt * ufl.dot(theta * flux + (1 - theta) * flux_n, geom.grad(q))) * wgt * dx

    R = R_mech + R_solv
    dw = ufl.TrialFunction(W)
    return MixedProblem(geom=geom, W=W, w=w, w_n=w_n, w_trial=fem.Function(W), c=c, dt=dt, theta=theta, residual=R,
                        residual_solvent=R_solv, jacobian=ufl.derivative(R, w, dw),
                        dx=dx, ds=ds)
