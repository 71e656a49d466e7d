"""The cases of a sweep: the plan (parameters, end time and cache folder of every case), the
cache key, writing and loading a finished case, and running one case into its row fields.

A case folder ``<cache>/<digest>/`` holds the case's own outputs (``history.csv``,
``profiles.npz``, ``summary.json`` of :meth:`SwellingResult.save`, or ``equilibrium.json``)
and ``case.json``, written last, with the SHA-256 of each of those files: a case whose files
are not the ones it vouches for (changed, truncated, missing) is computed again.  It is
written into a hidden temporary folder and renamed when complete, so a killed sweep never
leaves a case that looks finished.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from gelswell import __version__
from gelswell.api import end_tau, simulate
from gelswell.errors import EquilibriumError, ParameterError, SolverFailure
from gelswell.model import equilibrium
from gelswell.model.equilibrium import EquilibriumState
from gelswell.model.parameters import Parameters, split_key
from gelswell.results import SwellingResult, jsonable
from gelswell.studies.sweep.values import value_label, value_text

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
#: Final values in sweep.csv: column -> the series (``SwellingResult.series``; the field of
#: an :class:`EquilibriumState` of the same name) whose last value it is.
FINAL_SERIES = {"final_stretch": "stretch", "final_surface_stress_Pa": "surface_stress_Pa"}


@dataclass
class Task:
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
class Outcome:
    """What running (or reusing) one case gave."""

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


# -------------------------------------------------------------------- plan ----
def _end(params: Parameters, solver: str, hours, tau_end) -> float | None:
    if solver == "equilibrium":
        return None
    if tau_end is not None:
        return end_tau(params, tau_end=tau_end)[0]
    return end_tau(params, hours=DEFAULT_HOURS if hours is None else hours)[0]


def _check_plan(key: str, values: list, solver: str, hours, tau_end) -> None:
    if solver not in SOLVERS:
        raise ParameterError(f"unknown solver {solver!r}: choose one of " + ", ".join(SOLVERS)
                             + ".")
    split_key(key)
    if not values:
        raise ParameterError("the sweep has no values: give at least one.")
    for name, x in (("hours", hours), ("tau_end", tau_end)):
        if x is not None and not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise ParameterError(f"{name} = {x!r} is not allowed: it must be a positive number.")
    if hours is not None and tau_end is not None:
        raise ParameterError("give only one of hours and tau_end.")


def plan_cases(base: Parameters, key: str, values: Sequence, solver: str, hours, tau_end,
               cache_dir: Path | None, label_prefix: str = "") -> list[Task]:
    """Parameters and cache folder of every case; ParameterError for bad input."""
    values = list(values)
    _check_plan(key, values, solver, hours, tau_end)
    sec, name = split_key(key)
    tasks = []
    for i, v in enumerate(values):
        p = base.with_values({key: v}, name=f"{base.name}[{key}={value_text(v)}]")
        used = getattr(getattr(p, sec), name)
        label = f"{label_prefix}{key}={value_label(used)}"
        try:
            tau = _end(p, solver, hours, tau_end)
            failed = ""
        except EquilibriumError as exc:   # the paper time scale needs the final state
            tau, failed = math.nan, f"no equilibrium: {exc}"
        digest = case_digest(p, solver, tau)
        case_dir = None if cache_dir is None else str(Path(cache_dir).resolve() / digest)
        tasks.append(Task(i, p, used, solver, tau, digest, case_dir, label, failed))
    return tasks


# -------------------------------------------------------------- row fields ----
def _transient_fields(result: SwellingResult) -> dict:
    d = {"final_stretch": float(result.series[FINAL_SERIES["final_stretch"]][-1]),
         "equilibrium_stretch": result.equilibrium_stretch,
         "final_surface_stress_Pa":
             float(result.series[FINAL_SERIES["final_surface_stress_Pa"]][-1])}
    for f in FRACTIONS:
        t = result.time_to_fraction(f)
        d[f"time_to_{round(100 * f)}pct_h"] = t / 3600.0 if math.isfinite(t) else None
    d["t_end_h"] = float(result.time_h[-1])
    return d


def _equilibrium_note(final: float, eq: float) -> str:
    if math.isfinite(eq):
        rel = final / eq - 1.0
        if abs(rel) > EQUILIBRIUM_NOTE_TOL:
            return (f"not at equilibrium at the end time: the final stretch differs from the "
                    f"equilibrium by {rel:+.2e} (relative), run longer")
    return ""


def row_fields(result, solver: str) -> tuple[dict, str]:
    """The numeric columns of a row, and a note (transient run not at equilibrium)."""
    if solver == "equilibrium":
        state = result.as_dict()
        lam = state[FINAL_SERIES["final_stretch"]]
        return dict(final_stretch=lam, equilibrium_stretch=lam,
                    final_surface_stress_Pa=state[FINAL_SERIES["final_surface_stress_Pa"]],
                    time_to_90pct_h=None, time_to_95pct_h=None, t_end_h=None), ""
    d = _transient_fields(result)
    return d, _equilibrium_note(d["final_stretch"], d["equilibrium_stretch"])


# ------------------------------------------------------------------- files ----
def _digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file of a case but case.json (what case.json vouches for)."""
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.iterdir()) if f.is_file() and f.name != "case.json"}


