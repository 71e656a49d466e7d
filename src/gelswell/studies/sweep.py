"""Parameter sweeps (``gelswell sweep``) and the paper's parametric study, Fig. 7.

    gelswell sweep --preset membrane-2.24MPa --param membrane.G_m --logspace 1e5,1e7,10 \\
                   [--solver fem|fd|equilibrium] [--hours 200] [--out DIR] [--jobs 2]

Python API::

    from gelswell import preset, sweep
    s = sweep.run_sweep(preset("membrane-2.24MPa"), "membrane.G_m", [1e6, 2e6, 5e6],
                        solver="fem", out="results/gm", jobs=2)
    s.rows[0]["final_stretch"], s.rows[0]["time_to_95pct_h"]

What a sweep writes into ``OUT``:

* ``sweep.csv``: one row per case, in the order of the values (:func:`csv_columns`); no wall
  times and no absolute paths, floats as ``repr``, so the file is byte-identical whether the
  cases ran serially, in ``--jobs N`` processes or split across ``mpirun -n K`` ranks, and
  whether they were computed or reused from the cache;
* ``cases/<hash>/``: each case's own outputs (``history.csv``, ``profiles.npz``,
  ``summary.json`` of :meth:`SwellingResult.save`, or ``equilibrium.json``) and ``case.json``.
  The hash is of the full parameter set (:meth:`Parameters.key`), the solver, the end time in
  tau and the gelswell version.  A case is written into a hidden temporary folder and renamed
  when complete, so a killed sweep never leaves a case that looks finished; a restarted sweep
  loads the finished cases instead of recomputing them (``reused`` in :attr:`SweepResult`);
* ``sweep.json``: what is not reproducible (wall times, reused/computed counts, jobs, ranks);
* ``sweep_kinetics.png/pdf`` (transient solvers) and ``sweep_final.png/pdf``.

A case that fails (the solver does not converge, no equilibrium exists, a value the solver
refuses) gets a row with ``status = failed`` and the message; the other cases go on.  A value
the parameters refuse (unknown key, not a number, out of range) is bad input: the sweep stops
before anything runs (:class:`ParameterError`).

Parallel modes: ``jobs = N`` runs the cases in the calling process plus ``N - 1`` worker
processes started with the ``spawn`` method (never ``fork`` after MPI/PETSc initialisation),
which take the next case from a shared counter; under ``mpirun -n K`` the cases are split
round-robin across the ranks, each case on ``MPI.COMM_SELF``, and rank 0 writes the files.
Scripts that call :func:`run_sweep` with ``jobs > 1`` need the usual
``if __name__ == "__main__":`` guard of the ``spawn`` method.

:func:`paper_fig7` reproduces the paper's Fig. 7 (kinetics for ranges of G_m, N, alpha,
chi0, final values from the exact equilibrium, fitted power laws) for ``gelswell paper``.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import queue
import shutil
import socket
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from gelswell import __version__
from gelswell.errors import ParameterError
from gelswell.model.parameters import Parameters, split_key
from gelswell.model.presets import preset
from gelswell.studies.plotting import pyplot, save
from gelswell.studies.tables import table_row

#: ``solver`` values: the two transient solvers and the exact final state.
SOLVERS = ("fem", "fd", "equilibrium")
#: Default end time of a transient sweep (h).  Long on purpose: the time grid is geometric,
#: so a long run costs the same number of steps, and every case of the paper's ranges
#: (G_m from 1 kPa to 10 MPa, N and alpha a decade either side, chi0 0.49-0.51) then ends
#: within 1e-4 of its equilibrium (at 20 h the constrained cases are not there yet).
DEFAULT_HOURS = 200.0
#: A transient case whose final stretch differs from the equilibrium by more than this
#: (relative) gets a note in its ``message``.
EQUILIBRIUM_NOTE_TOL = 1e-4
#: Fractions of the stretch change reported in sweep.csv.
FRACTIONS = (0.90, 0.95)
#: JIT compilation of a form another process is compiling can time out in a cold cache
#: (FFCx waits 10 s); such a case is retried this many times.
JIT_RETRIES = 3


def csv_columns(key: str) -> tuple[str, ...]:
    """Columns of ``sweep.csv``; the second is named by the swept key."""
    return ("case", key, "solver", "status", "final_stretch", "equilibrium_stretch",
            "final_surface_stress_Pa", "time_to_90pct_h", "time_to_95pct_h", "t_end_h", "path",
            "message")


# ------------------------------------------------------------------ values ----
def _field_type(base: Parameters, key: str) -> type:
    sec, name = split_key(key)
    return type(getattr(getattr(base, sec), name))


def _float(text: str, what: str) -> float:
    try:
        x = float(text.strip())
    except ValueError:
        raise ParameterError(f"{what} {text.strip()!r} is not a number.") from None
    if not math.isfinite(x):
        raise ParameterError(f"{what} {text.strip()!r} is not a finite number.")
    return x


def _spaced(text: str, option: str, log: bool) -> list[float]:
    parts = [s for s in text.split(",")]
    if len(parts) != 3:
        raise ParameterError(f"{option} {text!r} is not allowed: write it as LO,HI,N.")
    lo = _float(parts[0], f"{option}: the lower bound")
    hi = _float(parts[1], f"{option}: the upper bound")
    n = _float(parts[2], f"{option}: the number of values")
    if not n.is_integer() or n < 2:
        raise ParameterError(f"{option} {text!r} is not allowed: the number of values N must be "
                             "an integer of at least 2.")
    if log and not (lo > 0 and hi > 0):
        raise ParameterError(f"{option} {text!r} is not allowed: both bounds must be positive.")
    if lo == hi:
        raise ParameterError(f"{option} {text!r} is not allowed: the bounds must differ.")
    vals = np.geomspace(lo, hi, int(n)) if log else np.linspace(lo, hi, int(n))
    out = [float(v) for v in vals]
    out[0], out[-1] = lo, hi
    return out


def parse_values(base: Parameters, key: str, *, values: str | None = None,
                 logspace: str | None = None, linspace: str | None = None) -> list:
    """The swept values from exactly one of the CLI forms ``"V1,V2,..."``, ``"LO,HI,N"``
    (log-spaced) or ``"LO,HI,N"`` (evenly spaced).  Numbers for numeric keys (generated values
    are rounded for integer keys), text for text keys (``membrane.law``); ParameterError on
    bad input."""
    typ = _field_type(base, key)
    given = [x is not None for x in (values, logspace, linspace)]
    if sum(given) != 1:
        raise ParameterError("give exactly one of --values, --logspace and --linspace.")
    if values is not None:
        items = [s.strip() for s in values.split(",")]
        if not items or any(s == "" for s in items):
            raise ParameterError(f"--values {values!r} is not allowed: write V1,V2,... "
                                 "without empty items.")
        if typ is str:
            return items
        return [_float(s, f"--values: the value for {key}") for s in items]
    if typ is str:
        raise ParameterError(f"{key} takes text values: give them with --values.")
    opt, text = ("--logspace", logspace) if logspace is not None else ("--linspace", linspace)
    out = _spaced(text, opt, log=logspace is not None)
    if typ is int:
        out = [int(round(v)) for v in out]
    return out


def _value_text(v) -> str:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _fmt_value(v) -> str:
    """Short label of a value (plots, progress)."""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


# ------------------------------------------------------------------- cases ----
@dataclass
class _Task:
    """One case to run: everything a worker process needs (picklable)."""

    index: int
    params: Parameters
    value: Any
    solver: str
    tau_end: float | None
    digest: str
    case_dir: str | None            # absolute folder of the finished case, None: no files
    label: str
    failed_message: str = ""        # failed already while planning (no equilibrium, ...)


@dataclass
class _Outcome:
    index: int
    status: str                     # "ok" | "failed"
    fields: dict                    # the numeric columns of the row
    message: str
    case_dir: str | None            # folder of the case's outputs (finished or partial)
    reused: bool
    wall_s: float
    result: Any = None              # SwellingResult | EquilibriumState | None
    pid: int = field(default_factory=os.getpid)   # the process that computed or loaded it


def case_digest(params: Parameters, solver: str, tau_end: float | None) -> str:
    """Cache key of a case: the full parameter set, the solver, the end time, the version."""
    end = "equilibrium" if solver == "equilibrium" else f"tau_end={tau_end!r}"
    text = f"gelswell {__version__}|{params.key()}|solver={solver}|{end}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _end(params: Parameters, solver: str, hours, tau_end) -> float | None:
    from gelswell.api import end_tau
    if solver == "equilibrium":
        return None
    if tau_end is not None:
        return end_tau(params, tau_end=tau_end)[0]
    return end_tau(params, hours=DEFAULT_HOURS if hours is None else hours)[0]


def _plan(base: Parameters, key: str, values: Sequence, solver: str, hours, tau_end,
          cache_dir: Path | None, label_prefix: str = "") -> list[_Task]:
    """Parameters and cache folder of every case; ParameterError for bad input."""
    from gelswell.errors import EquilibriumError
    if solver not in SOLVERS:
        raise ParameterError(f"unknown solver {solver!r}: choose one of " + ", ".join(SOLVERS)
                             + ".")
    split_key(key)
    values = list(values)
    if not values:
        raise ParameterError("the sweep has no values: give at least one.")
    for name, x in (("hours", hours), ("tau_end", tau_end)):
        if x is not None and not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise ParameterError(f"{name} = {x!r} is not allowed: it must be a positive number.")
    if hours is not None and tau_end is not None:
        raise ParameterError("give only one of hours and tau_end.")
    sec, name = split_key(key)
    tasks = []
    for i, v in enumerate(values):
        p = base.with_values({key: v}, name=f"{base.name}[{key}={_value_text(v)}]")
        used = getattr(getattr(p, sec), name)
        label = f"{label_prefix}{key}={_fmt_value(used)}"
        try:
            tau = _end(p, solver, hours, tau_end)
            failed = ""
        except EquilibriumError as exc:   # the paper time scale needs the final state
            tau, failed = math.nan, f"no equilibrium: {exc}"
        digest = case_digest(p, solver, tau)
        case_dir = None if cache_dir is None else str(Path(cache_dir).resolve() / digest)
        tasks.append(_Task(i, p, used, solver, tau, digest, case_dir, label, failed))
    return tasks


def _fields(result, solver: str) -> tuple[dict, str]:
    """The numeric columns of a row, and a note (transient run not at equilibrium)."""
    if solver == "equilibrium":
        return dict(final_stretch=result.stretch, equilibrium_stretch=result.stretch,
                    final_surface_stress_Pa=result.surface_stress_Pa, time_to_90pct_h=None,
                    time_to_95pct_h=None, t_end_h=None), ""
    d = dict(final_stretch=result.final_stretch, equilibrium_stretch=result.equilibrium_stretch,
             final_surface_stress_Pa=float(result.surface_stress_Pa[-1]))
    for f in FRACTIONS:
        t = result.time_to_fraction(f)
        d[f"time_to_{round(100 * f)}pct_h"] = t / 3600.0 if math.isfinite(t) else None
    d["t_end_h"] = float(result.time_h[-1])
    note = ""
    eq = result.equilibrium_stretch
    if math.isfinite(eq):
        rel = result.final_stretch / eq - 1.0
        if abs(rel) > EQUILIBRIUM_NOTE_TOL:
            note = (f"not at equilibrium at the end time: the final stretch differs from the "
                    f"equilibrium by {rel:+.2e} (relative), run longer")
    return d, note


def _load_case(case_dir: Path, solver: str):
    """The finished case in ``case_dir`` (None if there is none)."""
    if not (case_dir / "case.json").exists():
        return None
    if solver == "equilibrium":
        from gelswell.model.equilibrium import EquilibriumState
        data = json.loads((case_dir / "equilibrium.json").read_text())
        return EquilibriumState(**data["state"])
    from gelswell.results import SwellingResult
    return SwellingResult.load(case_dir)


def _write_case(task: _Task, result, final: Path, partial: bool = False) -> Path:
    """Write the case into a hidden temporary folder, then rename it (atomic)."""
    from gelswell.results import jsonable
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{final.name}-{socket.gethostname()}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    if task.solver == "equilibrium":
        (tmp / "equilibrium.json").write_text(json.dumps(
            jsonable(dict(state=result.as_dict(), parameters=task.params.to_dict())), indent=2))
    else:
        result.save(tmp)
    (tmp / "case.json").write_text(json.dumps(jsonable(dict(
        label=task.label, solver=task.solver, tau_end=task.tau_end, gelswell=__version__,
        parameters_key=task.params.key(), partial=partial)), indent=2))
    if partial and final.exists():
        shutil.rmtree(final, ignore_errors=True)
    try:
        os.rename(tmp, final)
    except OSError:
        if (final / "case.json").exists():   # the same case finished elsewhere meanwhile
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            raise
    return final


def _run_task(task: _Task) -> _Outcome:
    """Run one case (on MPI.COMM_SELF), save it, and build its row fields."""
    from gelswell.errors import SolverFailure
    t0 = time.perf_counter()
    if task.failed_message:
        return _Outcome(task.index, "failed", {}, task.failed_message, None, False, 0.0)
    for attempt in range(JIT_RETRIES + 1):
        try:
            result = _compute(task)
            break
        except SolverFailure as exc:
            path = None
            if exc.result is not None and task.case_dir is not None:
                path = str(_write_case(task, exc.result, Path(task.case_dir + ".failed"),
                                       partial=True))
            return _Outcome(task.index, "failed", {}, _one_line(str(exc)), path, False,
                            time.perf_counter() - t0)
        except TimeoutError as exc:      # FFCx: another process compiles the same form
            if attempt < JIT_RETRIES and "JIT" in str(exc):
                continue
            return _failed(task, exc, t0)
        except Exception as exc:  # noqa: BLE001 - a failing case must not stop the sweep
            return _failed(task, exc, t0)
    path = None
    if task.case_dir is not None:
        final = _write_case(task, result, Path(task.case_dir))
        shutil.rmtree(task.case_dir + ".failed", ignore_errors=True)
        result = _load_case(final, task.solver)   # rows from the files: as a reused case
        path = str(final)
    fields, note = _fields(result, task.solver)
    return _Outcome(task.index, "ok", fields, note, path, False, time.perf_counter() - t0,
                    result)


def _compute(task: _Task):
    if task.solver == "equilibrium":
        from gelswell.model import equilibrium
        return equilibrium.solve(task.params)
    from mpi4py import MPI

    from gelswell.api import simulate
    return simulate(task.params, solver=task.solver, tau_end=task.tau_end, comm=MPI.COMM_SELF)


def _failed(task: _Task, exc: BaseException, t0: float) -> _Outcome:
    from gelswell.errors import EquilibriumError
    msg = str(exc) if isinstance(exc, (ParameterError, EquilibriumError)) \
        else f"{type(exc).__name__}: {exc}"
    if isinstance(exc, EquilibriumError):
        msg = f"no equilibrium: {msg}"
    return _Outcome(task.index, "failed", {}, _one_line(msg), None, False,
                    time.perf_counter() - t0)


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _reuse(task: _Task) -> _Outcome | None:
    """The outcome of a finished case in the cache, or None (a broken one is removed)."""
    if task.case_dir is None or task.failed_message:
        return None
    d = Path(task.case_dir)
    t0 = time.perf_counter()
    try:
        result = _load_case(d, task.solver)
    except Exception:  # noqa: BLE001 - unreadable: recompute
        shutil.rmtree(d, ignore_errors=True)
        return None
    if result is None:
        if d.exists():
            shutil.rmtree(d, ignore_errors=True)
        return None
    fields, note = _fields(result, task.solver)
    return _Outcome(task.index, "ok", fields, note, str(d), True, time.perf_counter() - t0,
                    result)


def _clean_stale(cache_dir: Path) -> None:
    """Remove temporary case folders of dead processes on this host (a killed sweep)."""
    if not cache_dir.is_dir():
        return
    host = socket.gethostname()
    for d in cache_dir.glob(".tmp-*"):
        # .tmp-<digest>[.failed]-<host>-<pid>; the digest has no "-", a host name may
        rest = d.name[len(".tmp-"):].partition("-")[2]
        owner, _, pid = rest.rpartition("-")
        if owner != host or not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
        except PermissionError:
            pass


# --------------------------------------------------------------- execution ----
def _claim(counter, n: int) -> int | None:
    with counter.get_lock():
        i = counter.value
        if i >= n:
            return None
        counter.value = i + 1
        return i


def _worker(tasks: list, counter, results, petsc_options: dict, parent: int) -> None:
    """Worker process (spawned): take the next case from the shared counter until none is
    left or the parent process is gone; send ("start", i, pid) and ("done", i, outcome).
    Ctrl-C is left to the parent, which terminates the workers."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if petsc_options:
        from petsc4py import PETSc
        opts = PETSc.Options()
        for k, v in petsc_options.items():
            opts[k] = v
    pid = os.getpid()
    while os.getppid() == parent and (i := _claim(counter, len(tasks))) is not None:
        results.put(("start", i, pid))
        results.put(("done", i, _run_task(tasks[i])))


