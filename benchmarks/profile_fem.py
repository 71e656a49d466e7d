"""Where the FEM's time goes: one default run (membrane-2.24MPa, 15 h) under cProfile, and PETSc's
own LU against MUMPS.

    PYTHONPATH=src .venv/bin/python benchmarks/profile_fem.py [--repeats 3]

1. The first run in a fresh process, with an empty JIT cache (``XDG_CACHE_HOME`` pointed at a
   new directory: the FFCx forms are generated and compiled) and with the warm cache.
2. In-process, after a warm-up run: one run under cProfile with PETSc's event log on.  The
   categories: assembly of the residual / Jacobian (the SNES callbacks, i.e. the FFCx kernels
   through dolfinx.fem.petsc), the linear solve (PETSc events: the LU factorisation PCSetUp
   = MatLUFactorSym + MatLUFactorNum, and KSPSolve = the triangular solves MatSolve; in this
   PETSc the two are logged side by side, not nested), the SNES overhead (SNESSolve minus
   callbacks, pre-check, PCSetUp and KSPSolve), the domain guard
   (fem/snes.py DomainGuard), post-processing (fem/post.py via the step's record, inflow and
   snapshot), set-up (FemRun construction) and the rest (the Python step loop, the
   continuation wrapper, the result).  cProfile inflates the cost of the Python-heavy parts;
   the un-profiled wall time of the same run is printed beside it.
3. MUMPS against PETSc's native LU (``petsc_options={"pc_factor_mat_solver_type": ...}``),
   alternating, best of N each; both always passed explicitly, because the options go to
   PETSc's global options database and persist into later runs of the same process.
"""
from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CASE, HOURS = "membrane-2.24MPa", 15
CHECK_H = np.array([0.5, 1, 2, 5, 10, 15])
EVENTS = ("SNESSolve", "SNESFunctionEval", "SNESJacobianEval", "KSPSolve", "PCSetUp",
          "MatLUFactorSym", "MatLUFactorNum", "MatSolve")


def run(petsc_options=None):
    from gelswell import preset, simulate
    return simulate(preset(CASE), solver="fem", hours=HOURS, xdmf=False,
                    petsc_options=petsc_options)


def first_runs_child():
    """In a fresh process: wall of import, first run and second run (JSON on stdout)."""
    t0 = time.perf_counter()
    import gelswell.fem.solver  # noqa: F401
    t1 = time.perf_counter()
    run()
    t2 = time.perf_counter()
    run()
    t3 = time.perf_counter()
    print(json.dumps({"import": t1 - t0, "first": t2 - t1, "second": t3 - t2}))


def first_runs(cold: bool) -> dict:
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmp:
        if cold:
            env["XDG_CACHE_HOME"] = tmp
        out = subprocess.run([sys.executable, __file__, "--child"], env=env, check=True,
                             capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def petsc_events(path: Path) -> dict:
    """Max time (s) and count of the events in EVENTS from a -log_view text."""
    ev = {}
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) > 4 and parts[0] in EVENTS and parts[0] not in ev:
            try:
                ev[parts[0]] = (float(parts[3]), int(parts[1]))
            except ValueError:
                continue
    return ev


def cumulative(stats: pstats.Stats, file_part: str, func: str) -> tuple[float, int]:
    """(cumulative time, calls) of the functions named ``func`` in files containing
    ``file_part``."""
    ct, nc = 0.0, 0
    for (fname, _, name), (_, ncalls, _, cum, _) in stats.stats.items():
        if name == func and file_part in fname:
            ct += cum
            nc += ncalls
    return ct, nc


