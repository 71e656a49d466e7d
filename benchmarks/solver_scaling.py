"""The linear solvers of mesh runs against the mesh size (docs/performance.md section 6): Krylov
iterations per Newton iteration, wall time and peak memory of the same short run on the 3-D
octant at several sizes, with the block preconditioner (``iterative``) and MUMPS's LU
(``direct`` and its variants), serially and under ``mpirun -n 2``.

    .venv/bin/python benchmarks/solver_scaling.py [--dofs 3k,21k,64k,250k] [--cases m224,free]
        [--solvers iterative,direct] [--ranks 1,2] [--hours 0.05] [--out FILE.json]

Each run is a process of its own (``mpirun -n R`` for R > 1), so that its peak memory (the
sum over the ranks of their largest resident size) is its own; the runs of one mesh and case
go one after the other, the solvers interleaved, so that their time ratio comes from one
stretch of the machine.  ``3k``, ``21k`` and ``64k`` are the committed octants
(``sphere-octant-coarse``, ``sphere-octant``, ``sphere-octant-fine``); other sizes are made
with ``meshes/generate.py sphere-octant --dofs N`` into ``--mesh-dir`` (default
``results/meshes``; gmsh: ``make meshes`` installs it) on their first use.

The cases are the preswollen gels of docs/meshes.md: ``m224`` membrane-2.24MPa at J0 = 2,
``free`` the free gel at J0 = 15.  Prints one JSON line per run and writes them to ``--out``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = {"3k": "sphere-octant-coarse", "21k": "sphere-octant", "64k": "sphere-octant-fine"}
CASES = {"m224": ("membrane-2.24MPa", 2.0), "free": ("free", 15.0)}
#: the solvers: numerics.linear_solver and PETSc options (prefix gelswell_)
SOLVERS = {
    "iterative": ({"numerics.linear_solver": "iterative"}, {}),
    "iterative-beta0": ({"numerics.linear_solver": "iterative"}, {"fs_beta": "0"}),
    "direct": ({"numerics.linear_solver": "direct"}, {}),
    "direct-blr": ({"numerics.linear_solver": "direct"},
                   {"mat_mumps_icntl_35": "2", "mat_mumps_cntl_7": "1e-6"}),
    "direct-metis": ({"numerics.linear_solver": "direct"}, {"mat_mumps_icntl_7": "5"}),
    "direct-metis-blr": ({"numerics.linear_solver": "direct"},
                         {"mat_mumps_icntl_7": "5", "mat_mumps_icntl_35": "2",
                          "mat_mumps_cntl_7": "1e-6"}),
    "direct-lag10": ({"numerics.linear_solver": "direct"}, {"snes_lag_preconditioner": "10"}),
}


def _size(text: str) -> int:
    text = text.strip().lower()
    return int(float(text[:-1]) * 1000) if text.endswith("k") else int(float(text))


def mesh_for(label: str, mesh_dir: Path) -> str:
    """The mesh of a size label: a committed octant, or one made on demand."""
    if label in COMMITTED:
        return COMMITTED[label]
    path = mesh_dir / f"sphere-octant-{label}.msh"
    if not path.is_file():
        mesh_dir.mkdir(parents=True, exist_ok=True)
        subprocess.run(["/usr/bin/python3", str(ROOT / "meshes" / "generate.py"),
                        "sphere-octant", "--dofs", str(_size(label)), "--out", str(path)],
                       check=True)
    return str(path)


def child(args) -> None:
    """One run (under mpirun when ranks > 1): prints its JSON line on rank 0."""
    from mpi4py import MPI

    from gelswell.fem.solver import solve
    from gelswell.model import timescale
    from gelswell.model.presets import preset
    comm = MPI.COMM_WORLD
    name, J0 = CASES[args.case]
    values, opts = SOLVERS[args.solver]
    p = preset(name).with_values({"material.J0": J0, "geometry.shape": "solid",
                                  "geometry.mesh": args.mesh, **values})
    spt = timescale.time_unit_s(p)
    comm.barrier()
    t = time.perf_counter()
    res = solve(p, 3600 * args.hours / spt, seconds_per_tau=spt, comm=comm, xdmf=False,
                petsc_options=opts or None)
    wall = time.perf_counter() - t
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # MiB
    total = comm.allreduce(rss)
    if comm.rank == 0:
        s = res.stats
        newton = s["newton_iterations"] + s.get("newton_iterations_failed", 0)
        print("RESULT " + json.dumps({
            "case": args.case, "mesh": Path(args.mesh).stem, "dofs": s["dofs"],
            "ranks": comm.size, "solver": args.solver, "linear_solver": s.get("linear_solver"),
            "hours": args.hours, "wall_s": round(wall, 1), "peak_MiB": round(total),
            "steps": s["steps"], "newton": s["newton_iterations"],
            "newton_failed": s.get("newton_iterations_failed", 0),
            "krylov": s.get("linear_iterations"),
            "krylov_per_newton": round(s.get("linear_iterations", 0) / max(newton, 1), 1),
            "s_per_newton": round(wall / max(newton, 1), 2),
            "final_stretch": res.final_stretch}), flush=True)


def table(paths: list) -> str:
    """A markdown table of the JSON results in ``paths`` (``--table``)."""
    rows = [r for path in paths for r in json.loads(Path(path).read_text())]
    head = ("| case | dofs | ranks | solver | steps | Newton | Krylov | Krylov / Newton | "
            "s / Newton | wall (s) | peak memory (MiB) | final stretch |")
    out = [head, "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in sorted(rows, key=lambda r: (r["case"], r.get("dofs", 0), r["ranks"],
                                         r["solver"])):
        if "error" in r:
            out.append(f"| {r['case']} | {r['label']} | {r['ranks']} | {r['solver']} | "
                       f"{r['error']} |")
            continue
        out.append(f"| {r['case']} | {r['dofs']:,} | {r['ranks']} | {r['solver']} | "
                   f"{r['steps']} | {r['newton']} | {r['krylov']} | {r['krylov_per_newton']} | "
                   f"{r['s_per_newton']} | {r['wall_s']} | {r['peak_MiB']:,} | "
                   f"{r['final_stretch']:.12f} |".replace(",", " "))
    return "\n".join(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dofs", default="3k,21k,64k,250k")
    ap.add_argument("--cases", default="m224,free")
    ap.add_argument("--solvers", default="iterative,direct")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--hours", type=float, default=0.05)
    ap.add_argument("--mesh-dir", type=Path, default=ROOT / "results" / "meshes")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--timeout", type=float, default=7200.0, help="seconds per run")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--mesh", help=argparse.SUPPRESS)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--solver", help=argparse.SUPPRESS)
    ap.add_argument("--table", nargs="+", type=Path, metavar="FILE.json",
                    help="print the markdown table of earlier --out files and stop")
    a = ap.parse_args(argv)
    if a.table:
        print(table(a.table))
        return None
    if a.child:
        return child(a)
    unknown = sorted(set(a.solvers.split(",")) - set(SOLVERS))
    unknown += sorted(set(a.cases.split(",")) - set(CASES))
    if unknown:
        ap.error(f"unknown {', '.join(unknown)} (solvers: {', '.join(SOLVERS)}; cases: "
                 f"{', '.join(CASES)})")
    rows = []
    for label in a.dofs.split(","):
        mesh = mesh_for(label, a.mesh_dir)
        for case in a.cases.split(","):
            for ranks in (int(r) for r in a.ranks.split(",")):
                for solver in a.solvers.split(","):
                    cmd = [sys.executable, __file__, "--child", "--mesh", mesh, "--case", case,
                           "--solver", solver, "--hours", str(a.hours)]
                    if ranks > 1:
                        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-n",
                               str(ranks), *cmd]
                    try:
                        r = subprocess.run(cmd, capture_output=True, text=True,
                                           timeout=a.timeout, env=dict(os.environ))
                        lines = [ln[7:] for ln in r.stdout.splitlines()
                                 if ln.startswith("RESULT ")]
                        row = (json.loads(lines[-1]) if lines else
                               {"error": (r.stderr.strip().splitlines() or ["?"])[-1]})
                    except subprocess.TimeoutExpired:
                        row = {"error": f"stopped after {a.timeout:.0f} s"}
                    row.update(label=label, case=case, ranks=ranks, solver=solver)
                    rows.append(row)
                    print(json.dumps(row), flush=True)
                    if a.out:
                        a.out.parent.mkdir(parents=True, exist_ok=True)
                        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
