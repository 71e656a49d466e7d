"""Wall time of a transient parameter sweep: serial against ``--jobs 2`` (gelswell.studies.sweep).

    .venv/bin/python benchmarks/bench_sweep.py                 # 10 FEM cases, 20 h, 1 repeat
    .venv/bin/python benchmarks/bench_sweep.py --repeat 3      # best of 3 of each mode
    .venv/bin/python benchmarks/bench_sweep.py --solver fd --cases 6

The sweep: membrane.G_m log-spaced from 0.1 to 10 MPa on the membrane-2.24MPa preset, every
case run to ``--hours`` (default 20) at the default resolution.  Each mode runs into a fresh
folder (nothing reused from the cache), after one warm-up run that loads the JIT-compiled
forms.  The timings are of :func:`gelswell.studies.sweep.run_sweep` in this process, so the parallel
one includes starting the worker process (spawn, import of dolfinx).  The script also checks
that both modes wrote the same sweep.csv, byte for byte.  The target on a 2-core machine is a
ratio (jobs 2 / serial) of at most 0.6; only a ratio measured in one run on an otherwise idle
machine means anything, so the load average is printed before and after, and so is the mean
wall time of one case in each mode: their ratio is how much two processes slow each other
down, and half of it is the lowest ratio the parallel run could reach.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10)
    ap.add_argument("--hours", type=float, default=20.0)
    ap.add_argument("--solver", default="fem", choices=["fem", "fd"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="best of N runs of each mode")
    args = ap.parse_args()

    from mpi4py import MPI

    from gelswell.api import simulate
    from gelswell.model.presets import preset
    from gelswell.studies import sweep

    base = preset("membrane-2.24MPa")
    values = sweep.parse_values(base, "membrane.G_m", logspace=f"1e5,1e7,{args.cases}")
    simulate(base, solver=args.solver, hours=args.hours, comm=MPI.COMM_SELF)  # warm the JIT
    load0 = os.getloadavg()
    best = {1: float("inf"), args.jobs: float("inf")}
    case_s = {1: [], args.jobs: []}
    paired = []
    csv = {}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for r in range(args.repeat):
            for jobs in (1, args.jobs):
                out = Path(tmp) / f"jobs{jobs}-{r}"
                t0 = time.perf_counter()
                s = sweep.run_sweep(base, "membrane.G_m", values, solver=args.solver, out=out,
                                    jobs=jobs, comm=MPI.COMM_SELF, hours=args.hours,
                                    plots=False)
                wall = time.perf_counter() - t0
                assert s.ok and s.reused == 0, "every case must be computed"
                best[jobs] = min(best[jobs], wall)
                case_s[jobs] += [row["wall_s"] for row in s.rows]
                if jobs == 1:
                    serial_wall = wall
                else:
                    paired.append(wall / serial_wall)
                csv.setdefault(jobs, (out / "sweep.csv").read_bytes())
                print(f"  run {r + 1}: jobs {jobs}: {wall:.2f} s "
                      f"({len({row['pid'] for row in s.rows})} processes)", flush=True)
    load1 = os.getloadavg()
    same = csv[1] == csv[args.jobs]
    ratio = best[args.jobs] / best[1]
    mean = {j: sum(v) / len(v) for j, v in case_s.items()}
    slowdown = mean[args.jobs] / mean[1]
    print()
    print(f"| sweep | cores | serial s | --jobs {args.jobs} s | ratio | sweep.csv identical |")
    print("|---|---|---|---|---|---|")
    print(f"| {args.cases} x {args.solver}, membrane.G_m 0.1-10 MPa, {args.hours:g} h | "
          f"{os.cpu_count()} | {best[1]:.2f} | {best[args.jobs]:.2f} | {ratio:.2f} | "
          f"{'yes' if same else 'NO'} |")
    print(f"\nload average (1, 5, 15 min) before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; best of {args.repeat}; "
          f"target ratio <= 0.6 on 2 idle cores")
    print(f"mean wall time of one case: serial {mean[1]:.2f} s, with {args.jobs} processes "
          f"{mean[args.jobs]:.2f} s (x{slowdown:.2f}: the cores slow each other down); even "
          f"without start-up cost the ratio could not go below {slowdown / args.jobs:.2f}")
    print("ratio of each repeat (parallel / the serial run just before it): "
          + ", ".join(f"{x:.2f}" for x in paired))


if __name__ == "__main__":
    main()
