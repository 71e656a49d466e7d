"""Running the cases of a plan: reuse from the cache, then the ones left either in this process
and ``jobs - 1`` spawned worker processes (a shared counter hands out the next case), or,
under ``mpirun -n K``, split round-robin across the ranks (each case on ``MPI.COMM_SELF``).

Worker processes are started with the ``spawn`` method (never ``fork`` after MPI/PETSc
initialisation) and without the MPI launcher's environment, so that they do not try to join
the job.  Scripts that run a sweep with ``jobs > 1`` need the usual
``if __name__ == "__main__":`` guard of the ``spawn`` method.
"""
from __future__ import annotations

import os
import queue
import sys
import time
from pathlib import Path

from gelswell.errors import ParameterError
from gelswell.mpi import without_launcher_env
from gelswell.studies.sweep.cases import Outcome, Task, clean_stale, reuse_case, run_task


# ------------------------------------------------------------- the workers ----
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
        results.put(("done", i, run_task(tasks[i])))


def petsc_options() -> dict:
    """The solver's PETSc options set in this process (passed on to worker processes)."""
    if "petsc4py.PETSc" not in sys.modules:
        return {}
    from petsc4py import PETSc

    from gelswell.fem.solver import OPTIONS_PREFIX
    return {k: v for k, v in PETSc.Options().getAll().items() if k.startswith(OPTIONS_PREFIX)}


class _Pool:
    """This process and ``jobs - 1`` spawned workers sharing ``tasks`` (dynamic scheduling);
    ``report(outcome)`` is called in this process for every finished case."""

    def __init__(self, tasks: list[Task], jobs: int, report):
        import multiprocessing as mp
        ctx = mp.get_context("spawn")
        self.tasks, self.report, self.n = tasks, report, len(tasks)
        self.counter = ctx.Value("i", 0)
        self.results = ctx.Queue()
        self.procs = [ctx.Process(target=_worker,
                                  args=(tasks, self.counter, self.results, petsc_options(),
                                        os.getpid()),
                                  daemon=True, name=f"gelswell-sweep-{k}")
                      for k in range(min(jobs, self.n) - 1)]
        self.by_pid: dict = {}
        self.done: dict[int, Outcome] = {}
        self.claimed: dict[int, int] = {}

    def _drain(self, timeout: float | None) -> None:
        """Take the workers' messages (waiting up to ``timeout`` for the first one)."""
        while True:
            try:
                msg = (self.results.get(timeout=timeout) if timeout
                       else self.results.get_nowait())
            except queue.Empty:
                return
            timeout = None
            if msg[0] == "start":
                self.claimed[msg[1]] = msg[2]
            else:
                self.done[msg[1]] = msg[2]
                self.report(msg[2])

    def _lost(self, indices: list[int]) -> None:
        """The cases whose worker died: failed rows."""
        for i in indices:
            p = self.by_pid.get(self.claimed.get(i))
            codes = ([p.exitcode] if p is not None
                     else [q.exitcode for q in self.procs if q.exitcode])
            self.done[i] = Outcome(self.tasks[i].index, "failed", {}, "the worker process "
                                   "running this case died (exit code "
                                   + ", ".join(map(str, codes)) + ")", None, False, 0.0)
            self.report(self.done[i])

    def _wait_for_workers(self) -> None:
        """Until every case is done, or the workers that were running the rest are dead."""
        while len(self.done) < self.n:
            self._drain(0.5)
            if len(self.done) == self.n:
                return
            if not any(p.is_alive() for p in self.procs):
                self._drain(None)
                self._lost([i for i in range(self.n) if i not in self.done])
                return
            crashed = {p.pid for p in self.procs if not p.is_alive() and p.exitcode}
            if crashed:
                self._drain(None)
                self._lost([i for i, pid in list(self.claimed.items())
                            if pid in crashed and i not in self.done])

    def run(self) -> list[Outcome]:
        with without_launcher_env():
            for p in self.procs:
                p.start()
        self.by_pid = {p.pid: p for p in self.procs}
        try:
            while (i := _claim(self.counter, self.n)) is not None:
                self.done[i] = run_task(self.tasks[i])
                self.report(self.done[i])
                self._drain(None)
            self._wait_for_workers()
        except BaseException:          # Ctrl-C or an error here: stop the workers at once
            for p in self.procs:
                p.terminate()
            raise
        finally:
            for p in self.procs:
                p.join(timeout=10)
                if p.is_alive():
                    p.terminate()
        return [self.done[i] for i in range(self.n)]


