"""The FEM's two formulations behind one interface: a 1-D shape's (u, mu) on its radial mesh,
and a gmsh mesh's (u, mu, p) in 2-D and 3-D (docs/model.md section 4, docs/meshes.md).

What differs between them, and only that, lives here: the mesh and its named boundaries,
the function space, the mechanics residual (the nominal stress, the pore pressure as a field
of its own on a mesh, the membrane as a Robin traction or as the variation of its surface
energy), the fixed boundaries, the initial state, the post-processor, the recorded
observables and annotations, the first step and the advice of a failed run.  The problem
(:mod:`gelswell.fem.problem`) and the stepper (:mod:`gelswell.fem.solver`) call these and
branch on nothing; :func:`formulation_of` picks one from the shape (the one place that
tells a mesh from a 1-D shape).
"""
from __future__ import annotations

import numpy as np
import ufl

from gelswell.errors import ParameterError
from gelswell.fem import compat, meshes
from gelswell.fem.post import Post
from gelswell.fem.post_mesh import MeshPost
from gelswell.model import constitutive as cl
from gelswell.model import stability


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


class Radial:
    """A 1-D shape (sphere, cylinder, slab, the hollow shapes): (u, mu) on the graded mesh of
    [inner, 1], u fixed at the symmetry or substrate end (none for a hollow shape), the
    membrane as the Robin traction of its surface energy."""

    name = "radial"
    #: the forms of a run are kept for the next run of the same discretisation (fem/reuse)
    reusable = True
    #: the iterative linear solver may be the default (numerics.iterative_dofs)
    iterative = False

    def mesh(self, comm, params, shape):
        """(mesh, facet tags, boundary name -> tag, facet dimension)."""
        num = params.numerics
        if num.n_elements < comm.size:
            raise ParameterError(
                f"numerics.n_elements = {num.n_elements} is not allowed with {comm.size} MPI "
                "processes: every process needs a cell of the 1-D mesh (use at least "
                f"{comm.size} elements, or fewer processes).")
        msh = graded_mesh(comm, num.n_elements, num.grading, shape.desc.inner)
        tag = {name: i + 1 for i, name in enumerate(shape.boundaries)}
        facet_tags, fdim = compat.vertex_tags(
            msh, {tag[name]: x0 for name, x0 in shape.boundaries.items()})
        return msh, facet_tags, tag, fdim

    def space(self, msh, num):
        return compat.mixed_space(msh, num.degree_u, num.degree_mu)

    def pressure(self, params) -> str:
        """A 1-D run's pore pressure is pointwise, p = mu - mu_mix(J)."""
        return "pointwise"

    def stress(self, fields, tests, F, J, c, wgt, dx, pressure: str):
        """(nominal stress, the extra residual of a pore-pressure field or None)."""
        return cl.nominal_stress(F, fields[1], c), None

    def membrane(self, geom, c, u, v, w, w_test, ds_bath):
        return geom.membrane_traction(u, c) * v * ds_bath  # Robin traction, section 5

    def bcs(self, prob, tags, fdim, bath) -> list:
        """u = 0 on the fixed end (none for a hollow shape, whose inner face is free), then
        the bath's condition ``bath``."""
        geom = prob.geom
        if geom.fixed is None:
            return [bath]
        fixed = compat.sub_dofs(prob.W, 0, fdim, tags.find(prob.tag[geom.fixed]))
        return [compat.zero_bc(prob.W, 0, fixed), bath]

    def initial_state(self, prob, params, lam0: float, mu0: float) -> None:
        """u = (lam0 - 1) rho and mu = mu0 are linear in (lam0 - 1, mu0): the interpolants
        of rho and of 1, made once per discretisation (a reused one, fem/reuse.py), scaled."""
        if prob.unit_initial is None:
            prob.w_n.x.array[:] = 0.0
            prob.w_n.sub(0).interpolate(lambda x: x[0])
            u_unit = prob.w_n.x.array.copy()
            prob.w_n.x.array[:] = 0.0
            prob.w_n.sub(1).interpolate(lambda x: np.ones(x.shape[1]))
            prob.unit_initial = (u_unit, prob.w_n.x.array.copy())
        u_unit, mu_unit = prob.unit_initial
        prob.w_n.x.array[:] = (lam0 - 1.0) * u_unit + mu0 * mu_unit

    def post(self, prob, params, comm):
        return Post(prob, params, comm)

    def observe(self, stepper, tau: float) -> dict:
        u_s, J_s = stepper.post.surface()
        geom = stepper.prob.geom
        lam = geom.face_stretch(u_s)
        uptake = geom.volume_ratio(lam, stepper.post.inner_radius()) - stepper.prob.J0
        return dict(stretch=lam, J_surface=J_s, uptake=uptake,
                    flux_integral=stepper.flux_consistent,
                    extra={"surface_stretch_ratio": stepper.post.surface_ratio()})

    def counters(self, stepper) -> dict:
        return {}

    def annotate(self, stepper, res) -> None:
        pass

    def verdict(self, stepper, tau: float) -> str | None:
        """A 1-D run reports its windows and never stops for them."""
        return None

    def final_state_known(self, prob) -> bool:
        """The exact final state (model/equilibrium.py) is this run's."""
        return True

    def first_step(self, stepper) -> float:
        """The first step of adaptive runs: ``numerics.first_step``, but at least the
        surface cell's thickness squared (tau units; at most 1e-3 of the end time).  A
        first step much shorter than that swells a layer thinner than the surface cell, for
        which the discrete step has no solution with J > 1; Newton then fails and the step
        doubles until it works (:data:`gelswell.stepping.MAX_MERGES`), which on a coarse
        mesh cost more than the rest of the run (30 cells: 524 failed Newton iterations).
        The default mesh (120 cells, grading 2: 4.8e-9) keeps 1e-8; the error control
        takes over from the third step either way.  Geometric steps keep
        ``numerics.first_step``."""
        num = stepper.num
        fs = float(num.first_step)
        if not stepper.adaptive:
            return fs
        h = surface_cell(num.n_elements, num.grading)
        return max(fs, min(h * h, 1e-3 * stepper.tau_end))

    #: what a failed run should refine
    refine = "(numerics.n_elements)."


