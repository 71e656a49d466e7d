"""Wall time against degrees of freedom of the 3-D octant (docs/performance.md): the same
short run (membrane-2.24MPa preswollen to J0 = 2, 1 h, adaptive steps) on the octant
meshes, serial or under MPI, with one of the linear solvers (through the gelswell_ PETSc
options):

- ``direct`` (the default of mesh runs): GMRES preconditioned by MUMPS's LU of the Jacobian,
  refactorised every 3rd Newton iteration (fem/snes.py MESH_OPTIONS);
- ``direct-fresh``: MUMPS's LU of every Jacobian (``ksp_type preonly``; 0.3.0's mesh default);
- ``iterative``: GMRES preconditioned by block Jacobi / ILU(0) per rank;
- ``block``: FGMRES preconditioned by the fixed-stress block preconditioner, algebraic
  multigrid on the displacement and on the chemical potential (fem/blockpc.py).

    .venv/bin/python benchmarks/mesh_scaling.py [--solver direct,block,...] [--meshes M,...]
    mpirun -n 2 .venv/bin/python benchmarks/mesh_scaling.py ...

prints one JSON line per mesh and solver (rank 0; the solvers of one mesh one after the
other, so that their ratio comes from one run): dofs, ranks, wall time, steps, Newton and
linear iterations and the final stretch (the runs of one mesh must agree whatever the solver
and the ranks).
"""
from __future__ import annotations

import argparse
import json
import time

from mpi4py import MPI

from gelswell.fem.blockpc import PYTHON_TYPE
from gelswell.fem.solver import solve
from gelswell.model import timescale
from gelswell.model.presets import preset

MESHES = ("sphere-octant-coarse", "sphere-octant", "sphere-octant-fine")
SOLVERS = {"direct": None, "direct-fresh": {"ksp_type": "preonly"},
           "iterative": {"ksp_type": "gmres", "pc_type": "bjacobi", "sub_pc_type": "ilu",
                         "ksp_rtol": "1e-10", "ksp_atol": "1e-14", "ksp_max_it": "2000"},
           "block": {"pc_type": "python", "pc_python_type": PYTHON_TYPE}}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solver", default="direct",
                    help="comma-separated, of: " + ", ".join(SOLVERS))
    ap.add_argument("--meshes", default=",".join(MESHES))
    ap.add_argument("--hours", type=float, default=1.0)
    a = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    solvers = a.solver.split(",")
    unknown = sorted(set(solvers) - set(SOLVERS))
    if unknown:
        ap.error(f"unknown solver {', '.join(unknown)} (choose from {', '.join(SOLVERS)})")
    for mesh, solver in ((m, s) for m in a.meshes.split(",") for s in solvers):
        p = preset("membrane-2.24MPa").with_values(
            {"material.J0": 2.0, "geometry.shape": "solid", "geometry.mesh": mesh})
        spt = timescale.time_unit_s(p)
        opts = SOLVERS[solver]
        comm.barrier()
        t = time.perf_counter()
        res = solve(p, 3600 * a.hours / spt, seconds_per_tau=spt, comm=comm, xdmf=False,
                    petsc_options=opts)
        wall = time.perf_counter() - t
        if comm.rank == 0:
            print(json.dumps({"mesh": mesh, "dofs": res.stats["dofs"], "ranks": comm.size,
                              "solver": solver, "wall_s": round(wall, 2),
                              "steps": res.stats["steps"],
                              "newton": res.stats["newton_iterations"],
                              "linear": res.stats.get("linear_iterations"),
                              "final_stretch": res.final_stretch}), flush=True)


if __name__ == "__main__":
    main()
