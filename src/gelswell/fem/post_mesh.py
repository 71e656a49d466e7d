"""What the FEM solver records of a gel on a mesh (docs/meshes.md): the surface stretch, the
stretches where the named axes leave the bath surface, the mean swelling ratio, the water
uptake (from the volume and from the consistent inflow), the bath surface's normal stress
(its mean and its value of largest magnitude, and where), and the fields of the XDMF file.

* surface stretch ``stretch``: sqrt(deformed bath area / dry bath area), the outward stretch
  r/R of a sphere;
* ``stretch_axis``, ``stretch_equator`` (axisymmetric), ``stretch_x``, ``_y``, ``_z``
  (solid): 1 + u_i / X_i at the bath vertex on that axis (where the mesh has one);
* the normal true stress sigma_nn = n . sigma n on the bath (n the deformed normal), lumped
  onto the bath vertices: sigma_nn(i) = int sigma_nn phi_i dA / int phi_i dA; its mean over
  the dry bath area is ``surface_stress_Pa`` (-P_m on a sphere).
"""
from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from gelswell.fem import compat
from gelswell.model import constitutive as cl
from gelswell.model.parameters import Parameters
from gelswell.mpi import allreduce

#: a coordinate below this counts as zero (a vertex on an axis)
ON_AXIS = 1e-9


