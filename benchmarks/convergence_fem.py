"""Measured convergence of the FEM solver: surface stretch at fixed times against a much finer run.

    .venv/bin/python benchmarks/convergence_fem.py --preset membrane-2.24MPa --kind time
    .venv/bin/python benchmarks/convergence_fem.py --preset free --kind space
    .venv/bin/python benchmarks/convergence_fem.py --preset free --set geometry.shape=slab

time:  mesh fixed, n_steps = N0, 2 N0, 4 N0, ... at a fixed growth parameter c of the time grid
       (so every refinement halves every step); reference 2^k N0 steps with k one more.
space: time grid fixed, n_elements = M0, 2 M0, ...; reference with twice the finest mesh.
The errors are taken at the times of the coarsest grid at s = 1/2, 3/4, 7/8, 1 (exactly on
every grid, no interpolation).  Prints a Markdown table with the observed orders.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from gelswell.api import end_tau
from gelswell.fem.solver import solve
from gelswell.model import equilibrium
from gelswell.model.parameters import parse_set
from gelswell.model.presets import preset
from gelswell.stepping import growth_rate


def run(params, tau_end, spt, n_steps, first_step, n_el):
    p = params.with_values({"numerics.n_steps": n_steps, "numerics.first_step": first_step,
                            "numerics.n_elements": n_el})
    return solve(p, tau_end, seconds_per_tau=spt, xdmf=False)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="membrane-2.24MPa")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a value")
    ap.add_argument("--kind", choices=["time", "space"], default="time")
    ap.add_argument("--hours", type=float, default=20.0)
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--base", type=int, default=None, help="N0 (steps) or M0 (cells)")
    ap.add_argument("--fixed", type=int, default=None,
                    help="cells (time study) or steps (space study)")
    args = ap.parse_args()

    params = preset(args.preset).with_values(parse_set(args.set))
    num = params.numerics
    tau_end, spt = end_tau(params, hours=args.hours)
    c = growth_rate(tau_end, num.n_steps, num.first_step)

    def first(N):
        return tau_end * math.expm1(c / N) / math.expm1(c)

    s_probe = np.array([1 / 2, 3 / 4, 7 / 8, 1.0])
    if args.kind == "time":
        base = args.base or 60
        n_el = args.fixed or num.n_elements
        Ns = [base * 2**k for k in range(args.levels)]
        n_ref = base * 2**(args.levels + 1)
        ref = run(params, tau_end, spt, n_ref, first(n_ref), n_el)
        runs = [run(params, tau_end, spt, N, first(N), n_el) for N in Ns]
        idx = lambda N: np.rint(s_probe * N).astype(int)  # noqa: E731
        ref_vals = ref.stretch[idx(base * 2**(args.levels + 1))]
        label, sizes = "n_steps", Ns
        errs = [np.abs(r.stretch[idx(N)] - ref_vals) / ref_vals for r, N in zip(runs, Ns)]
    else:
        base = args.base or 60
        n_steps = args.fixed or 480
        Ms = [base * 2**k for k in range(args.levels)]
        ref = run(params, tau_end, spt, n_steps, first(n_steps), base * 2**(args.levels + 1))
        runs = [run(params, tau_end, spt, n_steps, first(n_steps), M) for M in Ms]
        idx = np.rint(s_probe * n_steps).astype(int)
        # the grid times (a coarse mesh may merge the first steps: interpolation at the
        # grid times is then exact, since those times are still hit)
        t_probe = ref.tau[idx]
        ref_vals = ref.stretch[idx]
        label, sizes = "n_elements", Ms
        errs = [np.abs(np.interp(t_probe, r.tau, r.stretch) - ref_vals) / ref_vals for r in runs]

    t_h = ref.time_h[idx(base * 2**(args.levels + 1))] if args.kind == "time" else ref.time_h[idx]
    eq = equilibrium.solve(params).stretch
    print(f"# {args.preset} {' '.join(args.set or [])}, {args.kind} convergence, "
          f"t_end = {args.hours} h, "
          f"equilibrium stretch {eq:.6f}")
    head = (f"| {label} | " + " | ".join(f"err @ {t:.3g} h" for t in t_h)
            + " | order (max err) | wall s |")
    print(head)
    print("|" + "---|" * (len(t_h) + 3))
    prev = None
    for n, e, r in zip(sizes, errs, runs):
        m = float(np.max(e))
        order = "" if prev is None else f"{math.log2(prev / m):.2f}"
        print(f"| {n} | " + " | ".join(f"{x:.2e}" for x in e)
              + f" | {order} | {r.stats['wall_s']:.1f} |")
        prev = m
    print(f"reference: {label} = {base * 2**(args.levels + 1)}" if args.kind == "space"
          else f"reference: n_steps = {base * 2**(args.levels + 1)}")


if __name__ == "__main__":
    main()
