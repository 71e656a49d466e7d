"""What the FEM solver records of its state: surface scalars, the water inflow through the
bath face and the profiles, each compiled once per run (docs/model.md section 8)."""
from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem

from gelswell.fem import compat
from gelswell.model import constitutive as cl
from gelswell.model.parameters import Parameters


class Post:
    """Surface scalars and profiles of a :class:`~gelswell.fem.problem.MixedProblem`."""

    def __init__(self, prob, params: Parameters, comm):
        self.comm = comm
        geom, c = prob.geom, prob.c
        u, mu = ufl.split(prob.w)
        u_n, mu_n = ufl.split(prob.w_n)
        ds = prob.ds_of("bath")
        lr, lt = geom.stretches(u)
        J = lr * lt**2
        self.f_u = compat.form(u * ds)
        self.f_J = compat.form(J * ds)
        # pointwise inflow rate through the bath face (new and old time level)
        self.f_flux = compat.form(geom.inflow_rate(cl.radial_mobility(lr, lt, c), mu) * ds)
        lr_n, lt_n = geom.stretches(u_n)
        self.f_flux_n = compat.form(
            geom.inflow_rate(cl.radial_mobility(lr_n, lt_n, c), mu_n) * ds)
        # variationally consistent inflow over a step: the solvent residual tested with the
        # bath basis function of mu (docs/model.md section 4; zero interior residuals make it
        # exact)
        self.phi_b = fem.Function(prob.W)
        self.phi_b.x.array[prob.bath_mu_dofs] = 1.0
        self.f_step_inflow = compat.form(ufl.action(prob.residual_solvent, self.phi_b))
        self.surface_to_volume = geom.surface_to_volume
        self._profiles_setup(prob, geom.profile_fields(u, mu, c, params.material.stress_unit))

    def _profiles_setup(self, prob, exprs: dict) -> None:
        """Profiles interpolated into P1, gathered on rank 0 in coordinate order."""
        self.V1 = compat.scalar_space(prob.W.mesh, 1)
        self.funcs = {}
        self.exprs = {}
        for name, e in exprs.items():
            f = fem.Function(self.V1)
            f.name = name
            self.funcs[name] = f
            self.exprs[name] = compat.expression(e, self.V1)
        n_owned = self.V1.dofmap.index_map.size_local
        x_owned = self.V1.tabulate_dof_coordinates()[:n_owned, 0].copy()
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

    def step_inflow(self) -> float:
        """Water taken up over the last step, per dry volume (the consistent flux)."""
        return self.scalar(self.f_step_inflow) * self.surface_to_volume

    def pointwise_inflow(self, dt: float, theta: float) -> float:
        """The same from the pointwise surface flux (theta-weighted): a check of the former."""
        return dt * (theta * self.scalar(self.f_flux) + (1 - theta) * self.scalar(self.f_flux_n))

    def profiles(self) -> dict:
        """{name: values along the coordinate} on rank 0 (empty elsewhere)."""
        out = {}
        for name, f in self.funcs.items():
            f.interpolate(self.exprs[name])
            vals = self.comm.gather(f.x.array[: self.n_owned].copy(), root=0)
            if self.comm.rank == 0:
                out[name] = np.concatenate(vals)[self.order]
        return out