def _petsc_options() -> dict:
    """The solver's PETSc options set in this process (passed on to worker processes)."""
    if "petsc4py.PETSc" not in sys.modules:
        return {}
    from petsc4py import PETSc

    from gelswell.fem.solver import OPTIONS_PREFIX
    return {k: v for k, v in PETSc.Options().getAll().items() if k.startswith(OPTIONS_PREFIX)}


#: Environment variables by which an MPI launcher tells a process its place in a job.
_LAUNCHER_ENV = ("OMPI_", "PMIX_", "PMI_", "HYDRA_", "MPI_LOCALRANKID", "MPI_LOCALNRANKS")


@contextmanager
def _without_launcher_env():
    """Spawn worker processes as stand-alone programs even under ``mpirun -n 1``: a child that
    inherits the launcher's variables would try to join the job and abort in MPI_Init."""
    launched = any(k in os.environ for k in ("OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE",
                                             "PMI_RANK"))
    saved = {k: v for k, v in os.environ.items() if k.startswith(_LAUNCHER_ENV)} \
        if launched else {}
    for k in saved:
        del os.environ[k]
    try:
        yield
    finally:
        os.environ.update(saved)


def _run_pool(tasks: list[_Task], jobs: int, report) -> list[_Outcome]:
    """Run ``tasks`` in this process and ``jobs - 1`` spawned workers (dynamic scheduling)."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    counter = ctx.Value("i", 0)
    results = ctx.Queue()
    n = len(tasks)
    procs = [ctx.Process(target=_worker,
                         args=(tasks, counter, results, _petsc_options(), os.getpid()),
                         daemon=True, name=f"gelswell-sweep-{k}")
             for k in range(min(jobs, n) - 1)]
    with _without_launcher_env():
        for p in procs:
            p.start()
    done: dict[int, _Outcome] = {}
    claimed: dict[int, int] = {}

    def drain(timeout: float | None) -> None:
        while True:
            try:
                msg = results.get(timeout=timeout) if timeout else results.get_nowait()
            except queue.Empty:
                return
            timeout = None
            if msg[0] == "start":
                claimed[msg[1]] = msg[2]
            else:
                done[msg[1]] = msg[2]
                report(msg[2])

    by_pid = {p.pid: p for p in procs}

    def lost(i: int) -> None:
        p = by_pid.get(claimed.get(i))
        codes = [p.exitcode] if p is not None else [q.exitcode for q in procs if q.exitcode]
        done[i] = _Outcome(tasks[i].index, "failed", {}, "the worker process running this "
                           "case died (exit code " + ", ".join(map(str, codes)) + ")", None,
                           False, 0.0)
        report(done[i])

    try:
        while (i := _claim(counter, n)) is not None:
            done[i] = _run_task(tasks[i])
            report(done[i])
            drain(None)
        while len(done) < n:
            drain(0.5)
            if len(done) == n:
                break
            if not any(p.is_alive() for p in procs):
                drain(None)
                for i in range(n):
                    if i not in done:
                        lost(i)
                break
            crashed = {p.pid for p in procs if not p.is_alive() and p.exitcode}
            if crashed:
                drain(None)
                for i, pid in list(claimed.items()):
                    if pid in crashed and i not in done:
                        lost(i)
    except BaseException:          # Ctrl-C or an error here: stop the workers at once
        for p in procs:
            p.terminate()
        raise
    finally:
        for p in procs:
            p.join(timeout=10)
            if p.is_alive():
                p.terminate()
    return [done[i] for i in range(n)]


def _check_jobs(jobs, comm) -> None:
    """``jobs`` must be a positive integer, and 1 under mpirun with more than one rank."""
    if not (isinstance(jobs, int) and not isinstance(jobs, bool) and jobs >= 1):
        raise ParameterError(f"jobs = {jobs!r} is not allowed: it must be a positive integer.")
    if comm.size > 1 and jobs > 1:
        raise ParameterError(f"jobs = {jobs} cannot be combined with {comm.size} MPI ranks: "
                             "under mpirun the cases are split across the ranks, so drop "
                             "--jobs (or run without mpirun).")


def _execute(tasks: list[_Task], *, jobs: int = 1, comm=None, progress: bool = False,
             title: str = "") -> tuple[list[_Outcome] | None, dict]:
    """Run every task that is not in the cache; outcomes in task order on rank 0."""
    from mpi4py import MPI
    comm = comm or MPI.COMM_WORLD
    root = comm.rank == 0
    _check_jobs(jobs, comm)
    n = len(tasks)
    outcomes: dict[int, _Outcome] = {}
    first_of: dict[str, int] = {}
    counter = {"k": 0}
    t_start = time.perf_counter()

    def report(o: _Outcome) -> None:
        counter["k"] += 1
        if not progress:
            return
        t = tasks[o.index]
        how = "reused" if o.reused else f"computed in {o.wall_s:.1f} s"
        if o.status == "ok":
            what = f"final stretch {o.fields['final_stretch']:.6f}"
        else:
            what = f"FAILED: {o.message[:160]}"
        rank = f"[rank {comm.rank}] " if comm.size > 1 else ""
        print(f"{rank}{title}[{counter['k']}/{n if comm.size == 1 else '?'}] {t.label}: {what} "
              f"({how})", flush=True)

    if root:
        dirs = {str(Path(t.case_dir).parent) for t in tasks if t.case_dir}
        for d in dirs:
            _clean_stale(Path(d))
        for t in tasks:
            if t.digest in first_of and not t.failed_message:
                continue                      # duplicate: filled in below
            o = _reuse(t)
            if o is not None:
                outcomes[t.index] = o
                report(o)
            first_of.setdefault(t.digest, t.index)
    first_of = comm.bcast(first_of if root else None, root=0)
    pending = comm.bcast(sorted(i for i in first_of.values() if i not in outcomes)
                         if root else None, root=0)
    run = [tasks[i] for i in pending]
    if comm.size > 1 and any(t.solver == "fem" for t in run):
        # PETSc's initialisation (on the first import) is collective on COMM_WORLD: every rank
        # imports it here, also a rank that gets no FEM case
        import petsc4py.PETSc  # noqa: F401
    if comm.size > 1:
        mine = {t.index: _run_task(t) for t in run[comm.rank::comm.size]}
        for o in mine.values():
            report(o)
        gathered = comm.gather(mine, root=0)
        if root:
            for part in gathered:
                outcomes.update(part)
    elif jobs > 1 and len(run) > 1:
        for o in _run_pool(run, jobs, report):
            outcomes[o.index] = o
    else:
        for t in run:
            outcomes[t.index] = _run_task(t)
            report(outcomes[t.index])
    info = dict(cases=n, jobs=jobs, mpi_size=comm.size, wall_s=time.perf_counter() - t_start)
    if not root:
        return None, info
    for t in tasks:                         # duplicates of another case: same outcome
        if t.index not in outcomes:
            src = outcomes[first_of[t.digest]]
            outcomes[t.index] = _Outcome(t.index, src.status, dict(src.fields), src.message,
                                         src.case_dir, True, 0.0, src.result, src.pid)
    return [outcomes[i] for i in range(n)], info


# ------------------------------------------------------------------ result ----
@dataclass
class SweepResult:
    """What :func:`run_sweep` returns.  ``rows`` (every rank) are the rows of sweep.csv plus
    ``reused`` and ``wall_s``; ``results`` (rank 0 only, else empty) the case results
    (:class:`SwellingResult`, :class:`EquilibriumState` or None for a failed case)."""

    key: str
    values: list
    solver: str
    rows: list[dict]
    results: list = field(default_factory=list)
    out: Path | None = None
    paths: list[Path] = field(default_factory=list)
    base: Parameters | None = None
    wall_s: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def reused(self) -> int:
        return sum(bool(r["reused"]) for r in self.rows)

    @property
    def failed(self) -> int:
        return sum(r["status"] != "ok" for r in self.rows)

    @property
    def computed(self) -> int:
        """Cases computed by this call (not reused) that finished."""
        return sum(r["status"] == "ok" and not r["reused"] for r in self.rows)

    @property
    def ok(self) -> bool:
        return self.failed == 0

    def column(self, name: str) -> np.ndarray:
        """A numeric column as floats (NaN where empty)."""
        return np.array([np.nan if r[name] is None else float(r[name]) for r in self.rows])

    def csv_text(self) -> str:
        return csv_text(self.rows, self.key)


def _rows(tasks: list[_Task], outcomes: list[_Outcome], key: str,
          out: Path | None) -> list[dict]:
    rows = []
    for t, o in zip(tasks, outcomes):
        path = ""
        if o.case_dir is not None and out is not None:
            path = Path(os.path.relpath(o.case_dir, out.resolve())).as_posix()
        row = {"case": t.index, key: t.value, "solver": t.solver, "status": o.status}
        for c in csv_columns(key)[4:10]:
            row[c] = o.fields.get(c)
        row.update(path=path, message=o.message, reused=o.reused, wall_s=o.wall_s, pid=o.pid)
        rows.append(row)
    return rows


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def csv_text(rows: list[dict], key: str) -> str:
    """sweep.csv as text (only the reproducible columns, floats with repr)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = csv_columns(key)
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def write_csv(rows: list[dict], key: str, path: str | Path) -> Path:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(csv_text(rows, key))
    tmp.replace(path)
    return path


