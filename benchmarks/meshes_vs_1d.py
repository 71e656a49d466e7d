"""The axisymmetric and 3-D sphere meshes against the 1-D sphere (docs/verification.md,
docs/meshes.md).

For each case (free and membrane-2.24MPa, the gel preswollen to material.J0 = 15 and 2:
from the paper's near-dry J0 = 1.02 the surface creases in 2-D and 3-D, docs/meshes.md)
and each mesh, the largest differences to the 1-D FEM sphere at 0.5, 1, 2, 5, 10, 15 h:
surface stretch (sqrt of the bath's area stretch), the stretches where the axes leave the
surface, the surface stress, the water uptake, and the water
balance (flux integral - uptake); the wall time and the dofs.

    .venv/bin/python benchmarks/meshes_vs_1d.py [--meshes a,b,...] [--cases free,...]
        [--stepping geometric|adaptive] [--out results/benchmarks/meshes_vs_1d.json]

``--stepping geometric`` (the default here): the mesh run and its 1-D reference take the same
240 steps, so that they differ by the spatial discretisation only (the convergence tables);
``adaptive``: both at the default error control (the cost of a default run).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import gelswell
from gelswell.model.presets import preset

HOURS = (0.5, 1, 2, 5, 10, 15)
MESHES = {"sphere-axisymmetric-coarse": "axisymmetric", "sphere-axisymmetric": "axisymmetric",
          "sphere-axisymmetric-fine": "axisymmetric", "sphere-octant-coarse": "solid",
          "sphere-octant": "solid"}
#: the preswollen state of each case (J_inf / J0 below the creasing threshold, about 2.5)
J0 = {"free": 15.0, "membrane-2.24MPa": 2.0}


def compare(res, ref) -> dict:
    """Largest differences of ``res`` to the 1-D ``ref`` at :data:`HOURS`."""
    T = np.array(HOURS) * 3600.0

    def at(r, name):
        return np.interp(T, r.time_s, r.series[name])
    lam = at(ref, "stretch")
    out = {"stretch": float(np.max(np.abs(at(res, "stretch") - lam)))}
    for k in res.series:
        if k.startswith("stretch_"):
            out[k] = float(np.max(np.abs(at(res, k) - lam)))
    out["surface_stress_Pa"] = float(np.max(np.abs(at(res, "surface_stress_Pa")
                                                   - at(ref, "surface_stress_Pa"))))
    out["surface_stress_scale_Pa"] = float(np.max(np.abs(at(ref, "surface_stress_Pa"))))
    out["water_uptake_rel"] = float(np.max(np.abs(at(res, "water_uptake")
                                                  / at(ref, "water_uptake") - 1)))
    out["water_balance"] = float(np.max(np.abs(res.flux_integral - res.water_uptake)))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=",".join(MESHES))
    ap.add_argument("--cases", default="free,membrane-2.24MPa")
    ap.add_argument("--out", default="results/benchmarks/meshes_vs_1d.json")
    ap.add_argument("--stepping", choices=("geometric", "adaptive"), default="geometric")
    a = ap.parse_args(argv)
    rows = []
    for case in a.cases.split(","):
        base = preset(case).with_values({"material.J0": J0[case],
                                         "numerics.stepping": a.stepping})
        ref = gelswell.simulate(base, solver="fem", hours=max(HOURS))
        for mesh in a.meshes.split(","):
            p = base.with_values({"geometry.shape": MESHES[mesh], "geometry.mesh": mesh})
            t = time.perf_counter()
            res = gelswell.simulate(p, solver="fem", hours=max(HOURS))
            wall = time.perf_counter() - t
            row = {"case": case, "mesh": mesh, "dofs": res.stats["dofs"], "wall_s": wall,
                   "steps": res.stats["steps"], "newton": res.stats["newton_iterations"],
                   **compare(res, ref)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
