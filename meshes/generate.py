"""Generate and check the gmsh meshes of the gelswell axisymmetric (2-D) and 3-D solvers.

Each shape has one function that builds its geometry with the gmsh Python API, tags the
physical groups by name, grades the element size from ``bath_size`` at the bath surface to
``size`` in the interior, and writes linear elements as MSH 4.1 ASCII with only the physical
entities.  Lengths are in units of the dry radius a = 1.  2-D axisymmetric meshes lie in the
(x, y) plane with x = r >= 0 and y = z (the axis is x = 0).

Physical names: ``gel`` (the domain), and on the boundary ``bath``, ``axis`` (2-D only),
``symmetry_x``, ``symmetry_y``, ``symmetry_z`` (in 2-D the equatorial line y = 0),
``held_z`` and ``substrate``.  Every boundary facet belongs to exactly one group.

Usage::

    python3 meshes/generate.py SHAPE [--size H] [--bath-size H] [--aspect A] [--length L]
        [--radius R] [--half-length L] --out P
    python3 meshes/generate.py SHAPE --dofs N --out P   # a mesh of about N solver dofs
    python3 meshes/generate.py all      # regenerate every committed mesh (needs gmsh)
    python3 meshes/generate.py check    # check the committed meshes (needs only meshio)
    python3 meshes/generate.py check my.msh [--shape disc]   # a mesh of your own

``check`` of a file of one's own checks its topology and groups (names, dimensions, every
boundary facet in exactly one group, the symmetry planes and the axis on their planes); its
bath surface is checked against a shape only when ``--shape`` names one.
"""

from __future__ import annotations

import argparse
import inspect
import io
import sys
import time
from contextlib import contextmanager, redirect_stdout
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

#: distance from the bath (in units of a) over which the element size grows from bath_size
#: to size
GRADE_WIDTH = 0.5

#: the physical groups each shape writes (besides ``gel``)
SHAPE_GROUPS = {
    "sphere-axisymmetric": ("bath", "axis", "symmetry_z"),
    "sphere-octant": ("bath", "symmetry_x", "symmetry_y", "symmetry_z"),
    "spheroid-axisymmetric": ("bath", "axis", "symmetry_z"),
    "cylinder-axisymmetric": ("bath", "axis", "symmetry_z", "held_z"),
    "cube-octant": ("bath", "symmetry_x", "symmetry_y", "symmetry_z"),
    "disc-axisymmetric": ("bath", "axis", "substrate"),
    "finite-cylinder-axisymmetric": ("bath", "axis", "symmetry_z"),
    "spheroid-octant": ("bath", "symmetry_x", "symmetry_y", "symmetry_z"),
    "finite-cylinder-octant": ("bath", "symmetry_x", "symmetry_y", "symmetry_z"),
}
SHAPE_DIM = {name: 2 if name.endswith("-axisymmetric") else 3 for name in SHAPE_GROUPS}
BOUNDARY_NAMES = ("bath", "axis", "symmetry_x", "symmetry_y", "symmetry_z", "held_z",
                  "substrate")

#: the committed meshes: file stem -> (shape, parameters of the shape's function)
COMMITTED = {
    "sphere-axisymmetric-coarse": ("sphere-axisymmetric", {"size": 0.12, "bath_size": 0.035}),
    "sphere-axisymmetric": ("sphere-axisymmetric", {"size": 0.06, "bath_size": 0.017}),
    "sphere-axisymmetric-fine": ("sphere-axisymmetric", {"size": 0.03, "bath_size": 0.004,
                                                         "grade_width": 0.25}),
    "sphere-octant-coarse": ("sphere-octant", {"size": 0.525, "bath_size": 0.15}),
    "sphere-octant": ("sphere-octant", {"size": 0.21, "bath_size": 0.06}),
    "sphere-octant-fine": ("sphere-octant", {"size": 0.133, "bath_size": 0.038}),
    "spheroid-2-axisymmetric": ("spheroid-axisymmetric",
                                {"aspect": 2.0, "size": 0.06, "bath_size": 0.017}),
    "cylinder-axisymmetric": ("cylinder-axisymmetric",
                              {"length": 4.0, "size": 0.11, "bath_size": 0.033}),
    "cube-octant-coarse": ("cube-octant", {"size": 0.7, "bath_size": 0.2}),
    "disc-axisymmetric": ("disc-axisymmetric", {"radius": 2.0, "thickness": 0.5, "size": 0.1,
                                                "bath_size": 0.03}),
    # the paper's bead in other shapes of the unit sphere's dry volume (docs/meshes.md)
    "spheroid-0.5-axisymmetric": ("spheroid-axisymmetric",
                                  {"aspect": 0.5, "size": 0.06, "bath_size": 0.017}),
    "finite-cylinder-axisymmetric": ("finite-cylinder-axisymmetric",
                                     {"size": 0.06, "bath_size": 0.017}),
    "spheroid-2-octant": ("spheroid-octant", {"aspect": 2.0, "size": 0.21, "bath_size": 0.06}),
    "spheroid-0.5-octant": ("spheroid-octant", {"aspect": 0.5, "size": 0.21, "bath_size": 0.06}),
    "finite-cylinder-octant": ("finite-cylinder-octant", {"size": 0.21, "bath_size": 0.06}),
}


