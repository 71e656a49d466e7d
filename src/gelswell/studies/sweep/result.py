"""What a sweep gives: :class:`SweepResult`, its rows, and the files of the rows.

* ``sweep.csv`` (:func:`csv_text`, :func:`write_csv`, :func:`read_csv`): one row per case in
  the order of the values, columns :func:`csv_columns`; no wall times and no absolute paths,
  floats as ``repr``, so the file is byte-identical whether the cases ran serially, in
  ``--jobs N`` processes or split across ``mpirun -n K`` ranks, and whether they were
  computed or reused from the cache;
* ``sweep.json`` (:func:`write_json`): what is not reproducible (wall times, reused/computed
  counts, jobs, ranks, host, process ids).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import socket
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gelswell import __version__
from gelswell.model.parameters import Parameters
from gelswell.results import jsonable
from gelswell.results.outdir import write_atomic
from gelswell.studies.sweep.cases import DEFAULT_HOURS, Outcome, Task
from gelswell.studies.sweep.values import RESULT_COLUMNS, csv_columns, value_text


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


def sweep_rows(tasks: list[Task], outcomes: list[Outcome], key: str,
               out: Path | None) -> list[dict]:
    """The rows of ``tasks`` and their ``outcomes``: the columns of sweep.csv (``case`` is the
    task's index, ``path`` relative to ``out``) plus ``reused``, ``wall_s`` and ``pid``."""
    rows = []
    for t, o in zip(tasks, outcomes):
        path = ""
        if o.case_dir is not None and out is not None:
            path = Path(os.path.relpath(o.case_dir, out.resolve())).as_posix()
        row = {"case": t.index, key: t.value, "solver": t.solver, "status": o.status}
        for c in RESULT_COLUMNS:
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
    """Write sweep.csv (through a temporary file: never half written)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(csv_text(rows, key))
    tmp.replace(path)
    return path


def read_csv(path: str | Path) -> list[dict]:
    """sweep.csv as a list of dicts of strings."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def write_json(sweep: SweepResult, tasks: list[Task], hours, tau_end) -> Path:
    """``sweep.out/sweep.json``: the end time, counts, timings, processes and the base."""
    end = ({} if sweep.solver == "equilibrium" else
           {"tau_end": tau_end} if tau_end is not None else
           {"hours": DEFAULT_HOURS if hours is None else hours})
    data = dict(
        key=sweep.key, values=[value_text(v) for v in sweep.values], solver=sweep.solver,
        end=end, cases=len(sweep.rows), reused=sweep.reused, computed=sweep.computed,
        failed=sweep.failed, jobs=sweep.info.get("jobs"), mpi_size=sweep.info.get("mpi_size"),
        wall_s=sweep.wall_s, host=socket.gethostname(), gelswell=__version__,
        case_wall_s=[r["wall_s"] for r in sweep.rows],
        case_reused=[r["reused"] for r in sweep.rows],
        case_pid=[r["pid"] for r in sweep.rows],
        case_labels=[t.label for t in tasks], case_tau_end=[t.tau_end for t in tasks],
        base_parameters=sweep.base.to_dict() if sweep.base is not None else None)
    path = sweep.out / "sweep.json"
    write_atomic(path, lambda fh: fh.write(json.dumps(jsonable(data), indent=2)))
    return path
