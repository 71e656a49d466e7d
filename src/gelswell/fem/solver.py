"""The FEniCSx solver's run: time loop, step control, outputs (docs/model.md section 8).

Time stepping: theta-method on the flux, theta = 1/2 by default, ``numerics.n_startup``
backward-Euler steps first (Rannacher start-up), geometrically growing steps
(:mod:`gelswell.stepping`).  A step whose SNES fails is retried with half the step; after
``numerics.max_cutbacks`` halvings the run stops with :class:`SolverFailure`, whose message
says at which time, and the partial result is saved.
"""
from __future__ import annotations

import math
import shutil
import time as _time
from pathlib import Path

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from gelswell import signals
from gelswell.errors import OutputError, ParameterError, RunInterrupted, SolverFailure
from gelswell.fem import checkpoint, compat, petsc_options, reuse
from gelswell.fem.post import Post
from gelswell.fem.post_mesh import MeshPost
from gelswell.fem.problem import initial_state, setup, surface_cell
from gelswell.fem.snes import (
    OPTIONS_PREFIX,
    AdaptiveNewtonTest,
    continuation_solve,
    create_snes,
    petsc_error_sentence,
    snes_parts,
)
from gelswell.geometry.radial import creasing
from gelswell.model import equilibrium
from gelswell.model.parameters import Parameters, from_dict
from gelswell.results import RunRecorder, SwellingResult, outdir
from gelswell.stepping import (
    MERGE,
    StepRejected,
    march,
    march_adaptive,
    output_times,
    ringing_amplitude,
    step_tolerance,
    time_grid,
)

__all__ = ["OPTIONS_PREFIX", "FemRun", "solve", "resume"]


