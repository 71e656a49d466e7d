"""Work-precision: wall time against the worst error of the surface stretch, FEM / FD / peer BDF.

    PYTHONPATH=src .venv/bin/python benchmarks/work_precision.py [--quick] [--json out.json]

For the three paper cases, 15 h (paper time scale).  Error: the largest relative error of the
surface stretch at 0.5, 1, 2, 5, 10, 15 h against a reference 4x finer in space and time than
the finest FEM setting shown (FEM, n_elements x4 and n_steps x4), cross-checked against the FD
solver at high resolution.  Methods: the FEM as it is by default (adaptive steps to
``numerics.time_tol``, PETSc's own LU, the forms kept between runs: fem/reuse.py), the FEM
of 0.2.0 (``FEM-0.2``: geometric steps, MUMPS), the FD solver with adaptive steps and with
geometric steps, and the peer (benchmarks/peer_bdf.py).  Every refinement of a geometric
step count keeps the growth rate of the 0.2.0 default grid (240 steps, first step 1e-8), as
benchmarks/bench_fem.py does; adaptive runs land on the six times (their output times).
Wall time: in-process, after one warm-up run per solver and preset (so the FEM's JIT compile is
not counted), best of 3 rounds, each round running every method and setting once (interleaved,
so that a slow stretch of the machine does not fall on one method); "first" is the first
round's (for the FEM: the run that builds the discretisation of that mesh, the later ones
reuse it).  The ratios at matched error come
from piecewise-linear interpolation of log(wall) against log(error) along each method's
Pareto front (outside the measured range the cheapest (dearest) setting's time is given as a
bound, ``<=`` (``>``), and so is the ratio).
The error is that of what a user gets: ``SwellingResult.stretch_at`` (linear interpolation
between the stored steps) for FEM and FD, BDF's dense output for the peer.  A second column
gives FEM's and FD's worst error at their own step times in 0.5-15 h (reference: a cubic
spline through the reference's steps), i.e. without the interpolation.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import make_interp_spline

from gelswell import simulate
from gelswell.api import end_tau
from gelswell.model.presets import preset
from gelswell.stepping import growth_rate

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peer_bdf  # noqa: E402

from gelswell.fem import reuse  # noqa: E402

#: the interleaved rounds (measure) visit 11 FEM and 4 FEM-0.2 meshes in turn: every one
#: keeps its discretisation, as the repeated runs of one setting would (fem/reuse.py)
reuse.MAX_ENTRIES = 32

HOURS = np.array([0.5, 1, 2, 5, 10, 15])
CASES = ("free", "membrane-1.14MPa", "membrane-2.24MPa")
FEM_SET = [(30, 60), (60, 120), (120, 240), (240, 480)]     # (n_elements, n_steps)
FD_SET = [(50, 60), (100, 120), (200, 240), (400, 480)]     # (n_points, n_steps)
FEM_ADAPTIVE_SET = [(20, 1e-3), (20, 5e-4), (30, 1e-3), (30, 5e-4), (40, 1e-3), (40, 5e-4),
                    (60, 3e-4), (120, 3e-4), (120, 1e-4), (120, 3e-5),
                    (240, 3e-5)]                            # (n_elements, time_tol)
FD_ADAPTIVE_SET = [(100, 1e-3), (200, 3e-4), (200, 1e-4), (400, 1e-4), (400, 3e-5)]
PEER_SET = [(50, 1e-4), (70, 1e-4), (100, 1e-4), (150, 1e-4), (100, 1e-5), (150, 1e-5),
            (200, 1e-5), (200, 1e-6), (400, 1e-6)]          # (cells, rtol)
TARGETS = (1e-4, 1e-3)
FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "work_precision.png"


def steps(p, n_steps):
    """Parameters with ``n_steps`` geometric steps on the growth rate of the 0.2.0 default
    grid (240 steps, first step 1e-8, 15 h)."""
    tau_end, _ = end_tau(p, hours=15)
    c = growth_rate(tau_end, 240, 1e-8)
    first = tau_end * math.expm1(c / n_steps) / math.expm1(c)
    return p.with_values({"numerics.stepping": "geometric", "numerics.n_steps": n_steps,
                          "numerics.first_step": first})


def adaptive(p, tol):
    """Parameters with adaptive steps to ``time_tol``, and the six times as output times
    (adaptive steps land on them)."""
    return p.with_values({"numerics.stepping": "adaptive", "numerics.time_tol": tol})


def outputs(p):
    tau_end, spt = end_tau(p, hours=15)
    return HOURS * 3600.0 / spt


def history(res):
    """(stretch at HOURS by the result's linear interpolation, (time_s, stretch) at the steps)."""
    keep = ("steps", "newton_iterations", "cutbacks", "rejected")
    stats = {k: res.stats[k] for k in keep if k in res.stats}
    return (res.stretch_at(HOURS * 3600.0), (np.asarray(res.time_s), np.asarray(res.stretch)),
            stats)


def fem_run(p, m, n, lu="mumps"):
    """The 0.2.0 default: geometric steps, MUMPS."""
    q = steps(p, n).with_values({"numerics.n_elements": m})
    return history(simulate(q, solver="fem", hours=15, xdmf=False,
                            petsc_options={"pc_factor_mat_solver_type": lu}))


def fem_adaptive(p, m, tol):
    """The default: adaptive steps, PETSc's LU (serial 1-D), the forms kept between runs."""
    q = adaptive(p, tol).with_values({"numerics.n_elements": m})
    return history(simulate(q, solver="fem", hours=15, xdmf=False, profile_tau=outputs(p)))


def fd_run(p, m, n):
    return history(simulate(steps(p, n), solver="fd", hours=15, n_points=m))


def fd_adaptive(p, m, tol):
    return history(simulate(adaptive(p, tol), solver="fd", hours=15, n_points=m,
                            profile_tau=outputs(p)))


def peer_run(p, cells, rtol):
    r = peer_bdf.solve(p, HOURS, rtol=rtol, n_cells=cells)
    return r.stretch, None, {"nfev": r.nfev, "njev": r.njev, "nlu": r.nlu}


def step_error(hist, spline):
    """Worst relative error at the run's own step times in 0.5-15 h (reference: a cubic
    spline through the reference's steps), i.e. without the linear interpolation."""
    if hist is None:
        return math.nan
    t, lam = hist
    sel = (t >= 0.5 * 3600.0 * (1 - 1e-9)) & (t <= 15 * 3600.0 * (1 + 1e-9))
    ref = spline(t[sel])
    return float(np.max(np.abs(lam[sel] - ref) / ref))


RUNNERS = {"FEM": (fem_adaptive, FEM_ADAPTIVE_SET), "FEM-0.2": (fem_run, FEM_SET),
           "FD": (fd_adaptive, FD_ADAPTIVE_SET), "FD-geometric": (fd_run, FD_SET),
           "peer": (peer_run, PEER_SET)}


def at_error(points, target):
    """Wall time at ``target`` error on the log-log Pareto front: (wall, kind), kind "=" when
    interpolated, "<=" when even the cheapest setting is more accurate (its wall time is an
    upper bound), ">" when no setting reaches the target (the dearest one's wall time is a
    lower bound)."""
    pts = sorted((e, w) for e, w in points if np.isfinite(e) and e > 0)
    front = []
    for e, w in pts:                        # increasing error: keep strictly falling wall time
        if not front or w < front[-1][1]:
            front.append((e, w))
    if not front:
        return math.nan, "?"
    if target >= front[-1][0]:
        return front[-1][1], "<="
    if target < front[0][0]:
        return front[0][1], ">"
    le = np.log([e for e, _ in front])
    lw = np.log([w for _, w in front])
    return float(np.exp(np.interp(math.log(target), le, lw))), "="


def ratio(a, b) -> str:
    """a/b with its bound: a = (wall, kind) of the numerator, b of the denominator."""
    (va, ka), (vb, kb) = a, b
    r = f"{va / vb:.2f}"
    if ka == "=" and kb == "=":
        return r
    if ka in ("=", ">") and kb in ("=", "<="):
        return ">=" + r
    if ka in ("=", "<=") and kb in ("=", ">"):
        return "<=" + r
    return "?"


def reference(p, quick):
    k = 2 if quick else 4
    m, n = FEM_SET[-1]
    t0 = time.perf_counter()
    ref, (t, lam), _ = fem_run(p, k * m, k * n)
    t_ref = time.perf_counter() - t0
    keep = np.concatenate([[True], np.diff(t) > 0])
    spline = make_interp_spline(t[keep], lam[keep], k=3)
    fd, _, _ = fd_run(p, 2 * k * FD_SET[-1][0], k * n)
    cross = float(np.max(np.abs(fd - ref) / ref))
    return ref, spline, cross, t_ref, (k * m, k * n, 2 * k * FD_SET[-1][0])


def measure(quick, repeats):
    """The rows of every preset, method and setting.  The repeats are interleaved: each
    round runs every method and setting once (after one warm-up run per method), and a
    setting's wall time is its best over the rounds.  The machine's speed drifts by up to
    1.6x over a minute (a virtual machine: a FEM setting measured 0.046 s in one stretch and
    0.073 s in the next, the peer alike), and timing one method after the other let such a
    stretch fall on one method only."""
    rows = []
    for name in CASES:
        p = preset(name)
        ref, spline, cross, t_ref, rs = reference(p, quick)
        print(f"# {name}: reference FEM {rs[0]} cells / {rs[1]} steps ({t_ref:.1f} s), "
              f"FD {rs[2]} points / {rs[1]} steps differs by {cross:.2e}", flush=True)
        cases = [(method, fn, s) for method, (fn, settings) in RUNNERS.items()
                 for s in settings]
        for fn, settings in RUNNERS.values():
            fn(p, *settings[0])                           # warm-up (JIT, caches)
        walls = {i: [] for i in range(len(cases))}
        outs, failed = {}, {}
        for _ in range(repeats):
            for i, (method, fn, s) in enumerate(cases):
                if i in failed:
                    continue
                t0 = time.perf_counter()
                try:
                    outs[i] = fn(p, *s)
                except Exception as exc:  # a coarse setting that fails is a data point too
                    failed[i] = exc
                    continue
                walls[i].append(time.perf_counter() - t0)
        for i, (method, fn, s) in enumerate(cases):
            if i in failed:
                print(f"#   {method} {s} failed: {failed[i]}", flush=True)
                wall, first, err, err_steps, stats = (math.nan,) * 4 + ({},)
            else:
                lam, hist, stats = outs[i]
                wall, first = min(walls[i]), walls[i][0]
                err = float(np.max(np.abs(lam - ref) / ref))
                err_steps = step_error(hist, spline)
            rows.append({"preset": name, "method": method, "setting": list(s),
                         "wall_s": wall, "first_wall_s": first, "error": err,
                         "error_at_steps": err_steps,
                         "reference_cross_fd": cross, "stats": stats})
            print(f"#   {method} {s}: {wall:.3f} s, {err:.2e} ({err_steps:.2e} at steps) "
                  f"{stats}", flush=True)
    return rows


def ratio_table(rows):
    others = [m for m in RUNNERS if m != "peer"]
    print("| preset | target error | " + " | ".join(f"{m} s" for m in RUNNERS) + " | "
          + " | ".join(f"{m}/peer" for m in others) + " |")
    print("|---|---|" + "---|" * (len(RUNNERS) + len(others)))
    for name in CASES:
        for tgt in TARGETS:
            w = {}
            for method in RUNNERS:
                pts = [(r["error"], r["wall_s"]) for r in rows
                       if r["preset"] == name and r["method"] == method]
                w[method] = at_error(pts, tgt)
            cell = [("" if k == "=" else k) + f"{v:.3f}" for v, k in w.values()]
            rat = [ratio(w[m], w["peer"]) for m in others]
            print(f"| {name} | {tgt:.0e} | " + " | ".join(cell + rat) + " |")


def plain_table(rows):
    print("| preset | method | setting | wall s (best of 3) | first s | worst rel. error at "
          "the six times | worst rel. error at own steps 0.5-15 h | steps | Newton its |")
    print("|---|---|---|---|---|---|---|---|---|")
    label = {"FEM": "cells {} / time_tol {:g}", "FEM-0.2": "cells {} / steps {}",
             "FD": "points {} / time_tol {:g}", "FD-geometric": "points {} / steps {}",
             "peer": "cells {} / rtol {:g}"}
    for r in rows:
        s = label[r["method"]].format(*r["setting"])
        es = "(dense output)" if r["method"] == "peer" else f"{r['error_at_steps']:.2e}"
        st = r.get("stats", {})
        print(f"| {r['preset']} | {r['method']} | {s} | {r['wall_s']:.3f} | "
              f"{r.get('first_wall_s', math.nan):.3f} | {r['error']:.2e} | {es} | "
              f"{st.get('steps', '')} | {st.get('newton_iterations', st.get('nfev', ''))} |")


def figure(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    style = {"FEM": ("o", "C0"), "FEM-0.2": ("D", "C3"), "FD": ("s", "C1"),
             "FD-geometric": ("v", "C4"), "peer": ("^", "C2")}
    for ax, name in zip(axes, CASES):
        for method in RUNNERS:
            pts = sorted((r["error"], r["wall_s"]) for r in rows
                         if r["preset"] == name and r["method"] == method
                         and np.isfinite(r["error"]) and r["error"] > 0)
            if not pts:
                continue
            front = [pts[0]]
            for e, w in pts[1:]:
                if w < front[-1][1]:
                    front.append((e, w))
            mk, col = style[method]
            ax.loglog(*zip(*pts), mk, color=col, mfc="none")
            ax.loglog(*zip(*front), mk + "-", color=col, label=method + " (line: Pareto front)")
        for tgt in TARGETS:
            ax.axvline(tgt, color="0.8", lw=0.8)
        ax.set_title(name)
        ax.set_xlabel("worst rel. error of the surface stretch, 0.5-15 h")
        ax.grid(True, which="both", lw=0.3)
    axes[0].set_ylabel("wall time, s (best of 3)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    print(f"figure: {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reference 2x finer, 1 repeat")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    ap.add_argument("--figure", type=Path, default=FIGURE)
    ap.add_argument("--from-json", type=Path, help="tables and figure from a saved run")
    args = ap.parse_args(argv)
    if args.from_json:
        rows = json.loads(args.from_json.read_text())
    else:
        rows = measure(args.quick, 1 if args.quick else 3)
    if args.json and not args.from_json:
        args.json.write_text(json.dumps(rows, indent=1))
    print()
    ratio_table(rows)
    print()
    plain_table(rows)
    figure(rows, args.figure)


if __name__ == "__main__":
    main()
