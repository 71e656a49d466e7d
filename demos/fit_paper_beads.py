"""Fit chi0, chi1 and D0 to the (synthetic) bead curves of demos/data/, as the paper did (§6).

The three curves (a bare bead and beads coated with membranes of 1.14 and 2.24 MPa) are
fitted jointly: the material is shared, each file's '# preset = ...' line gives its case.
The fit starts away from the truth (chi0 = 0.5, chi1 = 0, D0 = 1e-10 m^2/s) and prints the
fitted values with their standard errors beside the values the data were made with
(demos/data/make_synthetic.py).  The same through the command line:

    .venv/bin/gelswell fit demos/data/free.csv demos/data/membrane-1.14MPa.csv \\
        demos/data/membrane-2.24MPa.csv --fit material.chi0,material.chi1,material.D0 \\
        --set material.chi0=0.5 --set material.chi1=0 --set material.D0=1e-10 --out results/fit-demo

    .venv/bin/python demos/fit_paper_beads.py [OUT_DIR] [--refine]   # default results/fit-demo
"""
from __future__ import annotations

import sys
from pathlib import Path

from gelswell.model.presets import preset
from gelswell.studies.fit import fit, read_curve

DATA = Path(__file__).resolve().parent / "data"
FILES = ("free.csv", "membrane-1.14MPa.csv", "membrane-2.24MPa.csv")
KEYS = ("material.chi0", "material.chi1", "material.D0")
TRUTH = {k: preset("free").to_dict()[k] for k in KEYS}      # what make_synthetic.py used
START = {"material.chi0": 0.5, "material.chi1": 0.0, "material.D0": 1e-10}


def main(argv: list[str]) -> int:
    refine = "--refine" in argv
    args = [a for a in argv if a != "--refine"]
    out = Path(args[0]) if args else Path("results") / "fit-demo"
    curves = [read_curve(DATA / f) for f in FILES]
    base = preset("free").with_values(START)
    res = fit(curves, base, KEYS, refine=refine, progress=lambda m: print("  " + m))
    print(f"\n{res.estimator} fit of {len(curves)} curves ({res.n_points} points), "
          f"{res.transient_solves} transient solves, {res.seconds:.1f} s")
    print(f"  {'key':<15} {'fitted':>12} {'stderr':>10} {'truth':>12} {'(fit-truth)/se':>15}")
    for k in KEYS:
        v, s, t = res.values[k], res.stderr[k], TRUTH[k]
        print(f"  {k:<15} {v:12.6g} {s:10.3g} {t:12.6g} {(v - t) / s:15.2f}")
    print(f"  residual RMS {res.residual_rms:.4f} (the data have 1 % noise)")
    for c in res.curves:
        print(f"  {c.name:<18} fitted final ratio {c.equilibrium_ratio:.5f}, model at "
              f"{c.completion:.2%} of its swelling at the last point")
    for w in res.notes + res.warnings:
        print(f"  note: {w}")
    res.save(out)
    print(f"outputs (fit.json, fitted.toml, CURVE.toml, fit.png) in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