def run_pool(tasks: list[Task], jobs: int, report) -> list[Outcome]:
    """Run ``tasks`` in this process and ``jobs - 1`` spawned workers (dynamic scheduling)."""
    return _Pool(tasks, jobs, report).run()


# --------------------------------------------------------------- execution ----
def check_jobs(jobs, comm) -> None:
    """``jobs`` must be a positive integer, and 1 under mpirun with more than one rank."""
    if not (isinstance(jobs, int) and not isinstance(jobs, bool) and jobs >= 1):
        raise ParameterError(f"jobs = {jobs!r} is not allowed: it must be a positive integer.")
    if comm.size > 1 and jobs > 1:
        raise ParameterError(f"jobs = {jobs} cannot be combined with {comm.size} MPI ranks: "
                             "under mpirun the cases are split across the ranks, so drop "
                             "--jobs (or run without mpirun).")


def _reporter(tasks: list[Task], comm, progress: bool, title: str):
    """``report(outcome)``: counts the finished cases and prints a progress line."""
    n = len(tasks)
    counter = {"k": 0}

    def report(o: Outcome) -> None:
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

    return report


def _reuse_finished(tasks: list[Task], report) -> tuple[dict[int, Outcome], dict[str, int]]:
    """(rank 0) The cases found in the cache, and the first task of every digest."""
    outcomes: dict[int, Outcome] = {}
    first_of: dict[str, int] = {}
    for d in {str(Path(t.case_dir).parent) for t in tasks if t.case_dir}:
        clean_stale(Path(d))
    for t in tasks:
        if t.digest in first_of and not t.failed_message:
            continue                      # duplicate: filled in by _fill_duplicates
        o = reuse_case(t)
        if o is not None:
            outcomes[t.index] = o
            report(o)
        first_of.setdefault(t.digest, t.index)
    return outcomes, first_of


def _run_pending(run: list[Task], jobs: int, comm, report) -> dict[int, Outcome]:
    """Outcomes of the cases to compute (all of them on rank 0, {} elsewhere)."""
    if comm.size > 1 and any(t.solver == "fem" for t in run):
        # PETSc's initialisation (on the first import) is collective on COMM_WORLD: every rank
        # imports it here, also a rank that gets no FEM case
        import petsc4py.PETSc  # noqa: F401
    if comm.size > 1:
        mine = {t.index: run_task(t) for t in run[comm.rank::comm.size]}
        for o in mine.values():
            report(o)
        gathered = comm.gather(mine, root=0)
        return {i: o for part in gathered for i, o in part.items()} if comm.rank == 0 else {}
    if jobs > 1 and len(run) > 1:
        return {o.index: o for o in run_pool(run, jobs, report)}
    outcomes = {}
    for t in run:
        outcomes[t.index] = run_task(t)
        report(outcomes[t.index])
    return outcomes


def _fill_duplicates(tasks: list[Task], outcomes: dict[int, Outcome],
                     first_of: dict[str, int]) -> None:
    """Duplicates of another case get its outcome (as reused)."""
    for t in tasks:
        if t.index not in outcomes:
            src = outcomes[first_of[t.digest]]
            outcomes[t.index] = Outcome(t.index, src.status, dict(src.fields), src.message,
                                        src.case_dir, True, 0.0, src.result, src.pid)


def execute(tasks: list[Task], *, jobs: int = 1, comm=None, progress: bool = False,
            title: str = "") -> tuple[list[Outcome] | None, dict]:
    """Run every task that is not in the cache; outcomes in task order on rank 0 (None on the
    other ranks), and ``dict(cases, jobs, mpi_size, wall_s)``."""
    from mpi4py import MPI
    comm = comm or MPI.COMM_WORLD
    root = comm.rank == 0
    check_jobs(jobs, comm)
    n = len(tasks)
    t_start = time.perf_counter()
    report = _reporter(tasks, comm, progress, title)
    outcomes, first_of = _reuse_finished(tasks, report) if root else ({}, {})
    first_of = comm.bcast(first_of if root else None, root=0)
    pending = comm.bcast(sorted(i for i in first_of.values() if i not in outcomes)
                         if root else None, root=0)
    outcomes.update(_run_pending([tasks[i] for i in pending], jobs, comm, report))
    info = dict(cases=n, jobs=jobs, mpi_size=comm.size, wall_s=time.perf_counter() - t_start)
    if not root:
        return None, info
    _fill_duplicates(tasks, outcomes, first_of)
    return [outcomes[i] for i in range(n)], info
