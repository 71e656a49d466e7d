"""SNES set-up, time loop and step control of the FEniCSx solver.

Each time step is one PETSc SNES solve (Newton with line search, direct LU by MUMPS) with
its Jacobian from UFL.  Options live under the prefix ``gelswell_``, so
``-gelswell_snes_monitor`` (command line, or ``PETSC_OPTIONS``) and friends work.

Time stepping (MODEL.md section 8): theta-method on the flux, theta = 1/2 by default,
``numerics.n_startup`` backward-Euler steps first (Rannacher start-up), geometrically growing
steps (:mod:`gelswell.stepping`).  A step whose SNES fails is retried with half the step;
after ``numerics.max_cutbacks`` halvings the run stops with :class:`SolverFailure`, whose
message says at which time, and the partial result is saved.
"""
from __future__ import annotations

import time as _time
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from gelswell.errors import SolverFailure  # noqa: F401 (re-exported)
from gelswell.fem import compat
from gelswell.fem.problem import CENTRE, SURFACE, build
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium
from gelswell.model.parameters import Parameters
from gelswell.results import RunRecorder, SwellingResult
from gelswell.stepping import MERGE, StepRejected, march, output_times, time_grid

OPTIONS_PREFIX = "gelswell_"
#: Newton iterates keep J above 1 + GUARD_FRACTION (J0 - 1) (see DomainGuard)
GUARD_FRACTION = 0.25
DEFAULT_PETSC_OPTIONS = {
    "snes_type": "newtonls",
    # Full Newton steps: near the swelling front the first iterate may raise the residual a
    # lot before converging quadratically; a norm-decrease line search rejects those steps.
    "snes_linesearch_type": "basic",
    "snes_divergence_tolerance": -1,
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
}


def _snes_solve(snes, x, w, bcs, comm):
    fem.petsc.set_bc(x, bcs)
    x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    snes.solve(None, x)
    reason = snes.getConvergedReason()
    ok = reason > 0 and np.isfinite(snes.getFunctionNorm())
    if ok:
        w.x.scatter_forward()
        ok = bool(comm.allreduce(np.all(np.isfinite(w.x.array)), op=MPI.LAND))
    return ok, reason, snes.getIterationNumber()


def _continuation_solve(snes, x, w, bcs, mu_b, mu_start, comm, max_levels: int = 5):
    """Solve the step; if the surface value jumps (mu_start != 0), reach mu_b = 0 by Newton
    continuation in the boundary value (mu_b = (1 - s) mu_start, s -> 1 adaptively).

    Only the last solve, with mu_b = 0, is the time step: the intermediate ones only supply
    Newton's initial guess, so the discrete problem solved is the one with the jump.
    """
    mu_b.value = 0.0
    if mu_start == 0.0:
        return _snes_solve(snes, x, w, bcs, comm)
    w_good = w.x.array.copy()
    s, ds, its_total = 0.0, 1.0, 0
    reason = 0
    for _ in range(200):
        s_try = min(1.0, s + ds)
        mu_b.value = (1.0 - s_try) * mu_start
        ok, reason, its = _snes_solve(snes, x, w, bcs, comm)
        its_total += its
        if ok:
            s = s_try
            w_good[:] = w.x.array
            if s >= 1.0:
                mu_b.value = 0.0
                return True, reason, its_total
            ds *= 1.5
        else:
            w.x.array[:] = w_good
            ds *= 0.25
            if ds < 0.25**max_levels:
                break
    mu_b.value = 0.0
    return False, reason, its_total


def graded_mesh(comm, n_cells: int, grading: float):
    """Mesh of [0, 1], cells shrinking toward rho = 1: x -> 1 - (1 - x)^grading."""
    msh = compat.interval_mesh(comm, n_cells)
    x = msh.geometry.x
    x[:, 0] = 1.0 - (1.0 - x[:, 0]) ** grading
    return msh


