""":func:`run_sweep`: one preset for every value of one parameter (``gelswell sweep``)."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Sequence

from gelswell.errors import ParameterError
from gelswell.model.parameters import Parameters
from gelswell.studies.sweep.cases import plan_cases
from gelswell.studies.sweep.plots import plot_sweep
from gelswell.studies.sweep.pool import check_jobs, execute
from gelswell.studies.sweep.result import SweepResult, sweep_rows, write_csv, write_json


def _folders(out, cache_dir) -> tuple[Path | None, Path | None]:
    """The output folder and the case cache (default ``out/cases``) as paths."""
    out = None if out is None else Path(out)
    if out is not None and out.exists() and not out.is_dir():
        raise ParameterError(f"the output folder {str(out)!r} exists and is not a folder.")
    if cache_dir is None and out is not None:
        cache_dir = out / "cases"
    return out, None if cache_dir is None else Path(cache_dir)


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
    out, cache_dir = _folders(out, cache_dir)
    tasks = plan_cases(base_params, key, values, solver, hours, tau_end, cache_dir)
    check_jobs(jobs, comm)
    root = comm.rank == 0
    if out is not None and root:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    outcomes, info = execute(tasks, jobs=jobs, comm=comm, progress=progress)
    rows = sweep_rows(tasks, outcomes, key, out) if root else None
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
        sweep.paths.append(write_json(sweep, tasks, hours, tau_end))
    return sweep
