"""The cost of the linear stability analysis (gelswell.model.linear_stability) of one 1-D
run: 50 stored times x 30 modes, both limits (the issue's budget: at most 10 s here).

    .venv/bin/python benchmarks/bench_stability.py                 # sphere, cylinder, slab
    .venv/bin/python benchmarks/bench_stability.py --shapes sphere --repeats 5 --out FILE.json

Each shape's run is the free preset's FD run to 20 h with ``numerics.n_profiles = 50``; the
analysis is timed ``--repeats`` times, interleaved between the shapes, and the least and the
median are reported with the time per eigenproblem.  Nothing here asserts.
"""
from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import gelswell
from gelswell.studies import stability as st


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default="sphere,cylinder,slab")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--elements", type=int, default=24)
    ap.add_argument("--out", help="write the timings to this JSON file")
    args = ap.parse_args()
    shapes = args.shapes.split(",")
    runs = {}
    for shape in shapes:
        p = gelswell.preset("free").with_values({"geometry.shape": shape,
                                                 "numerics.n_profiles": 50})
        runs[shape] = gelswell.simulate(p, "fd", hours=20)
    times = {s: [] for s in shapes}
    last = {}
    for _ in range(args.repeats):
        for shape in shapes:
            t0 = time.perf_counter()
            last[shape] = st.analyse(runs[shape], elements=args.elements)
            times[shape].append(time.perf_counter() - t0)
    rows = []
    for shape in shapes:
        a = last[shape]
        n = len(a.time_h) * len(a.modes) * len(a.margin)
        row = {"shape": shape, "times": len(a.time_h), "modes": len(a.modes),
               "eigenproblems": n, "elements": args.elements,
               "least_s": min(times[shape]), "median_s": float(np.median(times[shape])),
               "ms_per_eigenproblem": 1e3 * min(times[shape]) / n,
               "onsets": {lim: a.onset(lim)["windows_h"] for lim in a.margin}}
        rows.append(row)
        print(f"{shape:9s} {row['times']} times x {row['modes']} modes x 2 limits: least "
              f"{row['least_s']:.2f} s, median {row['median_s']:.2f} s "
              f"({row['ms_per_eigenproblem']:.2f} ms per eigenproblem)")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"machine": platform.node(), "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
