"""The mixed (u, mu) swelling problem over a Shape: mesh, spaces, UFL residual, boundary
conditions and initial state (docs/model.md section 4).

Unknowns: displacement ``u`` (units of the dry size ``geometry.a``) and chemical potential
``mu`` (units of kT).  Stresses in kT/Omega, time tau = D0 t / a^2.  Everything that depends
on the geometry (measure weight, F(u), its variation, gradients, the named boundaries, the
membrane traction) comes from the shape (:mod:`gelswell.geometry`).

Mechanics at the new time level, for all v with v = 0 on the symmetry boundary:
    int s(F, mu) : dF(v) w dX + int_bath t_m(u) v dA = 0     (t_m: the membrane's Robin traction)
Solvent, theta-method on the flux, for all q with q = 0 on the bath:
    int (J - J_n) q w dX
      + dt int [theta M grad mu . grad q + (1 - theta) M_n grad mu_n . grad q] w dX = 0
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from gelswell.fem import compat
from gelswell.fem.formulation import formulation_of
from gelswell.geometry.radial import RadialShape, shape_of
from gelswell.model import constitutive as cl
from gelswell.model.parameters import Parameters


def constants(msh, params: Parameters) -> cl.Coefficients:
    """Material groups as dolfinx Constants (one compiled form serves any values)."""
    c = cl.Coefficients.from_parameters(params)

    def K(x):
        return fem.Constant(msh, PETSc.ScalarType(x))

    return cl.Coefficients(n=K(c.n), alpha=K(c.alpha), chi0=K(c.chi0), chi1=K(c.chi1),
                           beta=K(c.beta), delta=K(c.delta), g_m=K(c.g_m),
                           h_over_a=K(c.h_over_a), law=c.law,
                           log_floor=params.numerics.log_floor, permeability=c.permeability,
                           mixing=c.mixing, network=c.network)


@dataclass
class MixedProblem:
    """The mesh, forms, functions and boundary conditions of one run."""

    geom: RadialShape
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
    tag: dict                # boundary name -> facet tag
    J0: float = 1.0
    bcs: list | None = None
    mu_b: fem.Constant | None = None       # bath value of mu (0 but inside a continuation)
    bath_mu_dofs: np.ndarray | None = None
    facet_tags: object = None                # the named boundaries' facet tags
    unit_initial: tuple | None = None        # 1-D: the interpolants of rho and 1 (initial_state)
    form: object = None                      # the formulation (fem/formulation.py)

    @property
    def msh(self):
        return self.W.mesh

    def ds_of(self, name: str):
        """Surface measure of the named boundary."""
        return self.ds(self.tag[name])

    def set_coefficients(self, c: cl.Coefficients, names) -> None:
        """The forms' Constants ``names`` set to the numbers of ``c`` (another parameter
        set of the same forms, fem/reuse.py)."""
        for name in names:
            getattr(self.c, name).value = getattr(c, name)


def build(msh, params: Parameters, facet_tags, tag: dict) -> MixedProblem:
    """The forms of the mixed problem on ``msh`` with boundaries ``tag`` (name -> facet tag)."""
    num = params.numerics
    geom = shape_of(params).bind(msh)
    form = formulation_of(geom)
    W = form.space(msh, num)
    w, w_n = fem.Function(W), fem.Function(W)
    w.name = "state"
    w_test = ufl.TestFunction(W)
    fields, tests = ufl.split(w), ufl.split(w_test)   # (u, mu) or, on a mesh, (u, mu, p)
    u, mu = fields[:2]
    u_n, mu_n = ufl.split(w_n)[:2]
    v, q = tests[:2]
    c = constants(msh, params)
    dt = fem.Constant(msh, PETSc.ScalarType(num.first_step))
    theta = fem.Constant(msh, PETSc.ScalarType(num.theta))

    md = {"quadrature_degree": num.quadrature_degree}
    dx = ufl.Measure("dx", domain=msh, metadata=md)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=facet_tags, metadata=md)
    wgt = geom.weight()

    F, F_n = geom.F(u), geom.F(u_n)
    J, J_n = ufl.det(F), ufl.det(F_n)

    # mechanics, docs/model.md section 4 (nominal stress of section 3, tensor form)
    s, R_pres = form.stress(fields, tests, F, J, c, wgt, dx, form.pressure(params))
    R_mech = ufl.inner(s, geom.dF(v)) * wgt * dx
    if c.law != "none":   # the membrane (section 5)
        R_mech += form.membrane(geom, c, u, v, w, w_test, ds(tag["bath"]))

    # solvent: Darcy flux with the mobility tensor M = (D/D0)(J-1) C^-1 (eq. 14-15)
    flux = ufl.dot(cl.mobility(F, c), geom.grad(mu))
    flux_n = ufl.dot(cl.mobility(F_n, c), geom.grad(mu_n))
    R_solv = ((J - J_n) * q
              + dt * ufl.dot(theta * flux + (1 - theta) * flux_n, geom.grad(q))) * wgt * dx

    R = R_mech + R_solv
    if R_pres is not None:
        R += R_pres
    dw = ufl.TrialFunction(W)
    return MixedProblem(geom=geom, W=W, w=w, w_n=w_n, w_trial=fem.Function(W), c=c, dt=dt,
                        theta=theta, residual=R, residual_solvent=R_solv,
                        jacobian=ufl.derivative(R, w, dw), dx=dx, ds=ds, tag=tag,
                        J0=params.material.J0, facet_tags=facet_tags, form=form)


def boundary_conditions(prob: MixedProblem, tags, fdim: int) -> None:
    """u = 0 on the fixed boundary (symmetry or substrate), mu = mu_b on the bath (mu_b
    stays 0, the bath; it differs from 0 only inside the Newton continuation of a step that
    starts from a state with another surface value: the jump at t = 0+)."""
    W = prob.W
    prob.mu_b = fem.Constant(prob.msh, PETSc.ScalarType(0.0))
    prob.bath_mu_dofs = compat.sub_dofs(W, 1, fdim, tags.find(prob.tag["bath"]))
    bath = compat.constant_bc(W, 1, prob.bath_mu_dofs, prob.mu_b)
    prob.bcs = prob.form.bcs(prob, tags, fdim, bath)


def initial_state(prob: MixedProblem, params: Parameters) -> float:
    """Uniform, stress-free J0 (docs/model.md section 4) into w_n and w; returns mu0."""
    J0 = params.material.J0
    lam0 = J0 ** (1.0 / 3.0)
    mu0 = float(cl.initial_chemical_potential(J0, cl.Coefficients.from_parameters(params)))
    prob.form.initial_state(prob, params, lam0, mu0)
    prob.w_n.x.scatter_forward()
    prob.w.x.array[:] = prob.w_n.x.array
    return mu0


def setup(comm, params: Parameters) -> MixedProblem:
    """Mesh, named boundaries, forms, boundary conditions and initial state of a run."""
    shape = shape_of(params)
    msh, facet_tags, tag, fdim = formulation_of(shape).mesh(comm, params, shape)
    prob = build(msh, params, facet_tags, tag)
    boundary_conditions(prob, facet_tags, fdim)
    return prob
