"""What the FEM solver records of its state: surface scalars, the water inflow through the
bath face and the profiles, each compiled once per run (docs/model.md section 8).

Profiles are values at the mesh vertices: P1 interpolation of UFL expressions of (u, mu),
except the total stresses and the pore pressure.  Those are recovered from equilibrium
(:class:`EquilibriumStress`): the normal stress sigma_1 by integrating the radial equilibrium
equation from the bath face inward, then ``p = sigma'_1 - sigma_1`` and
``sigma_i = sigma'_i - p``, the reduced solver's definitions.  The pointwise
``p = mu - mu_mix(J)`` is not used: mu (P1) and mu_mix(J) (through ln(J - 1), from u' of the
P2 field) are O(1) and satisfy the mechanical equation only weakly, while p is O(n) ~ 5e-4;
across the thin early front their mismatch was up to 500 times the stress itself
(docs/verification.md, ``benchmarks/profiles_fem_fd.py``).
"""
from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from gelswell.fem import compat
from gelswell.model import constitutive as cl
from gelswell.model.parameters import Parameters


def constant_value(e) -> float | None:
    """The value of an expression that does not vary over the mesh (a number, or a UFL
    constant value such as the held stretch l0 or a zero rate), else None."""
    if isinstance(e, (int, float)):
        return float(e)
    if isinstance(e, ufl.constantvalue.ConstantValue):
        return float(e)
    return None


class EquilibriumStress:
    """The normal true stress of a 1-D shape recovered from radial equilibrium:

        sigma_1(rho) = sigma_1(1) + int_rho^1 r(x) dx,   r = -d sigma_1/d rho (the shape's
                                                          :meth:`stress_rate`)

    with sigma_1(1) the bath face's normal stress (minus the membrane pressure).  The integrand
    is evaluated at Gauss points inside the cells (no vertex values of u'); the per-cell
    integrals are all-gathered (one number per cell), so every rank evaluates sigma_1 at its
    own vertices.
    """

    def __init__(self, prob, comm, quadrature_degree: int):
        u, _ = ufl.split(prob.w)
        msh = prob.msh
        cell = compat.cell_name(msh)
        self.pts, self.wts = compat.quadrature(cell, quadrature_degree)
        rate = prob.geom.stress_rate(u, prob.c)
        self.rate = constant_value(rate)    # the slab: sigma_1 is uniform
        self.expr = None if self.rate is not None else compat.expression(rate, self.pts)
        self.msh = msh
        self.cells = compat.owned_cells(msh)
        x = ufl.SpatialCoordinate(msh)[0]
        ends = compat.expression(x, np.array([[0.0], [1.0]]))
        xe = compat.eval_expression(ends, msh, self.cells).reshape(len(self.cells), 2)
        self.h = np.abs(xe[:, 1] - xe[:, 0])           # |det J| of the affine cell
        self.comm = comm
        x_lo = np.concatenate(comm.allgather(xe.min(axis=1)))
        self.order = np.argsort(x_lo)
        self.x_lo = x_lo[self.order]
        h_min = float(self.h.min()) if len(self.cells) else np.inf
        self.tol = 0.5 * comm.allreduce(h_min, op=MPI.MIN)

    def __call__(self, x, face_stress: float) -> np.ndarray:
        """sigma_1 (kT/Omega) at the points ``x`` (mesh vertices)."""
        if self.expr is None:
            local = self.rate * self.h
        else:
            vals = compat.eval_expression(self.expr, self.msh, self.cells)
            local = (vals.reshape(len(self.cells), -1) @ self.wts) * self.h
        per_cell = np.concatenate(self.comm.allgather(local))[self.order]
        tail = np.concatenate([np.cumsum(per_cell[::-1])[::-1], [0.0]])  # over x_lo >= rho
        return face_stress + tail[np.searchsorted(self.x_lo, np.asarray(x) - self.tol)]