def read_csv(path: str | Path) -> list[dict]:
    """sweep.csv as a list of dicts of strings."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------- API ----
def run_sweep(base_params: Parameters, key: str, values: Sequence, *, solver: str = "fem",
              out: str | Path | None = None, jobs: int = 1, comm=None,
              hours: float | None = None, tau_end: float | None = None,
              progress: bool = False, plots: bool = True,
              cache_dir: str | Path | None = None) -> SweepResult:
    """Run ``base_params`` with ``key`` set to each of ``values``.

    ``solver``: ``fem`` (default), ``fd`` or ``equilibrium`` (the exact final state only).
    End time: ``hours`` (under the parameters' time scale) or ``tau_end``; default
    :data:`DEFAULT_HOURS`.  ``out``: folder of sweep.csv, sweep.json, the plots and (unless
    ``cache_dir`` is given) the case cache ``out/cases``; None keeps everything in memory.
    ``jobs``: processes on this machine; ``comm`` (default COMM_WORLD): with more than one
    rank the cases are split across the ranks.  Bad input raises :class:`ParameterError`
    before anything runs; failed cases are rows with ``status = "failed"``.
    """
    from mpi4py import MPI
    comm = comm or MPI.COMM_WORLD
    t0 = time.perf_counter()
    out = None if out is None else Path(out)
    if out is not None and out.exists() and not out.is_dir():
        raise ParameterError(f"the output folder {str(out)!r} exists and is not a folder.")
    if cache_dir is None and out is not None:
        cache_dir = out / "cases"
    tasks = _plan(base_params, key, values, solver, hours, tau_end,
                  None if cache_dir is None else Path(cache_dir))
    _check_jobs(jobs, comm)
    root = comm.rank == 0
    if out is not None and root:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    outcomes, info = _execute(tasks, jobs=jobs, comm=comm, progress=progress)
    rows = _rows(tasks, outcomes, key, out) if root else None
    rows = comm.bcast(rows, root=0)
    sweep = SweepResult(key=key, values=[t.value for t in tasks], solver=solver, rows=rows,
                        results=[o.result for o in outcomes] if root else [], out=out,
                        base=base_params, info=info)
    if root and out is not None:
        sweep.paths.append(write_csv(rows, key, out / "sweep.csv"))
        if plots:
            sweep.paths += plot_sweep(sweep, out)
    sweep.wall_s = time.perf_counter() - t0
    if root and out is not None:
        sweep.paths.append(_write_json(sweep, tasks, hours, tau_end))
    return sweep


def _write_json(sweep: SweepResult, tasks: list[_Task], hours, tau_end) -> Path:
    from gelswell.results import jsonable
    end = ({} if sweep.solver == "equilibrium" else
           {"tau_end": tau_end} if tau_end is not None else
           {"hours": DEFAULT_HOURS if hours is None else hours})
    data = dict(
        key=sweep.key, values=[_value_text(v) for v in sweep.values], solver=sweep.solver,
        end=end, cases=len(sweep.rows), reused=sweep.reused, computed=sweep.computed,
        failed=sweep.failed, jobs=sweep.info.get("jobs"), mpi_size=sweep.info.get("mpi_size"),
        wall_s=sweep.wall_s, host=socket.gethostname(), gelswell=__version__,
        case_wall_s=[r["wall_s"] for r in sweep.rows],
        case_reused=[r["reused"] for r in sweep.rows],
        case_pid=[r["pid"] for r in sweep.rows],
        case_labels=[t.label for t in tasks], case_tau_end=[t.tau_end for t in tasks],
        base_parameters=sweep.base.to_dict() if sweep.base is not None else None)
    path = sweep.out / "sweep.json"
    path.write_text(json.dumps(jsonable(data), indent=2))
    return path


# ------------------------------------------------------------------- plots ----
def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _log_axis(values) -> bool:
    """Log scale when the values are positive and span more than a decade."""
    if not _numeric(values):
        return False
    v = np.asarray(values, dtype=float)
    return bool(np.all(v > 0) and v.max() / v.min() > 10.0)


def _value_colors(values, cmap_name: str = "coolwarm"):
    import matplotlib
    cmap = matplotlib.colormaps[cmap_name]
    n = len(values)
    if not _numeric(values) or n == 1:
        return [cmap(x) for x in np.linspace(0.0, 1.0, max(n, 2))][:n]
    v = np.asarray(values, dtype=float)
    s = np.log(v) if _log_axis(values) else v
    lo, hi = s.min(), s.max()
    t = (s - lo) / (hi - lo) if hi > lo else np.zeros_like(s)
    return [cmap(0.05 + 0.9 * x) for x in t]


def plot_sweep(sweep: SweepResult, out: str | Path) -> list[Path]:
    """``sweep_kinetics`` (transient solvers: stretch and surface stress against time, one
    curve per case coloured by the value) and ``sweep_final`` (final stretch, surface stress
    and times to 90/95 % against the parameter), PNG and PDF."""
    out = Path(out)
    plt = pyplot()
    key, rows, results = sweep.key, sweep.rows, sweep.results
    ok = [i for i, r in enumerate(rows) if r["status"] == "ok"]
    colors = _value_colors(sweep.values)
    paths: list[Path] = []
    transient = sweep.solver != "equilibrium"
    if transient and ok:
        fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.8), constrained_layout=True)
        t99 = [results[i].time_to_fraction(0.99) for i in ok]
        t99 = [t for t in t99 if math.isfinite(t)]
        t_end = max(float(results[i].time_s[-1]) for i in ok)
        xmax = min(t_end, 1.5 * max(t99)) if t99 else t_end
        for i in ok:
            res = results[i]
            lab = _fmt_value(sweep.values[i])
            axes[0].plot(res.time_h, res.stretch, color=colors[i], label=lab)
            axes[1].plot(res.time_h, res.surface_stress_Pa / 1e6, color=colors[i], label=lab)
            t95 = rows[i]["time_to_95pct_h"]
            if t95 is not None:
                axes[0].plot([t95], [res.stretch_at(t95 * 3600.0)], "o", color=colors[i],
                             ms=3.5)
        for ax in axes:
            ax.set_xlim(0, xmax / 3600.0)
            ax.set_xlabel(f"time t (h, time scale '{results[ok[0]].time_scale}')")
        axes[0].set_ylabel(r"surface stretch $\lambda = a(t)/a_0$")
        axes[0].set_title("(a) kinetics (dots: 95 % of the change)")
        axes[1].set_ylabel(r"surface radial stress $\sigma_r(a)$ (MPa)")
        axes[1].set_title("(b) actuation stress (< 0: compressive)")
        axes[1].legend(title=key, ncol=1 if len(ok) <= 8 else 2, fontsize=6, title_fontsize=7)
        fig.suptitle(f"sweep of {key} ({sweep.solver}, base '{sweep.base.name}')")
        paths += save(fig, out, "sweep_kinetics", tight=False)
    if ok:
        ncol = 3 if transient else 2
        fig, axes = plt.subplots(1, ncol, figsize=(3.7 * ncol, 3.4), constrained_layout=True)
        numeric = _numeric(sweep.values)
        x = (np.array([float(sweep.values[i]) for i in ok]) if numeric
             else np.array(ok, dtype=float))
        lam = sweep.column("final_stretch")[ok]
        lam_eq = sweep.column("equilibrium_stretch")[ok]
        sig = np.abs(sweep.column("final_surface_stress_Pa")[ok]) / 1e6
        ax = axes[0]
        ax.plot(x, lam, "o-", color="tab:blue", label="final (at t_end)" if transient
                else "equilibrium (root)")
        if transient:
            ax.plot(x, lam_eq, "k--", lw=0.9, label="equilibrium (root)")
        ax.set_ylabel(r"final surface stretch $\lambda$")
        ax.legend()
        ax = axes[1]
        ax.plot(x, sig, "o-", color="tab:red")
        ax.set_ylabel(r"final |surface radial stress| (MPa)")
        if np.all(sig > 0) and sig.max() / sig.min() > 10:
            ax.set_yscale("log")
        if transient:
            ax = axes[2]
            for col, style, lab in (("time_to_90pct_h", "o-", "90 %"),
                                    ("time_to_95pct_h", "s--", "95 %")):
                ax.plot(x, sweep.column(col)[ok], style, label=lab)
            ax.set_ylabel("time to a fraction of the change (h)")
            ax.legend()
        for ax in axes:
            if _log_axis([sweep.values[i] for i in ok]):
                ax.set_xscale("log")
            if not numeric:
                ax.set_xticks(x, [str(sweep.values[i]) for i in ok])
            ax.set_xlabel(key)
        axes[0].set_title("(a) final stretch")
        axes[1].set_title("(b) final actuation stress")
        if transient:
            axes[2].set_title("(c) time to equilibrium")
        fig.suptitle(f"final values against {key} ({sweep.solver}, base '{sweep.base.name}')")
        paths += save(fig, out, "sweep_final", tight=False)
    return paths


# --------------------------------------------------------------- Fig. 7 ----
#: Membrane moduli of the fitted power laws (Pa) and the number of roots in the fit.
FIT_RANGE_GM = (1e6, 1e7)
FIT_POINTS = 11
#: A wider fit range (three decades), reported beside: it happens to give the paper's -0.102.
FIT_RANGE_GM_WIDE = (1e4, 1e7)
#: Exponent of lambda in eq. (23) of the paper (lambda^8 ~ T/G_m).
EQ23_EXPONENT = -1.0 / 8.0
PAPER_EXPONENT_STRETCH = -0.102
PAPER_EXPONENT_STRESS = 0.796
#: End time (tau = D0 t / a^2) of the Fig. 7 kinetics: every case reaches its equilibrium.
FIG7_TAU_END = 2000.0
#: Reduced numerics of ``quick``.
FIG7_QUICK_VALUES = {"numerics.n_steps": 120}
FIG7_CASES = ("free", "membrane-2.24MPa")
#: Left end of the kinetics axes (tau): nothing visible happens before.
FIG7_TAU_MIN = 1e-4
FIG7_COLORS = {"free": "tab:blue", "membrane-2.24MPa": "tab:red"}
FIG7_CMAPS = {"free": "Blues", "membrane-2.24MPa": "Reds"}


def fig7_ranges(quick: bool = False) -> dict:
    """Kinetics values and dense equilibrium values of the four parameters of Fig. 7.

    G_m from 1 kPa to 10 MPa (the paper's range); N and alpha a decade either side of the
    preset (the paper: 'centered on the previously fixed value'); chi0 from 0.49 to 0.51.
    The preset value is always one of the kinetics values (exactly)."""
    base = preset("free").material
    nk, nd, ngk, ng = (3, 11, 5, 17) if quick else (5, 21, 9, 41)
    dec = 10.0 ** np.linspace(-1.0, 1.0, nk)
    dense = 10.0 ** np.linspace(-1.0, 1.0, nd)
    return {
        "membrane.G_m": dict(kinetics=[float(x) for x in 10.0 ** np.linspace(3, 7, ngk)],
                             dense=[float(x) for x in 10.0 ** np.linspace(3, 7, ng)],
                             preset=(1.14e6, 2.24e6), label=r"$G_m$ (Pa)"),
        "material.N": dict(kinetics=[float(base.N * x) for x in dec],
                           dense=[float(base.N * x) for x in dense], preset=(base.N,),
                           label=r"$N$ (m$^{-3}$)"),
        "material.alpha": dict(kinetics=[float(base.alpha * x) for x in dec],
                               dense=[float(base.alpha * x) for x in dense],
                               preset=(base.alpha,), label=r"$\alpha$"),
        "material.chi0": dict(kinetics=[float(x) for x in np.linspace(0.49, 0.51, nk)],
                              dense=[float(x) for x in np.linspace(0.49, 0.51, nd)],
                              preset=(base.chi0,), label=r"$\chi_0$"),
    }


def fit_power_law(x, y) -> tuple[float, float]:
    """Least squares of log(y) against log(x): (exponent, prefactor)."""
    k, c = np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)
    return float(k), float(np.exp(c))


def gm_exponents(base: Parameters | None = None, lo: float = FIT_RANGE_GM[0],
                 hi: float = FIT_RANGE_GM[1], n: int = FIT_POINTS) -> dict:
    """Power laws lambda ~ G_m^k and |sigma_r| ~ G_m^k_s fitted to ``n`` exact equilibrium
    roots, G_m log-spaced in [lo, hi] (base: the 2.24 MPa preset, membrane law eq. 21);
    also the local exponents d ln / d ln G_m at the roots (finite differences of the fit data
    are avoided: the exact implicit derivative of the root is used)."""
    from gelswell.model import constitutive as cl
    from gelswell.model import equilibrium, membrane
    base = base or preset("membrane-2.24MPa")
    G = np.geomspace(lo, hi, n)
    G[0], G[-1] = lo, hi
    lam, sig, k_loc, ks_loc = [], [], [], []
    for g in G:
        p = base.with_values({"membrane.G_m": float(g)})
        st = equilibrium.solve(p)
        c = cl.Coefficients.from_parameters(p)
        lam.append(st.stretch)
        sig.append(abs(st.surface_stress_Pa))
        # implicit derivative of residual(lam; G_m) = 0: P_m is proportional to G_m
        dlam_dlnG = -float(membrane.pressure(st.stretch, c)) / float(
            equilibrium.residual_dlam(st.stretch, c))
        k = dlam_dlnG / st.stretch
        k_loc.append(k)
        dP = float(membrane.pressure_dlam(st.stretch, c)) * st.stretch \
            / float(membrane.pressure(st.stretch, c))
        ks_loc.append(1.0 + dP * k)
    k, A = fit_power_law(G, lam)
    ks, As = fit_power_law(G, sig)
    return dict(G_m=G, stretch=np.array(lam), stress_abs=np.array(sig), k_stretch=k,
                A_stretch=A, k_stress=ks, A_stress=As, local_stretch=np.array(k_loc),
                local_stress=np.array(ks_loc), range=(lo, hi), n=n)


def paper_fig7(out: str | Path, *, quick: bool = False, progress: bool = True,
               jobs: int = 1, comm=None) -> dict:
    """The paper's Fig. 7: run the kinetics sweeps (FEM, tau up to :data:`FIG7_TAU_END`),
    the dense equilibrium sweeps and the power-law fits; draw ``out/fig7.png`` and
    ``out/fig7.pdf``; the sweeps' csv files go to ``out/fig7/``.

    Returns ``dict(paths=[fig7.png, fig7.pdf], csv_paths=[...], rows=[...], exponents=...,
    max_transient_rel_diff=...)``; ``rows`` have the format of
    :func:`gelswell.studies.paper.paper_table` (no "|" in their texts: they go into a Markdown
    table).  ``quick``: fewer
    kinetics cases and 120 time steps.  Under mpirun the cases are split across the ranks
    (``jobs`` is then ignored); only rank 0 draws and gets paths and rows."""
    from mpi4py import MPI
    comm = comm or MPI.COMM_WORLD
    root = comm.rank == 0
    t0 = time.perf_counter()
    out = Path(out)
    sub = out / "fig7"
    if comm.size > 1 and jobs > 1:
        if root and progress:
            print(f"fig7: --jobs {jobs} ignored under mpirun ({comm.size} ranks share the "
                  "cases)", flush=True)
        jobs = 1
    ranges = fig7_ranges(quick)
    bases = {c: preset(c) for c in FIG7_CASES}
    if quick:
        bases = {c: p.with_values(FIG7_QUICK_VALUES) for c, p in bases.items()}
    # kinetics: (name, base case, key), all cases in one batch (one pool, shared cache)
    specs = [("G_m", "membrane-2.24MPa", "membrane.G_m")]
    for key in ("material.N", "material.alpha", "material.chi0"):
        for c in FIG7_CASES:
            specs.append((f"{key.split('.')[1]}-{c}", c, key))
    plans, tasks = {}, []
    for name, c, key in specs:
        ts = _plan(bases[c], key, ranges[key]["kinetics"], "fem", None, FIG7_TAU_END,
                   sub / "cases", label_prefix=f"{c}: ")
        for t in ts:
            t.index = len(tasks)
            tasks.append(t)
        plans[name] = (c, key, ts)
    if root:
        sub.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    outcomes, _ = _execute(tasks, jobs=jobs, comm=comm, progress=progress, title="fig7 ")
    # final values: exact roots (cheap, every rank computes them, only rank 0 uses them)
    eq: dict[tuple[str, str], SweepResult] = {}
    for key, r in ranges.items():
        for c in (("membrane-2.24MPa",) if key == "membrane.G_m" else FIG7_CASES):
            eq[(key, c)] = run_sweep(bases[c], key, r["dense"], solver="equilibrium",
                                     comm=MPI.COMM_SELF, plots=False)
    fits = gm_exponents(bases["membrane-2.24MPa"])
    fits["wide"] = gm_exponents(bases["membrane-2.24MPa"], *FIT_RANGE_GM_WIDE)
    if not root:
        return dict(paths=[], csv_paths=[], rows=[], exponents=fits,
                    max_transient_rel_diff=None)
    kin: dict[str, SweepResult] = {}
    paths: list[Path] = []
    for name, (c, key, ts) in plans.items():
        oc = [outcomes[t.index] for t in ts]
        d = sub / name
        d.mkdir(parents=True, exist_ok=True)
        rows = _rows([_Task(i, t.params, t.value, t.solver, t.tau_end, t.digest, t.case_dir,
                            t.label) for i, t in enumerate(ts)],
                     [_Outcome(i, o.status, o.fields, o.message, o.case_dir, o.reused, o.wall_s,
                               o.result, o.pid) for i, o in enumerate(oc)], key, d)
        kin[name] = SweepResult(key=key, values=[t.value for t in ts], solver="fem", rows=rows,
                                results=[o.result for o in oc], out=d, base=bases[c])
        paths.append(write_csv(rows, key, d / "sweep.csv"))
    for (key, c), s in eq.items():
        paths.append(write_csv(s.rows, key, sub / f"equilibrium-{key.split('.')[1]}-{c}.csv"))
    # transient final values against the roots
    worst, worst_sig, n_ok, n_failed = 0.0, 0.0, 0, 0
    from gelswell.model import equilibrium
    for s in kin.values():
        for r, res in zip(s.rows, s.results):
            if r["status"] != "ok":
                n_failed += 1
                continue
            n_ok += 1
            st = equilibrium.solve(res_params(s, r))
            worst = max(worst, abs(r["final_stretch"] / st.stretch - 1.0))
            if st.surface_stress_Pa != 0.0:
                worst_sig = max(worst_sig, abs(r["final_surface_stress_Pa"]
                                               / st.surface_stress_Pa - 1.0))
    n_runs = len({t.digest for t in tasks})
    rows = _fig7_table(fits, eq, ranges, worst, worst_sig, n_ok, n_failed, n_runs)
    figs = _fig7_plot(out, kin, eq, fits, ranges, quick)
    if progress:
        print(f"fig7: {n_ok} kinetics curves ({n_runs} distinct runs, {n_failed} failed), "
              f"exponents lambda ~ G_m^{fits['k_stretch']:.4f}, |sigma_r| ~ "
              f"G_m^{fits['k_stress']:.4f}; {time.perf_counter() - t0:.1f} s", flush=True)
    return dict(paths=figs, csv_paths=paths, rows=rows, exponents=fits,
                max_transient_rel_diff=worst)


def res_params(s: SweepResult, row: dict) -> Parameters:
    """The parameters of one row of a sweep."""
    return s.base.with_values({s.key: row[s.key]})


def _log_slope(s: SweepResult) -> float:
    ok = [i for i, r in enumerate(s.rows) if r["status"] == "ok"]
    return fit_power_law(np.array(s.values, float)[ok], s.column("final_stretch")[ok])[0]


def _fig7_table(fits, eq, ranges, worst, worst_sig, n_ok, n_failed, n_runs) -> list[dict]:
    lo, hi = fits["range"]
    k, ks = fits["k_stretch"], fits["k_stress"]
    kl = fits["local_stretch"]
    gm = eq[("membrane.G_m", "membrane-2.24MPa")]
    Gd, lamd = np.array(gm.values), gm.column("final_stretch")
    loc = np.gradient(np.log(lamd), np.log(Gd))
    j = int(np.argmin(loc))
    case = "membrane (eq. 21), G_m varied"
    rows = [
        table_row("fig7_exponent_stretch_Gm",
                  f"exponent k of lambda ~ G_m^k, G_m = {lo / 1e6:g}-{hi / 1e6:g} MPa "
                  f"(least squares, {fits['n']} exact roots)", case, "-",
                  PAPER_EXPONENT_STRETCH, k,
                  f"eq. (23) estimate {EQ23_EXPONENT:.3f}; the local exponent d ln(lambda)/"
                  f"d ln(G_m) goes from {kl[0]:.4f} to {kl[-1]:.4f} over the range; the paper "
                  "fits 'for high values of G_m' without giving the range"),
        table_row("fig7_exponent_stretch_Gm_eq23",
                  "eq. (23) estimate of the same exponent (lambda^8 ~ T/G_m)", case, "-",
                  EQ23_EXPONENT, k,
                  "paper column: the paper's own power-law estimate (membrane against the "
                  "first enthalpic mixing term only); the exact local exponent never reaches "
                  f"it: its extreme is {loc[j]:.4f} at G_m = {Gd[j]:.3g} Pa and it tends to 0 "
                  "as G_m grows (lambda -> 1)"),
        table_row("fig7_exponent_stretch_Gm_wide",
                  f"the same exponent fitted over G_m = {fits['wide']['range'][0] / 1e3:g} kPa-"
                  f"{fits['wide']['range'][1] / 1e6:g} MPa ({fits['wide']['n']} roots)", case,
                  "-", PAPER_EXPONENT_STRETCH, fits["wide"]["k_stretch"],
                  "a wider range than 'high values of G_m'; abs(sigma_r) exponent over it: "
                  f"{fits['wide']['k_stress']:.4f}; the local exponent is not constant (Fig. 7j), "
                  "so the fitted value depends on the range"),
        table_row("fig7_exponent_stress_Gm",
                  f"exponent of abs(sigma_r) ~ G_m^k, G_m = {lo / 1e6:g}-{hi / 1e6:g} MPa "
                  "(least squares, same roots)", case, "-", PAPER_EXPONENT_STRESS, ks,
                  "the paper's 0.796 is derived, 1 + 2(-0.102), from sigma ~ G_m lambda^2 "
                  f"(lambda^-4 neglected); eq. (23) gives {1 + 2 * EQ23_EXPONENT:.3f}"),
        table_row("fig7_exponent_stress_Gm_derived",
                  "1 + 2k: the paper's derivation of the stress exponent (sigma ~ G_m lambda^2)",
                  case, "-", PAPER_EXPONENT_STRESS, 1.0 + 2.0 * k,
                  "k fitted above; the exact fit of abs(sigma_r) (row above) also keeps lambda^-4"),
    ]
    for key, statement in (("material.N", "N matters for free swelling, hardly for "
                            "constrained (Fig. 7f)"),
                           ("material.alpha", "alpha matters for free swelling, hardly for "
                            "constrained (Fig. 7g)"),
                           ("material.chi0", "chi0 non-negligible in both cases, less relevant "
                            "than N and alpha in the free case (Fig. 7h)")):
        name = key.split(".")[1]
        v = ranges[key]["dense"]
        rng = f"{name} = {v[0]:.4g}-{v[-1]:.4g}"
        slopes = {}
        for c in FIG7_CASES:
            slopes[c] = _log_slope(eq[(key, c)])
            s = eq[(key, c)]
            lam = s.column("final_stretch")
            rows.append(table_row(
                f"fig7_log_slope_{name}:{c}",
                f"d ln(lambda_eq) / d ln({name}) over {rng} (least squares)", c, "-", None,
                slopes[c], f"paper: {statement}; lambda_eq from {lam.min():.4f} to "
                f"{lam.max():.4f}"))
        rows.append(table_row(
            f"fig7_log_slope_ratio_{name}",
            f"ratio of the log-slopes d ln(lambda)/d ln({name}), constrained / free",
            "membrane-2.24MPa/free", "-", None,
            slopes["membrane-2.24MPa"] / slopes["free"], f"paper: {statement}"))
        s = eq[(key, "membrane-2.24MPa")]
        sig = np.abs(s.column("final_surface_stress_Pa"))
        sig0 = abs(equilibrium_stress(s.base))
        rows.append(table_row(
            f"fig7_stress_range_{name}:membrane-2.24MPa",
            f"(max - min) / abs(sigma_r(preset)) of the final surface stress over {rng}",
            "membrane-2.24MPa", "-", None, (sig.max() - sig.min()) / sig0,
            "paper (Fig. 7 caption): 'for other parameters, the value of the stress remains "
            f"almost constant'; abs(sigma_r) from {sig.min() / 1e6:.3f} to {sig.max() / 1e6:.3f} "
            "MPa"))
    rows.append(table_row(
        "fig7_transient_vs_root",
        f"max abs(final stretch / root - 1) of the {n_ok} Fig. 7 FEM curves ({n_runs} distinct "
        f"runs, tau_end = {FIG7_TAU_END:g})", "all Fig. 7 runs", "-", None, worst,
        f"surface stress: max relative difference {worst_sig:.2e}; {n_failed} runs failed"))
    return rows


def equilibrium_stress(params: Parameters) -> float:
    from gelswell.model import equilibrium
    return equilibrium.solve(params).surface_stress_Pa


def _plain_log(ax) -> None:
    """Plain numbers (not 2x10^0) on a log y axis that spans less than two decades."""
    from matplotlib import ticker
    lo, hi = ax.get_ylim()
    if lo > 0 and hi / lo < 100:
        ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(ticker.FormatStrFormatter("%g"))


def _fig7_plot(out: Path, kin, eq, fits, ranges, quick: bool) -> list[Path]:
    import matplotlib
    plt = pyplot()
    fig, axes = plt.subplots(3, 4, figsize=(15.5, 10.5), constrained_layout=True)
    # (a) G_m kinetics, colour ramp blue -> red with G_m
    s = kin["G_m"]
    cols = _value_colors(s.values, "coolwarm")
    ax = axes[0, 0]
    for i, (r, res) in enumerate(zip(s.rows, s.results)):
        if r["status"] == "ok":
            pos = res.tau > 0
            ax.semilogx(res.tau[pos], res.stretch[pos], color=cols[i],
                        label=f"{s.values[i]:.3g} Pa")
    ax.set_title(r"(a) kinetics, $G_m$ from 1 kPa to 10 MPa")
    ax.legend(fontsize=5.5, ncol=2, title=r"$G_m$", title_fontsize=6)
    panels = (("material.N", "(b)", r"$N$"), ("material.alpha", "(c)", r"$\alpha$"),
              ("material.chi0", "(d)", r"$\chi_0$"))
    for j, (key, letter, sym) in enumerate(panels, start=1):
        ax = axes[0, j]
        name = key.split(".")[1]
        for c in FIG7_CASES:
            s = kin[f"{name}-{c}"]
            cmap = matplotlib.colormaps[FIG7_CMAPS[c]]
            shades = [cmap(x) for x in np.linspace(0.35, 1.0, len(s.values))]
            for i, (r, res) in enumerate(zip(s.rows, s.results)):
                if r["status"] != "ok":
                    continue
                pos = res.tau > 0
                is_preset = any(np.isclose(s.values[i], ranges[key]["preset"]))
                ax.semilogx(res.tau[pos], res.stretch[pos], color=shades[i],
                            lw=1.8 if is_preset else 1.0,
                            label=f"{'free' if c == 'free' else '2.24 MPa'}: {s.values[i]:.3g}")
        ax.set_title(f"{letter} kinetics, {sym} varied (blue free, red 2.24 MPa)")
        ax.legend(fontsize=5, ncol=2)
    for ax in axes[0]:
        ax.set_xlim(FIG7_TAU_MIN, FIG7_TAU_END)
        ax.set_xlabel(r"dimensionless time $\tau = D_0 t / a^2$")
        ax.set_ylabel(r"surface stretch $\lambda$")
    # (e) final stretch against G_m, (i) final stress against G_m
    g = eq[("membrane.G_m", "membrane-2.24MPa")]
    Gd = np.array(g.values)
    lamd = g.column("final_stretch")
    sigd = np.abs(g.column("final_surface_stress_Pa")) / 1e6
    sk = kin["G_m"]
    okk = [i for i, r in enumerate(sk.rows) if r["status"] == "ok"]
    Gk = np.array(sk.values)[okk]
    lo, hi = fits["range"]
    Gf = np.geomspace(lo, hi, 20)
    for ax, yd, yk, kfit, A, paper, ylabel, title in (
            (axes[1, 0], lamd, sk.column("final_stretch")[okk], fits["k_stretch"],
             fits["A_stretch"], PAPER_EXPONENT_STRETCH, r"final stretch $\lambda$",
             r"(e) final stretch against $G_m$"),
            (axes[2, 0], sigd, np.abs(sk.column("final_surface_stress_Pa")[okk]) / 1e6,
             fits["k_stress"], fits["A_stress"] / 1e6, PAPER_EXPONENT_STRESS,
             r"final |surface radial stress| $|\sigma_r|$ (MPa)",
             r"(i) final stress against $G_m$")):
        ax.loglog(Gd, yd, color="0.4", lw=1.0, label="equilibrium (exact root)")
        ax.scatter(Gk, yk, c=[cols[i] for i in okk], s=22, zorder=3, edgecolor="k",
                   linewidth=0.4, label="FEM at the end of (a)")
        ax.loglog(Gf, A * Gf**kfit, "k--", lw=2.2, zorder=4,
                  label=f"fit {lo / 1e6:g}-{hi / 1e6:g} MPa: exponent {kfit:.3f}")
        for gp in ranges["membrane.G_m"]["preset"]:
            yp = np.interp(np.log(gp), np.log(Gd), np.log(yd))
            ax.plot([gp], [np.exp(yp)], "x", color="k", ms=8, mew=1.5)
        ax.set_xlabel(r"membrane modulus $G_m$ (Pa)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.text(0.03, 0.04 if ax is axes[1, 0] else 0.96,
                f"$\\sim G_m^{{{kfit:.3f}}}$ (fit)\npaper: {paper:+.3f}"
                + (f", eq. (23): {EQ23_EXPONENT:+.3f}" if ax is axes[1, 0] else
                   f", eq. (23): {1 + 2 * EQ23_EXPONENT:+.3f}"),
                transform=ax.transAxes, fontsize=7,
                va="bottom" if ax is axes[1, 0] else "top")
        ax.legend(fontsize=6, loc="upper right" if ax is axes[1, 0] else "lower right")
    _plain_log(axes[1, 0])
    # (f)-(h) final stretch against N, alpha, chi0
    for j, (key, letter, sym) in enumerate(panels, start=1):
        ax = axes[1, j]
        name = key.split(".")[1]
        for c in FIG7_CASES:
            s = eq[(key, c)]
            ax.plot(s.values, s.column("final_stretch"), color=FIG7_COLORS[c],
                      label=("free" if c == "free" else r"$G_m$ = 2.24 MPa") + " (root)")
            k = kin[f"{name}-{c}"]
            okc = [i for i, r in enumerate(k.rows) if r["status"] == "ok"]
            ax.plot(np.array(k.values)[okc], k.column("final_stretch")[okc], "o", ms=4,
                    mfc="none", color=FIG7_COLORS[c])
            for vp in ranges[key]["preset"]:
                yp = np.interp(vp, s.values, s.column("final_stretch"))
                ax.plot([vp], [yp], "x", color="k", ms=8, mew=1.5)
        ax.plot([], [], "o", mfc="none", color="0.3", label="FEM, end of kinetics")
        ax.plot([], [], "x", color="k", label="preset value")
        ax.set_yscale("log")
        if key != "material.chi0":     # 0.49-0.51: a log axis would look linear anyway
            ax.set_xscale("log")
        _plain_log(ax)
        ax.set_xlabel(ranges[key]["label"] + ("" if key != "material.chi0" else " (linear)"))
        ax.set_ylabel(r"final stretch $\lambda$ (log)")
        ax.set_title(f"({'fgh'[j - 1]}) final stretch against {sym}")
        ax.legend(fontsize=6)
    # (j) local exponents against G_m
    ax = axes[2, 1]
    loc = np.gradient(np.log(lamd), np.log(Gd))
    locs = np.gradient(np.log(sigd), np.log(Gd))
    ax.semilogx(Gd, loc, color="tab:blue", label=r"d ln $\lambda$ / d ln $G_m$ (left)")
    ax.axhline(EQ23_EXPONENT, color="k", ls=":", lw=1, label="eq. (23): -1/8")
    ax.axhline(PAPER_EXPONENT_STRETCH, color="tab:blue", ls="--", lw=0.8,
               label="paper: -0.102")
    ax.axvspan(lo, hi, color="0.9", zorder=0)
    ax.set_xlabel(r"membrane modulus $G_m$ (Pa)")
    ax.set_ylabel(r"local exponent of $\lambda$", color="tab:blue")
    ax.set_title("(j) local exponents of the roots (grey: fit range)")
    ax2 = ax.twinx()
    ax2.semilogx(Gd, locs, color="tab:red", label=r"d ln $|\sigma_r|$ / d ln $G_m$ (right)")
    ax2.axhline(PAPER_EXPONENT_STRESS, color="tab:red", ls="--", lw=0.8, label="paper: 0.796")
    ax2.set_ylabel(r"local exponent of $|\sigma_r|$", color="tab:red")
    ax2.grid(False)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="upper right")
    # (k) constrained stress against the other parameters
    ax = axes[2, 2]
    for key, style in (("material.N", "-"), ("material.alpha", "--"), ("material.chi0", ":")):
        s = eq[(key, "membrane-2.24MPa")]
        p0 = ranges[key]["preset"][0]
        sig = np.abs(s.column("final_surface_stress_Pa"))
        sig0 = abs(equilibrium_stress(s.base))
        ax.semilogx(np.array(s.values) / p0, sig / sig0, style, color="tab:red",
                    label=key.split(".")[1])
    ax.axhline(1.0, color="0.5", lw=0.6)
    ax.set_xlabel("parameter / preset value")
    ax.set_ylabel(r"$|\sigma_r| / |\sigma_r|$(preset)")
    ax.set_title("(k) final stress of the 2.24 MPa gel, other parameters")
    ax.legend(fontsize=6)
    # (l) the exponents
    ax = axes[2, 3]
    ax.axis("off")
    lines = [f"power laws for G_m = {lo / 1e6:g}-{hi / 1e6:g} MPa",
             f"({fits['n']} exact roots, least squares)", "",
             f"{'':14}{'ours':>9}{'eq. 23':>9}{'paper':>9}",
             f"{'lambda':14}{fits['k_stretch']:9.4f}{EQ23_EXPONENT:9.4f}"
             f"{PAPER_EXPONENT_STRETCH:9.3f}",
             f"{'|sigma_r|':14}{fits['k_stress']:9.4f}{1 + 2 * EQ23_EXPONENT:9.4f}"
             f"{PAPER_EXPONENT_STRESS:9.3f}",
             f"{'1 + 2 k':14}{1 + 2 * fits['k_stretch']:9.4f}{'':9}{PAPER_EXPONENT_STRESS:9.3f}",
             "", f"kinetics: FEM{' (quick)' if quick else ''}, tau_end = {FIG7_TAU_END:g}",
             "final values: exact equilibrium roots"]
    ax.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=7.5, va="top",
            transform=ax.transAxes)
    fig.suptitle("Fig. 7: parametric study (membrane law eq. 21; blue free, red "
                 r"$G_m$ = 2.24 MPa; crosses: preset values)")
    return save(fig, out, "fig7", tight=False)


# --------------------------------------------------------------------- CLI ----
def cmd_sweep(args) -> int:
    from mpi4py import MPI

    from gelswell.cli.common import EXIT_NOT_CONVERGED
    from gelswell.cli.common import params_from_args as _params
    comm = MPI.COMM_WORLD
    params = _params(args)
    values = parse_values(params, args.param, values=args.values, logspace=args.logspace,
                          linspace=args.linspace)
    if args.jobs < 1:
        raise ParameterError(f"--jobs {args.jobs} is not allowed: it must be at least 1.")
    if comm.size > 1 and args.jobs > 1:
        raise ParameterError(f"--jobs {args.jobs} cannot be combined with mpirun -n "
                             f"{comm.size}: under mpirun the cases are split across the ranks, "
                             "so drop --jobs.")
    out = Path(args.out) if args.out else Path("results") / f"sweep-{params.name}-{args.param}"
    sweep = run_sweep(params, args.param, values, solver=args.solver, out=out, jobs=args.jobs,
                      comm=comm, hours=args.hours, tau_end=args.tau_end,
                      progress=not args.quiet, plots=not args.no_plots)
    if comm.rank != 0:
        return EXIT_NOT_CONVERGED if sweep.failed else 0
    n = len(sweep.rows)
    print(f"sweep of {args.param} over {n} values ({args.solver}): {n - sweep.failed} ok "
          f"({sweep.reused} reused from {out}/cases), {sweep.failed} failed; "
          f"{sweep.wall_s:.1f} s with {sweep.info['jobs']} job(s) x {sweep.info['mpi_size']} "
          f"rank(s); sweep.csv{'' if args.no_plots else ' and plots'} in {out}/", flush=True)
    if sweep.failed:
        bad = [r for r in sweep.rows if r["status"] != "ok"]
        sys.stderr.write(f"gelswell sweep: {len(bad)} of {n} cases failed (see the message "
                         f"column of {out / 'sweep.csv'}); first: case {bad[0]['case']} "
                         f"({args.param}={_value_text(bad[0][args.param])}): "
                         f"{bad[0]['message']}\n")
        return EXIT_NOT_CONVERGED
    return 0


def add_cli(subparsers) -> None:
    """Register ``gelswell sweep`` (called by :mod:`gelswell.cli`)."""
    from gelswell.cli.common import add_param_args as _add_param_args
    q = subparsers.add_parser(
        "sweep", help="parameter sweep: every case, sweep.csv and plots",
        description="Run the preset (with --config/--set) for every value of one parameter "
        "and write sweep.csv (one row per case), sweep.json (timings), the plots "
        "sweep_kinetics and sweep_final, and each case's outputs into OUT/cases/ (a cache: "
        "a restarted sweep reuses the finished cases). Cases run in --jobs processes, or "
        "split across the ranks under mpirun. Exit status 3 if some case failed.")
    _add_param_args(q)
    q.add_argument("--param", required=True, metavar="KEY",
                   help="the swept key, e.g. membrane.G_m, material.N, material.chi0")
    g = q.add_mutually_exclusive_group(required=True)
    g.add_argument("--values", metavar="V1,V2,...", help="the values, comma-separated")
    g.add_argument("--logspace", metavar="LO,HI,N", help="N log-spaced values from LO to HI")
    g.add_argument("--linspace", metavar="LO,HI,N", help="N evenly spaced values from LO to HI")
    q.add_argument("--solver", default="fem", choices=list(SOLVERS),
                   help="fem (default), fd, or equilibrium (the exact final state only)")
    e = q.add_mutually_exclusive_group()
    e.add_argument("--hours", type=float, default=None,
                   help=f"end time in hours (default {DEFAULT_HOURS:g}: the time grid is "
                   "geometric, so a long end time is cheap and the cases reach equilibrium)")
    e.add_argument("--tau-end", type=float, default=None, dest="tau_end",
                   help="end time in tau = D0 t / a^2 instead of --hours")
    q.add_argument("--out", metavar="DIR",
                   help="output folder (default results/sweep-PRESET-KEY)")
    q.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="processes on this machine (default 1); not with mpirun -n K > 1")
    q.add_argument("--no-plots", action="store_true", help="write sweep.csv only")
    q.add_argument("--quiet", action="store_true", help="no progress lines")
    q.set_defaults(func=cmd_sweep)


__all__ = ["run_sweep", "SweepResult", "parse_values", "csv_columns", "csv_text", "write_csv",
           "read_csv", "plot_sweep", "paper_fig7", "fig7_ranges", "gm_exponents",
           "fit_power_law", "case_digest", "SOLVERS", "DEFAULT_HOURS"]