def load_case(case_dir: Path, solver: str):
    """The finished case in ``case_dir`` (None if there is none, or if its files are not the
    ones its case.json vouches for: changed, truncated, missing or added)."""
    if not (case_dir / "case.json").exists():
        return None
    meta = json.loads((case_dir / "case.json").read_text())
    if meta.get("files") != _digests(case_dir):
        return None
    if solver == "equilibrium":
        data = json.loads((case_dir / "equilibrium.json").read_text())
        return EquilibriumState(**data["state"])
    return SwellingResult.load(case_dir)


def write_case(task: Task, result, final: Path, partial: bool = False) -> Path:
    """Write the case into a hidden temporary folder, then rename it (atomic)."""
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
        parameters_key=task.params.key(), partial=partial, files=_digests(tmp))), indent=2))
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


def reuse_case(task: Task) -> Outcome | None:
    """The outcome of a finished case in the cache, or None (a broken one is removed)."""
    if task.case_dir is None or task.failed_message:
        return None
    d = Path(task.case_dir)
    t0 = time.perf_counter()
    try:
        result = load_case(d, task.solver)
    except Exception:  # noqa: BLE001 - unreadable: recompute
        shutil.rmtree(d, ignore_errors=True)
        return None
    if result is None:
        if d.exists():
            shutil.rmtree(d, ignore_errors=True)
        return None
    fields, note = row_fields(result, task.solver)
    return Outcome(task.index, "ok", fields, note, str(d), True, time.perf_counter() - t0,
                   result)


def clean_stale(cache_dir: Path) -> None:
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


# --------------------------------------------------------------------- run ----
def _compute(task: Task):
    if task.solver == "equilibrium":
        return equilibrium.solve(task.params)
    from mpi4py import MPI
    return simulate(task.params, solver=task.solver, tau_end=task.tau_end, comm=MPI.COMM_SELF)


def one_line(text: str) -> str:
    """``text`` with every run of white space (newlines too) made one blank."""
    return " ".join(text.split())


def _failed(task: Task, exc: BaseException, t0: float) -> Outcome:
    msg = str(exc) if isinstance(exc, (ParameterError, EquilibriumError)) \
        else f"{type(exc).__name__}: {exc}"
    if isinstance(exc, EquilibriumError):
        msg = f"no equilibrium: {msg}"
    return Outcome(task.index, "failed", {}, one_line(msg), None, False,
                   time.perf_counter() - t0)


def _not_converged(task: Task, exc: SolverFailure, t0: float) -> Outcome:
    """A run that did not converge: its partial result is kept in ``<case>.failed``."""
    path = None
    if exc.result is not None and task.case_dir is not None:
        path = str(write_case(task, exc.result, Path(task.case_dir + ".failed"), partial=True))
    return Outcome(task.index, "failed", {}, one_line(str(exc)), path, False,
                   time.perf_counter() - t0)


def run_task(task: Task) -> Outcome:
    """Run one case (on MPI.COMM_SELF), save it, and build its row fields."""
    t0 = time.perf_counter()
    if task.failed_message:
        return Outcome(task.index, "failed", {}, task.failed_message, None, False, 0.0)
    for attempt in range(JIT_RETRIES + 1):
        try:
            result = _compute(task)
            break
        except SolverFailure as exc:
            return _not_converged(task, exc, t0)
        except TimeoutError as exc:      # FFCx: another process compiles the same form
            if attempt < JIT_RETRIES and "JIT" in str(exc):
                continue
            return _failed(task, exc, t0)
        except Exception as exc:  # noqa: BLE001 - a failing case must not stop the sweep
            return _failed(task, exc, t0)
    path = None
    if task.case_dir is not None:
        final = write_case(task, result, Path(task.case_dir))
        shutil.rmtree(task.case_dir + ".failed", ignore_errors=True)
        result = load_case(final, task.solver)   # rows from the files: as a reused case
        path = str(final)
    fields, note = row_fields(result, task.solver)
    return Outcome(task.index, "ok", fields, note, path, False, time.perf_counter() - t0,
                   result)