class Post:
    """Surface scalars and profiles of a :class:`~gelswell.fem.problem.MixedProblem`."""

    def __init__(self, prob, params: Parameters, comm):
        self.comm = comm
        geom, c = prob.geom, prob.c
        u, mu = ufl.split(prob.w)
        u_n, mu_n = ufl.split(prob.w_n)
        ds = prob.ds_of("bath")
        self.f_u = compat.form(u * ds)
        self.f_J = compat.form(geom.J(u) * ds)
        self.f_du = compat.form(u.dx(0) * ds)   # u' at the bath face (from its cell)
        inner = geom.desc.inner            # a hollow shape's free inner face
        self.inner = inner
        self.f_u_inner = compat.form(u * prob.ds_of("inner")) if inner else None
        # pointwise inflow rate through the bath face (new and old time level)
        self.f_flux = compat.form(geom.inflow_rate(geom.normal_mobility(u, c), mu) * ds)
        self.f_flux_n = compat.form(geom.inflow_rate(geom.normal_mobility(u_n, c), mu_n) * ds)
        # variationally consistent inflow over a step: the solvent residual tested with the
        # bath basis function of mu (docs/model.md section 4; zero interior residuals make it
        # exact)
        self.phi_b = fem.Function(prob.W)
        self.phi_b.x.array[prob.bath_mu_dofs] = 1.0
        self.f_step_inflow = compat.form(ufl.action(prob.residual_solvent, self.phi_b))
        self.surface_to_volume = geom.surface_to_volume
        self.geom, self.unit = geom, params.material.stress_unit
        self.c_num = cl.Coefficients.from_parameters(params)
        self.stress = EquilibriumStress(prob, comm, params.numerics.quadrature_degree)
        self._profiles_setup(prob, geom.profile_fields(u, mu, c, self.unit))

    def set_coefficients(self, c) -> None:
        """The numbers of another parameter set of the same forms (fem/reuse.py)."""
        self.c_num = c

    def _profiles_setup(self, prob, exprs: dict) -> None:
        """Profiles interpolated into P1, gathered on rank 0 in coordinate order."""
        self.V1 = compat.scalar_space(prob.W.mesh, 1)
        self.recovered = self.geom.recovered_fields()
        self.funcs = {}
        self.exprs = {}
        for name, e in exprs.items():
            f = fem.Function(self.V1)
            f.name = name
            self.funcs[name] = f
            if name in self.recovered:
                continue
            value = constant_value(e)
            if value is not None:       # a held stretch: the same at every vertex
                f.x.array[:] = value
            else:
                self.exprs[name] = compat.expression(e, self.V1)
        self.x_local = self.V1.tabulate_dof_coordinates()[:, 0].copy()
        n_owned = self.V1.dofmap.index_map.size_local
        x_owned = self.x_local[:n_owned].copy()
        self.n_owned = n_owned
        xs = self.comm.gather(x_owned, root=0)
        root = self.comm.rank == 0
        self.order = np.argsort(np.concatenate(xs)) if root else None
        self.coord = np.concatenate(xs)[self.order] if root else None

    def scalar(self, f) -> float:
        return compat.assemble_scalar(self.comm, f)

    def surface(self) -> tuple[float, float]:
        """(u, J) on the bath face."""
        return self.scalar(self.f_u), self.scalar(self.f_J)

    def surface_ratio(self) -> float:
        """The bath face's normal over its smaller in-plane stretch, l1 = 1 + u' from the
        surface cell (:mod:`gelswell.model.stability`)."""
        l1 = 1.0 + self.scalar(self.f_du)
        return float(self.geom.desc.surface_ratio(l1, self.geom.face_stretch(
            self.scalar(self.f_u))))

    def inner_radius(self) -> float:
        """The current radius of a hollow shape's inner face (0: a solid shape)."""
        return self.inner + self.scalar(self.f_u_inner) if self.inner else 0.0

    def step_inflow(self) -> float:
        """Water taken up over the last step, per dry volume (the consistent flux)."""
        return self.scalar(self.f_step_inflow) * self.surface_to_volume

    def pointwise_inflow(self, dt: float, theta: float) -> float:
        """The same from the pointwise surface flux (theta-weighted): a check of the former."""
        return dt * (theta * self.scalar(self.f_flux) + (1 - theta) * self.scalar(self.f_flux_n))

    def _recover_stresses(self) -> None:
        """sigma_1 from equilibrium, then p = sigma'_1 - sigma_1, sigma_i = sigma'_i - p."""
        fs, dirs = self.funcs, self.geom.directions
        lam = self.geom.face_stretch(self.scalar(self.f_u))
        face = float(self.geom.surface_stress(lam, self.c_num))
        s1 = self.stress(self.x_local, face) * self.unit
        p = fs[f"sigma_eff_{dirs[0]}_Pa"].x.array - s1
        fs["pore_pressure_Pa"].x.array[:] = p
        for d in dict.fromkeys(dirs):
            fs[f"sigma_{d}_Pa"].x.array[:] = fs[f"sigma_eff_{d}_Pa"].x.array - p
        fs[f"sigma_{dirs[0]}_Pa"].x.array[:] = s1

    def profiles(self) -> dict:
        """{name: values along the coordinate} on rank 0 (empty elsewhere); also updates
        :attr:`funcs` (the XDMF output)."""
        for name, e in self.exprs.items():
            self.funcs[name].interpolate(e)
        self._recover_stresses()
        out = {}
        for name, f in self.funcs.items():
            own = f.x.array[: self.n_owned]
            # one process: no gather (a pickled round trip per field)
            vals = [own] if self.comm.size == 1 else self.comm.gather(own.copy(), root=0)
            if self.comm.rank == 0:
                out[name] = np.concatenate(vals)[self.order]
        return out