class SNESProblem:
    """Residual and Jacobian callbacks for PETSc SNES (dolfinx demo pattern)."""

    def __init__(self, F, J, w, bcs, jit_options=None):
        self.L = compat.form(F, jit_options)
        self.a = compat.form(J, jit_options)
        self.w = w
        self.bcs = bcs

    def F(self, snes, x, b):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(compat.petsc_vec(self.w))
        compat.petsc_vec(self.w).ghostUpdate(addv=PETSc.InsertMode.INSERT,
                                             mode=PETSc.ScatterMode.FORWARD)
        with b.localForm() as b_local:
            b_local.set(0.0)
        fem.petsc.assemble_vector(b, self.L)
        fem.petsc.apply_lifting(b, [self.a], [self.bcs], [x], -1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem.petsc.set_bc(b, self.bcs, x, -1.0)

    def J(self, snes, x, A, P):
        A.zeroEntries()
        fem.petsc.assemble_matrix(A, self.a, bcs=self.bcs)
        A.assemble()


class DomainGuard:
    """SNES line-search pre-check that keeps Newton iterates physical.

    The trial state x - y is evaluated at the quadrature points of every cell; while its
    smallest swelling ratio J falls below ``J_floor`` (> 1: ln(J - 1) and the mobility are
    defined only for J > 1), the step y is halved.  Converged states never come near the
    floor (J >= J0 in the model), so the solution is unchanged; only wild iterates are tamed.
    """

    def __init__(self, prob, J_floor: float, comm, quadrature_degree: int):
        import basix
        u, _ = ufl.split(prob.w_trial)
        lr, lt = prob.geom.stretches(u)
        pts, _ = basix.make_quadrature(basix.CellType.interval, quadrature_degree)
        self.expr = fem.Expression(lr * lt**2, pts)
        msh = prob.W.mesh
        n_cells = msh.topology.index_map(msh.topology.dim).size_local
        self.cells = np.arange(n_cells, dtype=np.int32)
        self.trial = prob.w_trial
        self.J_floor = J_floor
        self.comm = comm
        self.halvings = 0

    def min_J(self) -> float:
        vals = self.expr.eval(self.cells)
        local = float(np.min(vals)) if vals.size else np.inf
        if not np.isfinite(local):
            local = -np.inf
        return self.comm.allreduce(local, op=MPI.MIN)

    def __call__(self, x, y):
        alpha = 1.0
        tv = compat.petsc_vec(self.trial)
        for _ in range(40):
            x.copy(tv)
            tv.axpy(-alpha, y)
            tv.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            if self.min_J() > self.J_floor:
                break
            alpha *= 0.5
            self.halvings += 1
        if alpha < 1.0:
            y.scale(alpha)


def _set_default_options(prefix: str, defaults: dict, overrides: dict | None) -> None:
    opts = PETSc.Options()
    for k, v in defaults.items():
        if not opts.hasName(prefix + k):
            opts[prefix + k] = v
    for k, v in (overrides or {}).items():
        opts[prefix + k] = v


class _Post:
    """Surface scalars and radial profiles, compiled once."""

    def __init__(self, prob, params: Parameters, comm, surface_mu_dofs):
        self.comm = comm
        self.params = params
        geom, c = prob.geom, prob.c
        u, mu = ufl.split(prob.w)
        u_n, mu_n = ufl.split(prob.w_n)
        ds = prob.ds(SURFACE)
        lr, lt = geom.stretches(u)
        J = lr * lt**2
        self.f_u = compat.form(u * ds)
        self.f_J = compat.form(J * ds)
        # pointwise surface inflow rate 3 m dmu/drho at rho = 1 (new and old time level)
        self.f_flux = compat.form(geom.inflow_rate(cl.radial_mobility(lr, lt, c), mu) * ds)
        lr_n, lt_n = geom.stretches(u_n)
        self.f_flux_n = compat.form(geom.inflow_rate(cl.radial_mobility(lr_n, lt_n, c), mu_n) * ds)
        # variationally consistent inflow over a step: the solvent residual tested with the
        # surface basis function of mu (MODEL.md section 4; zero interior residuals make it exact)
        self.phi_b = fem.Function(prob.W)
        self.phi_b.x.array[surface_mu_dofs] = 1.0
        self.f_step_inflow = compat.form(ufl.action(prob.residual_solvent, self.phi_b))
        # profiles interpolated into P1
        self.V1 = compat.scalar_space(prob.W.mesh, 1)
        n = c.n
        lr, lt = geom.stretches(u, at_centre=True)
        J = lr * lt**2
        se_r, se_t = cl.radial_effective_stresses(lr, lt, c)
        p = cl.pore_pressure(J, mu, c)
        unit = params.material.stress_unit
        exprs = {
            "stretch_t": lt, "stretch_r": lr, "J": J, "fluid_fraction": 1 - 1 / J,
            "mu_normalised": mu / n, "sigma_eff_r_Pa": se_r * unit, "sigma_eff_t_Pa": se_t * unit,
            "pore_pressure_Pa": p * unit, "osmotic_normalised": cl.mu_mix(J, c) / n,
            "sigma_r_Pa": (se_r - p) * unit, "sigma_t_Pa": (se_t - p) * unit,
        }
        self.funcs = {}
        self.exprs = {}
        for name, e in exprs.items():
            f = fem.Function(self.V1)
            f.name = name
            self.funcs[name] = f
            self.exprs[name] = compat.expression(e, self.V1)
        n_owned = self.V1.dofmap.index_map.size_local
        self.x_owned = self.V1.tabulate_dof_coordinates()[:n_owned, 0].copy()
        self.n_owned = n_owned
        xs = comm.gather(self.x_owned, root=0)
        self.order = np.argsort(np.concatenate(xs)) if comm.rank == 0 else None
        self.rho = np.concatenate(xs)[self.order] if comm.rank == 0 else None

    def scalar(self, f):
        return compat.assemble_scalar(self.comm, f)

    def surface(self):
        return self.scalar(self.f_u), self.scalar(self.f_J)

    def profiles(self):
        out = {}
        for name, f in self.funcs.items():
            f.interpolate(self.exprs[name])
            vals = self.comm.gather(f.x.array[: self.n_owned].copy(), root=0)
            if self.comm.rank == 0:
                out[name] = np.concatenate(vals)[self.order]
        return out


def solve(params: Parameters, tau_end: float, *, seconds_per_tau: float,
          out_dir: str | Path | None = None, progress: bool = False, comm=None,
          petsc_options: dict | None = None, xdmf: bool = True,
          profile_tau: np.ndarray | None = None) -> SwellingResult:
    """Run the mixed (u, mu) FEM solver from tau = 0 to ``tau_end`` (D0 a^-2 units)."""
    comm = comm or MPI.COMM_WORLD
    root = comm.rank == 0
    num = params.numerics
    wall0 = _time.perf_counter()

    msh = graded_mesh(comm, num.n_elements, num.grading)
    tags, fdim = compat.vertex_tags(msh, {SURFACE: 1.0, CENTRE: 0.0})
    prob = build(msh, params, tags)
    W, w, w_n = prob.W, prob.w, prob.w_n

    # boundary conditions: u(0) = 0, mu(1) = 0
    # mu_b stays 0 (the bath); it differs from 0 only inside the Newton continuation of a
    # step that starts from a state with another surface value (the jump at t = 0+).
    mu_b = fem.Constant(msh, PETSc.ScalarType(0.0))
    surface_mu_dofs = compat.sub_dofs(W, 1, fdim, tags.find(SURFACE))
    bcs = [compat.zero_bc(W, 0, compat.sub_dofs(W, 0, fdim, tags.find(CENTRE))),
           compat.constant_bc(W, 1, surface_mu_dofs, mu_b)]

    # initial state: uniform J0, stress-free (MODEL.md section 4)
    c_num = cl.Coefficients.from_parameters(params)
    J0 = params.material.J0
    lam0 = J0 ** (1.0 / 3.0)
    mu0 = float(cl.initial_chemical_potential(J0, c_num))
    w_n.sub(0).interpolate(lambda x: (lam0 - 1.0) * x[0])
    w_n.sub(1).interpolate(lambda x: np.full(x.shape[1], mu0))
    w_n.x.scatter_forward()
    w.x.array[:] = w_n.x.array

    problem = SNESProblem(prob.residual, prob.jacobian, w, bcs)
    b = fem.petsc.create_vector(problem.L)
    A = fem.petsc.create_matrix(problem.a)
    snes = PETSc.SNES().create(comm)
    snes.setOptionsPrefix(OPTIONS_PREFIX)
    _set_default_options(OPTIONS_PREFIX, DEFAULT_PETSC_OPTIONS, petsc_options)
    snes.setFunction(problem.F, b)
    snes.setJacobian(problem.J, A)
    # stol = 0: a step shortened by the domain guard must not count as convergence
    snes.setTolerances(rtol=num.snes_rtol, atol=num.snes_atol, stol=0.0, max_it=num.snes_max_it)
    snes.setFromOptions()
    guard = DomainGuard(prob, 1.0 + GUARD_FRACTION * (J0 - 1.0), comm, num.quadrature_degree)
    snes.setLineSearchPreCheck(guard)
    x = compat.petsc_vec(w)

    post = _Post(prob, params, comm, surface_mu_dofs)
    run = RunRecorder(params, "fem", seconds_per_tau, equilibrium.solve(params).stretch,
                      prob.geom)

    grid = time_grid(tau_end, num.n_steps, num.first_step)
    if profile_tau is None:
        profile_tau = output_times(grid, num.n_profiles)
    profile_tau = np.sort(np.asarray(profile_tau, dtype=float))

    flux_consistent = 0.0
    flux_pointwise = 0.0

    xdmf_file = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        if root:
            out_dir.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        if xdmf:
            xdmf_file = compat.xdmf_file(comm, str(out_dir / "fields.xdmf"))
            xdmf_file.write_mesh(msh)

    def record(tau):
        u_s, J_s = post.surface()
        lam = 1.0 + u_s
        run.record(tau, lam, J_s, lam**3 - J0, flux_consistent)

    def snapshot(tau):
        data = post.profiles()
        if root:
            run.snapshot(tau, data)
        if xdmf_file is not None:
            for f in post.funcs.values():
                xdmf_file.write_function(f, tau * seconds_per_tau / 3600.0)

    def make_result(complete: bool, message: str = "") -> SwellingResult | None:
        if not root:
            return None
        return run.result(post.rho, complete, message, dict(
            stats, wall_s=_time.perf_counter() - wall0, newton_step_halvings=guard.halvings,
            flux_integral_pointwise=flux_pointwise, mpi_size=comm.size))

    stats = {"steps": 0, "newton_iterations": 0, "cutbacks": 0, "rejected": 0}
    record(0.0)

    bar = None
    if progress and root:
        from tqdm import tqdm
        bar = tqdm(total=len(grid) - 1, desc=f"fem {params.name}", unit="step", leave=False)

    mu_start = [mu0]  # surface value of mu in w_n: the jump to 0 is made by continuation
    flux = {"consistent": 0.0, "pointwise": 0.0}

    def attempt(k, tau, dt, th):
        prob.dt.value = dt
        prob.theta.value = th
        w.x.array[:] = w_n.x.array
        ok, reason, its = _continuation_solve(snes, x, w, bcs, mu_b, mu_start[0], comm)
        if not ok and mu_start[0] != 0.0 and k < len(grid) // 4:
            # The jump at t = 0+: on a mesh whose surface cell is much thicker than the
            # swollen layer of a tiny first step, the discrete step may have no solution
            # with J > 1; a larger first step (up to the next grid time) does.
            return MERGE
        if not ok:
            raise StepRejected(reason)
        stats["newton_iterations"] += its
        flux["consistent"] += post.scalar(post.f_step_inflow) * prob.geom.surface_to_volume
        flux["pointwise"] += dt * (th * post.scalar(post.f_flux)
                                   + (1 - th) * post.scalar(post.f_flux_n))
        mu_start[0] = 0.0
        w_n.x.array[:] = w.x.array

    def accept(tau):
        nonlocal flux_consistent, flux_pointwise
        flux_consistent, flux_pointwise = flux["consistent"], flux["pointwise"]
        record(tau)

    def at_grid_time(tau):
        stats.setdefault("first_step", run.hist["tau"][1])

    def give_up(tau, dt, reason):
        return (f"SNES did not converge at tau = {tau:.6g} "
                f"(t = {tau * seconds_per_tau / 3600:.6g} h) after "
                f"{num.max_cutbacks} step halvings (last step {dt:.3g}, reason "
                f"{reason}); the result up to that time is kept"
                + (f" in {out_dir}/" if out_dir is not None else "")
                + ". Try a smaller numerics.first_step, more numerics.n_steps or "
                "a finer mesh (numerics.n_elements).")

    try:
        tau = march(grid, theta=num.theta, n_startup=num.n_startup,
                    max_cutbacks=num.max_cutbacks, attempt=attempt, accept=accept,
                    give_up=give_up, stats=stats, outputs=profile_tau, snapshot=snapshot,
                    at_grid_time=at_grid_time, bar=bar)
    except SolverFailure as exc:
        res = make_result(False, str(exc))
        if root and out_dir is not None:
            res.save(out_dir)
        exc.result = res
        raise
    finally:
        if bar is not None:
            bar.close()
        if xdmf_file is not None:
            xdmf_file.close()
        snes.destroy()
    res = make_result(True)
    if root and out_dir is not None:
        res.save(out_dir)
    return res
