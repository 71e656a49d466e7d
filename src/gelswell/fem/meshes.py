"""gmsh meshes for the axisymmetric and solid shapes: found, checked and read (docs/meshes.md).

``geometry.mesh`` is a ``.msh`` file (gmsh's MSH 2.2 or 4.1 format, read by meshio: gmsh
itself is not needed) or the name of one in the project's ``meshes/`` folder
(``sphere-axisymmetric`` is ``meshes/sphere-axisymmetric.msh``).  Rank 0 reads it, checks it
(one sentence and exit 2 for what is wrong: a missing file, a file that is no mesh, a mesh of
the wrong dimension for the shape, missing or unknown physical groups, boundary facets in no
group); dolfinx distributes it over the ranks (:func:`gelswell.fem.compat.mesh_from_arrays`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gelswell.errors import ParameterError
from gelswell.fem import compat
from gelswell.geometry.meshed import BOUNDARIES
from gelswell.mpi import agree

#: the project's meshes (top-level meshes/ of a checkout)
MESH_DIR = Path(__file__).resolve().parents[3] / "meshes"
_CELLS = {2: ("triangle", "line"), 3: ("tetra", "triangle")}


def locate(name: str) -> Path:
    """The file of ``geometry.mesh``: a path, or a name in :data:`MESH_DIR`."""
    p = Path(name).expanduser()
    if p.is_file():
        return p
    for cand in (MESH_DIR / name, MESH_DIR / f"{name}.msh"):
        if cand.is_file():
            return cand
    known = sorted(q.stem for q in MESH_DIR.glob("*.msh")) if MESH_DIR.is_dir() else []
    hint = f" (the meshes in meshes/: {', '.join(known)})" if known else ""
    raise ParameterError(f"geometry.mesh = {name!r} is not allowed: there is no such file"
                         f"{hint}.")


def _boundary_facets(cells: np.ndarray, tdim: int) -> set:
    """The facets (sorted vertex tuples) that belong to one cell only."""
    from itertools import combinations
    count: dict = {}
    for c in cells:
        for f in combinations(sorted(c), tdim):
            count[f] = count.get(f, 0) + 1
    return {f for f, k in count.items() if k == 1}


def examine(path: Path, shape) -> dict:
    """Read and check the mesh file for ``shape`` (a MeshShape); returns the cells, points,
    facets, facet values and {boundary name: tag}.  Raises ParameterError."""
    import contextlib
    import io

    import meshio
    try:   # meshio prints (and may exit) on a file it cannot parse
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            m = meshio.read(str(path), file_format="gmsh")
    except (Exception, SystemExit) as exc:
        raise ParameterError(f"geometry.mesh = {str(path)!r} cannot be read as a gmsh mesh "
                             f"({type(exc).__name__}: {str(exc)[:80]}).") from None
    tdim = 3 if "tetra" in m.cells_dict else 2 if "triangle" in m.cells_dict else 0
    want = 2 if shape.gdim == 2 else 3
    if tdim != want:
        what = {0: "neither triangles nor tetrahedra", 2: "a 2-D mesh (triangles)",
                3: "a 3-D mesh (tetrahedra)"}[tdim]
        raise ParameterError(f"geometry.mesh = {str(path)!r} is {what}, but geometry.shape = "
                             f"{shape.name!r} needs " + ("a 2-D mesh of triangles in the "
                                                         "(r, z) plane." if want == 2 else
                                                         "a 3-D mesh of tetrahedra."))
    cell_t, facet_t = _CELLS[tdim]
    pts = np.asarray(m.points, dtype=float)
    if tdim == 2 and pts.shape[1] > 2 and np.ptp(pts[:, 2]) > 0:
        raise ParameterError(f"geometry.mesh = {str(path)!r} is not flat: an axisymmetric "
                             "mesh lies in the plane z = 0 (x = r, y = the axis).")
    pts = pts[:, :tdim]
    names = {n: int(t) for n, (t, d) in ((n, v[:2]) for n, v in m.field_data.items())
             if d == tdim - 1}
    phys = m.cell_data_dict.get("gmsh:physical", {})
    if facet_t not in m.cells_dict or facet_t not in phys or not names:
        raise ParameterError(f"geometry.mesh = {str(path)!r} has no named boundaries: give "
                             "its boundary " + ("curves" if tdim == 2 else "surfaces") +
                             " gmsh physical groups named as in docs/meshes.md (bath, "
                             "axis, symmetry_x/y/z, held_x/y/z, substrate).")
    unknown = sorted(set(names) - set(shape.allowed()))
    if unknown:
        raise ParameterError(f"geometry.mesh = {str(path)!r} has the boundary group(s) "
                             f"{', '.join(unknown)}, which a {shape.name} gel does not know: "
                             f"its boundaries are {', '.join(shape.allowed())}.")
    if "bath" not in names:
        raise ParameterError(f"geometry.mesh = {str(path)!r} has no physical group named "
                             "'bath' (the surface in contact with the solvent), so nothing "
                             "could swell.")
    cells = np.asarray(m.cells_dict[cell_t], dtype=np.int64)
    facets = np.asarray(m.cells_dict[facet_t], dtype=np.int64)
    values = np.asarray(phys[facet_t], dtype=np.int32)
    _check_cells(path, pts, cells, tdim)
    if tdim == 2 and pts[:, 0].min() < -1e-12:
        raise ParameterError(f"geometry.mesh = {str(path)!r} reaches x = r < 0: an "
                             "axisymmetric mesh lies at r = x >= 0.")
    _check_scale(path, pts, facets[values == names["bath"]])
    known = {tuple(sorted(f)) for f, v in zip(facets, values) if v in names.values()}
    missing = _boundary_facets(cells, tdim) - known
    if missing:
        raise ParameterError(f"geometry.mesh = {str(path)!r}: {len(missing)} boundary facet(s) "
                             "belong to no named boundary group; every boundary facet needs "
                             "one of " + ", ".join(shape.allowed()) + ".")
    return {"points": pts, "cells": cells, "facets": facets, "values": values,
            "names": names, "tdim": tdim, "cell_type": cell_t, "facet_type": facet_t}


#: a bath farther from the origin than this (or nearer, its inverse) in units of a mesh's
#: length unit, geometry.a, is refused as a mesh drawn in other units
SCALE_LIMIT = 100.0


def _check_scale(path: Path, pts: np.ndarray, bath: np.ndarray) -> None:
    """A mesh is drawn in units of geometry.a (the committed ones: the unit sphere's size);
    one whose bath lies at 1000 (a sphere in millimetres) failed in Newton at t = 0 with
    advice about the time step."""
    if bath.size == 0:
        return
    reach = float(np.max(np.linalg.norm(pts[np.unique(bath)], axis=1)))
    if not 1.0 / SCALE_LIMIT <= reach <= SCALE_LIMIT:
        raise ParameterError(
            f"geometry.mesh = {str(path)!r} has its bath up to {reach:.4g} from the origin, "
            "but a mesh is drawn in units of geometry.a (the dry size; the committed sphere "
            f"has its bath at 1): rescale it by 1/{reach:.4g} (for a mesh in other units) and "
            "set geometry.a to the size it stands for.")


def _check_cells(path: Path, pts: np.ndarray, cells: np.ndarray, tdim: int) -> None:
    """Refuse non-finite coordinates and degenerate cells (zero area or volume: no discrete
    solution exists on them; before 0.4 such a mesh computed and ended in exit 3)."""
    if not np.all(np.isfinite(pts)):
        raise ParameterError(f"geometry.mesh = {str(path)!r} has non-finite point "
                             "coordinates.")
    if cells.size == 0:
        raise ParameterError(f"geometry.mesh = {str(path)!r} has no cells.")
    if cells.min() < 0 or cells.max() >= len(pts):
        raise ParameterError(f"geometry.mesh = {str(path)!r} has cells whose vertices are not "
                             "among its points.")
    edges = pts[cells[:, 1:]] - pts[cells[:, :1]]            # (cells, tdim, tdim)
    measure = np.abs(np.linalg.det(edges)) / (2.0 if tdim == 2 else 6.0)
    scale = float(np.median(measure))
    bad = np.nonzero(measure <= 1e-10 * scale)[0]
    if bad.size:
        i = int(bad[0])
        where = ", ".join(f"{x:.4g}" for x in pts[cells[i]].mean(axis=0))
        what = "area" if tdim == 2 else "volume"
        raise ParameterError(
            f"geometry.mesh = {str(path)!r} has {bad.size} degenerate cell(s) of zero {what} "
            f"(the first, cell {i}, at ({where})): the gel cannot be solved on them; repair "
            "the mesh (e.g. gmsh -optimize_netgen, or a coarser size there).")


def read(comm, name: str, shape):
    """(mesh, facet tags, {boundary name: tag}) of ``geometry.mesh = name`` on ``comm``."""
    message, data = None, None
    if comm.rank == 0:
        try:
            data = examine(locate(name), shape)
        except ParameterError as exc:
            message = str(exc)
    message = agree(message, comm)
    if message:
        raise ParameterError(message)
    head = comm.bcast(None if data is None else
                      (data["names"], data["tdim"], data["cell_type"]), root=0)
    names, tdim, cell_t = head
    if comm.rank != 0:
        data = {"points": np.zeros((0, tdim)), "cells": np.zeros((0, tdim + 1), np.int64),
                "facets": np.zeros((0, tdim), np.int64), "values": np.zeros(0, np.int32)}
    msh, tags = compat.mesh_from_arrays(comm, _DOLFINX_CELL[cell_t], data["points"],
                                        data["cells"], data["facets"], data["values"])
    return msh, tags, names


_DOLFINX_CELL = {"triangle": "triangle", "tetra": "tetrahedron"}


__all__ = ["BOUNDARIES", "MESH_DIR", "locate", "examine", "read"]