# --------------------------------------------------------------------------- gmsh helpers

@contextmanager
def _gmsh_model(name: str, verbose: bool = False):
    """A fresh gmsh session with the deterministic, field-driven meshing options."""
    import gmsh

    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        for option, value in (
            ("General.RandomSeed", 1),  # not in gmsh 4.8: skipped there
            ("Mesh.RandomSeed", 1),
            ("General.NumThreads", 1),
            ("Mesh.Algorithm", 6),  # Frontal-Delaunay (2-D and the 3-D surfaces)
            ("Mesh.Algorithm3D", 1),  # Delaunay
            ("Mesh.ElementOrder", 1),
            ("Mesh.MeshSizeFromPoints", 0),
            ("Mesh.MeshSizeFromCurvature", 0),
            ("Mesh.MeshSizeExtendFromBoundary", 0),
            ("Mesh.MshFileVersion", 4.1),
            ("Mesh.Binary", 0),
            ("Mesh.SaveAll", 0),
        ):
            try:
                gmsh.option.setNumber(option, value)
            except Exception:  # an option this gmsh version does not have
                pass
        gmsh.model.add(name)
        yield gmsh
    finally:
        gmsh.finalize()


def _tag_groups(gmsh, dim: int, domain: list[int], boundary: dict[str, list[int]]) -> None:
    """Physical groups by name: ``gel`` on the domain entities, then the boundary groups."""
    tag = gmsh.model.addPhysicalGroup(dim, domain)
    gmsh.model.setPhysicalName(dim, tag, "gel")
    for name, entities in boundary.items():
        tag = gmsh.model.addPhysicalGroup(dim - 1, entities)
        gmsh.model.setPhysicalName(dim - 1, tag, name)


def _grade(gmsh, dim: int, bath: list[int], size: float, bath_size: float,
           grade_width: float) -> None:
    """Size bath_size on the bath entities, growing linearly to size over grade_width."""
    field = gmsh.model.mesh.field
    dist = field.add("Distance")
    field.setNumbers(dist, "CurvesList" if dim == 2 else "SurfacesList", bath)
    # curves: points per curve; surfaces (gmsh 4.8): an n x n sampling in parameter space
    field.setNumber(dist, "NumPointsPerCurve", 400 if dim == 2 else 200)
    thr = field.add("Threshold")
    field.setNumber(thr, "InField", dist)
    field.setNumber(thr, "SizeMin", bath_size)
    field.setNumber(thr, "SizeMax", size)
    field.setNumber(thr, "DistMin", 0.0)
    field.setNumber(thr, "DistMax", grade_width)
    field.setAsBackgroundMesh(thr)


def _mesh_and_write(gmsh, dim: int, out: Path) -> dict:
    """Mesh, write out (MSH 4.1 ASCII, physical entities only); return the P2 x P1 counts."""
    gmsh.model.mesh.generate(dim)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    gmsh.write(str(out))
    cells = []
    for etype, _, nodes in zip(*gmsh.model.mesh.getElements(dim)):
        nvert = gmsh.model.mesh.getElementProperties(etype)[3]
        cells.append(np.asarray(nodes, dtype=np.int64).reshape(-1, nvert))
    return mesh_counts(np.concatenate(cells), dim)


