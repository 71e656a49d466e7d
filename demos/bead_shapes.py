"""The paper's 2.24 MPa bead in other shapes: the sphere, the oblate and the prolate spheroid
(aspect 2 and 1/2) and a finite cylinder as long as it is wide, all of the unit sphere's dry
volume, from the paper's near-dry start (J0 = 1.02), on axisymmetric and on 3-D meshes.

Run as::

    .venv/bin/python demos/bead_shapes.py [--out DIR] [--figures DIR] [--hours H] [--with-3d]

(default ``--out results/demos/bead_shapes``, ``--figures docs/figures``, ``--hours 20``).  Each
gel runs with the default numerics (serial); a case whose ``DIR/<case>/summary.json`` holds a
complete run to the end time is read back instead of run again.  The meshes are the
committed ``*-axisymmetric`` ones and, with ``--with-3d``, the ``*-octant`` ones
(meshes/README.md; the octants of the same solids, their axis of symmetry along z).  In 3-D
only the sphere's octant runs from the near-dry jump so far (215 s); the spheroid's octant
sat at its first step for over 6 minutes (docs/meshes.md).

It writes ``bead-shapes-stress.png``: the bath's normal true stress at the pole (where the
axis of symmetry leaves the bath) and at the equator against time, solid the axisymmetric
run, dashed the 3-D one; prints a table of those stresses at 0.1, 1, 5 and 20 h; and writes
it as ``DIR/bead_shapes.csv``.  The table in docs/meshes.md is its output.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import gelswell
from gelswell.model.presets import preset
from gelswell.results import SwellingResult
from gelswell.studies.plotting import pyplot, save

#: shape -> (axisymmetric mesh, 3-D mesh)
SHAPES = {
    "sphere": ("sphere-axisymmetric", "sphere-octant"),
    "oblate spheroid (aspect 2)": ("spheroid-2-axisymmetric", "spheroid-2-octant"),
    "prolate spheroid (aspect 1/2)": ("spheroid-0.5-axisymmetric", "spheroid-0.5-octant"),
    "finite cylinder (length = diameter)": ("finite-cylinder-axisymmetric",
                                            "finite-cylinder-octant"),
}
#: the series of the pole and the equator in each kind of mesh
POINTS = {"axisymmetric": ("stress_axis_Pa", "stress_equator_Pa"),
          "solid": ("stress_z_Pa", "stress_x_Pa")}
TABLE_HOURS = (0.1, 1.0, 5.0, 20.0)


def run(mesh: str, kind: str, out: Path, hours: float) -> SwellingResult:
    folder = out / mesh
    if (folder / "summary.json").exists():
        res = SwellingResult.load(folder)
        if res.complete and res.time_s[-1] / 3600.0 >= hours * (1 - 1e-9):
            return res
    p = preset("membrane-2.24MPa").with_values({"geometry.shape": kind, "geometry.mesh": mesh})
    start = time.perf_counter()
    res = gelswell.simulate(p, hours=hours, out_dir=folder)
    print(f"{mesh}: {time.perf_counter() - start:.0f} s, {res.stats['dofs']} dofs, "
          f"{res.stats['steps']} steps", flush=True)
    return res


def pole_equator(res: SwellingResult, kind: str, hours) -> tuple:
    """The pole's and the equator's stress (MPa) at ``hours``."""
    t = res.time_s / 3600.0
    return tuple(np.interp(hours, t, res.series[name]) / 1e6 for name in POINTS[kind])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/demos/bead_shapes"))
    ap.add_argument("--figures", type=Path, default=Path("docs/figures"))
    ap.add_argument("--hours", type=float, default=20.0)
    ap.add_argument("--with-3d", action="store_true", help="the 3-D octants too")
    a = ap.parse_args(argv)
    if not a.hours > 0:
        raise SystemExit(f"bead_shapes.py: --hours {a.hours!r} is not allowed: it must be "
                         "positive.")
    kinds = ("axisymmetric", "solid") if a.with_3d else ("axisymmetric",)
    runs = {}
    for shape, meshes in SHAPES.items():
        for kind, mesh in zip(("axisymmetric", "solid"), meshes):
            if kind in kinds:
                runs[shape, kind] = run(mesh, kind, a.out, a.hours)

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.4), sharey=True, constrained_layout=True)
    for (shape, kind), res in runs.items():
        t = res.time_s / 3600.0
        keep = t > 0
        colour = f"C{list(SHAPES).index(shape)}"
        for ax, name in zip(axes, POINTS[kind]):
            ax.plot(t[keep], res.series[name][keep] / 1e6, color=colour,
                    ls="-" if kind == "axisymmetric" else "--",
                    label=f"{shape}, {'axisymmetric' if kind == 'axisymmetric' else '3-D'}")
    for ax, where in zip(axes, ("pole", "equator")):
        ax.set_xscale("log")
        ax.set_xlabel("time (h)")
        ax.set_title(f"the bath's normal stress at the {where}")
    axes[0].set_ylabel("sigma_nn (MPa)")
    axes[1].legend(loc="lower left")
    a.figures.mkdir(parents=True, exist_ok=True)
    paths = save(fig, a.figures, "bead-shapes-stress", tight=False)

    hours = [h for h in TABLE_HOURS if h <= a.hours]
    head = ["shape", "mesh"] + [f"{w} {h:g} h (MPa)" for w in ("pole", "equator")
                                for h in hours]
    rows = []
    for (shape, kind), res in runs.items():
        pole, eq = pole_equator(res, kind, hours)
        rows.append([shape, "axisymmetric" if kind == "axisymmetric" else "3-D octant",
                     *(f"{x:.3f}" for x in pole), *(f"{x:.3f}" for x in eq)])
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "bead_shapes.csv").write_text(
        "\n".join(",".join(r) for r in [head, *rows]) + "\n")
    if a.with_3d:
        print("largest |axisymmetric - 3-D| from 0.1 h (MPa), pole and equator:")
        for shape in SHAPES:
            ax_, so = runs[shape, "axisymmetric"], runs[shape, "solid"]
            t = so.time_s[so.time_s / 3600.0 >= 0.1] / 3600.0
            d = [np.max(np.abs(np.array(pole_equator(ax_, "axisymmetric", t)[k])
                               - np.array(pole_equator(so, "solid", t)[k]))) for k in (0, 1)]
            print(f"  {shape}: {d[0]:.3f}, {d[1]:.3f}")
    print("figures: " + ", ".join(str(p) for p in paths))


if __name__ == "__main__":
    main()
