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

from gelswell.fem import compat, meshes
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


def surface_cell(n_cells: int, grading: float) -> float:
    """The thickness of :func:`graded_mesh`'s cell at rho = 1: (1/n_cells)^grading."""
    return (1.0 / n_cells) ** grading


def graded_mesh(comm, n_cells: int, grading: float, inner: float = 0.0):
    """Mesh of [inner, 1], cells shrinking toward rho = 1:
    x -> 1 - (1 - inner) (1 - x)^grading (the fd solver's faces)."""
    msh = compat.interval_mesh(comm, n_cells)
    x = msh.geometry.x
    x[:, 0] = 1.0 - (1.0 - x[:, 0]) ** grading
    if inner:
        x[:, 0] = inner + (1.0 - inner) * x[:, 0]
    return msh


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

    @property
    def msh(self):
        return self.W.mesh

    def ds_of(self, name: str):
        """Surface measure of the named boundary."""
        return self.ds(self.tag[name])


def build(msh, params: Parameters, facet_tags, tag: dict) -> MixedProblem:
    """The forms of the mixed problem on ``msh`` with boundaries ``tag`` (name -> facet tag)."""
    num = params.numerics
    geom = shape_of(params).bind(msh)
    if geom.on_mesh:   # (u, mu, p): the pore pressure p a field of its own (section 4.1)
        W = compat.vector_mixed_space(msh, num.degree_u, num.degree_mu, n_scalars=2)
    else:
        W = compat.mixed_space(msh, num.degree_u, num.degree_mu)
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
    if geom.on_mesh:
        # 2-D and 3-D: near the dry state the gel is almost incompressible (the mixing
        # energy's bulk stiffness is ~1e4 times the shear modulus n), and the pointwise
        # p = mu - mu_mix(det F) of a displacement formulation locks; p is a P1 field and
        # p = mu - mu_mix(J) holds weakly (the Taylor-Hood pair of incompressible elasticity)
        p, r = fields[2], tests[2]
        FinvT = ufl.inv(F).T
        s = c.network.nominal(F, c) - p * J * FinvT
        R_pres = (p - cl.pore_pressure(J, mu, c)) * r * wgt * dx
    else:
        s = cl.nominal_stress(F, mu, c)
        R_pres = None
    R_mech = ufl.inner(s, geom.dF(v)) * wgt * dx
    if c.law != "none" and geom.on_mesh:   # the variation of the surface energy
        R_mech += ufl.derivative(geom.membrane_energy(u, c) * wgt * ds(tag["bath"]), w, w_test)
    elif c.law != "none":
        R_mech += geom.membrane_traction(u, c) * v * ds(tag["bath"])  # Robin traction, section 5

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
                        J0=params.material.J0, facet_tags=facet_tags)


def boundary_conditions(prob: MixedProblem, tags, fdim: int) -> None:
    """u = 0 on the fixed boundary (symmetry or substrate), mu = mu_b on the bath (mu_b
    stays 0, the bath; it differs from 0 only inside the Newton continuation of a step that
    starts from a state with another surface value: the jump at t = 0+)."""
    W = prob.W
    prob.mu_b = fem.Constant(prob.msh, PETSc.ScalarType(0.0))
    prob.bath_mu_dofs = compat.sub_dofs(W, 1, fdim, tags.find(prob.tag["bath"]))
    bath = compat.constant_bc(W, 1, prob.bath_mu_dofs, prob.mu_b)
    geom = prob.geom
    if not geom.on_mesh:
        prob.bcs = [bath]
        if geom.fixed is not None:    # a hollow shape's inner face is free
            fixed = compat.sub_dofs(W, 0, fdim, tags.find(prob.tag[geom.fixed]))
            prob.bcs = [compat.zero_bc(W, 0, fixed), bath]
        return
    prob.bcs = [bath]
    for name, components in geom.held.items():   # held at the prepared value (l0 - 1) X_j
        if name not in prob.tag:
            continue
        facets = tags.find(prob.tag[name])
        for j in components:
            prob.bcs.append(compat.component_bc(
                W, 0, j, fdim, facets, lambda x, j=j: (geom.l0 - 1.0) * x[j]))


def initial_state(prob: MixedProblem, params: Parameters) -> float:
    """Uniform, stress-free J0 (docs/model.md section 4) into w_n and w; returns mu0."""
    J0 = params.material.J0
    lam0 = J0 ** (1.0 / 3.0)
    mu0 = float(cl.initial_chemical_potential(J0, cl.Coefficients.from_parameters(params)))
    if prob.geom.on_mesh:
        prob.w_n.sub(0).interpolate(prob.geom.initial_displacement)
        p0 = float(cl.pore_pressure(J0, mu0, cl.Coefficients.from_parameters(params)))
        prob.w_n.sub(2).interpolate(lambda x: np.full(x.shape[1], p0))
        prob.w_n.sub(1).interpolate(lambda x: np.full(x.shape[1], mu0))
    else:
        # u = (lam0 - 1) rho and mu = mu0 are linear in (lam0 - 1, mu0): the interpolants
        # of rho and of 1, made once per discretisation (a reused one, fem/reuse.py), scaled
        if prob.unit_initial is None:
            prob.w_n.x.array[:] = 0.0
            prob.w_n.sub(0).interpolate(lambda x: x[0])
            u_unit = prob.w_n.x.array.copy()
            prob.w_n.x.array[:] = 0.0
            prob.w_n.sub(1).interpolate(lambda x: np.ones(x.shape[1]))
            prob.unit_initial = (u_unit, prob.w_n.x.array.copy())
        u_unit, mu_unit = prob.unit_initial
        prob.w_n.x.array[:] = (lam0 - 1.0) * u_unit + mu0 * mu_unit
    prob.w_n.x.scatter_forward()
    prob.w.x.array[:] = prob.w_n.x.array
    return mu0


def setup(comm, params: Parameters) -> MixedProblem:
    """Mesh, named boundaries, forms, boundary conditions and initial state of a run."""
    num = params.numerics
    shape = shape_of(params)
    if shape.on_mesh:
        msh, facet_tags, tag = meshes.read(comm, params.geometry.mesh, shape)
        prob = build(msh, params, facet_tags, tag)
        boundary_conditions(prob, facet_tags, msh.topology.dim - 1)
        return prob
    msh = graded_mesh(comm, num.n_elements, num.grading, shape.desc.inner)
    tag = {name: i + 1 for i, name in enumerate(shape.boundaries)}
    facet_tags, fdim = compat.vertex_tags(
        msh, {tag[name]: x0 for name, x0 in shape.boundaries.items()})
    prob = build(msh, params, facet_tags, tag)
    boundary_conditions(prob, facet_tags, fdim)
    return prob