class MeshPost:
    """Surface scalars and output fields of a MixedProblem on a gmsh mesh."""

    def __init__(self, prob, params: Parameters, comm):
        self.comm, self.prob = comm, prob
        geom, c = prob.geom, prob.c
        self.geom, self.unit = geom, params.material.stress_unit
        u, mu, p = ufl.split(prob.w)
        u_n, mu_n, _ = ufl.split(prob.w_n)
        wgt = geom.weight()
        dx, ds = prob.dx, prob.ds_of("bath")
        self.volume0 = self.scalar(compat.form(wgt * dx))   # dry volume (per radian if axisym.)
        self.area0 = self.scalar(compat.form(wgt * ds))
        _, Js = geom.surface_invariants(u)
        self.f_area = compat.form(Js * wgt * ds)
        self.f_J_bath = compat.form(geom.J(u) * wgt * ds)
        self.f_volume = compat.form(geom.J(u) * wgt * dx)
        N = geom.normal3()

        def inflow(F, m):
            return ufl.dot(ufl.dot(cl.mobility(F, c), geom.grad(m)), N) * wgt * ds
        self.f_flux = compat.form(inflow(geom.F(u), mu))
        self.f_flux_n = compat.form(inflow(geom.F(u_n), mu_n))
        self.phi_b = fem.Function(prob.W)
        self.phi_b.x.array[prob.bath_mu_dofs] = 1.0
        self.f_step_inflow = compat.form(ufl.action(prob.residual_solvent, self.phi_b))
        # the pressure the mechanics takes (formulation.Mesh.stress): the field, or pointwise
        p_stress = (p if prob.form.pressure(params) == "mixed"
                    else cl.pore_pressure(geom.J(u), mu, c))
        self.sigma_nn = self._normal_stress(u, p_stress, c)
        self.f_stress = compat.form(self.sigma_nn * wgt * ds)
        self.ratio = self._stretch_ratio(u)
        self._lumping_setup(u, ds)
        self._sphere_setup()
        self._points_setup()
        self._fields_setup(u, mu, p, c)
        self.coord = None
        self.extreme = {"value_Pa": 0.0, "at": None, "time_tau": None}
        #: the largest surface stretch ratio over the run, where and when
        self.ratio_max = {"value": 0.0, "at": None, "time_tau": None}
        self.ratio_now = (1.0, None)
        #: the least local margin of a membrane-covered bath over the run (formulation.Mesh)
        self.margin_min = {"value": None, "limit": None, "at": None, "time_tau": None}

    def scalar(self, f) -> float:
        return compat.assemble_scalar(self.comm, f)

    # ---- setup ----
    def _normal_stress(self, u, p, c):
        """n . sigma n with sigma = sigma' - p I, p the pore pressure of the stress."""
        F = self.geom.F(u)
        sigma = cl.effective_stress(F, c) - p * ufl.Identity(3)
        n = self.geom.current_normal(u)
        return ufl.dot(n, ufl.dot(sigma, n))

    def _stretch_ratio(self, u):
        """r = lambda_n / min(lambda_a, lambda_b) on the bath (docs/stability.md): the
        in-plane stretches from the surface invariants l_a^2 + l_b^2 and l_a l_b, the normal
        one lambda_n = J / (l_a l_b)."""
        I1s, Js = self.geom.surface_invariants(u)
        disc = ufl.max_value(I1s**2 / 4 - Js**2, 0.0)
        lam_min2 = ufl.max_value(I1s / 2 - ufl.sqrt(disc), 1e-12)
        return self.geom.J(u) / Js / ufl.sqrt(lam_min2)

    def _lumping_setup(self, u, ds) -> None:
        self.V1 = compat.scalar_space(self.prob.msh, 1)
        q = ufl.TestFunction(self.V1)
        self.f_lump_num = compat.form(self.sigma_nn * q * ds)
        self.b_num = compat.create_vector(self.f_lump_num)
        self.f_lump_ratio = compat.form(self.ratio * q * ds)
        self.b_ratio = compat.create_vector(self.f_lump_ratio)
        # the bath face's state for the local rule (face_states): its surface invariants
        # and J, lumped like the ratio
        I1s, Js = self.geom.surface_invariants(u)
        self.f_lump_face = [compat.form(e * q * ds) for e in (I1s, Js, self.geom.J(u))]
        self.b_face = [compat.create_vector(f) for f in self.f_lump_face]
        f_area = compat.form(q * ds)
        den = compat.create_vector(f_area)
        self._assemble(den, f_area)
        self.den = self._local(den)
        self.on_bath = np.nonzero(self.den > 0)[0]
        self.on_bath = self.on_bath[self.on_bath < self.V1.dofmap.index_map.size_local]
        self.x1 = self.V1.tabulate_dof_coordinates()

    @staticmethod
    def _local(b) -> np.ndarray:
        """The owned and ghost entries of ``b`` (the layout of a Function's x.array)."""
        with b.localForm() as loc:
            return loc.array.copy()

    def _assemble(self, b, f) -> None:
        with b.localForm() as loc:
            loc.set(0.0)
        compat.assemble_vector(b, f)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        b.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _lumped(self, b, f) -> np.ndarray:
        """The bath form ``f`` (into ``b``) lumped onto the bath vertices,
        int f phi_i dA / int phi_i dA (zero off the bath)."""
        self._assemble(b, f)
        vals = np.zeros(len(self.den))
        on = self.den > 0
        vals[on] = self._local(b)[on] / self.den[on]
        return vals

    def _points_setup(self) -> None:
        """The bath vertex on each named axis (the owning rank keeps its dof)."""
        prob, geom = self.prob, self.geom
        gdim = geom.gdim
        facets = prob.facet_tags.find(prob.tag["bath"])
        self.points = {}
        self.point_v1 = {}
        for name, i in geom.points.items():
            dofs, xs = compat.component_dofs(prob.W, 0, i, gdim - 1, facets)
            others = [k for k in range(gdim) if k != i]
            ok = np.all(np.abs(xs[:, others]) < ON_AXIS, axis=1) & (xs[:, i] > ON_AXIS)
            best = (float(xs[ok, i].max()), self.comm.rank) if ok.any() else (-1.0, -1)
            X, owner = max(self.comm.allgather(best))
            if owner < 0:
                continue
            dof = int(dofs[ok][np.argmax(xs[ok, i])]) if owner == self.comm.rank else None
            self.points[f"stretch_{name}"] = (owner, dof, X)
            v1 = None
            if owner == self.comm.rank:   # the same vertex's P1 dof (the lumped stress)
                point = np.zeros(3)
                point[i] = X
                own = self.on_bath
                v1 = int(own[np.argmin(np.linalg.norm(self.x1[own] - point, axis=1))])
            self.point_v1[f"stress_{name}_Pa"] = (owner, v1)

    def _fields_setup(self, u, mu, p, c) -> None:
        """P1 fields for the XDMF file: displacement, J, mu/n, the pore pressure, sigma_nn
        on the bath."""
        msh = self.prob.msh
        Vv = compat.vector_space(msh, 1)
        self.funcs, self.exprs = {}, {}
        for name, V, e in (("displacement", Vv, u), ("J", self.V1, None),
                           ("mu_normalised", self.V1, mu / c.n),
                           ("pore_pressure_Pa", self.V1, p * self.unit),
                           ("surface_normal_stress_Pa", self.V1, None)):
            f = fem.Function(V)
            f.name = name
            self.funcs[name] = f
            if e is not None:
                self.exprs[name] = compat.expression(e, V)
        # J = det F of the P2 displacement, lumped onto the vertices:
        # J_i = int J phi_i w dX / int phi_i w dX over the cells around vertex i (defined on
        # the axis, where the hoop stretch 1 + u_r/r is 0/0 at the vertex, and the same on
        # every partition: the interpolation took J from whichever cell owned the vertex)
        q = ufl.TestFunction(self.V1)
        wgt, dx = self.geom.weight(), self.prob.dx
        self.f_lump_J = compat.form(self.geom.J(u) * q * wgt * dx)
        self.b_J = compat.create_vector(self.f_lump_J)
        f_vol = compat.form(q * wgt * dx)
        vol = compat.create_vector(f_vol)
        self._assemble(vol, f_vol)
        self.vol = self._local(vol)

    # ---- what is recorded ----
    def surface(self) -> dict:
        """The surface scalars of the current state (every rank)."""
        area = self.scalar(self.f_area) / self.area0
        out = {"stretch": float(np.sqrt(area)),
               "J_surface": self.scalar(self.f_J_bath) / self.area0,
               "uptake": self.scalar(self.f_volume) / self.volume0 - self.prob.J0,
               "stress_Pa": self.scalar(self.f_stress) / self.area0 * self.unit}
        w = self.prob.w.x.array
        for name, (owner, dof, X) in self.points.items():
            val = 1.0 + w[dof] / X if owner == self.comm.rank else None
            out[name] = self.comm.bcast(val, root=owner)
        return out

    def surface_stress_vertices(self) -> np.ndarray:
        """sigma_nn (Pa) lumped onto this rank's P1 dofs (zero off the bath)."""
        return self._lumped(self.b_num, self.f_lump_num) * self.unit

    def point_stresses(self) -> dict:
        """The bath's lumped normal stress (Pa) at the named points (every rank): the vertex
        values that :meth:`extreme_stress` has just computed."""
        vals = self.funcs["surface_normal_stress_Pa"].x.array
        return {name: self.comm.bcast(float(vals[k]) if owner == self.comm.rank else None,
                                      root=owner)
                for name, (owner, k) in self.point_v1.items()}

    def extreme_stress(self, tau: float) -> float:
        """The bath's normal stress of largest magnitude now (Pa); remembers where and when
        it was largest over the run (:attr:`extreme`)."""
        vals = self.surface_stress_vertices()
        self.funcs["surface_normal_stress_Pa"].x.array[:] = vals
        own = self.on_bath
        if len(own):
            k = own[np.argmax(np.abs(vals[own]))]
            local = (abs(vals[k]), float(vals[k]), self.x1[k, : self.geom.gdim].tolist())
        else:
            local = (-1.0, 0.0, None)
        _, value, at = max(self.comm.allgather(local), key=lambda t: t[0])
        if abs(value) >= abs(self.extreme["value_Pa"]):
            self.extreme = {"value_Pa": value, "at": at, "time_tau": tau}
        return value

    def surface_ratio(self, tau: float) -> float:
        """The largest surface stretch ratio over the bath now (lumped onto its vertices like
        the normal stress); remembers where it is (:attr:`ratio_now`) and the largest over
        the run (:attr:`ratio_max`)."""
        vals = self._lumped(self.b_ratio, self.f_lump_ratio)
        own = self.on_bath
        if len(own):
            k = own[np.argmax(vals[own])]
            local = (float(vals[k]), self.x1[k, : self.geom.gdim].tolist())
        else:
            local = (-np.inf, None)
        value, at = max(self.comm.allgather(local), key=lambda t: t[0])
        self.ratio_now = (value, at)
        if value > self.ratio_max["value"]:
            self.ratio_max = {"value": value, "at": at, "time_tau": tau}
        return value

    @staticmethod
    def _in_plane(I1s, Js) -> tuple:
        """The in-plane stretches (larger, smaller) of the surface invariants
        I1s = l_a^2 + l_b^2, Js = l_a l_b (vertex values)."""
        disc = np.sqrt(np.maximum(I1s ** 2 / 4 - Js ** 2, 0.0))
        return (np.sqrt(np.maximum(I1s / 2 + disc, 1e-300)),
                np.sqrt(np.maximum(I1s / 2 - disc, 1e-300)))

    def face_layer_ratio(self, mu_b: float, c) -> tuple:
        """(r, position): the largest stretch ratio of the bare bath face in its local
        equilibrium with the bath value ``mu_b`` (:func:`gelswell.model.equilibrium.
        face_normal_stretch` at each bath vertex's in-plane stretches, the lumped surface
        invariants), over all ranks.  The continuum's face ratio: a bath cell thicker than
        the swollen layer averages the lumped ratio down (docs/stability.md)."""
        from gelswell.model.equilibrium import face_normal_stretch
        I1s, Js = (self._lumped(b, f) for b, f in zip(self.b_face[:2], self.f_lump_face[:2]))
        own = self.on_bath
        local = (-np.inf, None)
        if len(own):
            la, lb = self._in_plane(I1s[own], Js[own])
            r = face_normal_stretch(mu_b, la, lb, c) / lb
            r = np.where(np.isfinite(r), r, np.inf)
            k = int(np.argmax(r))
            local = (float(r[k]), self.x1[own[k], : self.geom.gdim].tolist())
        return max(self.comm.allgather(local), key=lambda t: t[0])

    def face_states(self, count: int) -> list:
        """The ``count`` bath vertices of largest surface stretch ratio over all ranks (the
        same list on every rank), each ``(r, (lambda_n, lambda_a, lambda_b), sigma_nn in
        kT/Omega, position)``: the state the local rule of a membrane-covered bath reads
        (docs/stability.md)."""
        I1s, Js, J = (self._lumped(b, f) for b, f in zip(self.b_face, self.f_lump_face))
        sig = self.surface_stress_vertices() / self.unit
        own = self.on_bath
        la, lb = self._in_plane(I1s[own], Js[own])
        lam_n = J[own] / np.maximum(Js[own], 1e-300)
        r = lam_n / lb
        best = np.argsort(-r)[:count]
        local = [(float(r[i]), (float(lam_n[i]), float(la[i]), float(lb[i])), float(sig[own][i]),
                  self.x1[own[i], : self.geom.gdim].tolist()) for i in best]
        every = [x for part in self.comm.allgather(local) for x in part]
        return sorted(every, key=lambda x: -x[0])[:count]

    def bath_cell(self) -> float:
        """The size of the mesh's cells at the bath: the shortest bath facet's largest vertex
        distance (dry, units of a; the same on every rank)."""
        prob = self.prob
        fdim = prob.msh.topology.dim - 1
        facets = prob.facet_tags.find(prob.tag["bath"])
        facets = facets[facets < prob.msh.topology.index_map(fdim).size_local]
        local = float(compat.entity_diameters(prob.msh, fdim, facets).min()) if facets.size \
            else np.inf
        return allreduce(self.comm, local, MPI.MIN)

    def bath_is_unit_sphere(self) -> bool:
        """Whether every bath vertex lies on the unit sphere |X| = 1 (dry, units of a): a
        sphere's mesh, whose exact final state in a membrane is the 1-D sphere's (found at
        the set-up, on every rank: the end of a run asks on rank 0 alone)."""
        return self._on_unit_sphere

    def _sphere_setup(self, tol: float = 1e-6) -> None:
        X = self.x1[self.on_bath]
        local = float(np.max(np.abs(np.linalg.norm(X, axis=1) - 1.0))) if len(X) else 0.0
        self._on_unit_sphere = allreduce(self.comm, local, MPI.MAX) <= tol

    def layer_depth(self) -> float:
        """The depth (units of a) of the swollen surface layer: the excess swelling over the
        core's per bath area over the bath's mean excess, (int J dV - J_core V) /
        (A (J_bath - J_core)), J_core the least vertex J (inf for a homogeneous gel)."""
        self._assemble(self.b_J, self.f_lump_J)
        Jv = self._local(self.b_J) / self.vol
        n_own = self.V1.dofmap.index_map.size_local
        core = allreduce(self.comm, float(np.min(Jv[:n_own])) if n_own else np.inf, MPI.MIN)
        bath = self.scalar(self.f_J_bath) / self.area0 - core
        if not bath > 1e-9 * (core + bath):
            return float("inf")
        excess = self.scalar(self.f_volume) - core * self.volume0
        return max(excess, 0.0) / (self.area0 * bath)

    def step_inflow(self) -> float:
        """Water taken up over the last step, per dry volume (the consistent flux)."""
        return self.scalar(self.f_step_inflow) / self.volume0

    def pointwise_inflow(self, dt: float, theta: float) -> float:
        return dt * (theta * self.scalar(self.f_flux)
                     + (1 - theta) * self.scalar(self.f_flux_n)) / self.volume0

    def profiles(self) -> dict:
        """No 1-D profiles: the fields go to the XDMF file (updated here)."""
        for name, e in self.exprs.items():
            self.funcs[name].interpolate(e)
        self._assemble(self.b_J, self.f_lump_J)
        self.funcs["J"].x.array[:] = self._local(self.b_J) / self.vol
        return {}

    def dofs(self) -> int:
        im = self.prob.W.dofmap.index_map
        return int(im.size_global * self.prob.W.dofmap.index_map_bs)


__all__ = ["MeshPost", "ON_AXIS"]
