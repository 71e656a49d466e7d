"""FEM against FD: the largest relative difference of the surface stretch at 0.5, 1, 2, 5, 10, 15 h,
at the default settings and with both solvers refined (x2, x4 in cells/points and steps).

    .venv/bin/python benchmarks/cross_fem_fd.py            # the paper's three spheres
    .venv/bin/python benchmarks/cross_fem_fd.py --shapes   # the other shapes and laws
"""
from __future__ import annotations

import math
import sys

import numpy as np

from gelswell.api import end_tau, simulate
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.stepping import growth_rate

HOURS = np.array([0.5, 1, 2, 5, 10, 15])


#: the other shapes and membrane laws: label -> (preset, overrides)
SHAPE_CASES = {
    "sphere thin-shell 2.24 MPa": ("membrane-2.24MPa", {"membrane.law": "thin-shell"}),
    "cylinder free": ("free", {"geometry.shape": "cylinder"}),
    "cylinder paper 2.24 MPa": ("membrane-2.24MPa", {"geometry.shape": "cylinder"}),
    "cylinder thin-shell 2.24 MPa": ("membrane-2.24MPa", {"geometry.shape": "cylinder",
                                                          "membrane.law": "thin-shell"}),
    "slab free": ("free", {"geometry.shape": "slab"}),
}


def main():
    if "--shapes" in sys.argv[1:]:
        cases = {k: preset(b).with_values(v) for k, (b, v) in SHAPE_CASES.items()}
    else:
        cases = {name: preset(name) for name in PAPER_CASES}
    print("| case | refinement | FEM cells / FD points | steps | max rel. difference |")
    print("|---|---|---|---|---|")
    for name, p in cases.items():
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