def profile_run() -> tuple[dict, float, dict]:
    from petsc4py import PETSc
    run()                                    # warm-up: JIT cache, imports
    t0 = time.perf_counter()
    run()
    plain = time.perf_counter() - t0
    PETSc.Log.begin()
    prof = cProfile.Profile()
    prof.enable()
    t0 = time.perf_counter()
    res = run()
    total = time.perf_counter() - t0
    prof.disable()
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "log.txt"
        viewer = PETSc.Viewer().createASCII(str(log))
        PETSc.Log.view(viewer)
        viewer.destroy()
        ev = petsc_events(log)
    st = pstats.Stats(prof)
    c = {}
    c["set-up (FemRun construction: mesh, forms from the JIT cache, SNES, Post)"] = \
        cumulative(st, "fem/solver.py", "__init__")
    c["assembly of the residual (SNESProblem.F)"] = cumulative(st, "fem/snes.py", "F")
    c["assembly of the Jacobian (SNESProblem.J)"] = cumulative(st, "fem/snes.py", "J")
    c["domain guard (DomainGuard.__call__)"] = cumulative(st, "fem/snes.py", "__call__")
    post = [cumulative(st, "fem/solver.py", f) for f in ("record", "snapshot")]
    post += [cumulative(st, "fem/post.py", f) for f in ("step_inflow", "pointwise_inflow")]
    c["post-processing (record, snapshot, inflows; fem/post.py)"] = (
        sum(x[0] for x in post), sum(x[1] for x in post))
    pcs, ksp = ev.get("PCSetUp", (0.0, 0)), ev.get("KSPSolve", (0.0, 0))
    c["linear solve: LU factorisation (PETSc PCSetUp; MatLUFactorNum)"] = pcs
    c["linear solve: triangular solves (PETSc KSPSolve; MatSolve)"] = ksp
    snes_py = cumulative(st, "~", "<method 'solve' of 'petsc4py.PETSc.SNES' objects>")
    inner = sum(c[k][0] for k in c if "SNESProblem" in k or "guard" in k) + pcs[0] + ksp[0]
    c["SNES overhead (SNESSolve minus callbacks, guard, PCSetUp, KSPSolve)"] = (
        snes_py[0] - inner, snes_py[1])
    c["rest: Python step loop, continuation wrapper, result"] = (
        total - sum(v[0] for v in c.values()), 0)
    info = {"total_profiled": total, "plain": plain, "events": ev,
            "steps": res.meta.get("stats", {}) if hasattr(res, "meta") else {}}
    return c, total, info


def lu_vs_mumps(repeats: int) -> dict:
    times = {"mumps": [], "petsc": []}
    lam = {}
    for _ in range(repeats):
        for solver in ("mumps", "petsc"):
            t0 = time.perf_counter()
            res = run({"pc_factor_mat_solver_type": solver})
            times[solver].append(time.perf_counter() - t0)
            lam[solver] = res
    a, b = lam["mumps"], lam["petsc"]
    same_grid = len(a.time_s) == len(b.time_s) and np.allclose(a.time_s, b.time_s)
    diff_all = float(np.max(np.abs(a.stretch - b.stretch))) if same_grid else float("nan")
    diff6 = float(np.max(np.abs(a.stretch_at(CHECK_H * 3600) - b.stretch_at(CHECK_H * 3600))))
    return {"mumps": min(times["mumps"]), "petsc": min(times["petsc"]), "diff_all": diff_all,
            "diff_6": diff6, "same_grid": same_grid, "all": times}


def leak_check() -> str:
    """The solver type left in PETSc's options database after a run with explicit options."""
    from petsc4py import PETSc

    from gelswell.fem.snes import OPTIONS_PREFIX
    run({"pc_factor_mat_solver_type": "petsc"})
    run()
    return PETSc.Options().getString(OPTIONS_PREFIX + "pc_factor_mat_solver_type", "unset")


def report(args):
    cold, warm = first_runs(True), first_runs(False)
    print("| fresh process | import gelswell.fem.solver s | first run s | second run s |")
    print("|---|---|---|---|")
    print(f"| empty JIT cache | {cold['import']:.2f} | {cold['first']:.2f} | "
          f"{cold['second']:.2f} |")
    print(f"| warm JIT cache | {warm['import']:.2f} | {warm['first']:.2f} | "
          f"{warm['second']:.2f} |")
    print(f"JIT/form compile on the first run ~ {cold['first'] - cold['second']:.2f} s "
          f"(cache load on a warm cache: {warm['first'] - warm['second']:.2f} s)\n", flush=True)
    cats, total, info = profile_run()
    print(f"{CASE}, {HOURS} h, default settings: {info['plain']:.3f} s un-profiled, "
          f"{total:.3f} s under cProfile")
    print("| category | s (profiled) | share | calls |")
    print("|---|---|---|---|")
    for k, (t, n) in cats.items():
        print(f"| {k} | {t:.3f} | {100 * t / total:.1f} % | {n or ''} |")
    print("\nPETSc events (max time s, count):")
    for k in EVENTS:
        if k in info["events"]:
            t, n = info["events"][k]
            print(f"  {k:18s} {t:.4f}  {n}")
    print(flush=True)
    lu = lu_vs_mumps(args.repeats)
    print("| LU | wall s (best of %d) | all |" % args.repeats)
    print("|---|---|---|")
    for k in ("mumps", "petsc"):
        print(f"| {k} | {lu[k]:.3f} | " + ", ".join(f"{t:.3f}" for t in lu["all"][k]) + " |")
    print(f"PETSc LU / MUMPS time ratio: {lu['petsc'] / lu['mumps']:.3f}; same time grid: "
          f"{lu['same_grid']}; max |stretch difference| over all steps: {lu['diff_all']:.2e}, "
          f"at the six times: {lu['diff_6']:.2e}")
    print(f"after run(petsc) then run(None) the options database says: {leak_check()!r}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        first_runs_child()
    else:
        report(args)


if __name__ == "__main__":
    main()