def _classify_planar_faces(gmsh, dim: int, entities: list[int], tol: float = 1e-6) -> dict:
    """Boundary entities of dimension dim - 1 sorted by the coordinate plane they lie on.

    Those on x = 0, y = 0, z = 0 go to symmetry_x, symmetry_y, symmetry_z; the rest to bath.
    (OCC enlarges bounding boxes by its tolerance, 1e-7: hence tol = 1e-6.)
    """
    groups: dict[str, list[int]] = {"bath": [], "symmetry_x": [], "symmetry_y": [],
                                    "symmetry_z": []}
    for _, tag in gmsh.model.getBoundary([(dim, e) for e in entities], oriented=False):
        box = gmsh.model.getBoundingBox(dim - 1, tag)
        lo, hi = box[:3], box[3:]
        for axis, name in enumerate(("symmetry_x", "symmetry_y", "symmetry_z")):
            if (abs(lo[axis]) < tol and abs(hi[axis]) < tol) or _on_plane(gmsh, dim - 1, tag,
                                                                          axis, tol):
                groups[name].append(tag)
                break
        else:
            groups["bath"].append(tag)
    return groups


def _on_plane(gmsh, dim: int, tag: int, axis: int, tol: float) -> bool:
    """Whether the entity lies on the plane x_axis = 0, from points sampled over its
    parametric domain (a dilated or spline face's bounding box is loose)."""
    lo, hi = gmsh.model.getParametrizationBounds(dim, tag)
    grids = [np.linspace(a, b, 5) for a, b in zip(lo, hi)]
    params = np.array(np.meshgrid(*grids)).reshape(len(grids), -1).T.ravel()
    xyz = np.asarray(gmsh.model.getValue(dim, tag, params)).reshape(-1, 3)
    return bool(np.all(np.abs(xyz[:, axis]) < 1e3 * tol))


def _rectangle(out, name: str, width: float, height: float, groups: dict, size: float,
               bath_size: float, grade_width: float, verbose: bool) -> dict:
    """The 2-D mesh of the rectangle 0 <= x <= width, 0 <= y <= height; ``groups``: physical
    name -> its sides (0 the bottom y = 0, 1 the right x = width, 2 the top, 3 the left
    x = 0, the axis); graded toward the ``bath`` sides."""
    with _gmsh_model(name, verbose) as gmsh:
        geo = gmsh.model.geo
        p = [geo.addPoint(x, y, 0) for x, y in ((0, 0), (width, 0), (width, height),
                                                (0, height))]
        sides = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
        surface = geo.addPlaneSurface([geo.addCurveLoop(sides)])
        geo.synchronize()
        _tag_groups(gmsh, 2, [surface],
                    {group: [sides[i] for i in which] for group, which in groups.items()})
        _grade(gmsh, 2, [sides[i] for i in groups["bath"]], size, bath_size, grade_width)
        return _mesh_and_write(gmsh, 2, out)


def _octant_of(gmsh, solid: int, extent, out, size: float, bath_size: float,
               grade_width: float) -> dict:
    """The octant x, y, z >= 0 of the OCC volume ``solid`` (cut by a box of ``extent``, a
    length or three, larger than the solid: no tangent faces), meshed by :func:`_octant`."""
    occ = gmsh.model.occ
    ex = (extent,) * 3 if isinstance(extent, (int, float)) else tuple(extent)
    box = occ.addBox(0, 0, 0, *ex)
    result, _ = occ.intersect([(3, solid)], [(3, box)])
    occ.synchronize()
    return _octant(gmsh, [tag for dim, tag in result if dim == 3], out, size, bath_size,
                   grade_width)


def _octant(gmsh, volumes: list, out, size: float, bath_size: float,
            grade_width: float) -> dict:
    """The 3-D mesh of ``volumes``: its faces on x, y, z = 0 the symmetry groups, the rest
    the bath, graded toward it."""
    groups = _classify_planar_faces(gmsh, 3, volumes)
    _tag_groups(gmsh, 3, volumes, groups)
    _grade(gmsh, 3, groups["bath"], size, bath_size, grade_width)
    return _mesh_and_write(gmsh, 3, out)


# --------------------------------------------------------------------------- the shapes

def sphere_axisymmetric(out, size: float = 0.06, bath_size: float = 0.017,
                        grade_width: float = GRADE_WIDTH, verbose: bool = False) -> dict:
    """Quarter disc r^2 + z^2 <= 1, r, z >= 0: gel, bath (the arc), axis, symmetry_z."""
    return spheroid_axisymmetric(out, aspect=1.0, size=size, bath_size=bath_size,
                                 grade_width=grade_width, verbose=verbose)


