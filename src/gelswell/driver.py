"""The run driver, shared by the FEM and the FD solvers: it owns the step loop, the
progress report, every file of a run, its checkpoints, and the stop, failure and signal
paths (docs/design.md).

A solver is a :class:`Solver`: the stepper the loops of :mod:`gelswell.stepping` step, plus
what the outputs need (the bath's state, the profiles, its counters, its state for a
checkpoint).  :class:`Run` drives one; it writes

* ``history.csv``, ``profiles.npz`` and ``summary.json`` (:meth:`SwellingResult.save`) at
  every profile output time (``complete: false`` until the end), at the end, and when the
  run stops (a failed step, a signal, a full disk), from one place, :meth:`Run._write`;
* the solver's fields (the FEM's ``fields.xdmf``) at every output time, if it has any;
* ``checkpoint.npz`` at every output time of a serial run into a folder
  (:mod:`gelswell.results.checkpoint`); ``gelswell run --resume DIR`` continues from it
  with the same steps the uninterrupted run takes.

The end of a run of :func:`gelswell.simulate` is checked for Crank-Nicolson ringing
(:func:`check_ringing`).
"""
from __future__ import annotations

import time as _time
from pathlib import Path
from typing import Protocol

import numpy as np

from gelswell import signals
from gelswell.errors import OutputError, RunInterrupted, SolverFailure
from gelswell.results import RunRecorder, SwellingResult, checkpoint, outdir
from gelswell.stepping import Counts, Schedule, Stepper, ringing_amplitude, run_loop

#: ringing left at the end of a run above this stretch amplitude is a failure (exit 3)
RINGING_FAIL_AMPLITUDE = 1e-4
#: wall seconds between the files written as a run goes (besides the profile output times)
#: and between the progress lines of a run whose stderr is not a terminal
EVERY_S = 30.0


class Fields(Protocol):
    """A solver's field output (the FEM's XDMF file), written at every output time."""

    def bytes_needed(self) -> int:
        """The bytes one more write takes (summed over the processes)."""

    def write(self, hours: float) -> None: ...

    def close(self) -> None: ...


class Solver(Stepper, Protocol):
    """What :class:`Run` needs of a solver beyond the stepper: ``name`` (``"fem"``,
    ``"fd"``), ``coord`` (the profiles' coordinate) and the methods below."""

    name: str
    coord: np.ndarray | None

    def observe(self, tau: float) -> dict:
        """The bath's state at ``tau``: the keywords of :meth:`RunRecorder.record` after
        ``tau`` (``stretch``, ``J_surface``, ``uptake``, ``flux_integral``, optionally
        ``stress_Pa`` and ``extra``)."""

    def profiles(self) -> dict:
        """The profiles of the current state (a collective call; rank 0's are kept)."""

    def stats(self) -> dict:
        """The solver's own counters and facts for ``summary.json``'s ``stats``."""

    def annotate(self, res: SwellingResult) -> None:
        """Add the solver's notes (warnings, stats) to a result."""

    def verdict(self, tau: float) -> str | None:
        """Why the run must stop after the state just observed at ``tau`` (the same on every
        rank), or None."""

    def give_up(self, tau: float, dt: float, reason: str, where: str) -> str:
        """The sentence of a run that stopped after its last step halving."""

    def state(self) -> tuple[dict, dict]:
        """(JSON-able values, arrays) of the solver's state for a checkpoint."""

    def restore(self, values: dict, arrays: dict) -> None:
        """Put a checkpoint's :meth:`state` back."""

    def translate(self, exc: Exception) -> Exception | None:
        """The error to raise for an exception of the solver's libraries (or None)."""

    def close(self, completed: bool) -> list[str]:
        """Release what the run holds; the warnings found on the way (after a run that
        ``completed`` its steps)."""


