"""The surface-instability table of docs/stability.md: for the paper's presets, the
preswollen gels of docs/meshes.md and the near-dry free gel with bath ramps, the windows
where the surface stretch ratio exceeds the creasing (2.4) and Biot (3.383) thresholds and
the linear stability analysis' windows, onsets and critical modes in both limits.

    .venv/bin/python benchmarks/stability_study.py --out benchmarks/results/stability_study.json
    .venv/bin/python benchmarks/stability_study.py --table benchmarks/results/stability_study.json

Each case is a 1-D run to 20 h (FEM unless the case says fd) storing 50 log-spaced profiles;
a ramp's run also stores 60 between 0.97 and 1.3 of its end, where the surface swells (the
ramp is linear in the bath's potential, and the surface's swelling follows the potential only
near 0).  Nothing here asserts: tests/test_linear_stability.py checks the analysis.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

import gelswell
from gelswell.api import end_tau
from gelswell.model import linear_stability as ls
from gelswell.studies import stability as st

#: label -> (preset, overrides, solver)
CASES = {
    "free (paper, J0 = 1.02)": ("free", {}, "fem"),
    "free (paper), FD": ("free", {}, "fd"),
    "membrane-1.14MPa (paper)": ("membrane-1.14MPa", {}, "fem"),
    "membrane-2.24MPa (paper)": ("membrane-2.24MPa", {}, "fem"),
    "membrane-2.24MPa, J0 = 2": ("membrane-2.24MPa", {"material.J0": 2.0}, "fem"),
    "free, J0 = 7": ("free", {"material.J0": 7.0}, "fem"),
    "free, J0 = 10": ("free", {"material.J0": 10.0}, "fem"),
    "free, J0 = 15": ("free", {"material.J0": 15.0}, "fem"),
    **{f"free, ramp tau_r = {r:g}": ("free", {"numerics.bath_ramp": r}, "fem")
       for r in (0.01, 0.1, 1.0, 10.0, 30.0, 100.0)},
}


def run_case(preset, overrides, solver, hours=20.0):
    p = gelswell.preset(preset).with_values({**overrides, "numerics.n_profiles": 50})
    opts = {}
    ramp = overrides.get("numerics.bath_ramp", 0.0)
    if ramp:
        tau_end, _ = end_tau(p, hours=hours)
        opts["profile_tau"] = np.unique(np.concatenate([
            np.geomspace(1e-6 * tau_end, tau_end, 50),
            np.linspace(0.97 * ramp, min(1.3 * ramp, tau_end), 60)]))
    t0 = time.perf_counter()
    res = gelswell.simulate(p, solver, hours=hours, **opts)
    t1 = time.perf_counter()
    an = st.analyse(res)
    t2 = time.perf_counter()
    stab = res.summary()["surface_stability"]
    return {"solver": solver, "run_s": t1 - t0, "analysis_s": t2 - t1,
            "times": len(an.time_h), "largest_ratio": stab["max_surface_stretch_ratio"],
            "largest_ratio_h": stab["time_of_max_h"],
            "crease_windows_h": stab["crease_windows_h"],
            "biot_windows_h": stab["biot_windows_h"],
            "limits": {lim: an.onset(lim) for lim in an.margin}}


def _w(wins, from_start=False):
    if not wins:
        return "none"
    return ", ".join(("0+" if from_start and k == 0 else f"{a:.4g}") + " - "
                     + ("end" if b is None else f"{b:.4g}") for k, (a, b) in enumerate(wins))


def table(rows) -> str:
    out = ["| case | largest r | r > 2.4 (h) | r > 3.383 (h) | drained: unstable (h) | "
           "critical l | undrained: unstable (h) | critical l |",
           "|---|---:|---|---|---|---:|---|---:|"]
    for label, r in rows.items():
        jump = "ramp" not in label
        cells = [label, f"{r['largest_ratio']:.3g}", _w(r["crease_windows_h"], jump),
                 _w(r["biot_windows_h"], jump)]
        for lim in ls.LIMITS:
            on = r["limits"][lim]
            cells.append(_w(on["windows_h"], on.get("from_start", False)) if on["windows_h"] else
                         f"stable (least margin {on['least_margin']:.2g})")
            if on["mode"] is None:
                cells.append("")
            else:
                cells.append(f"{on['mode']:g}" + (" (the shortest)" if on.get(
                    "mode_is_largest") else "") + f", {on['wavelength_dry_m'] * 1e6:.3g} um dry")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", help="comma-separated labels (default: all)")
    ap.add_argument("--out", help="write the rows to this JSON file")
    ap.add_argument("--table", help="print the markdown table of this JSON file and exit")
    args = ap.parse_args()
    if args.table:
        with open(args.table) as fh:
            print(table(json.load(fh)["rows"]))
        return
    labels = args.cases.split(",") if args.cases else list(CASES)
    rows = {}
    for label in labels:
        rows[label] = run_case(*CASES[label])
        print(f"{label}: run {rows[label]['run_s']:.1f} s, analysis "
              f"{rows[label]['analysis_s']:.1f} s", flush=True)
    print(table(rows))
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"rows": rows}, fh, indent=2, default=float)


if __name__ == "__main__":
    main()