def spheroid_axisymmetric(out, aspect: float = 2.0, size: float = 0.06,
                          bath_size: float = 0.017, equatorial: float | None = None,
                          grade_width: float = GRADE_WIDTH, verbose: bool = False) -> dict:
    """Quarter meridian section of a spheroid, aspect = equatorial / polar semi-axis.

    By default of the volume of the unit sphere: equatorial b = aspect^(1/3), polar
    c = aspect^(-2/3); with ``equatorial`` given, b = equatorial and c = b / aspect.
    Groups gel, bath (the exact ellipse arc), axis (x = 0), symmetry_z (y = 0).
    """
    b = aspect ** (1.0 / 3.0) if equatorial is None else float(equatorial)
    c = b / aspect
    with _gmsh_model("spheroid-axisymmetric", verbose) as gmsh:
        geo = gmsh.model.geo
        centre = geo.addPoint(0, 0, 0)
        equator = geo.addPoint(b, 0, 0)
        pole = geo.addPoint(0, c, 0)
        if abs(b - c) <= 1e-12 * b:
            arc = geo.addCircleArc(equator, centre, pole)
        else:  # the third point lies on the major axis
            arc = geo.addEllipseArc(equator, centre, equator if b > c else pole, pole)
        axis = geo.addLine(pole, centre)
        sym = geo.addLine(centre, equator)
        surface = geo.addPlaneSurface([geo.addCurveLoop([sym, arc, axis])])
        geo.synchronize()
        _tag_groups(gmsh, 2, [surface], {"bath": [arc], "axis": [axis], "symmetry_z": [sym]})
        _grade(gmsh, 2, [arc], size, bath_size, grade_width)
        return _mesh_and_write(gmsh, 2, out)


def cylinder_axisymmetric(out, length: float = 4.0, size: float = 0.11, bath_size: float = 0.033,
                          grade_width: float = GRADE_WIDTH, verbose: bool = False) -> dict:
    """Rectangle 0 <= x <= 1, 0 <= y <= length: a finite cylinder of radius 1, half-length L.

    Groups gel, bath (x = 1), axis (x = 0), symmetry_z (y = 0), held_z (the end y = L);
    graded toward the bath only.
    """
    return _rectangle(out, "cylinder-axisymmetric", 1.0, length,
                      {"bath": [1], "axis": [3], "symmetry_z": [0], "held_z": [2]},
                      size, bath_size, grade_width, verbose)


def sphere_octant(out, size: float = 0.21, bath_size: float = 0.06,
                  grade_width: float = GRADE_WIDTH, verbose: bool = False) -> dict:
    """The octant x, y, z >= 0 of the unit ball: gel, bath, symmetry_x, _y, _z."""
    with _gmsh_model("sphere-octant", verbose) as gmsh:
        occ = gmsh.model.occ
        ball = occ.addSphere(0, 0, 0, 1)
        return _octant_of(gmsh, ball, 2.0, out, size, bath_size, grade_width)


def cube_octant(out, size: float = 0.7, bath_size: float = 0.2,
                grade_width: float = GRADE_WIDTH, verbose: bool = False) -> dict:
    """The octant [0, 1]^3 of the cube [-1, 1]^3: gel, bath (x, y, z = 1), symmetry_x, _y, _z."""
    with _gmsh_model("cube-octant", verbose) as gmsh:
        volume = gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1)
        gmsh.model.occ.synchronize()
        return _octant(gmsh, [volume], out, size, bath_size, grade_width)


def disc_axisymmetric(out, radius: float = 2.0, thickness: float = 0.5, size: float = 0.1,
                      bath_size: float = 0.03, grade_width: float = GRADE_WIDTH,
                      verbose: bool = False) -> dict:
    """A disc bonded to a rigid substrate (the classic creasing geometry): the rectangle
    0 <= x <= radius, 0 <= y <= thickness.  Groups gel, substrate (y = 0), axis (x = 0) and
    bath (the top face y = thickness and the rim x = radius); graded toward the bath.  With a
    large radius over thickness its centre is the bonded layer of the 1-D ``slab`` (dry
    thickness = ``geometry.a`` times ``thickness``)."""
    return _rectangle(out, "disc-axisymmetric", radius, thickness,
                      {"bath": [1, 2], "axis": [3], "substrate": [0]},
                      size, bath_size, grade_width, verbose)


def finite_cylinder_axisymmetric(out, radius: float = (2.0 / 3.0) ** (1.0 / 3.0),
                                 half_length: float | None = None, size: float = 0.06,
                                 bath_size: float = 0.017, grade_width: float = GRADE_WIDTH,
                                 verbose: bool = False) -> dict:
    """A finite cylinder all in the bath (side and end face), the quarter meridian
    0 <= x <= radius, 0 <= y <= half_length (default: the radius, a cylinder as long as it is
    wide; the default radius (2/3)^(1/3) gives the unit sphere's volume).  Groups gel, bath
    (the side x = radius and the end y = half_length), axis (x = 0), symmetry_z (y = 0)."""
    L = radius if half_length is None else float(half_length)
    return _rectangle(out, "finite-cylinder-axisymmetric", radius, L,
                      {"bath": [1, 2], "axis": [3], "symmetry_z": [0]},
                      size, bath_size, grade_width, verbose)


