"""Your own geometry, from a gmsh script to a run and its fields: a gel dome bonded to a
rigid substrate (a soft actuator's shape), axisymmetric.

Run as (serially or under MPI; the outputs are the same)::

    .venv/bin/python demos/own_mesh.py [outdir]                 # default results/own_mesh
    mpirun -n 2 .venv/bin/python demos/own_mesh.py [outdir]

It needs gmsh's Python module (Debian: ``apt-get install python3-gmsh``, or ``make meshes``).
The steps, each one a user repeats for a shape of their own (docs/meshes.md, "Your own
mesh"):

1. the geometry in gmsh, in units of the dry radius ``geometry.a``, the axisymmetric plane
   x = r >= 0, y = z, with the physical names gelswell reads: ``gel`` for the domain and
   ``bath``, ``axis``, ``substrate`` (here) for every piece of the boundary;
2. ``meshes/generate.py check`` on the file: topology and names;
3. the run, with ``geometry.shape = axisymmetric`` and ``geometry.mesh`` = the file;
4. the fields, read back with ``gelswell.read_fields`` and plotted.
"""
import subprocess
import sys
from pathlib import Path

import numpy as np

import gelswell

ROOT = Path(__file__).resolve().parent.parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results") / "own_mesh"


def dome_mesh(path: Path, radius: float = 1.0, bath_size: float = 0.03,
              size: float = 0.1) -> None:
    """The user's gmsh script: the meridian section of a hemispherical dome r^2 + z^2 <= 1,
    z >= 0, bonded to the substrate z = 0, graded from ``bath_size`` at the free surface."""
    import gmsh
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("dome")
        geo = gmsh.model.geo
        centre = geo.addPoint(0, 0, 0)
        rim = geo.addPoint(radius, 0, 0)
        top = geo.addPoint(0, radius, 0)
        bottom = geo.addLine(centre, rim)                    # on the substrate
        arc = geo.addCircleArc(rim, centre, top)             # the free surface: the bath
        axis = geo.addLine(top, centre)                      # r = 0
        surface = geo.addPlaneSurface([geo.addCurveLoop([bottom, arc, axis])])
        geo.synchronize()
        for name, dim, tags in (("gel", 2, [surface]), ("bath", 1, [arc]),
                                ("axis", 1, [axis]), ("substrate", 1, [bottom])):
            gmsh.model.setPhysicalName(dim, gmsh.model.addPhysicalGroup(dim, tags), name)
        # finer at the bath, where the swelling front starts
        dist = gmsh.model.mesh.field.add("Distance")
        gmsh.model.mesh.field.setNumbers(dist, "CurvesList", [arc])
        thr = gmsh.model.mesh.field.add("Threshold")
        for key, value in (("InField", dist), ("SizeMin", bath_size), ("SizeMax", size),
                           ("DistMin", 0.0), ("DistMax", 0.5)):
            gmsh.model.mesh.field.setNumber(thr, key, value)
        gmsh.model.mesh.field.setAsBackgroundMesh(thr)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.SaveAll", 0)             # the physical groups only
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def rank() -> int:
    from mpi4py import MPI
    return MPI.COMM_WORLD.rank


# %% 1-2. The mesh (on one rank) and its check
out.mkdir(parents=True, exist_ok=True)
mesh = out / "dome.msh"
if rank() == 0:
    dome_mesh(mesh)
    check = subprocess.run([sys.executable, str(ROOT / "meshes" / "generate.py"), "check",
                            str(mesh)], capture_output=True, text=True)
    print(check.stdout.splitlines()[0])
    if check.returncode != 0:
        raise SystemExit(check.stdout)
from mpi4py import MPI  # noqa: E402

MPI.COMM_WORLD.Barrier()

# %% 3. The run: a preswollen gel (J0 = 20; from a near-dry start the free surface creases,
# docs/stability.md), 15 h
params = gelswell.preset("free").with_values(
    {"material.J0": 20.0, "geometry.shape": "axisymmetric", "geometry.mesh": str(mesh)},
    name="dome")
res = gelswell.simulate(params, solver="fem", hours=15, out_dir=out / "run")

# %% 4. The fields
if res is not None:
    res.save(out / "run")
    worst = res.stats["surface_stretch_ratio_max"]
    print(f"final stretch at 15 h {res.final_stretch:.6f}; largest surface stretch ratio "
          f"{worst['value']:.3f} at {worst['time_h']:.3g} h")
    for w in res.warnings:
        print(f"warning: {w}")
    fields = gelswell.read_fields(out / "run")
    x, tri = fields.points[:, :2], fields.cells[0].data
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    times = [fields.time_h[np.argmin(np.abs(fields.time_h - 0.5))], fields.time_h[-1]]
    fig, axes = plt.subplots(1, 2, figsize=(7.5, 3.2), constrained_layout=True)
    for ax, t in zip(axes, times):
        J = fields.at("J", t)
        u = fields.at("displacement", t)[:, :2]
        im = ax.tripcolor(x[:, 0] + u[:, 0], x[:, 1] + u[:, 1], tri, np.ravel(J),
                          shading="gouraud")
        ax.set_aspect("equal")
        ax.set_title(f"J at {t:.3g} h (swollen shape)")
        ax.set_xlabel("r / a")
        ax.set_ylabel("z / a")
        fig.colorbar(im, ax=ax)
    fig.savefig(out / "dome_J.png", dpi=130)
    print(f"fields: {', '.join(fields.names)} at {len(fields.time_h)} times; figure "
          f"{out / 'dome_J.png'}")
