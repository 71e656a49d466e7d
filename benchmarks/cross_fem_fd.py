"""FEM against FD: the largest relative difference of the surface stretch at 0.5, 1, 2, 5, 10, 15 h,
at the default settings and with both solvers refined (x2, x4 in cells/points and steps).

    .venv/bin/python benchmarks/cross_fem_fd.py
"""
from __future__ import annotations

import math

import numpy as np

from gelswell.api import end_tau, simulate
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.stepping import growth_rate

HOURS = np.array([0.5, 1, 2, 5, 10, 15])


def main():
    print("| preset | refinement | FEM cells / FD points | steps | max rel. difference |")
    print("|---|---|---|---|---|")
    for name in PAPER_CASES:
        p = preset(name)
        num = p.numerics
        tau_end, _ = end_tau(p, hours=15)
        c = growth_rate(tau_end, num.n_steps, num.first_step)
        for k in (1, 2, 4):
            ns = k * num.n_steps
            q = p.with_values({"numerics.n_steps": ns, "numerics.n_elements": k * num.n_elements,
                               "numerics.first_step": tau_end * math.expm1(c / ns) / math.expm1(c)})
            fem = simulate(q, solver="fem", hours=15)
            fd = simulate(q, solver="fd", hours=15, n_points=200 * k)
            d = np.max(np.abs(fem.stretch_at(HOURS * 3600) - fd.stretch_at(HOURS * 3600))
                       / fd.stretch_at(HOURS * 3600))
            print(f"| {name} | x{k} | {k * num.n_elements} / {200 * k} | {ns} | {d:.2e} |")


if __name__ == "__main__":
    main()