class Progress:
    """A run's progress (rank 0): a bar on a terminal, a line every :data:`EVERY_S` wall
    seconds into a log; its beat (rank 0's clock, shared) also times the files written as
    the run goes."""

    def __init__(self, run: "Run", wanted: bool):
        self.run, self.wanted = run, wanted
        self.bar, self.log = None, False
        self.last = run.wall0

    def open(self) -> None:
        run = self.run
        if not (self.wanted and run.root):
            return
        import sys
        if not sys.stderr.isatty():
            self.log = True
            return
        from tqdm import tqdm
        total = None if run.schedule.adaptive else len(run.schedule.grid) - 1
        self.bar = tqdm(total=total, desc=f"{run.solver.name} {run.params.name}", unit="step",
                        leave=False)

    def beat(self, tau: float) -> bool:
        """One accepted step; whether :data:`EVERY_S` has passed since the last beat (the
        same answer on every rank)."""
        if self.bar is not None:
            self.bar.update(1)
        self.tau = tau
        return self._line(tau, "")

    def tick(self) -> None:
        """A Newton iteration inside a step (the solver's heartbeat, on every rank): the log
        line is due every :data:`EVERY_S` even while no step completes (a hard first step)."""
        self._line(self.tau, ", working on the next step")

    tau = 0.0      # the time of the last accepted step

    def _line(self, tau: float, doing: str) -> bool:
        run = self.run
        now = _time.perf_counter()
        if not run._bcast(now - self.last >= EVERY_S):
            return False
        self.last = now
        if self.log and run.root:
            import sys
            hours = tau * run.seconds_per_tau / 3600.0
            end = run.schedule.tau_end * run.seconds_per_tau / 3600.0
            c = run.counts
            sys.stderr.write(f"gelswell: {run.solver.name} {run.params.name}: t = {hours:.4g} h "
                             f"of {end:.4g} h, {c.steps} steps ({c.rejected} rejected), "
                             f"{now - run.wall0:.0f} s{doing}\n")
            sys.stderr.flush()
        return True

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Run:
    """One run of ``solver`` on ``schedule``: the listener of the step loop.

    ``meta`` (JSON-able) is what a resumed run needs to rebuild the solver (the
    parameters, the end time, the time unit and the solver's options); it goes into every
    checkpoint.  ``fields``: a callable that opens the solver's field output at a path
    (None: no fields).  ``ringing_check``: :func:`check_ringing` at the end (the runs of
    :func:`gelswell.simulate` and ``--resume``; a fit's runs leave it to the fit)."""

    def __init__(self, solver: Solver, schedule: Schedule, params, *, seconds_per_tau: float,
                 equilibrium_stretch: float, shape, out_dir=None, comm=None,
                 progress: bool = False, fields=None, meta: dict | None = None,
                 ringing_check: bool = False):
        self.wall0 = _time.perf_counter()
        self.solver, self.schedule, self.params = solver, schedule, params
        self.seconds_per_tau = seconds_per_tau
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.comm = comm
        self.root = comm is None or comm.rank == 0
        self.size = 1 if comm is None else comm.size
        self.recorder = RunRecorder(params, solver.name, seconds_per_tau, equilibrium_stretch,
                                    shape)
        self.counts = Counts()
        self.meta = dict(meta or {})
        self.ringing_check = ringing_check
        self.warnings: list[str] = []
        self.bar = Progress(self, progress)
        if hasattr(solver, "heartbeat"):     # the solver calls it at each Newton iteration
            solver.heartbeat = self.bar.tick
        # a signal while the run's files are set up is kept for execute(), which saves the
        # state at t = 0 and then stops (before, it left the files without a summary)
        self._early: RunInterrupted | None = None
        self.fields = None
        try:
            with signals.deferred():
                if self.out_dir is not None and self.root:
                    outdir.reserve(self.out_dir)
                self.fields = self._open_fields(fields)
        except RunInterrupted as exc:
            self._early = exc

    def _barrier(self) -> None:
        if self.comm is not None and self.size > 1:
            self.comm.barrier()

    def _bcast(self, value):
        return self.comm.bcast(value, root=0) if self.comm is not None and self.size > 1 \
            else value

    def _open_fields(self, opener):
        if opener is None or self.out_dir is None:
            return None
        if self.root:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self._barrier()
        return opener(str(self.out_dir / "fields.xdmf"))

    # ---- the listener of the step loop ----
    def accepted(self, tau: float) -> None:
        self.recorder.record(tau, **self.solver.observe(tau))
        why = self.solver.verdict(tau)
        if why is not None:
            raise SolverFailure(why)
        if self.bar.beat(tau) and self.out_dir is not None and tau > 0:
            # the files as far as the run has come: a run killed before its first profile
            # output time keeps its history
            self._save_progress(tau)
        if (self.schedule.damp_ringing and not self.schedule.adaptive
                and self.counts.damped_from is None
                and ringing_amplitude(self.recorder.values("stretch")) is not None):
            # Crank-Nicolson is not L-stable: on steps much longer than the local relaxation
            # time it alternates about the solution; backward Euler damps that at once.
            self.counts.damped_from = tau

    def output(self, tau: float) -> None:
        data = self.solver.profiles()
        if self.root:
            self.recorder.snapshot(tau, data)
        if self.fields is not None:
            self._check_space()
            self.fields.write(tau * self.seconds_per_tau / 3600.0)
        if self.out_dir is not None and tau > 0:
            self._save_progress(tau)

    def checkpoint(self, position: dict) -> None:
        """``checkpoint.npz`` (serial runs into a folder)."""
        if self.out_dir is None or self.size != 1:
            return
        position = dict(position)
        states = position.pop("states", [])      # the adaptive loop's predictor history
        values, arrays = self.solver.state()
        meta = dict(self.meta, solver=self.solver.name, parameters=self.params.to_dict(),
                    tau_end=float(self.schedule.tau_end), seconds_per_tau=self.seconds_per_tau,
                    position=position, counts=vars(self.counts), solver_state=values,
                    xdmf=self.fields is not None)
        arrays = {f"solver_{k}": v for k, v in arrays.items()}
        arrays.update(self.recorder.arrays(), profile_tau=self.schedule.outputs)
        arrays.update({f"state_{i}": x for i, x in enumerate(states)})
        checkpoint.save(self.out_dir, meta, arrays)

    def restore(self, data: dict) -> dict:
        """Put the checkpoint ``data`` (:func:`gelswell.results.checkpoint.load`) into this
        freshly built run; returns the loop position to start from."""
        meta = data["meta"]
        self.solver.restore(meta["solver_state"], {k[len("solver_"):]: v for k, v in
                                                   data.items() if k.startswith("solver_")})
        for key, value in meta["counts"].items():
            setattr(self.counts, key, value)
        self.recorder.restore(data)
        position = dict(meta["position"])
        n = sum(1 for k in data if k.startswith("state_"))
        if n:
            position["states"] = [data[f"state_{i}"] for i in range(n)]
        tau = position["tau"] * self.seconds_per_tau / 3600
        if self.fields is not None:
            self.warnings.append(f"resumed at t = {tau:.6g} h: fields.xdmf holds the output "
                                 "times from there on only.")
        return position

    def give_up(self, tau: float, dt: float, reason: str) -> str:
        where = f" in {self.out_dir}/" if self.out_dir is not None else ""
        return self.solver.give_up(tau, dt, reason, where)

    # ---- the files ----
    def _write(self, res: SwellingResult, summary_only: bool = False) -> None:
        """The one place a run's history.csv, profiles.npz and summary.json are written."""
        if summary_only:
            res.save_summary(self.out_dir)
        else:
            res.save(self.out_dir)

    def _save_progress(self, tau: float) -> None:
        """The files as far as the run has come (rank 0); every rank stops if they cannot
        be written (a verdict shared before the next collective call)."""
        message = None
        if self.root:
            hours = tau * self.seconds_per_tau / 3600.0
            try:
                self._write(self.result(False, f"in progress at t = {hours:.6g} h, or stopped "
                                        "there without a word (killed): written at every "
                                        f"profile output time and every {EVERY_S:g} s"))
            except OutputError as exc:
                message = str(exc)
        message = self._bcast(message)
        if message:
            raise OutputError(message)

    def _check_space(self) -> None:
        """Stop (OutputError, on every rank) before a field write that the disk cannot
        take: HDF5 on a full disk floods stderr and may crash the process."""
        import shutil
        need = self.fields.bytes_needed()
        message = None
        if self.root:
            free = shutil.disk_usage(self.out_dir).free
            if free < 2 * need + outdir.MARGIN_BYTES:
                message = (f"the disk of {str(self.out_dir)!r} is full ({free / 1024:.0f} KiB "
                           "free): the run stopped there, and summary.json (complete: false) "
                           "says how far history.csv and profiles.npz go.")
        message = self._bcast(message)
        if message:
            raise OutputError(message)

    def result(self, complete: bool, message: str = "") -> SwellingResult | None:
        """The result as far as the run has come (rank 0; None elsewhere)."""
        if not self.root:
            return None
        stats = dict(self.counts.stats(), **self.solver.stats(),
                     wall_s=_time.perf_counter() - self.wall0)
        res = self.recorder.result(self.solver.coord, complete, message, stats)
        res.warnings.extend(self.warnings)
        self.solver.annotate(res)
        if self.counts.damped_from is not None:
            res.warnings.append(
                f"Crank-Nicolson ringing (the stretch alternating up and down from step to "
                f"step) was damped by backward-Euler steps from tau = "
                f"{self.counts.damped_from:.6g} on; more numerics.n_steps avoid it.")
        return res

    # ---- the run ----
    def execute(self, start: dict | None = None) -> SwellingResult | None:
        """March to the end time (from the checkpoint position ``start`` if given); the
        result on rank 0 (None elsewhere), saved to ``out_dir``."""
        marched = False
        try:
            if start is None:
                self.accepted_initial()
            self.bar.open()
            if self._early is not None:
                raise self._early
            run_loop(self.schedule, self.solver, self, self.counts, start)
            marched = True
        except SolverFailure as exc:
            exc.result = self.result(False, str(exc))
            self._save(exc.result)
            raise
        except (KeyboardInterrupt, OutputError) as exc:
            self._save_stopped(exc)
            raise
        except Exception as exc:
            stop = self.solver.translate(exc)
            if stop is None:
                raise
            if isinstance(stop, RunInterrupted):
                self._save_stopped(stop)
            raise stop from None
        finally:
            self.bar.close()
            if self.fields is not None:
                self.fields.close()
            self.warnings.extend(self.solver.close(marched))
            if self.out_dir is not None and self.root:
                outdir.release(self.out_dir)
        res = self.result(True)
        self._save(res)
        if self.root and self.out_dir is not None:
            checkpoint.remove(self.out_dir)     # complete: not needed
        if res is not None and self.ringing_check:
            check_ringing(res, self._write if self.out_dir is not None else None)
        return res

    def accepted_initial(self) -> None:
        """The bath's state at tau = 0 (the first history row)."""
        self.recorder.record(0.0, **self.solver.observe(0.0))

    def _save(self, res) -> None:
        if self.root and self.out_dir is not None:
            self._write(res)

    def _save_stopped(self, exc) -> None:
        """Keep what was computed when a signal or a full disk stops the run (rank 0 only:
        no collective call, the other ranks may be elsewhere)."""
        if not (self.root and self.out_dir is not None):
            return
        hours = self.recorder.values("tau")[-1] * self.seconds_per_tau / 3600.0
        if isinstance(exc, KeyboardInterrupt):
            why = f"interrupted by {getattr(exc, 'signal', 'SIGINT')} at t = {hours:.6g} h"
            try:
                self._write(self.result(False, why))
                return
            except OutputError:
                pass
        else:
            why = f"stopped at t = {hours:.6g} h by a full disk or an unwritable file ({exc})"
        outdir.release(self.out_dir)
        last = self.recorder.last_output_tau() * self.seconds_per_tau / 3600.0
        try:
            self._write(self.result(False, f"{why} (history.csv and profiles.npz hold the run "
                                    f"up to the last output time they could be written at, "
                                    f"t = {last:.6g} h or earlier)"), summary_only=True)
        except OutputError:
            pass


