"""Benchmarks and verification tables of the reduced J-form solver (gelswell.reduced.fd).

    .venv/bin/python benchmarks/bench_fd.py              # time per step vs grid size
    .venv/bin/python benchmarks/bench_fd.py --orders     # convergence orders (space, time)
    .venv/bin/python benchmarks/bench_fd.py --presets    # the paper's three cases, 20 h

Only ratios measured in one run are meaningful (the machine may be shared); each timing is
the best of ``--repeat`` runs.  Nothing here asserts: tests/test_fd.py does.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from gelswell import stepping as timegrid
from gelswell.model import timescale
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.reduced import fd


def bench_cost(sizes=(125, 250, 500, 1000), repeat=3, n_steps=60) -> None:
    """Wall time per step and per Newton iteration; ratios between successive sizes."""
    params = preset("membrane-2.24MPa")
    print(f"time per step, membrane-2.24MPa, tau_end = 1, {n_steps} steps, best of {repeat}")
    print(f"{'n_points':>8} {'ms/step':>9} {'ms/iter':>9} {'iter/step':>9} "
          f"{'ratio/step':>10} {'ratio/iter':>10}")
    prev = None
    for n in sizes:
        best = None
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = fd.solve(params, 1.0, seconds_per_tau=1.0, n_points=n, n_steps=n_steps)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, res.stats["steps"], res.stats["newton_iterations"])
        wall, steps, its = best
        per_step, per_it = 1e3 * wall / steps, 1e3 * wall / its
        ratios = ("", "") if prev is None else (f"{per_step / prev[0]:.2f}",
                                                f"{per_it / prev[1]:.2f}")
        print(f"{n:8d} {per_step:9.2f} {per_it:9.3f} {its / steps:9.2f} "
              f"{ratios[0]:>10} {ratios[1]:>10}")
        prev = (per_step, per_it)
    print("(linear cost: the ratios tend to 2 per doubling; at small sizes the fixed "
          "Python overhead per call keeps them below 2)")


def _table(title, keys, values, points_label):
    keys = sorted(keys)
    ref = values[keys[-1]]
    print(title)
    print(f"  reference: {keys[-1]}; errors of the surface stretch at {points_label}")
    prev = None
    for k in keys[:-1]:
        err = np.abs(values[k] - ref)
        line = f"  {k:6d}  " + "  ".join(f"{e:9.2e}" for e in err)
        if prev is not None:
            line += "   order " + "  ".join(f"{o:5.2f}" for o in np.log2(prev / err))
        print(line)
        prev = err


def orders() -> None:
    """The convergence tables of docs/verification-fd.md."""
    # space: same time grid (n_steps = 120) for every grid, errors at fixed grid times
    for name, tau_end in (("membrane-2.24MPa", 1.0), ("free", 100.0)):
        params = preset(name)
        for grading in (1.0, 2.0):
            vals = {}
            for n in (25, 50, 100, 200, 400, 800, 3200):
                res = fd.solve(params, tau_end, seconds_per_tau=1.0, n_points=n,
                               n_steps=120, grading=grading)
                vals[n] = res.stretch[[60, 80, 100, 120]]
            taus = res.tau[[60, 80, 100, 120]]
            _table(f"space, {name}, grading {grading:g}", vals, vals,
                   "tau = " + ", ".join(f"{t:.3g}" for t in taus))
    # time: fixed growth parameter c (nested grids), N = 100
    params = preset("membrane-2.24MPa")
    c = timegrid.growth_rate(1.0, 240, params.numerics.first_step)
    s = np.array([1 / 3, 1 / 2, 2 / 3, 5 / 6, 1.0])
    taus = np.expm1(c * s) / np.expm1(c)
    for theta in (0.5, 1.0):
        vals = {}
        for m in (30, 60, 120, 240, 480, 1920):
            res = fd.solve(params, 1.0, seconds_per_tau=1.0, n_points=100, n_steps=m,
                           growth_rate=c, theta=theta)
            idx = [int(np.argmin(np.abs(res.tau - t))) for t in taus]
            vals[m] = res.stretch[idx]
        _table(f"time, membrane-2.24MPa, theta = {theta:g} (n_startup = "
               f"{params.numerics.n_startup}), c = {c:.4f}", vals, vals,
               "tau = " + ", ".join(f"{t:.3g}" for t in taus))


def presets(n_points=200) -> None:
    """The paper's three cases at default settings, 20 h under the paper time scale."""
    print(f"paper cases, 20 h (time scale 'paper'), n_points = {n_points}, default numerics")
    print(f"{'case':18s} {'tau_end':>8} {'wall s':>7} {'steps':>5} {'iters':>5} {'cuts':>4} "
          f"{'stretch(20h)':>12} {'equilibrium':>11} {'rel.diff':>9} {'t95 h':>6} "
          f"{'conservation':>12}")
    for name in PAPER_CASES:
        params = preset(name)
        spt = timescale.time_unit_s(params)
        tau_end = 20 * 3600 / spt
        t0 = time.perf_counter()
        res = fd.solve(params, tau_end, seconds_per_tau=spt, n_points=n_points)
        wall = time.perf_counter() - t0
        st = res.stats
        print(f"{name:18s} {tau_end:8.3f} {wall:7.2f} {st['steps']:5d} "
              f"{st['newton_iterations']:5d} {st['cutbacks']:4d} {res.final_stretch:12.7f} "
              f"{res.equilibrium_stretch:11.7f} "
              f"{res.final_stretch / res.equilibrium_stretch - 1:9.2e} "
              f"{res.time_to_fraction(0.95) / 3600:6.2f} "
              f"{res.water_uptake[-1] / res.flux_integral[-1] - 1:12.1e}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--orders", action="store_true", help="print the convergence tables")
    p.add_argument("--presets", action="store_true", help="run the paper's cases for 20 h")
    p.add_argument("--repeat", type=int, default=3, help="timing repeats (best is kept)")
    p.add_argument("--sizes", default="125,250,500,1000",
                   help="grid sizes of the timing table (comma-separated)")
    args = p.parse_args()
    if args.orders:
        orders()
    elif args.presets:
        presets()
    else:
        bench_cost(sizes=tuple(int(x) for x in args.sizes.split(",")), repeat=args.repeat)


if __name__ == "__main__":
    main()
