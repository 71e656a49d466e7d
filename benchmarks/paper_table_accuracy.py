"""How accurate the paper table's numbers are, and how far they moved from version 0.2.0
(docs/paper.md, docs/performance.md).

Runs the paper's six cases (the three cases and their constant-chi variants, to 20 h) three
times: at the presets' default settings (adaptive steps, ``gelswell paper --stepping
adaptive``), on 0.2.0's grid (``numerics.stepping = geometric``, 240 steps: what
``gelswell paper`` runs them on by default) and converged (960 cells, 1920 geometric steps:
the reference), and prints, for every numeric row of the table, the relative differences

* 0.3.0 (adaptive runs) against the converged reference;
* 0.2.0 (geometric runs, linear interpolation between the steps, as 0.2.0 computed it)
  against the reference;
* 0.3.0 against 0.2.0 (the issue's "within 2e-4 of today's").

    .venv/bin/python benchmarks/paper_table_accuracy.py [--dirs DIR] [--json FILE]

``--dirs DIR`` keeps the runs in DIR/{default,geometric,reference} and reuses them when
they are there (the reference takes about 5 min).
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from gelswell.api import simulate
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.studies import paper as P

RUNS = {
    "default": {},
    "geometric": {"numerics.stepping": "geometric"},
    "reference": {"numerics.stepping": "geometric", "numerics.n_elements": 960,
                  "numerics.n_steps": 1920},
}
CASES = PAPER_CASES + P.CONSTANT_CHI_CASES


def run(kind: str, out: Path) -> float:
    """Run the six cases of ``kind`` into ``out`` unless they are there; the wall time."""
    t0 = time.perf_counter()
    for name in CASES:
        if (out / name / "summary.json").is_file():
            continue
        res = simulate(preset(name).with_values(RUNS[kind]) if RUNS[kind] else preset(name),
                       solver="fem", hours=20.0, progress=False)
        res.save(out / name)
    return time.perf_counter() - t0


def table(out: Path, interpolation: str) -> dict:
    res = P.load_cases(out)
    cchi = P.load_cases(out, P.CONSTANT_CHI_CASES)
    tf = P.tf_fits(res, interpolation=interpolation)
    rows = P.paper_table(res, cchi, tf, interpolation=interpolation)
    return {r["key"]: r["computed"] for r in rows}


def rel(a, b) -> float:
    return abs(a / b - 1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dirs", default="results/benchmarks/paper_table_accuracy")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    base = Path(args.dirs)
    walls = {k: run(k, base / k) for k in RUNS}
    new = table(base / "default", P.INTERPOLATION)
    old = table(base / "geometric", "linear")
    ref = table(base / "reference", P.INTERPOLATION)
    rows = []
    for key, r in ref.items():
        vals = (new.get(key), old.get(key), r)
        if not all(isinstance(v, float) and math.isfinite(v) for v in vals) or r == 0:
            continue
        if vals[0] == vals[1] == r:
            continue       # exact roots, parameters: no discretisation in them
        rows.append(dict(key=key, new_vs_ref=rel(vals[0], r), old_vs_ref=rel(vals[1], r),
                         new_vs_old=rel(vals[0], vals[1])))
    print("| row | 0.3.0 vs converged | 0.2.0 vs converged | 0.3.0 vs 0.2.0 |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['key']} | {r['new_vs_ref']:.1e} | {r['old_vs_ref']:.1e} | "
              f"{r['new_vs_old']:.1e} |")
    for col in ("new_vs_ref", "old_vs_ref", "new_vs_old"):
        n = sum(r[col] <= 2e-4 for r in rows)
        print(f"{col}: {n}/{len(rows)} rows within 2e-4, worst {max(r[col] for r in rows):.1e}")
    print("wall (s, 0 if reused):", {k: round(v, 1) for k, v in walls.items()})
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(dict(rows=rows, wall_s=walls), indent=1))


if __name__ == "__main__":
    main()
