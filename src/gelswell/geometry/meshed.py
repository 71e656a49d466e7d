"""Gels on a gmsh mesh: 2-D axisymmetric (``geometry.shape = "axisymmetric"``) and 3-D
(``"solid"``), in units of ``geometry.a`` (docs/meshes.md).

The unknown is a displacement vector ``u`` (components along the mesh's axes) and the
chemical potential ``mu``; the mixed residual is that of the 1-D shapes (docs/model.md
section 4) with

* axisymmetric: coordinates (r, z) = (x[0], x[1]), F = [[1 + u_r,r, u_r,z, 0],
  [u_z,r, 1 + u_z,z, 0], [0, 0, 1 + u_r/r]] (order r, z, theta), measure weight r;
* solid: F = I + grad u, weight 1;

and the membrane as the surface energy h w(l1, l2) of the bath surface (model/membrane.py)
through the surface invariants l1^2 + l2^2 = tr C - N.C.N and l1 l2 = J |F^-T N| (N the
reference normal), whose first variation is the Robin term.

Named boundaries (gmsh physical groups, :data:`BOUNDARIES`): ``bath`` (mu = 0, the
membrane), ``axis`` (axisymmetric: u_r = 0), the symmetry planes ``symmetry_x``,
``symmetry_y``, ``symmetry_z`` (that displacement component 0), ``held_x``, ``held_y``,
``held_z`` (that component held at its prepared value), ``substrate`` (every component held).
Every boundary but the bath is impermeable.  A held component keeps the prepared value
(l0 - 1) X_i of the initial state, which is 0 on a symmetry plane through the origin.
"""
from __future__ import annotations

import ufl

from gelswell.model import membrane

#: boundary name -> what it is (docs/meshes.md)
BOUNDARIES = {
    "bath": "in contact with the bath: mu = 0, the membrane if any",
    "axis": "the symmetry axis r = 0 (axisymmetric only): u_r = 0",
    "symmetry_x": "the symmetry plane x = 0: u_x = 0",
    "symmetry_y": "the symmetry plane y = 0: u_y = 0",
    "symmetry_z": "the symmetry plane z = 0: u_z = 0",
    "held_x": "u_x held at its prepared value",
    "held_y": "u_y held at its prepared value",
    "held_z": "u_z held at its prepared value (e.g. the end face of a finite cylinder)",
    "substrate": "bonded to a rigid substrate: u held at its prepared value",
}


class MeshShape:
    """What the axisymmetric and the solid shape share."""

    name = ""
    gdim = 3
    #: names of the coordinate axes (component i of u is along axis i)
    axes: tuple[str, ...] = ()
    #: boundary name -> displacement components held on it
    held: dict[str, tuple[int, ...]] = {}
    #: the named points where a stretch is recorded: name -> (axis index, other coordinates 0)
    points: dict[str, int] = {}
    on_mesh = True
    coord_name = "x"

    def __init__(self, l0: float = 1.0, x=None, normal=None):
        self.l0 = l0
        self.x = x
        self.N = normal

    def bind(self, msh) -> "MeshShape":
        """The same shape with the UFL coordinate and facet normal of ``msh``."""
        return type(self)(self.l0, ufl.SpatialCoordinate(msh), ufl.FacetNormal(msh))

    def allowed(self) -> tuple[str, ...]:
        """The boundary names this shape knows."""
        return ("bath",) + tuple(self.held)

    # ---- UFL ----
    def weight(self):
        return 1.0

    def H(self, u):
        """The displacement gradient as a 3x3 matrix (F = I + H(u), linear in u)."""
        raise NotImplementedError

    def F(self, u):
        return ufl.Identity(3) + self.H(u)

    def dF(self, v):
        """Variation of F in the direction ``v``."""
        return self.H(v)

    def grad(self, q):
        raise NotImplementedError

    def J(self, u):
        return ufl.det(self.F(u))

    def normal3(self):
        raise NotImplementedError

    def surface_invariants(self, u):
        """(l1^2 + l2^2, l1 l2) of the bath surface (on ds)."""
        F = self.F(u)
        C = F.T * F
        N = self.normal3()
        I1 = ufl.tr(C) - ufl.dot(N, ufl.dot(C, N))
        Js = ufl.det(F) * ufl.sqrt(ufl.dot(N, ufl.dot(ufl.inv(C), N)))
        return I1, Js

    def membrane_energy(self, u, c):
        """Surface energy of the membrane per reference area (on ds(bath))."""
        I1, Js = self.surface_invariants(u)
        return membrane.energy_invariants(I1, Js, c)

    def current_normal(self, u):
        """Unit normal of the deformed bath surface, F^-T N / |F^-T N| (on ds)."""
        m = ufl.dot(ufl.inv(self.F(u)).T, self.normal3())
        return m / ufl.sqrt(ufl.dot(m, m))

    def position(self, i: int):
        """Reference coordinate along axis ``i``."""
        return self.x[i]

    def initial_displacement(self, x):
        """The prepared state u = (l0 - 1) X (numpy, x of shape (3, n))."""
        return (self.l0 - 1.0) * x[: self.gdim]

    def volume_ratio(self, stretch):
        """The volume ratio of the reference sphere of bath stretch ``stretch``
        (:func:`gelswell.model.equilibrium.reference_shape`)."""
        return stretch**3

    def warnings(self, final_J: float, c=None) -> list[str]:
        return []


class Axisymmetric(MeshShape):
    """A body of revolution about the axis x = 0 of a 2-D mesh in the (r, z) plane."""

    name = "axisymmetric"
    gdim = 2
    axes = ("r", "z")
    held = {"axis": (0,), "symmetry_z": (1,), "held_z": (1,), "substrate": (0, 1)}
    points = {"axis": 1, "equator": 0}
    coord_name = "r"

    def weight(self):
        return self.x[0]

    def H(self, u):
        r = self.x[0]
        return ufl.as_matrix([[u[0].dx(0), u[0].dx(1), 0],
                              [u[1].dx(0), u[1].dx(1), 0],
                              [0, 0, u[0] / r]])

    def grad(self, q):
        return ufl.as_vector([q.dx(0), q.dx(1), 0])

    def normal3(self):
        return ufl.as_vector([self.N[0], self.N[1], 0])


class Solid(MeshShape):
    """A 3-D body (or a symmetric part of one)."""

    name = "solid"
    gdim = 3
    axes = ("x", "y", "z")
    held = {"symmetry_x": (0,), "symmetry_y": (1,), "symmetry_z": (2,), "held_x": (0,),
            "held_y": (1,), "held_z": (2,), "substrate": (0, 1, 2)}
    points = {"x": 0, "y": 1, "z": 2}

    def H(self, u):
        return ufl.grad(u)

    def grad(self, q):
        return ufl.grad(q)

    def normal3(self):
        return self.N


MESH_SHAPES = {"axisymmetric": Axisymmetric, "solid": Solid}
