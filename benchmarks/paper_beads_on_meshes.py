"""The paper's beads on meshes: which gels run, and how close they come to the 1-D sphere
(docs/meshes.md, "The paper's beads on meshes").

``coverage``: each gel of :data:`CASES` on each mesh to 15 h with the default numerics, as a
user runs it; the outcome (``complete``; ``stopped``: the run's own stability rule stopped it,
exit 3; ``refused``: refused before computing, exit 2; ``failed``: a solver failure), the
wall time, and the verdict of the 1-D linear stability analysis of the same gel
(:func:`gelswell.studies.stability.analyse` of the 1-D sphere run, 50 stored profiles: its
least margin over both limits and all times, negative where it is unstable).

``accuracy``: the paper's 2.24 MPa bead from J0 = 1.02 on each mesh to 20 h with the default
numerics: the largest |stretch - 1-D| from 0.05 h to 20 h at the mesh run's own times, and at
0.05, 0.5, 5 and 20 h.  The 1-D reference is the 1-D FEM sphere at 480 elements and
``time_tol`` 1e-5 (its default run differs from it by 1.2e-4 at most).

    .venv/bin/python benchmarks/paper_beads_on_meshes.py coverage [--meshes a,b] [--cases ...]
    .venv/bin/python benchmarks/paper_beads_on_meshes.py accuracy [--meshes a,b]
    mpirun -n 2 .venv/bin/python benchmarks/paper_beads_on_meshes.py accuracy --meshes sphere-octant

Results go to ``results/benchmarks/paper_beads_<what>.json`` (``--out``).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

import gelswell
from gelswell.errors import ParameterError, SolverFailure
from gelswell.model.presets import preset

#: the gels of the coverage table: (name, preset, values)
CASES = {
    "free-J15": ("free", {"material.J0": 15.0}),
    "free-J10": ("free", {"material.J0": 10.0}),
    "free-J7": ("free", {"material.J0": 7.0}),
    "2.24MPa-J2": ("membrane-2.24MPa", {"material.J0": 2.0}),
    "2.24MPa-J1.6": ("membrane-2.24MPa", {"material.J0": 1.6}),
    "2.24MPa": ("membrane-2.24MPa", {}),
    "1.14MPa": ("membrane-1.14MPa", {}),
    "free": ("free", {}),
    "free-ramp": ("free", {"numerics.bath_ramp": 0.01}),
}
MESHES = {"sphere-axisymmetric-coarse": "axisymmetric", "sphere-axisymmetric": "axisymmetric",
          "sphere-axisymmetric-fine": "axisymmetric", "sphere-octant": "solid"}
ACCURACY_HOURS = (0.05, 0.5, 5.0, 20.0)


def _on_mesh(name: str, values: dict, mesh: str):
    return preset(name).with_values({**values, "geometry.shape": MESHES[mesh],
                                     "geometry.mesh": mesh})


def _run(params, hours: float, comm) -> tuple:
    """(outcome, result or None, wall time s, the sentence of a refusal or a stop)."""
    t = time.perf_counter()
    try:
        res = gelswell.simulate(params, hours=hours, comm=comm)
        return "complete", res, time.perf_counter() - t, ""
    except ParameterError as e:
        return "refused", None, time.perf_counter() - t, str(e)
    except SolverFailure as e:
        outcome = "stopped" if "no longer the physical one" in str(e) else "failed"
        return outcome, getattr(e, "result", None), time.perf_counter() - t, str(e)


def analysis_verdict(name: str, values: dict) -> dict:
    """The 1-D analysis of the gel (serial): least margin, its limit and time."""
    from gelswell.studies.stability import analyse
    one_d = preset(name).with_values({**values, "numerics.n_profiles": 50})
    res = gelswell.simulate(one_d, hours=15, comm=MPI.COMM_SELF)
    rep = analyse(res)
    worst = min((float(np.min(rep.margin[lim])), lim) for lim in rep.margin)
    return {"least_margin": worst[0], "limit": worst[1]}


def coverage(meshes, cases, comm) -> list:
    rows = []
    for case in cases:
        name, values = CASES[case]
        verdict = analysis_verdict(name, values) if comm.rank == 0 else None
        for mesh in meshes:
            outcome, res, wall, words = _run(_on_mesh(name, values, mesh), 15.0, comm)
            row = {"case": case, "mesh": mesh, "outcome": outcome, "wall_s": round(wall, 1),
                   **(verdict or {})}
            if res is not None and outcome != "refused":
                row["reached_h"] = float(res.time_s[-1] / 3600.0)
            if words:
                row["sentence"] = words[:160]
            rows.append(row)
            if comm.rank == 0:
                print(json.dumps(row), flush=True)
    return rows


def reference_1d(comm):
    p = preset("membrane-2.24MPa").with_values({"numerics.n_elements": 480,
                                                "numerics.time_tol": 1e-5})
    return gelswell.simulate(p, hours=20, comm=MPI.COMM_SELF) if comm.rank == 0 else None


def accuracy(meshes, comm) -> list:
    ref = reference_1d(comm)
    rows = []
    for mesh in meshes:
        outcome, res, wall, words = _run(_on_mesh("membrane-2.24MPa", {}, mesh), 20.0, comm)
        if comm.rank != 0:
            continue
        row = {"mesh": mesh, "ranks": comm.size, "outcome": outcome, "wall_s": round(wall, 1)}
        if outcome == "complete":
            t, s = res.time_s / 3600.0, res.series["stretch"]
            t_ref, s_ref = ref.time_s / 3600.0, ref.series["stretch"]
            late = t >= 0.05
            gap = np.abs(s[late] - np.interp(t[late], t_ref, s_ref))
            row.update(dofs=res.stats["dofs"], steps=res.stats["steps"],
                       newton=res.stats["newton_iterations"],
                       max_gap_from_0_05h=float(gap.max()),
                       max_gap_at_h=float(t[late][int(np.argmax(gap))]),
                       gap_at={f"{h:g}": float(np.interp(h, t, s) - np.interp(h, t_ref, s_ref))
                               for h in ACCURACY_HOURS},
                       final_stretch=float(s[-1]), time_h=[float(x) for x in t],
                       stretch=[float(x) for x in s])
        else:
            row["sentence"] = words[:200]
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k not in ("time_h", "stretch")}),
              flush=True)
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("coverage", "accuracy"))
    ap.add_argument("--meshes", default=None)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    meshes = a.meshes.split(",") if a.meshes else list(MESHES)
    if a.what == "coverage":
        rows = coverage(meshes, a.cases.split(","), comm)
    else:
        rows = accuracy(meshes, comm)
    if comm.rank == 0:
        out = Path(a.out or f"results/benchmarks/paper_beads_{a.what}.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
