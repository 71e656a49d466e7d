"""Wall time and accuracy of the FEM solver at its default settings, 20 h, the three presets.

    .venv/bin/python benchmarks/bench_fem.py

Accuracy: the surface stretch at 0.5, 1, 2, 5, 10, 20 h against a run with 4x the cells and
4x the steps (the same time-grid growth), relative difference, maximum over the times.
"""
from __future__ import annotations

import math
import time

import numpy as np

from gelswell.api import end_tau
from gelswell.fem.solver import solve
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.stepping import growth_rate

HOURS = np.array([0.5, 1, 2, 5, 10, 20])


def main():
    print("| preset | cells | steps | wall s (default run) | max rel. error of the stretch at "
          "0.5-20 h vs 4x finer | final stretch | reference |")
    print("|---|---|---|---|---|---|---|")
    for name in PAPER_CASES:
        p = preset(name)
        num = p.numerics
        tau_end, spt = end_tau(p, hours=20)
        solve(p, tau_end, seconds_per_tau=spt, xdmf=False)  # warm the JIT cache
        t0 = time.perf_counter()
        res = solve(p, tau_end, seconds_per_tau=spt, xdmf=False)
        wall = time.perf_counter() - t0
        c = growth_rate(tau_end, num.n_steps, num.first_step)
        n4 = 4 * num.n_steps
        fine = p.with_values({"numerics.n_elements": 4 * num.n_elements, "numerics.n_steps": n4,
                              "numerics.first_step": tau_end * math.expm1(c / n4) / math.expm1(c)})
        ref = solve(fine, tau_end, seconds_per_tau=spt, xdmf=False)
        a = res.stretch_at(HOURS * 3600)
        b = ref.stretch_at(HOURS * 3600)
        err = np.max(np.abs(a - b) / b)
        print(f"| {name} | {num.n_elements} | {num.n_steps} | {wall:.2f} | {err:.2e} | "
              f"{res.final_stretch:.5f} | {ref.final_stretch:.5f} |")


if __name__ == "__main__":
    main()