def spheroid_octant(out, aspect: float = 2.0, size: float = 0.21, bath_size: float = 0.06,
                    grade_width: float = GRADE_WIDTH, verbose: bool = False) -> dict:
    """The octant x, y, z >= 0 of the spheroid of the unit sphere's volume with its axis of
    symmetry along z, aspect = equatorial / polar semi-axis (b = aspect^(1/3) along x and y,
    c = b / aspect along z): gel, bath, symmetry_x, _y, _z (the 3-D twin of
    :func:`spheroid_axisymmetric`, whose y is this z)."""
    b = aspect ** (1.0 / 3.0)
    c = b / aspect
    with _gmsh_model("spheroid-octant", verbose) as gmsh:
        occ = gmsh.model.occ
        ball = occ.addSphere(0, 0, 0, 1)
        occ.dilate([(3, ball)], 0, 0, 0, b, b, c)
        return _octant_of(gmsh, ball, 2 * max(b, c), out, size, bath_size, grade_width)


def finite_cylinder_octant(out, radius: float = (2.0 / 3.0) ** (1.0 / 3.0),
                           half_length: float | None = None, size: float = 0.21,
                           bath_size: float = 0.06, grade_width: float = GRADE_WIDTH,
                           verbose: bool = False) -> dict:
    """The octant of :func:`finite_cylinder_axisymmetric`'s cylinder, its axis along z:
    gel, bath (the side and the end z = half_length), symmetry_x, _y, _z."""
    L = radius if half_length is None else float(half_length)
    with _gmsh_model("finite-cylinder-octant", verbose) as gmsh:
        occ = gmsh.model.occ
        cyl = occ.addCylinder(0, 0, 0, 0, 0, L, radius)
        return _octant_of(gmsh, cyl, (2 * radius, 2 * radius, 2 * L), out, size, bath_size,
                          grade_width)


SHAPES = {
    "sphere-axisymmetric": sphere_axisymmetric,
    "sphere-octant": sphere_octant,
    "spheroid-axisymmetric": spheroid_axisymmetric,
    "cylinder-axisymmetric": cylinder_axisymmetric,
    "cube-octant": cube_octant,
    "disc-axisymmetric": disc_axisymmetric,
    "finite-cylinder-axisymmetric": finite_cylinder_axisymmetric,
    "spheroid-octant": spheroid_octant,
    "finite-cylinder-octant": finite_cylinder_octant,
}


# --------------------------------------------------------------------------- counting

def _edges(cells: np.ndarray) -> np.ndarray:
    """The unique edges (sorted vertex pairs) of simplex cells given as an (n, k) array."""
    k = cells.shape[1]
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    edges = np.concatenate([cells[:, [i, j]] for i, j in pairs])
    return np.unique(np.sort(edges, axis=1), axis=0)


def mesh_counts(cells: np.ndarray, dim: int) -> dict:
    """Vertices, cells, edges and the dofs of the P2 (vector) x P1 (scalar) mixed space."""
    vertices = len(np.unique(cells))
    edges = len(_edges(cells))
    return {"vertices": vertices, "cells": len(cells), "edges": edges,
            "dofs": dim * (vertices + edges) + vertices,
            "solver_dofs": dim * (vertices + edges) + 2 * vertices}


#: --dofs: the relative tolerance on the solver's dof count
DOFS_RTOL = 0.03


def sized(shape: str, out, dofs: int, params: dict, verbose: bool = False) -> dict:
    """A mesh of ``shape`` with about ``dofs`` solver dofs (P2 vector x P1 mu x P1 p, the
    space of a mesh run; within :data:`DOFS_RTOL`): the committed mesh's ratio of bath_size
    to size is kept (unless given) and both are scaled together, by a secant iteration on
    log(dofs) against log(size) (gmsh's counts are not exactly a power of the size)."""
    fn = SHAPES[shape]
    defaults = {k: v.default for k, v in inspect.signature(fn).parameters.items()
                if v.default is not inspect.Parameter.empty}
    size0 = params.pop("size", defaults["size"])
    ratio = params.pop("bath_size", defaults["bath_size"] * size0 / defaults["size"]) / size0
    dim = SHAPE_DIM[shape]
    slope = -2.5 if dim == 3 else -1.8    # d log(dofs) / d log(size), first guess
    h, last = size0, None
    for _ in range(12):
        counts = fn(out, size=h, bath_size=ratio * h, verbose=verbose, **params)
        n = counts["solver_dofs"]
        if abs(n / dofs - 1.0) <= DOFS_RTOL:
            break
        if last is not None and abs(np.log(n / last[1])) > 1e-3:
            slope = np.log(n / last[1]) / np.log(h / last[0])
        last = (h, n)
        h = h * np.exp(np.log(dofs / n) / slope)
    else:
        raise SystemExit(f"--dofs {dofs}: no size found within {DOFS_RTOL:.0%} (last {n})")
    counts.update(size=h, bath_size=ratio * h)
    return counts