class Mesh:
    """A gmsh mesh, 2-D axisymmetric or 3-D (docs/meshes.md): (u, mu, p) with the pore
    pressure a P1 field of its own, the held boundaries of the mesh's physical groups, the
    membrane as the variation of its surface energy."""

    name = "mesh"
    reusable = False
    iterative = True
    refine = "at the bath (geometry.mesh), or numerics.bath_ramp (docs/meshes.md)."

    def mesh(self, comm, params, shape):
        msh, facet_tags, tag = meshes.read(comm, params.geometry.mesh, shape)
        return msh, facet_tags, tag, msh.topology.dim - 1

    def space(self, msh, num):
        # (u, mu, p): the pore pressure p a field of its own (section 4.1)
        return compat.vector_mixed_space(msh, num.degree_u, num.degree_mu, n_scalars=2)

    #: numerics.pressure = auto: mixed where the mixing's stiffness dmu_mix/dJ at J0 exceeds
    #: this many times the shear modulus n (docs/meshes.md, "The pore pressure")
    MIXED_STIFFNESS_RATIO = 50.0

    def pressure(self, params) -> str:
        """``mixed`` or ``pointwise``: ``numerics.pressure``, or for ``auto`` mixed where the
        start is near dry (the mixing's stiffness above :data:`MIXED_STIFFNESS_RATIO` n at J0)
        and pointwise else."""
        choice = params.numerics.pressure
        if choice != "auto":
            return choice
        c = cl.Coefficients.from_parameters(params)
        K = float(cl.dmu_mix_dJ(params.material.J0, c))
        return "mixed" if K > self.MIXED_STIFFNESS_RATIO * c.n else "pointwise"

    def stress(self, fields, tests, F, J, c, wgt, dx, pressure: str):
        """The stress with the pore pressure ``pressure``; the P1 field p is p = mu - mu_mix(J)
        weakly in both.  ``mixed``: the stress takes the field p (the Taylor-Hood pair of
        incompressible elasticity).  Near the dry state the gel is almost incompressible
        (the mixing's stiffness is up to 1e5 times the shear modulus n) and the pointwise
        pressure of a displacement formulation locks: the paper's beads from J0 = 1.02 have
        no first step.  ``pointwise``: the stress takes p = mu - mu_mix(det F) at every
        quadrature point and the field p is only its projection, an output.  A preswollen
        gel's bare bath needs it: there the mixed pair's one-cell swollen layer turns
        unstable at the mesh's own wavelength (Newton stalls at tau ~ 1e-4 for J0 = 5 to 10,
        docs/meshes.md)."""
        mu, p, r = fields[1], fields[2], tests[2]
        FinvT = ufl.inv(F).T
        pore = cl.pore_pressure(J, mu, c)
        s = c.network.nominal(F, c) - (p if pressure == "mixed" else pore) * J * FinvT
        return s, (p - pore) * r * wgt * dx

    def membrane(self, geom, c, u, v, w, w_test, ds_bath):
        """The variation of the surface energy."""
        return ufl.derivative(geom.membrane_energy(u, c) * geom.weight() * ds_bath, w, w_test)

    def bcs(self, prob, tags, fdim, bath) -> list:
        """The bath's condition ``bath``, then each held boundary's components at the
        prepared value (l0 - 1) X_j."""
        geom, W, out = prob.geom, prob.W, [bath]
        for name, components in geom.held.items():
            if name not in prob.tag:
                continue
            facets = tags.find(prob.tag[name])
            for j in components:
                out.append(compat.component_bc(
                    W, 0, j, fdim, facets, lambda x, j=j: (geom.l0 - 1.0) * x[j]))
        return out

    def initial_state(self, prob, params, lam0: float, mu0: float) -> None:
        prob.w_n.sub(0).interpolate(prob.geom.initial_displacement)
        c = cl.Coefficients.from_parameters(params)
        p0 = float(cl.pore_pressure(params.material.J0, mu0, c))
        prob.w_n.sub(2).interpolate(lambda x: np.full(x.shape[1], p0))
        prob.w_n.sub(1).interpolate(lambda x: np.full(x.shape[1], mu0))

    def post(self, prob, params, comm):
        return MeshPost(prob, params, comm)

    def observe(self, stepper, tau: float) -> dict:
        s = stepper.post.surface()
        extra = {k: v for k, v in s.items() if k.startswith("stretch_")}
        extra["surface_stress_extreme_Pa"] = stepper.post.extreme_stress(tau)
        extra.update(stepper.post.point_stresses())
        extra["surface_stretch_ratio"] = stepper.post.surface_ratio(tau)
        return dict(stretch=s["stretch"], J_surface=s["J_surface"], uptake=s["uptake"],
                    flux_integral=stepper.flux_consistent, stress_Pa=s["stress_Pa"],
                    extra=extra)

    def counters(self, stepper) -> dict:
        return {"linear_solver": stepper.solver.linear_solver}

    def annotate(self, stepper, res) -> None:
        ext = dict(stepper.post.extreme)
        if ext["time_tau"] is not None:
            ext["time_h"] = ext["time_tau"] * stepper.seconds_per_tau / 3600.0
        rmax = dict(stepper.post.ratio_max)
        if rmax["time_tau"] is not None:
            rmax["time_h"] = rmax["time_tau"] * stepper.seconds_per_tau / 3600.0
        res.stats.update(mesh=stepper.params.geometry.mesh, dofs=stepper.post.dofs(),
                         surface_stress_extreme=ext, surface_stretch_ratio_max=rmax)
        if self.covered(stepper):
            least = dict(stepper.post.margin_min)
            if least["time_tau"] is not None:
                least["time_h"] = least["time_tau"] * stepper.seconds_per_tau / 3600.0
            res.stats["surface_margin_min"] = least
        if not self.final_state_known(stepper.prob):
            held = ", ".join(n for n in self.HOLDING if n in stepper.prob.tag)
            res.warnings.append(
                f"the mesh holds part of its boundary ({held}): its final state is not "
                "homogeneous and gelswell has no exact one for it, so equilibrium_stretch is "
                "null and the times to 90-99 % are measured against the run's last stretch; "
                "the paper time scale is the sphere's.")
        elif stepper.params.membrane.present and not stepper.post.bath_is_unit_sphere():
            res.warnings.append(
                "equilibrium_stretch (and the paper time scale) are those of the sphere of dry "
                "radius geometry.a: exact for a sphere's mesh; a gel of another shape in a "
                "membrane has no homogeneous final state.")

    def first_step(self, stepper) -> float:
        """The first step of an adaptive run from the jump at t = 0+ (no
        ``numerics.bath_ramp``): ``numerics.first_step``, but at least the bath cell's size
        squared (:data:`FIRST_STEP_CELLS` of them; tau units; at most 1e-2 of the end
        time), as on a 1-D mesh (:meth:`Radial.first_step`).  A shorter first step swells
        a layer thinner than the bath cell: for a near-dry gel the discrete step then has
        no solution with J > 1, and Newton fails at the first step (the paper's beads on
        every committed sphere mesh with the first step of 1e-8, docs/meshes.md)."""
        num = stepper.num
        fs = float(num.first_step)
        if not stepper.adaptive or num.bath_ramp > 0:
            return fs
        h = stepper.post.bath_cell()
        c = self.FIRST_STEP_CELLS[stepper.prob.msh.topology.dim]
        return max(fs, min(c * h * h, 1e-2 * stepper.tau_end))

    #: the first step of a jump in units of the bath cell's size squared, by the mesh's
    #: dimension (measured on the paper's 2.24 MPa bead: in 2-D 1 h^2 converges on the
    #: coarse and the 9k mesh; in 3-D, on the 21k octant, h^2 and 3 h^2 have no solution
    #: with J > 1, 4.3 h^2 and 6 h^2 converge in 7 and 9 Newton iterations; on the 3k one
    #: h^2 does not, 2.7 h^2 does)
    FIRST_STEP_CELLS = {2: 1.0, 3: 6.0}

    #: boundaries that hold the gel at its prepared stretch (not symmetry planes)
    HOLDING = ("substrate", "held_x", "held_y", "held_z")

    def final_state_known(self, prob) -> bool:
        """A gel held on part of its boundary (a bonded disc, a clamped face) has no
        homogeneous final state, and gelswell no exact one for it."""
        return not any(name in prob.tag for name in self.HOLDING)

    #: the bath vertices of largest stretch ratio that the local rule of a membrane-covered
    #: bath reads at every step
    RULE_VERTICES = 3

    def covered(self, stepper) -> bool:
        """Whether the bath is ruled as membrane-covered (docs/stability.md)."""
        return stepper.params.membrane.present and stepper.num.surface_rule == "auto"

    def verdict(self, stepper, tau: float) -> str | None:
        """Stop a run whose bath has turned unstable (``numerics.on_instability = stop``):
        a bare bath where its stretch ratio passes the creasing threshold, a
        membrane-covered one where its local rule's margin turns negative
        (:func:`gelswell.model.linear_stability.local_margins`); ``warn`` records it once
        and goes on."""
        if stepper.crossed is not None:
            return None
        hours = tau * stepper.seconds_per_tau / 3600.0
        words = (self._covered_words(stepper, tau, hours) if self.covered(stepper)
                 else self._bare_words(stepper, hours))
        if words is None:
            return None
        stepper.crossed = words
        if stepper.num.on_instability == "warn":
            return None
        return (words + "; the run stopped, its outputs are kept (a preswollen gel, larger "
                "material.J0, or a slower numerics.bath_ramp keeps the surface stable; "
                "numerics.on_instability = warn runs on at the user's risk).")

    @staticmethod
    def _where(at) -> str:
        return ", ".join(f"{x:.3g}" for x in at) if at is not None else "?"

    def _bare_words(self, stepper, hours: float) -> str | None:
        """A bare bath: its lumped stretch ratio, or that of its face in equilibrium with the
        bath (the continuum's; a bath cell thicker than the swollen layer averages the
        lumped one down, and the near-dry bead's ramped run met no solution before its
        lumped ratio reached 2.4), beyond the creasing threshold."""
        value, at = stepper.post.ratio_now
        how = ""
        if not stepper.params.membrane.present:
            face, face_at = stepper.post.face_layer_ratio(stepper.mu_start, stepper.c_numbers)
            if face > value:
                how = (f" (that of its face in equilibrium with the bath, mu = "
                       f"{stepper.mu_start + 0.0:.3g} kT; the mesh's bath cells average it to "
                       f"{value:.3g})")
                value, at = face, face_at
        if value <= stability.CREASE_RATIO:
            return None
        return (f"the bath's surface stretch ratio reached {value:.3g}{how} at t = {hours:.6g} "
                f"h at ({self._where(at)}), beyond the creasing threshold "
                f"{stability.CREASE_RATIO:g} (docs/stability.md): the surface creases there and "
                "the symmetric solution this run computes is no longer the physical one")

    def _covered_words(self, stepper, tau: float, hours: float) -> str | None:
        from gelswell.model.linear_stability import local_margins
        post, c = stepper.post, stepper.c_numbers
        depth = post.layer_depth()
        least = None
        for r, face, sigma, at in post.face_states(self.RULE_VERTICES):
            for limit, m in local_margins(face, sigma, depth, c).items():
                if least is None or m < least[0]:
                    least = (m, limit, r, at)
        if least is None:
            return None
        rec = post.margin_min
        if rec["value"] is None or least[0] < rec["value"]:
            post.margin_min = {"value": least[0], "limit": least[1], "at": least[3],
                               "time_tau": tau, "surface_stretch_ratio": least[2],
                               "layer_depth": depth}
        m, limit, r, at = least
        if m >= 0.0:
            return None
        return (f"the membrane-covered bath's local stability margin fell to {m:.3g} "
                f"({limit} limit) at t = {hours:.6g} h at ({self._where(at)}), surface stretch "
                f"ratio {r:.3g}: the membrane no longer holds the surface there "
                "(docs/stability.md) and the symmetric solution this run computes is no "
                "longer the physical one")


RADIAL, MESH = Radial(), Mesh()


def formulation_of(geom):
    """The formulation of a shape: :data:`MESH` for a gmsh mesh, :data:`RADIAL` else."""
    return MESH if geom.on_mesh else RADIAL


__all__ = ["Radial", "Mesh", "RADIAL", "MESH", "formulation_of", "graded_mesh",
           "surface_cell"]