def check_ringing(res: SwellingResult, write=None) -> None:
    """Look for Crank-Nicolson ringing left at the end of a run: the last steps' stretch
    increments alternating in sign, each above :data:`gelswell.stepping.RINGING_TOL`.  An
    amplitude above :data:`RINGING_FAIL_AMPLITUDE` (the final stretch is off by about that
    much) raises :class:`SolverFailure`; a smaller one is recorded as
    ``stats["ringing_amplitude_at_end"]``.  ``write(res, summary_only)`` (if given) saves
    the changed result."""
    amp = ringing_amplitude(res.stretch)
    if amp is None:
        return
    if amp <= RINGING_FAIL_AMPLITUDE:
        res.stats["ringing_amplitude_at_end"] = amp
        if write is not None:
            write(res, True)
        return
    res.complete = False
    res.message = (f"the surface stretch oscillates from step to step at the end of the run "
                   f"(amplitude {amp:.3g}): the steps are too large for theta = "
                   f"{res.parameters.get('numerics.theta')}; use numerics.theta=1 or more "
                   "numerics.n_steps.")
    if write is not None:
        write(res)
    raise SolverFailure(res.message, res)


__all__ = ["Run", "Solver", "Fields", "check_ringing", "RINGING_FAIL_AMPLITUDE"]