class FemRun:
    """One run of the mixed (u, mu) solver: the problem, SNES, the recorder and the step
    callbacks of :func:`gelswell.stepping.march`."""

    def __init__(self, params: Parameters, tau_end: float, *, seconds_per_tau: float,
                 out_dir=None, comm=None, petsc_options: dict | None = None,
                 xdmf: bool = True, profile_tau=None):
        self.wall0 = _time.perf_counter()
        self.comm = comm = comm or MPI.COMM_WORLD
        self.root = comm.rank == 0
        self.params, self.num = params, params.numerics
        self.seconds_per_tau = seconds_per_tau
        self.out_dir = Path(out_dir) if out_dir is not None else None
        built = reuse.get(params, comm)    # the forms of an earlier run of this process
        if built is None:
            prob = setup(comm, params)
            built = reuse.Built(comm, prob, snes_parts(prob, prob.bcs, comm, self.num),
                                (MeshPost if prob.geom.on_mesh else Post)(prob, params, comm))
            reuse.keep(params, comm, built)
        self.built, self.prob, self.post = built, built.prob, built.post
        # the jump to 0 is made by continuation (or the ramp of numerics.bath_ramp)
        self.mu0 = self.mu_start = initial_state(self.prob, params)
        self.snes, self.callbacks, self.guard = create_snes(self.prob, self.prob.bcs, comm,
                                                            self.num, petsc_options,
                                                            parts=built.parts)
        self.x = compat.petsc_vec(self.prob.w)
        self.on_mesh = self.prob.geom.on_mesh
        eq = equilibrium.solve(params)
        self.swelling = eq.J / params.material.J0     # J_inf / J0 (the creasing hint)
        # the size of the displacement field over the run (error_norm): the final one
        self.u_size = abs(eq.stretch - 1.0)
        self.run = RunRecorder(params, "fem", seconds_per_tau, eq.stretch, self.prob.geom)
        self.adaptive = self.num.stepping == "adaptive"
        self.newton_test = None
        if self.adaptive:
            self.newton_test = AdaptiveNewtonTest(self.num, self.guard)
            self.snes.setConvergenceTest(self.newton_test)
        self.tau_end = float(tau_end)
        self.first_step = self._first_step()
        self.grid = (np.array([0.0, self.num.first_step, tau_end]) if self.adaptive
                     else time_grid(tau_end, self.num.n_steps, self.num.first_step))
        if profile_tau is None:
            profile_tau = output_times(self.grid, self.num.n_profiles)
        self.profile_tau = np.sort(np.asarray(profile_tau, dtype=float))
        self.flux_consistent = 0.0
        self.flux_pointwise = 0.0
        self._target = 0.0
        self.stats = {"steps": 0, "newton_iterations": 0, "cutbacks": 0, "rejected": 0}
        if self.prob.geom.on_mesh:
            self.stats["linear_solver"] = self.callbacks.linear_solver
        self.damped_from = None   # tau from which ringing is damped by backward Euler
        self.late_warnings: list[str] = []
        if self.out_dir is not None and self.root:
            outdir.reserve(self.out_dir)
        self.xdmf_file = self._open_xdmf() if xdmf else None

    def _open_xdmf(self):
        if self.out_dir is None:
            return None
        if self.root:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self.comm.barrier()
        f = compat.xdmf_file(self.comm, str(self.out_dir / "fields.xdmf"))
        f.write_mesh(self.prob.msh)
        return f

    # ---- what is recorded ----
    def record(self, tau: float) -> None:
        if self.on_mesh:
            return self._record_mesh(tau)
        u_s, J_s = self.post.surface()
        geom = self.prob.geom
        lam = geom.face_stretch(u_s)
        self.run.record(tau, lam, J_s, geom.volume_ratio(lam) - self.prob.J0,
                        self.flux_consistent)

    def _record_mesh(self, tau: float) -> None:
        s = self.post.surface()
        extra = {k: v for k, v in s.items() if k.startswith("stretch_")}
        extra["surface_stress_extreme_Pa"] = self.post.extreme_stress(tau)
        self.run.record(tau, s["stretch"], s["J_surface"], s["uptake"], self.flux_consistent,
                        stress_Pa=s["stress_Pa"], extra=extra)

    def snapshot(self, tau: float) -> None:
        data = self.post.profiles()
        if self.root:
            self.run.snapshot(tau, data)
        if self.xdmf_file is not None:
            self._check_space()
            for f in self.post.funcs.values():
                self.xdmf_file.write_function(f, tau * self.seconds_per_tau / 3600.0)
        if self.out_dir is not None and tau > 0:
            self._save_progress(tau)

    def _save_progress(self, tau: float) -> None:
        """The files as far as the run has come (rank 0); every rank stops if they cannot
        be written (a verdict shared before the next collective call)."""
        message = None
        if self.root:
            hours = tau * self.seconds_per_tau / 3600.0
            try:
                self.result(False, f"in progress at t = {hours:.6g} h, or stopped there "
                            "without a word (killed): written at every profile output "
                            "time").save(self.out_dir)
            except OutputError as exc:
                message = str(exc)
        if self.comm.size > 1:
            message = self.comm.bcast(message, root=0)
        if message:
            raise OutputError(message)

    def _check_space(self) -> None:
        """Stop (OutputError, on every rank) before an XDMF write that the disk cannot take:
        HDF5 on a full disk floods stderr and may crash the process."""
        need = 8 * sum(f.x.array.size for f in self.post.funcs.values()) * self.comm.size
        message = None
        if self.root:
            free = shutil.disk_usage(self.out_dir).free
            if free < 2 * need + outdir.MARGIN_BYTES:
                message = (f"the disk of {str(self.out_dir)!r} is full ({free / 1024:.0f} KiB "
                           "free): the run stopped there, and summary.json (complete: false) "
                           "says how far history.csv and profiles.npz go.")
        message = self.comm.bcast(message, root=0)
        if message:
            raise OutputError(message)

    def result(self, complete: bool, message: str = "") -> SwellingResult | None:
        if not self.root:
            return None
        res = self.run.result(self.post.coord, complete, message, dict(
            self.stats, wall_s=_time.perf_counter() - self.wall0,
            newton_step_halvings=self.guard.halvings,
            **({} if self.newton_test is None
               else {"newton_accepted_early": self.newton_test.accepted_early}),
            flux_integral_pointwise=self.flux_pointwise, mpi_size=self.comm.size))
        res.warnings.extend(self.late_warnings)
        if self.on_mesh:
            self._mesh_notes(res)
        if self.damped_from is not None:
            res.warnings.append(
                f"Crank-Nicolson ringing (the stretch alternating up and down from step to "
                f"step) was damped by backward-Euler steps from tau = {self.damped_from:.6g} "
                "on; more numerics.n_steps avoid it.")
        return res

    def _mesh_notes(self, res) -> None:
        ext = dict(self.post.extreme)
        if ext["time_tau"] is not None:
            ext["time_h"] = ext["time_tau"] * self.seconds_per_tau / 3600.0
        res.stats.update(mesh=self.params.geometry.mesh, dofs=self.post.dofs(),
                         surface_stress_extreme=ext)
        if self.params.membrane.present:
            res.warnings.append(
                "equilibrium_stretch (and the paper time scale) are those of the sphere of dry "
                "radius geometry.a: exact for a sphere's mesh; a gel of another shape in a "
                "membrane has no homogeneous final state.")

    # ---- the callbacks of stepping.march and march_adaptive ----
    def attempt(self, k, tau, dt, th):
        """One step of the geometric grid (solve and commit)."""
        if self.solve_step(tau, dt, th, None, may_merge=k < len(self.grid) // 4) is MERGE:
            return MERGE
        self.commit(tau, dt, th)
        return None

    def solve_step(self, tau, dt, th, guess, may_merge=None):
        """Solve the step from ``tau`` to ``tau + dt`` into ``w`` (``w_n`` unchanged), from
        the initial iterate ``guess`` (the adaptive loop's predictor) if it is usable, else
        from ``w_n``.  None, MERGE, or raises StepRejected."""
        prob = self.prob
        prob.dt.value = dt
        prob.theta.value = 1.0 if self.damped_from is not None else th
        if self.newton_test is not None:
            tol = step_tolerance(self.num.time_tol, tau, dt)
            w_n = prob.w_n.x.array
            self.newton_test.norm = lambda y, x: self.error_norm(y, x, w_n) / tol
        target = self.bath_value(tau + dt)
        starts = [prob.w_n.x.array]
        if guess is not None and self._usable(guess):
            starts.insert(0, guess)
        if may_merge is None:
            may_merge = self.stats["steps"] == 0
        # adaptive steps: a first step that may be merged gives up after two levels of
        # continuation (the merged, longer one is cheaper than the deep continuation)
        levels = 2 if (self.adaptive and may_merge) else 5
        for x0 in starts:
            prob.w.x.array[:] = x0
            # from the predictor: give up early, the last state is the fallback
            self.guard.strict = self.newton_test is not None and x0 is guess
            self.guard.refused = False
            try:
                ok, reason, its = continuation_solve(self.snes, self.x, prob.w, prob.bcs,
                                                     prob.mu_b, self.mu_start, self.comm,
                                                     max_levels=levels, target=target,
                                                     counts=self.stats)
            finally:
                self.guard.strict = self.guard.refused = False
            if ok:
                self.stats["newton_iterations"] += its
                break
            self.stats["newton_iterations_failed"] = (
                self.stats.get("newton_iterations_failed", 0) + its)
        if not ok and self.mu_start != 0.0 and may_merge:
            # The jump at t = 0+: on a mesh whose surface cell is much thicker than the
            # swollen layer of a tiny first step, the discrete step may have no solution
            # with J > 1; a larger first step (up to the next grid time) does.
            return MERGE
        if not ok:
            raise StepRejected(reason)
        self._target = target
        return None

    def _usable(self, guess) -> bool:
        """The predictor as Newton's initial iterate: only where J stays above the guard's
        floor (an extrapolation may leave the physical states)."""
        self.guard.trial.x.array[:] = guess
        return self.guard.min_J() > self.guard.J_floor

    def commit(self, tau, dt, th) -> None:
        """The solved step becomes the current state (flux integrals, w_n)."""
        prob = self.prob
        self.flux_consistent += self.post.step_inflow()
        self.flux_pointwise += self.post.pointwise_inflow(dt, th)
        self.mu_start = self._target
        prob.w_n.x.array[:] = prob.w.x.array

    def trial(self) -> np.ndarray:
        return self.prob.w.x.array.copy()

    def error_norm(self, est, x_new, x_old) -> float:
        """The volume-weighted RMS of ``est`` over the displacement's owned dofs of all
        processes (weights: the diagonal of the mass matrix), relative to the displacement's
        size: its largest value in the two states, at least the final displacement
        (stepping.march_adaptive)."""
        if self.built.weights is None:
            self.built.weights = self._displacement_weights()
        d, w, w_sum = self.built.weights
        ed = est[d]
        local = np.array([float(np.dot(w, ed * ed)), w_sum,
                          max(np.abs(x_new[d]).max(initial=0.0),
                              np.abs(x_old[d]).max(initial=0.0))])
        if self.comm.size > 1:
            sums, maxs = np.empty_like(local), np.empty_like(local)
            self.comm.Allreduce(local, sums, op=MPI.SUM)
            self.comm.Allreduce(local, maxs, op=MPI.MAX)
            local = np.array([sums[0], sums[1], maxs[2]])
        e2, wsum, scale = local
        scale = max(scale, self.u_size)
        return math.sqrt(e2 / wsum) / scale if wsum > 0 else 0.0

    def _displacement_weights(self):
        """(owned dofs of the displacement, the mass matrix's diagonal there, its sum)."""
        import ufl
        prob = self.prob
        W = prob.W
        owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        form = compat.form(ufl.inner(ufl.TrialFunction(W), ufl.TestFunction(W))
                           * prob.geom.weight() * prob.dx)
        M = compat.create_matrix(form)
        compat.assemble_matrix(M, form, [])
        M.assemble()
        diag = M.getDiagonal().array.copy()
        M.destroy()
        dofs = np.asarray(W.sub(0).collapse()[1], dtype=np.int64)
        dofs = dofs[dofs < owned]
        w = np.abs(diag[dofs])
        return dofs, w, float(np.sum(w))

    def bath_value(self, tau: float) -> float:
        """mu on the bath at ``tau``: 0, or on the linear ramp of numerics.bath_ramp."""
        ramp = self.num.bath_ramp
        return self.mu0 * max(0.0, 1.0 - tau / ramp) if ramp > 0 else 0.0

    def accept(self, tau) -> None:
        self.record(tau)
        if self.adaptive:       # the error control keeps Crank-Nicolson's steps short enough
            return
        if self.damped_from is None and ringing_amplitude(self.run.hist["stretch"]) is not None:
            # Crank-Nicolson is not L-stable: on steps much longer than the local relaxation
            # time it alternates about the solution; backward Euler damps that at once.
            self.damped_from = tau
            self.stats["ringing_damped_from_tau"] = tau

    def at_grid_time(self, tau) -> None:
        self.stats.setdefault("first_step", self.run.hist["tau"][1])

    def give_up(self, tau, dt, reason) -> str:
        where = f" in {self.out_dir}/" if self.out_dir is not None else ""
        return (f"SNES did not converge at tau = {tau:.6g} "
                f"(t = {tau * self.seconds_per_tau / 3600:.6g} h) after "
                f"{self.num.max_cutbacks} step halvings (last step {dt:.3g}, reason "
                f"{reason}); the result up to that time is kept{where}. Try "
                # (a first step raised to the surface cell's, _first_step, does not shrink)
                + ("a smaller numerics.first_step, "
                   if self.first_step == self.num.first_step else "")
                + ("a smaller numerics.time_tol" if self.adaptive else "more numerics.n_steps")
                + " or a finer mesh "
                + ("at the bath (geometry.mesh), or numerics.bath_ramp (docs/meshes.md)."
                   if self.on_mesh else "(numerics.n_elements).") + self._crease_hint())

    def _crease_hint(self) -> str:
        words = creasing(self.on_mesh, self.swelling)
        return "" if words is None else (
            f" {words[0].upper()}{words[1:]}; a preswollen gel, larger material.J0, stays "
            "below it (docs/meshes.md).")

    def _first_step(self) -> float:
        """The first step of adaptive 1-D runs: ``numerics.first_step``, but at least the
        surface cell's thickness squared (tau units; at most 1e-3 of the end time).  A
        first step much shorter than that swells a layer thinner than the surface cell, for
        which the discrete step has no solution with J > 1; Newton then fails and the step
        doubles until it works (:data:`gelswell.stepping.MAX_MERGES`), which on a coarse
        mesh cost more than the rest of the run (30 cells: 524 failed Newton iterations).
        The default mesh (120 cells, grading 2: 4.8e-9) keeps 1e-8; the error control
        takes over from the third step either way.  Geometric steps and meshes keep
        ``numerics.first_step``."""
        fs = float(self.num.first_step)
        if not self.adaptive or self.on_mesh:
            return fs
        h = surface_cell(self.num.n_elements, self.num.grading)
        return max(fs, min(h * h, 1e-3 * self.tau_end))

    # ---- the run ----
    def _march(self, bar, start) -> None:
        num = self.num
        if self.adaptive:
            march_adaptive(self.tau_end, first_step=self.first_step, tol=num.time_tol,
                           theta=num.theta, n_startup=num.n_startup,
                           max_cutbacks=num.max_cutbacks, stepper=self, accept=self.accept,
                           give_up=self.give_up, stats=self.stats, outputs=self.profile_tau,
                           snapshot=self.snapshot, bar=bar, checkpoint=self.checkpoint,
                           start=start, max_step_ratio=num.max_step_ratio)
            self.stats.setdefault("first_step", self.run.hist["tau"][1])
            return
        march(self.grid, theta=num.theta, n_startup=num.n_startup,
              max_cutbacks=num.max_cutbacks, attempt=self.attempt, accept=self.accept,
              give_up=self.give_up, stats=self.stats, outputs=self.profile_tau,
              snapshot=self.snapshot, at_grid_time=self.at_grid_time, bar=bar,
              checkpoint=self.checkpoint, start=start)

    def checkpoint(self, position: dict) -> None:
        """Write ``checkpoint.npz`` (serial runs into a folder; see fem/checkpoint.py)."""
        if self.out_dir is not None and self.comm.size == 1:
            checkpoint.save(self, position)

    def _bar(self, progress: bool):
        if not (progress and self.root):
            return None
        from tqdm import tqdm
        return tqdm(total=None if self.adaptive else len(self.grid) - 1,
                    desc=f"fem {self.params.name}", unit="step", leave=False)

    def _save(self, res) -> None:
        if self.root and self.out_dir is not None:
            res.save(self.out_dir)

    def execute(self, progress: bool = False, start: dict | None = None) -> SwellingResult | None:
        """March to the end time (from the checkpoint position ``start`` if given); the
        result on rank 0 (None elsewhere), saved to ``out_dir``."""
        if start is None:
            self.record(0.0)
        bar = self._bar(progress)
        marched = False
        try:
            self._march(bar, start)
            marched = True
        except SolverFailure as exc:
            exc.result = self.result(False, str(exc))
            self._save(exc.result)
            raise
        except PETSc.Error as exc:
            if signals.received() is None:
                raise ParameterError(petsc_error_sentence(exc)) from None
            # a signal inside a PETSc callback comes out as a PETSc error (petsc4py 3.22)
            stop = RunInterrupted(signals.received())
            self._save_stopped(stop)
            raise stop from None
        except (KeyboardInterrupt, OutputError) as exc:
            self._save_stopped(exc)
            raise
        finally:
            if bar is not None:
                bar.close()
            if self.xdmf_file is not None:
                self.xdmf_file.close()
            self.snes.destroy()
            if self.out_dir is not None and self.root:
                outdir.release(self.out_dir)
            if not marched:
                self.callbacks.restore_options()
        try:
            self._check_late_options()
        finally:
            self.callbacks.restore_options()
        res = self.result(True)
        self._save(res)
        if self.root and self.out_dir is not None:
            (self.out_dir / checkpoint.NAME).unlink(missing_ok=True)   # complete: not needed
        return res

    def _save_stopped(self, exc) -> None:
        """Keep what was computed when a signal or a full disk stops the run (rank 0 only:
        no collective call, the other ranks may be elsewhere)."""
        if not (self.root and self.out_dir is not None):
            return
        tau = self.run.hist["tau"][-1]
        hours = tau * self.seconds_per_tau / 3600.0
        if isinstance(exc, KeyboardInterrupt):
            why = f"interrupted by {getattr(exc, 'signal', 'SIGINT')} at t = {hours:.6g} h"
            try:
                self.result(False, why).save(self.out_dir)
                return
            except OutputError:
                pass
        else:
            why = f"stopped at t = {hours:.6g} h by a full disk or an unwritable file ({exc})"
        outdir.release(self.out_dir)
        last = self.run.prof_tau[-1] * self.seconds_per_tau / 3600.0 if self.run.prof_tau else 0
        try:
            self.result(False, f"{why} (history.csv and profiles.npz hold the run up to the "
                        f"last output time they could be written at, t = {last:.6g} h or "
                        "earlier)").save_summary(self.out_dir)
        except OutputError:
            pass

    def _check_late_options(self) -> None:
        left = petsc_options.unused(OPTIONS_PREFIX)
        if left:
            self.late_warnings.append(
                "PETSc option(s) " + ", ".join(f"-{OPTIONS_PREFIX}{k}" for k in left)
                + " were not used by the solver (check the spelling).")


def solve(params: Parameters, tau_end: float, *, seconds_per_tau: float,
          out_dir: str | Path | None = None, progress: bool = False, comm=None,
          petsc_options: dict | None = None, xdmf: bool = True,
          profile_tau: np.ndarray | None = None) -> SwellingResult:
    """Run the mixed (u, mu) FEM solver from tau = 0 to ``tau_end`` (D0 a^-2 units)."""
    return FemRun(params, tau_end, seconds_per_tau=seconds_per_tau, out_dir=out_dir, comm=comm,
                  petsc_options=petsc_options, xdmf=xdmf,
                  profile_tau=profile_tau).execute(progress)


def resume(out_dir, *, progress: bool = False, comm=None) -> SwellingResult | None:
    """Continue the interrupted serial run whose checkpoint is in ``out_dir`` (see
    fem/checkpoint.py) to its end time; the same result as the uninterrupted run."""
    comm = comm or MPI.COMM_WORLD
    if comm.size != 1:
        raise ParameterError("--resume works in serial runs only (checkpoints are written "
                             "by serial runs): run it without mpirun.")
    data = checkpoint.load(out_dir)
    meta = data["meta"]
    params = from_dict(meta["parameters"])
    run = FemRun(params, meta["tau_end"], seconds_per_tau=meta["seconds_per_tau"],
                 out_dir=out_dir, comm=comm, xdmf=meta["xdmf"],
                 profile_tau=data["profile_tau"])
    start = checkpoint.restore(run, data)
    if run.xdmf_file is not None:
        run.late_warnings.append(
            f"resumed at t = {start['tau'] * run.seconds_per_tau / 3600:.6g} h: fields.xdmf "
            "holds the output times from there on only.")
    return run.execute(progress, start=start)
