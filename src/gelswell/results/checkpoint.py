"""Checkpoints of a run (``checkpoint.npz`` in its output folder), written by the run driver
(:mod:`gelswell.driver`) at every profile output time of a serial run, and what
``gelswell run --resume DIR`` reads back.

A checkpoint holds everything the step loop carries from one step to the next: the solver's
state (the FEM's vector ``w_n``, the FD's cell values, their flux integrals and counters),
the loop's position and counters, the recorded history and profiles, and what rebuilds the
solver: its name, the run's parameters, end time, time unit and options.  Continuing from
it repeats the remaining steps exactly as the uninterrupted run would have made them.

Format 2 (this version); format 1 (a FEM run of gelswell 0.3) is read as well.
"""
from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from gelswell.errors import ParameterError
from gelswell.results.io import jsonable
from gelswell.results.outdir import write_atomic

NAME = "checkpoint.npz"
FORMAT = 2


def save(out_dir, meta: dict, arrays: dict) -> Path:
    """Write ``meta`` (JSON-able) and ``arrays`` into ``out_dir/checkpoint.npz``."""
    meta = dict(meta, format=FORMAT)
    return write_atomic(Path(out_dir) / NAME, lambda fh: np.savez(
        fh, meta=json.dumps(jsonable(meta)), **arrays), mode="wb")


def remove(out_dir) -> None:
    (Path(out_dir) / NAME).unlink(missing_ok=True)


def load(out_dir) -> dict:
    """The checkpoint in ``out_dir``: ``meta`` (a dict) and the arrays."""
    path = Path(out_dir) / NAME
    if Path(out_dir).is_file() or not path.is_file():
        raise ParameterError(f"{str(out_dir)!r} holds no checkpoint of an interrupted run "
                             f"({NAME}); only a serial run that was stopped after its "
                             "first profile output time can be resumed.")
    try:
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(str(data.pop("meta")))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error):
        raise ParameterError(f"the checkpoint {str(path)!r} cannot be read (damaged or "
                             "truncated): run the case again without --resume.") from None
    if meta.get("format") == 1:
        meta, data = _from_format_1(meta, data)
    elif meta.get("format") != FORMAT:
        raise ParameterError(f"the checkpoint {str(path)!r} has an unknown format.")
    data["meta"] = meta
    return data


def _from_format_1(meta: dict, data: dict) -> tuple[dict, dict]:
    """A FEM checkpoint of gelswell 0.3 in the terms of format 2."""
    stats = dict(meta["stats"])
    counts = {k: stats.pop(k) for k in ("steps", "rejected", "cutbacks", "rejected_error")
              if k in stats}
    counts["damped_from"] = meta.get("damped_from")
    stats.pop("ringing_damped_from_tau", None)
    stats.pop("linear_solver", None)
    new = {"format": FORMAT, "solver": "fem", "parameters": meta["parameters"],
           "tau_end": meta["tau_end"], "seconds_per_tau": meta["seconds_per_tau"],
           "position": meta["position"], "counts": counts, "xdmf": meta["xdmf"],
           "solver_state": {"counters": stats, "flux_consistent": meta["flux_consistent"],
                            "flux_pointwise": meta["flux_pointwise"],
                            "mu_start": meta["mu_start"], "halvings": meta["halvings"]}}
    data = dict(data)
    data["solver_w_n"] = data.pop("w_n")
    return new, data