# --------------------------------------------------------------------------- checking

def _bath_residual(shape: str, params: dict, x: np.ndarray) -> np.ndarray:
    """How far the nodes x lie from the shape's bath surface (0 on it)."""
    r = np.linalg.norm(x, axis=1)
    if shape in ("sphere-axisymmetric", "sphere-octant"):
        return r - 1.0
    if shape == "spheroid-axisymmetric":
        aspect = params.get("aspect")
        if aspect is None:  # unknown file: semi-axes from the extent of the bath
            b, c = x[:, 0].max(), x[:, 1].max()
        else:
            b = params.get("equatorial") or aspect ** (1.0 / 3.0)
            c = b / aspect
        return (x[:, 0] / b) ** 2 + (x[:, 1] / c) ** 2 - 1.0
    if shape == "spheroid-octant":
        aspect = params.get("aspect")
        if aspect is None:
            b, c = x[:, 0].max(), x[:, 2].max()
        else:
            b = aspect ** (1.0 / 3.0)
            c = b / aspect
        return (x[:, 0] ** 2 + x[:, 1] ** 2) / b**2 + (x[:, 2] / c) ** 2 - 1.0
    if shape in ("finite-cylinder-axisymmetric", "finite-cylinder-octant"):
        axial = 1 if shape.endswith("axisymmetric") else 2
        rr = x[:, 0] if axial == 1 else np.hypot(x[:, 0], x[:, 1])
        radius = params.get("radius", rr.max())     # unknown file: from the bath's extent
        L = params.get("half_length") or (radius if "radius" in params else x[:, axial].max())
        return np.minimum(np.abs(rr - radius), np.abs(x[:, axial] - L))
    if shape == "cylinder-axisymmetric":
        return x[:, 0] - 1.0
    if shape == "cube-octant":
        return x.max(axis=1) - 1.0
    if shape == "disc-axisymmetric":
        radius = params.get("radius", x[:, 0].max())
        thickness = params.get("thickness", x[:, 1].max())
        return np.minimum(np.abs(x[:, 0] - radius), np.abs(x[:, 1] - thickness))
    raise ValueError(f"unknown shape {shape!r}")


def _plane_residual(name: str, dim: int, x: np.ndarray, params: dict) -> np.ndarray | None:
    """For the groups on a fixed plane, the nodes' distance from it; None for the others."""
    if name == "axis" or name == "symmetry_x":
        return x[:, 0]
    if name == "symmetry_y" or (name == "symmetry_z" and dim == 2):
        return x[:, 1]
    if name == "symmetry_z":
        return x[:, 2]
    if name == "held_z" and "length" in params:
        return x[:, dim - 1] - params["length"]
    if name == "substrate" and "thickness" in params:   # the disc's: its bottom face
        return x[:, dim - 1]
    return None


def _boundary_facets(cells: np.ndarray) -> set:
    """The facets (sorted vertex tuples) that belong to one cell only."""
    k = cells.shape[1]
    faces = np.concatenate([np.delete(cells, i, axis=1) for i in range(k)])
    faces, counts = np.unique(np.sort(faces, axis=1), axis=0, return_counts=True)
    return set(map(tuple, faces[counts == 1]))


def _read_blocks(mesh, dim: int, names: dict, errors: list) -> tuple:
    """The domain cells and the tagged facets by group, checking each block's tag."""
    cell_type, facet_type = ("triangle", "line") if dim == 2 else ("tetra", "triangle")
    gel_tag = mesh.field_data["gel"][0]
    cells, facets = [], {}
    for block, tags in zip(mesh.cells, mesh.cell_data["gmsh:physical"]):
        if block.type == cell_type:
            if not np.all(tags == gel_tag):
                errors.append(f"{cell_type} cells with tags {set(tags) - {gel_tag}} (not gel)")
            cells.append(block.data)
        elif block.type == facet_type:
            for tag in np.unique(tags):
                name = names.get(int(tag), f"<untitled tag {tag}>")
                facets.setdefault(name, []).append(block.data[tags == tag])
        else:
            errors.append(f"unexpected cell type {block.type}")
    facets = {name: np.concatenate(blocks) for name, blocks in facets.items()}
    return np.concatenate(cells), facets


