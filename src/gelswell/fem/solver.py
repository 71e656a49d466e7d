"""The FEniCSx solver of a run: the mixed (u, mu) stepper the run driver steps
(docs/model.md section 8, docs/design.md).

Time stepping (:mod:`gelswell.stepping`, driven by :class:`gelswell.driver.Run`):
theta-method on the flux, theta = 1/2 by default, ``numerics.n_startup`` backward-Euler
steps first (Rannacher start-up), adaptive or geometrically growing steps.  A step whose
SNES fails is retried with half the step; after ``numerics.max_cutbacks`` halvings the run
stops with :class:`SolverFailure`, whose message says at which time, and the partial result
is saved.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from gelswell import signals
from gelswell.driver import Run
from gelswell.errors import OutputError, ParameterError, RunInterrupted
from gelswell.fem import compat, petsc_options, reuse
from gelswell.fem.problem import initial_state, setup
from gelswell.fem.snes import (
    OPTIONS_PREFIX,
    AdaptiveNewtonTest,
    continuation_solve,
    create_snes,
    petsc_error_sentence,
    snes_parts,
)
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium
from gelswell.model.parameters import Parameters, from_dict
from gelswell.stepping import (
    MERGE,
    STALLED,
    Schedule,
    StepRejected,
    profile_times,
    step_tolerance,
    time_grid,
)

__all__ = ["OPTIONS_PREFIX", "FemStepper", "solve", "resume"]


class FemFields:
    """The run's ``fields.xdmf`` (:class:`gelswell.driver.Fields`): the post-processor's
    functions at every output time."""

    def __init__(self, comm, msh, funcs: dict, path: str):
        self.comm, self.funcs, self.path = comm, funcs, Path(path)
        self.file = compat.xdmf_file(comm, path)
        self.file.write_mesh(msh)

    def bytes_needed(self) -> int:
        return 8 * sum(f.x.array.size for f in self.funcs.values()) * self.comm.size

    def write(self, hours: float) -> None:
        for f in self.funcs.values():
            self.file.write_function(f, hours)

    def close(self) -> None:
        """Close the file, and rewrite its XML as one temporal collection (every field at
        every time in one grid: meshio reads all of them; gelswell.results.xdmf)."""
        self.file.close()
        self.comm.barrier()
        if self.comm.rank == 0:
            from gelswell.results.xdmf import one_collection
            try:
                one_collection(self.path)
            except (OSError, OutputError, ET.ParseError):   # the file DOLFINx wrote stays
                pass


class DisplacementNorm:
    """The error measure of the adaptive steps (``error_norm`` of the stepper)."""

    def __init__(self, built, comm, u_size: float):
        self.built, self.comm, self.u_size = built, comm, u_size

    def __call__(self, est, x_new, x_old) -> float:
        """The volume-weighted RMS of ``est`` over the displacement's owned dofs of all
        processes (weights: the diagonal of the mass matrix), relative to the displacement's
        size: its largest value in the two states, at least the final displacement
        (stepping.march_adaptive)."""
        if self.built.weights is None:
            self.built.weights = self._weights()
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

    def _weights(self):
        """(owned dofs of the displacement, the mass matrix's diagonal there, its sum)."""
        import ufl
        prob = self.built.prob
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


class FemStepper:
    """The mixed (u, mu) problem of one run, its SNES and post-processor: the
    :class:`gelswell.driver.Solver` of the FEM."""

    name = "fem"

    def __init__(self, params: Parameters, tau_end: float, *, seconds_per_tau: float,
                 comm=None, petsc_options: dict | None = None):
        self.comm = comm = comm or MPI.COMM_WORLD
        self.params, self.num = params, params.numerics
        self.seconds_per_tau = seconds_per_tau
        built = reuse.get(params, comm)    # the forms of an earlier run of this process
        if built is None:
            prob = setup(comm, params)
            built = reuse.Built(comm, prob, snes_parts(prob, prob.bcs, comm, self.num),
                                prob.form.post(prob, params, comm))
            reuse.keep(params, comm, built)
        self.built, self.prob, self.post = built, built.prob, built.post
        self.coord = self.post.coord
        # the jump to 0 is made by continuation (or the ramp of numerics.bath_ramp)
        self.mu0 = self.mu_start = initial_state(self.prob, params)
        self.solver = create_snes(self.prob, self.prob.bcs, comm, self.num, petsc_options,
                                  parts=built.parts)
        self.snes, self.guard = self.solver.snes, self.solver.guard
        #: called at every Newton iteration (the run's progress line, driver.Progress.tick)
        self.heartbeat = None
        self.snes.setMonitor(self._monitor)
        self.x = compat.petsc_vec(self.prob.w)
        self.form = self.prob.form
        self.crossed = None        # the words of the bath's crossing of its stability rule
        self.c_numbers = cl.Coefficients.from_parameters(params)   # the laws' numbers
        self.signals_at_start = signals.count()
        eq = equilibrium.solve(params)
        # NaN: no exact final state for this run (a mesh held on part of its boundary)
        self.equilibrium_stretch = (eq.stretch if self.form.final_state_known(self.prob)
                                    else math.nan)
        # the size of the displacement field over the run (error_norm): the final one
        self.norm = DisplacementNorm(built, comm, abs(eq.stretch - 1.0))
        self.adaptive = self.num.stepping == "adaptive"
        self.newton_test = None
        if self.adaptive:
            self.newton_test = AdaptiveNewtonTest(self.num, self.guard)
            self.snes.setConvergenceTest(self.newton_test)
        self.tau_end = float(tau_end)
        self.first_step = self._first_step()
        self.flux_consistent = 0.0
        self.flux_pointwise = 0.0
        self._target = 0.0
        self.counters = {"newton_iterations": 0, **self.form.counters(self)}

    def _monitor(self, snes, it, fnorm) -> None:
        if self.heartbeat is not None:
            self.heartbeat()

    def open_fields(self, path: str) -> FemFields:
        return FemFields(self.comm, self.prob.msh, self.post.funcs, path)

    # ---- what is recorded ----
    def observe(self, tau: float) -> dict:
        return self.form.observe(self, tau)

    def profiles(self) -> dict:
        return self.post.profiles()

    def stats(self) -> dict:
        out = dict(self.counters, newton_step_halvings=self.guard.halvings)
        if self.newton_test is not None:
            out["newton_accepted_early"] = self.newton_test.accepted_early
        out.update(flux_integral_pointwise=self.flux_pointwise, mpi_size=self.comm.size)
        return out

    def annotate(self, res) -> None:
        self.form.annotate(self, res)
        if self.crossed is not None and self.num.on_instability == "warn":
            res.warnings.append(self.crossed + " (numerics.on_instability = warn: the run went "
                                "on, at the user's risk).")

    # ---- the stepper ----
    def solve_step(self, tau, dt, th, guess, may_merge):
        """Solve the step from ``tau`` to ``tau + dt`` into ``w`` (``w_n`` unchanged), from
        the initial iterate ``guess`` (the adaptive loop's predictor) if it is usable, else
        from ``w_n``.  None, MERGE, or raises StepRejected (RunInterrupted after a signal that
        a PETSc callback swallowed)."""
        if signals.count() > self.signals_at_start:
            raise RunInterrupted(signals.received())
        prob = self.prob
        prob.dt.value = dt
        prob.theta.value = th
        if self.newton_test is not None:
            self.newton_test.for_step(self.error_norm, prob.w_n.x.array,
                                      step_tolerance(self.num.time_tol, tau, dt))
        target = self.bath_value(tau + dt)
        starts = [prob.w_n.x.array]
        if guess is not None and self._usable(guess):
            starts.insert(0, guess)
        # adaptive steps: a first step that may be merged gives up after two levels of
        # continuation (the merged, longer one is cheaper than the deep continuation)
        levels = 2 if (self.adaptive and may_merge) else 5
        for x0 in starts:
            ok, reason = self._newton(x0, x0 is guess, levels, target)
            if ok:
                break
        if not ok and self.mu_start != 0.0 and may_merge:
            # The jump at t = 0+: on a mesh whose surface cell is much thicker than the
            # swollen layer of a tiny first step, the discrete step may have no solution
            # with J > 1; a larger first step (up to the next grid time) does.
            return MERGE
        if not ok:
            raise StepRejected(reason)
        self._target = target
        return None

    def _newton(self, x0, from_guess: bool, levels: int, target: float):
        """Newton (with continuation) from ``x0``; (converged, reason)."""
        prob = self.prob
        prob.w.x.array[:] = x0
        # from the predictor: give up early, the last state is the fallback
        with self.guard.attempt(strict=self.newton_test is not None and from_guess):
            ok, reason, its = continuation_solve(self.snes, self.x, prob.w, prob.bcs, prob.mu_b,
                                                 self.mu_start, self.comm, max_levels=levels,
                                                 target=target, counts=self.counters)
        key = "newton_iterations" if ok else "newton_iterations_failed"
        self.counters[key] = self.counters.get(key, 0) + its
        return ok, reason

    def _usable(self, guess) -> bool:
        """The predictor as Newton's initial iterate: only where J stays above the guard's
        floor (an extrapolation may leave the physical states)."""
        return self.guard.usable(guess)

    def commit(self, tau, dt, th) -> None:
        """The solved step becomes the current state (flux integrals, w_n)."""
        prob = self.prob
        self.flux_consistent += self.post.step_inflow()
        self.flux_pointwise += self.post.pointwise_inflow(dt, th)
        self.mu_start = self._target
        prob.w_n.x.array[:] = prob.w.x.array
        if tau == 0.0:
            self.counters.setdefault("first_step", tau + dt)

    def trial(self) -> np.ndarray:
        return self.prob.w.x.array.copy()

    def error_norm(self, est, x_new, x_old) -> float:
        return self.norm(est, x_new, x_old)

    def bath_value(self, tau: float) -> float:
        """mu on the bath at ``tau``: 0, or on the linear ramp of numerics.bath_ramp."""
        ramp = self.num.bath_ramp
        return self.mu0 * max(0.0, 1.0 - tau / ramp) if ramp > 0 else 0.0

    def give_up(self, tau, dt, reason, where) -> str:
        at = f"tau = {tau:.6g} (t = {tau * self.seconds_per_tau / 3600:.6g} h)"
        what = (f"the run stopped at {at}: {reason} (last step {dt:.3g})" if STALLED in reason
                else f"SNES did not converge at {at} after {self.num.max_cutbacks} step "
                f"halvings (last step {dt:.3g}, reason {reason})")
        return (f"{what}; the result up to that time is kept{where}. Try "
                # (a first step raised to the surface cell's, _first_step, does not shrink)
                + ("a smaller numerics.first_step, "
                   if self.first_step == self.num.first_step else "")
                + ("a smaller numerics.time_tol" if self.adaptive else "more numerics.n_steps")
                + " or a finer mesh " + self.form.refine)

    def verdict(self, tau: float) -> str | None:
        """Why the run must stop after the state just observed (a mesh run whose surface
        creases), or None."""
        return self.form.verdict(self, tau)

    def _first_step(self) -> float:
        """The first step (the formulation's: a 1-D adaptive run's is at least its surface
        cell's thickness squared)."""
        return self.form.first_step(self)

    # ---- checkpoints and the end of a run ----
    def state(self) -> tuple[dict, dict]:
        values = {"counters": self.counters, "flux_consistent": self.flux_consistent,
                  "flux_pointwise": self.flux_pointwise, "mu_start": self.mu_start,
                  "halvings": self.guard.halvings}
        if self.newton_test is not None:
            values["accepted_early"] = self.newton_test.accepted_early
        return values, {"w_n": self.prob.w_n.x.array}

    def restore(self, values: dict, arrays: dict) -> None:
        w_n = self.prob.w_n.x.array
        if arrays["w_n"].shape != w_n.shape:
            raise ParameterError("the checkpoint does not fit this mesh (another size of "
                                 "run?).")
        w_n[:] = arrays["w_n"]
        self.prob.w.x.array[:] = w_n
        self.flux_consistent = values["flux_consistent"]
        self.flux_pointwise = values["flux_pointwise"]
        self.mu_start = values["mu_start"]
        self.guard.restart(values["halvings"])
        if self.newton_test is not None:
            self.newton_test.restart(values.get("accepted_early", 0))
        self.counters.update({k: v for k, v in values["counters"].items()
                              if k != "linear_solver"})

    def translate(self, exc: Exception) -> Exception | None:
        if not isinstance(exc, PETSc.Error):
            return None
        if signals.count() <= self.signals_at_start:     # no signal of this run's
            return ParameterError(petsc_error_sentence(exc))
        # a signal inside a PETSc callback comes out as a PETSc error (petsc4py 3.22)
        return RunInterrupted(signals.received())

    def close(self, completed: bool) -> list[str]:
        self.snes.destroy()
        warnings = []
        try:
            left = petsc_options.unused(OPTIONS_PREFIX) if completed else []
            if left:
                warnings.append("PETSc option(s) " + ", ".join(f"-{OPTIONS_PREFIX}{k}"
                                                               for k in left)
                                + " were not used by the solver (check the spelling).")
        finally:
            self.solver.restore_options()
        return warnings


def _run(params: Parameters, tau_end: float, seconds_per_tau: float, out_dir, comm,
         petsc_options, xdmf: bool, profile_tau, progress: bool,
         ringing_check: bool = False) -> Run:
    stepper = FemStepper(params, tau_end, seconds_per_tau=seconds_per_tau, comm=comm,
                         petsc_options=petsc_options)
    num = params.numerics
    grid = None if stepper.adaptive else time_grid(tau_end, num.n_steps, num.first_step)
    outputs = profile_times(tau_end, grid, stepper.first_step, num.n_profiles, profile_tau)
    schedule = Schedule(float(tau_end), outputs, num.theta, num.n_startup, num.max_cutbacks,
                        grid=grid, first_step=stepper.first_step, tol=num.time_tol,
                        max_step_ratio=num.max_step_ratio, damp_ringing=True)
    return Run(stepper, schedule, params, seconds_per_tau=seconds_per_tau,
               equilibrium_stretch=stepper.equilibrium_stretch, shape=stepper.prob.geom,
               out_dir=out_dir, comm=stepper.comm, progress=progress,
               fields=stepper.open_fields if xdmf else None, ringing_check=ringing_check)


def solve(params: Parameters, tau_end: float, *, seconds_per_tau: float,
          out_dir=None, progress: bool = False, comm=None,
          petsc_options: dict | None = None, xdmf: bool = True,
          profile_tau: np.ndarray | None = None, ringing_check: bool = False):
    """Run the mixed (u, mu) FEM solver from tau = 0 to ``tau_end`` (D0 a^-2 units); the
    result on rank 0 (None elsewhere).  ``ringing_check``: see :class:`gelswell.driver.Run`."""
    return _run(params, tau_end, seconds_per_tau, out_dir, comm, petsc_options, xdmf,
                profile_tau, progress, ringing_check).execute()


def resume(out_dir, data: dict, *, progress: bool = False, comm=None):
    """Continue the interrupted serial run whose checkpoint ``data``
    (:func:`gelswell.results.checkpoint.load`) is in ``out_dir`` to its end time; the same
    result as the uninterrupted run."""
    comm = comm or MPI.COMM_WORLD
    if comm.size != 1:
        raise ParameterError("--resume works in serial runs only (checkpoints are written "
                             "by serial runs): run it without mpirun.")
    meta = data["meta"]
    run = _run(from_dict(meta["parameters"]), meta["tau_end"], meta["seconds_per_tau"],
               out_dir, comm, None, meta["xdmf"], data["profile_tau"], progress,
               ringing_check=True)
    return run.execute(start=run.restore(data))

