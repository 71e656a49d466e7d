"""Convergence orders of the reduced solver (gelswell.reduced.fd) for every 1-D shape.

    .venv/bin/python benchmarks/bench_fd_shapes.py            # orders, every case (~45 s)
    .venv/bin/python benchmarks/bench_fd_shapes.py --late     # late-time limit, water balance
    .venv/bin/python benchmarks/bench_fd_shapes.py --fem      # against the FEM solver, 15 h
    .venv/bin/python benchmarks/bench_fd_shapes.py --cases slab-free,cylinder-free

Errors are of the bath face's outward stretch (r/R; h/H for the slab) against the finest run
of the same table, at fixed times of the grid; the observed order between successive
refinements (factor 2) is in brackets.  Space: one time grid for every ``n_points``.  Time:
``n_steps`` refined at a fixed growth parameter ``c`` (nested grids, as ``bench_fd.py
--orders``), Crank-Nicolson with ``numerics.n_startup`` backward-Euler steps.  Nothing here
asserts: tests/test_fd_shapes.py does.  The tables are in docs/verification-fd.md.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import gelswell
from gelswell import stepping as timegrid
from gelswell.geometry.radial import shape_of
from gelswell.model.presets import preset
from gelswell.reduced import fd

#: case -> (preset, overrides, tau_end of the order tables, tau of the late-time run)
CASES = {
    "sphere-free": ("free", {}, 10.0, 400.0),
    "cylinder-free": ("free", {"geometry.shape": "cylinder"}, 10.0, 1000.0),
    "cylinder-paper": ("membrane-2.24MPa", {"geometry.shape": "cylinder"}, 10.0, 200.0),
    "cylinder-thin-shell": ("membrane-2.24MPa", {"geometry.shape": "cylinder",
                                                 "membrane.law": "thin-shell"}, 10.0, 200.0),
    "slab-free": ("free", {"geometry.shape": "slab"}, 100.0, 2000.0),
}
SPACE_N = (25, 50, 100, 200, 400, 3200)
TIME_M = (30, 60, 120, 240, 1920)


def case_params(name: str):
    base, values, _, _ = CASES[name]
    return preset(base).with_values(values, name=name)


def _table(title, values, taus):
    """Errors against the last (finest) entry and orders between successive entries."""
    keys = sorted(values)
    ref = values[keys[-1]]
    print(f"{title}; reference {keys[-1]}")
    print("  tau = " + ", ".join(f"{t:.3g}" for t in taus))
    prev = None
    for k in keys[:-1]:
        err = np.abs(values[k] - ref)
        cells = [f"{e:8.2e}" + (f" ({o:4.2f})" if prev is not None else "       ")
                 for e, o in zip(err, np.log2(prev / err) if prev is not None else err)]
        print(f"  {k:5d}  " + "  ".join(cells))
        prev = err


def space(name: str) -> None:
    params = case_params(name)
    tau_end = CASES[name][2]
    vals = {}
    idx = [60, 80, 100, 120]
    for n in SPACE_N:
        res = fd.solve(params, tau_end, seconds_per_tau=1.0, n_points=n, n_steps=120)
        vals[n] = res.stretch[idx]
    _table(f"space, {name}, grading {params.numerics.grading:g}, 120 steps to "
           f"tau = {tau_end:g}", vals, res.tau[idx])


def time_order(name: str) -> None:
    params = case_params(name)
    tau_end = CASES[name][2]
    c = timegrid.growth_rate(tau_end, 240, params.numerics.first_step)
    s = np.array([1 / 3, 1 / 2, 2 / 3, 5 / 6, 1.0])
    taus = tau_end * np.expm1(c * s) / np.expm1(c)
    vals = {}
    for m in TIME_M:
        res = fd.solve(params, tau_end, seconds_per_tau=1.0, n_points=100, n_steps=m,
                       growth_rate=c)
        idx = [int(np.argmin(np.abs(res.tau - t))) for t in taus]
        vals[m] = res.stretch[idx]
    _table(f"time, {name}, CN (n_startup = {params.numerics.n_startup}), c = {c:.4f}, "
           "N = 100", vals, taus)


def late(name: str) -> None:
    """Late-time stretch against the exact root, and the water balance."""
    params = case_params(name)
    tau_end = CASES[name][3]
    st = gelswell.equilibrium_state(params)
    t0 = time.perf_counter()
    res = fd.solve(params, tau_end, seconds_per_tau=1.0, n_points=200)
    wall = time.perf_counter() - t0
    shape = shape_of(params)
    up = res.water_uptake
    vol = shape.volume_ratio(res.stretch) - params.material.J0
    print(f"{name:20s} tau {tau_end:6g}  stretch {res.final_stretch:.9f}  root "
          f"{st.stretch:.9f}  rel.err {res.final_stretch / st.stretch - 1:+.1e}  "
          f"|root residual| {abs(st.residual):.1e}  water balance "
          f"{np.max(np.abs(up - res.flux_integral)) / up[-1]:.1e}  volume "
          f"{np.max(np.abs(up - vol)):.1e}  {wall:.2f} s")


def against_fem(name: str) -> None:
    """FD against FEM at default settings, 15 h (paper time scale): the bath face's stretch
    at 0.5-15 h and the final profiles at the mid-point of the coordinate."""
    params = case_params(name)
    hours = np.array([0.5, 1, 2, 5, 10, 15])
    t0 = time.perf_counter()
    fem = gelswell.simulate(params, solver="fem", hours=15)
    t1 = time.perf_counter()
    red = gelswell.simulate(params, solver="fd", hours=15)
    t2 = time.perf_counter()
    a, b = fem.stretch_at(hours * 3600), red.stretch_at(hours * 3600)
    rel = np.abs(a - b) / b
    prof = []
    for k in sorted(red.profiles):
        x = np.interp(0.5, fem.rho, fem.profiles[k][-1])
        y = np.interp(0.5, red.rho, red.profiles[k][-1])
        if abs(y) > 1e-6:
            prof.append(abs(x / y - 1))
    print(f"{name:20s} max rel. stretch difference {rel.max():.1e} (at 15 h {rel[-1]:.1e}); "
          f"profiles at the mid-point, 15 h: max rel. difference {max(prof):.1e}; "
          f"fem {t1 - t0:.1f} s, fd {t2 - t1:.1f} s")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default=",".join(CASES),
                   help="comma-separated cases (default: all): " + ", ".join(CASES))
    p.add_argument("--late", action="store_true", help="late-time limit and water balance")
    p.add_argument("--fem", action="store_true", help="against the FEM solver (15 h)")
    args = p.parse_args()
    names = [x.strip() for x in args.cases.split(",") if x.strip()]
    for name in names:
        if args.late:
            late(name)
        elif args.fem:
            against_fem(name)
        else:
            space(name)
            time_order(name)


if __name__ == "__main__":
    main()