def _check_names(mesh, shape: str | None, errors: list) -> tuple:
    """The physical names: gel of the mesh's dimension, known boundary names one lower."""
    field_data = {name: (int(v[0]), int(v[1])) for name, v in mesh.field_data.items()}
    if "gel" not in field_data:
        errors.append("no physical group named gel")
        return None, {}
    dim = field_data["gel"][1]
    for name, (_, d) in field_data.items():
        if name != "gel" and (name not in BOUNDARY_NAMES or d != dim - 1):
            errors.append(f"group {name!r} of dimension {d} is not a boundary name of dim {dim-1}")
    if dim == 3 and "axis" in field_data:
        errors.append("axis is a 2-D group")
    if shape is not None:
        expected = {"gel", *SHAPE_GROUPS[shape]}
        if set(field_data) != expected or SHAPE_DIM[shape] != dim:
            errors.append(f"groups {sorted(field_data)} (dim {dim}), expected {sorted(expected)}")
    names = {tag: name for name, (tag, d) in field_data.items() if d == dim - 1}
    return dim, names


def _check_facets(boundary: set, facets: dict, errors: list) -> None:
    """Every boundary facet tagged by exactly one group, and only boundary facets tagged."""
    seen: dict[tuple, str] = {}
    for name, data in facets.items():
        for facet in map(tuple, np.sort(data, axis=1)):
            if facet in seen:
                errors.append(f"facet {facet} in {seen[facet]} and in {name}")
            seen[facet] = name
            if facet not in boundary:
                errors.append(f"{name} facet {facet} is not on the domain boundary")
    missing = boundary - set(seen)
    if missing:
        errors.append(f"{len(missing)} boundary facets in no group")


def check_file(path, shape: str | None = None, params: dict | None = None) -> tuple:
    """Check one mesh file; return (errors, counts).  Needs only meshio."""
    import meshio

    params = dict(params or {})
    with redirect_stdout(io.StringIO()):  # meshio 5.0 prints an empty line per gmsh file
        mesh = meshio.read(str(path))
    errors: list[str] = []
    dim, names = _check_names(mesh, shape, errors)
    if dim is None:
        return errors, {}
    notes = [] if shape else ["bath surface not checked against a shape (name one with "
                              "--shape to check it)"]
    cells, facets = _read_blocks(mesh, dim, names, errors)
    x = mesh.points
    if dim == 2 and (np.abs(x[:, 2]).max() > 0 or x[:, 0].min() < -1e-12):
        errors.append("a 2-D axisymmetric mesh must lie in z = 0 with x = r >= 0")
    _check_facets(_boundary_facets(cells), facets, errors)
    for name in names.values():
        if name not in facets:
            errors.append(f"group {name} has no facets")
    for name, data in facets.items():
        nodes = x[np.unique(data)]
        residual = _plane_residual(name, dim, nodes, params)
        if residual is None and name == "bath" and shape is not None:
            residual = _bath_residual(shape, params, nodes)
        if residual is not None and np.abs(residual).max() > 1e-6:
            errors.append(f"{name}: nodes up to {np.abs(residual).max():.2e} off their surface")
    counts = {"shape": shape, "notes": notes, **mesh_counts(cells, dim)}
    counts["facets"] = {name: len(data) for name, data in facets.items()}
    return errors, counts


def run_check(files: list, shape: str | None, params: dict) -> int:
    """Check files (default: the committed set); print a line per file; 0 if all pass."""
    paths = [Path(f) for f in files] or [HERE / f"{stem}.msh" for stem in COMMITTED]
    failed = 0
    for path in paths:
        file_shape, file_params = COMMITTED.get(path.stem, (shape, {}))
        errors, counts = check_file(path, file_shape, {**file_params, **params})
        status = "FAIL" if errors else "ok"
        print(f"{status:4} {path.name:31} {counts.get('shape')}: " + _format_counts(counts))
        for error in errors[:20]:
            print(f"     {error}")
        for note in counts.get("notes", []):
            print(f"     note: {note}")
        failed += bool(errors)
    print(f"{len(paths) - failed} passed, {failed} failed")
    return 1 if failed else 0


