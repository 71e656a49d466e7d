"""Checkpoints of a FEM run (``checkpoint.npz`` in its output folder), written at every
profile output time of a serial run, and what ``gelswell run --resume DIR`` reads back.

A checkpoint holds everything the step loop carries from one step to the next: the state
vector ``w_n``, the loop's position (grid index, time, next output), the flux integrals,
the counters, the recorded history and profiles, and the run's parameters, end time and
time unit.  Continuing from it repeats the remaining steps exactly as the uninterrupted run
would have made them.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gelswell.errors import ParameterError
from gelswell.results.io import jsonable
from gelswell.results.outdir import write_atomic

NAME = "checkpoint.npz"
FORMAT = 1


def save(run, position: dict) -> Path:
    """Write the checkpoint of the FemRun ``run`` at the loop position ``position``."""
    rec = run.run
    position = dict(position)
    states = position.pop("states", [])      # the adaptive loop's predictor history
    meta = {
        "format": FORMAT, "parameters": run.params.to_dict(), "tau_end": float(run.grid[-1]),
        "seconds_per_tau": run.seconds_per_tau, "position": position, "stats": run.stats,
        "flux_consistent": run.flux_consistent, "flux_pointwise": run.flux_pointwise,
        "mu_start": run.mu_start, "halvings": run.guard.halvings,
        "damped_from": run.damped_from, "xdmf": run.xdmf_file is not None,
    }
    arrays = {"w_n": run.prob.w_n.x.array, "profile_tau": run.profile_tau,
              "prof_tau": np.array(rec.prof_tau)}
    arrays.update({f"state_{i}": x for i, x in enumerate(states)})
    arrays.update({f"hist_{k}": np.array(v, dtype=float) for k, v in rec.hist.items()})
    for name in (rec.prof_data[0] if rec.prof_data else {}):
        arrays[f"prof_{name}"] = np.array([d[name] for d in rec.prof_data])
    return write_atomic(run.out_dir / NAME, lambda fh: np.savez(
        fh, meta=json.dumps(jsonable(meta)), **arrays), mode="wb")


def load(out_dir) -> dict:
    """The checkpoint in ``out_dir``: ``meta`` (a dict) and the arrays."""
    path = Path(out_dir) / NAME
    if Path(out_dir).is_file() or not path.is_file():
        raise ParameterError(f"{str(out_dir)!r} holds no checkpoint of an interrupted run "
                             f"({NAME}); only a serial fem run that was stopped after its "
                             "first profile output time can be resumed.")
    try:
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(str(data.pop("meta")))
    except (OSError, ValueError, KeyError):
        raise ParameterError(f"the checkpoint {str(path)!r} cannot be read.") from None
    if meta.get("format") != FORMAT:
        raise ParameterError(f"the checkpoint {str(path)!r} has an unknown format.")
    data["meta"] = meta
    return data


def restore(run, data: dict) -> dict:
    """Put the checkpoint ``data`` into the freshly built FemRun ``run``; returns the loop
    position to start :func:`gelswell.stepping.march` from."""
    meta = data["meta"]
    w_n = run.prob.w_n.x.array
    if data["w_n"].shape != w_n.shape:
        raise ParameterError("the checkpoint does not fit this mesh (another size of run?).")
    w_n[:] = data["w_n"]
    run.prob.w.x.array[:] = w_n
    run.flux_consistent = meta["flux_consistent"]
    run.flux_pointwise = meta["flux_pointwise"]
    run.mu_start = meta["mu_start"]
    run.guard.halvings = meta["halvings"]
    run.damped_from = meta["damped_from"]
    run.stats.update(meta["stats"])
    rec = run.run
    for key in data:
        if key.startswith("hist_"):
            rec.hist[key[len("hist_"):]] = [float(x) for x in data[key]]
    rec.prof_tau = [float(x) for x in data["prof_tau"]]
    names = [k[len("prof_"):] for k in data if k.startswith("prof_") and k != "prof_tau"]
    rec.prof_data = [{n: data[f"prof_{n}"][i] for n in names} for i in range(len(rec.prof_tau))]
    position = dict(meta["position"])
    n = sum(1 for k in data if k.startswith("state_"))
    if n:
        position["states"] = [data[f"state_{i}"] for i in range(n)]
    return position