# --------------------------------------------------------------------------- CLI

def _format_counts(counts: dict) -> str:
    if not counts:
        return ""
    text = (f"vertices={counts['vertices']} cells={counts['cells']} "
            f"P2xP1 dofs={counts['dofs']} solver dofs={counts['solver_dofs']}")
    if "size" in counts:
        text += f" size={counts['size']:.5g} bath_size={counts['bath_size']:.5g}"
    if "facets" in counts:
        text += " facets=" + ",".join(f"{k}:{v}" for k, v in sorted(counts["facets"].items()))
    return text


def generate_all(directory: Path, verbose: bool = False) -> None:
    """Write the committed set, COMMITTED, into directory."""
    for stem, (shape, params) in COMMITTED.items():
        start = time.perf_counter()
        out = Path(directory) / f"{stem}.msh"
        counts = SHAPES[shape](out, verbose=verbose, **params)
        size_kb = out.stat().st_size / 1024
        print(f"{stem:28} {_format_counts(counts)} ({size_kb:.0f} kB, "
              f"{time.perf_counter() - start:.1f} s)")


def _resolve_shape(name: str) -> str:
    """A shape name, or an unambiguous prefix of one (e.g. spheroid, cylinder, cube)."""
    if name in SHAPES:
        return name
    matches = [shape for shape in SHAPES if shape.startswith(name)]
    if len(matches) != 1:
        raise SystemExit(f"unknown or ambiguous shape {name!r}: choose from {', '.join(SHAPES)}")
    return matches[0]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="shapes: " + ", ".join(SHAPES) + " (or a unique prefix, e.g. spheroid)")
    parser.add_argument("target", help="a shape, 'all' (the committed set) or 'check'")
    parser.add_argument("files", nargs="*", help="check: the files (default: the committed set)")
    parser.add_argument("--size", type=float, help="element size away from the bath")
    parser.add_argument("--bath-size", type=float, help="element size at the bath surface")
    parser.add_argument("--dofs", type=int,
                        help="a mesh of about this many solver dofs (P2 x P1 x P1, within 3 %%): "
                             "size and bath size scaled together")
    parser.add_argument("--aspect", type=float, help="spheroid: equatorial / polar semi-axis")
    parser.add_argument("--equatorial", type=float,
                        help="spheroid: equatorial semi-axis (default: the unit sphere's volume)")
    parser.add_argument("--length", type=float, help="cylinder: half-length L (default 4)")
    parser.add_argument("--radius", type=float, help="disc: radius (default 2); finite "
                        "cylinder: radius (default (2/3)^(1/3))")
    parser.add_argument("--half-length", type=float,
                        help="finite cylinder: half-length (default: its radius)")
    parser.add_argument("--thickness", type=float, help="disc: thickness (default 0.5)")
    parser.add_argument("--grade-width", type=float,
                        help=f"distance over which the size grows (default {GRADE_WIDTH})")
    parser.add_argument("--shape", help="check: the shape of files not in the committed set")
    parser.add_argument("--out", type=Path, help="the output .msh file (all: a directory)")
    parser.add_argument("-v", "--verbose", action="store_true", help="gmsh's messages")
    return parser


def main(argv: list | None = None) -> int:
    args = _parser().parse_args(argv)
    names = ("size", "bath_size", "aspect", "equatorial", "length", "half_length", "radius",
             "thickness", "grade_width")
    params = {k: getattr(args, k) for k in names if getattr(args, k) is not None}
    if args.target == "check":
        shape = _resolve_shape(args.shape) if args.shape else None
        return run_check(args.files, shape, params)
    if args.target == "all":
        generate_all(args.out or HERE, args.verbose)
        return 0
    shape = _resolve_shape(args.target)
    if args.out is None:
        raise SystemExit("--out PATH is required")
    accepted = inspect.signature(SHAPES[shape]).parameters
    unknown = [k for k in params if k not in accepted]
    if unknown:  # e.g. --aspect for a sphere
        flags = ", ".join("--" + k.replace("_", "-") for k in unknown)
        raise SystemExit(f"{shape} takes no {flags}")
    if args.dofs is not None:
        if args.dofs < 100:
            raise SystemExit(f"--dofs {args.dofs}: at least 100")
        counts = sized(shape, args.out, args.dofs, params, args.verbose)
    else:
        counts = SHAPES[shape](args.out, verbose=args.verbose, **params)
    print(f"{args.out}: {_format_counts(counts)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
