"""One-dimensional shapes on a mesh of [0, 1]: the sphere, the long cylinder and the bonded
layer (slab).

The reference coordinate is dimensionless (units of ``geometry.a``: the dry radius, or the
dry thickness of the slab), the unknown a scalar displacement ``u`` in the same unit.  A
shape tells the solvers everything that depends on the geometry (docs/model.md sections 4
and 11):

* the measure weight of volume integrals (rho^2, rho, 1), F(u) as a full 3x3 matrix (so the
  constitutive law serves every shape; the resolved direction is the first), the variation
  of F and the reference gradient of a scalar;
* the named boundaries, as points of [0, 1]: ``bath`` (mu = 0, the membrane) and the fixed
  end, ``symmetry`` (centre or axis) or ``substrate`` (u = 0, no flux);
* the surface observables: the outward stretch of the bath face, the nominal membrane
  traction (the first variation of the membrane's surface energy: the Robin term of the weak
  form), the true normal stress on the bath face, the volume ratio, and the
  surface-to-volume ratio that turns the inflow through the bath face into water uptake per
  dry volume;
* the profiles along the coordinate, named by the principal directions (sphere r, t;
  cylinder r, t, z; slab z, x).

Directions a shape does not resolve keep their prepared stretch ``l0 = J0^(1/3)``.  The
formulas are the shape's description (:mod:`gelswell.model.shapes`, written once for UFL and
NumPy); :class:`RadialShape` evaluates them with l1 = 1 + u', l2 = 1 + u/rho.  The UFL
expressions need the mesh's spatial coordinate, given to :meth:`RadialShape.bind`; the
numeric observables need nothing.
"""
from __future__ import annotations

import ufl

from gelswell.geometry.meshed import MESH_SHAPES
from gelswell.model import constitutive as cl
from gelswell.model.shapes import SHAPES, Shape1D, shape


class RadialShape:
    """A 1-D shape of :mod:`gelswell.model.shapes` (its description ``desc``) on the mesh of
    [0, 1]: the UFL kinematics, measure, variations and observables every 1-D run uses.  The
    formulas are the description's, evaluated with l1 = 1 + u' and l2 = 1 + u/rho (or l0)."""

    on_mesh = False

    def __init__(self, desc: Shape1D, x=None):
        self.desc = desc
        self.l0 = desc.l0
        self.rho = x

    # ---- the description's (read, not copied) ----
    name = property(lambda self: self.desc.name)
    coord_name = property(lambda self: self.desc.coord_name)
    boundaries = property(lambda self: self.desc.boundaries)
    fixed = property(lambda self: self.desc.fixed)
    directions = property(lambda self: self.desc.directions)
    surface_to_volume = property(lambda self: self.desc.surface_to_volume)

    def bind(self, msh) -> "RadialShape":
        """The same shape with the UFL coordinate of ``msh`` (for the weak form)."""
        return type(self)(self.desc, ufl.SpatialCoordinate(msh)[0])

    # ---- UFL: measure and kinematics ----
    def weight(self):
        """The measure weight rho^(d - 1) (rho^2, rho, 1)."""
        d = self.desc.dim
        return self.rho**2 if d == 3 else self.rho if d == 2 else 1.0

    def radial_and_hoop(self, u, at_centre: bool = False):
        """(1 + u', 1 + u/rho) of a shape with an axis or a centre at rho = 0 (UFL).

        ``at_centre=True``: the hoop stretch takes its limit, the radial one, at rho = 0, for
        evaluating at mesh vertices (outputs); the weak form is only evaluated inside cells.
        """
        lr = 1 + u.dx(0)
        if not at_centre:
            return lr, 1 + u / self.rho
        off = ufl.gt(self.rho, 1e-12)
        return lr, ufl.conditional(off, 1 + u / ufl.conditional(off, self.rho, 1.0), lr)

    def _stretches(self, u, at_centre: bool = False):
        """(l1, l2): the resolved and the hoop stretch (l0 for a shape without one)."""
        if self.desc.has_hoop:
            return self.radial_and_hoop(u, at_centre)
        return 1 + u.dx(0), self.l0

    def principal(self, u, at_centre: bool = False):
        """The three principal stretches (UFL)."""
        return self.desc.principal(*self._stretches(u, at_centre))

    def F(self, u):
        """Deformation gradient of the displacement ``u``."""
        a, b, c = self.principal(u)
        return ufl.as_matrix([[a, 0, 0], [0, b, 0], [0, 0, c]])

    def dF(self, v):
        """Variation of F in the direction of the test function ``v``."""
        a, b, c = self.principal_variation(v)
        return ufl.as_matrix([[a, 0, 0], [0, b, 0], [0, 0, c]])

    def principal_variation(self, v):
        hoop = v / self.rho if self.desc.has_hoop else 0
        f2, f3 = self.desc.follows
        return v.dx(0), hoop if f2 else 0, hoop if f3 else 0

    def grad(self, q):
        """Reference gradient of a scalar field as a 3-vector (resolved component only)."""
        return ufl.as_vector([q.dx(0), 0, 0])

    def stretches(self, u, at_centre: bool = False):
        """(first, second) principal stretches, as the sphere's (lambda_r, lambda_t)."""
        p = self.principal(u, at_centre)
        return p[0], p[1]

    def J(self, u, at_centre: bool = False):
        """Swelling ratio det F (UFL)."""
        return self.desc.J(*self._stretches(u, at_centre))

    def normal_mobility(self, u, c):
        """M_00 = (D/D0) (J - 1) / lambda_1^2 (the resolved component of the mobility)."""
        l1, l2 = self._stretches(u)
        return self.desc.mobility(l1, l2, self.desc.J(l1, l2), c)

    def inflow_rate(self, mobility, mu):
        """Inflow through the bath face per dry volume and unit tau (on ``ds(bath)``)."""
        return self.surface_to_volume * mobility * mu.dx(0)

    def profile_fields(self, u, mu, c, unit: float) -> dict:
        """The profiles of :data:`gelswell.results.result.PROFILE_FIELDS` this shape has, as
        UFL expressions (stresses times ``unit`` = kT/Omega in Pa), defined up to rho = 0."""
        lam = self.principal(u, at_centre=True)
        J = self.J(u, at_centre=True)
        p = cl.pore_pressure(J, mu, c)
        out = {}
        for d, li in zip(self.directions, lam):
            if f"stretch_{d}" in out:
                continue
            se = cl.principal_effective(li, lam, J, c)
            out[f"stretch_{d}"] = li
            out[f"sigma_eff_{d}_Pa"] = se * unit
            out[f"sigma_{d}_Pa"] = (se - p) * unit
        out.update({"J": J, "fluid_fraction": 1 - 1 / J, "mu_normalised": mu / c.n,
                    "pore_pressure_Pa": p * unit, "osmotic_normalised": cl.mu_mix(J, c) / c.n})
        return out

    def stress_rate(self, u, c):
        """-d sigma_1 / d rho, the rate of the normal true stress from radial equilibrium
        (UFL): the pore pressure cancels from sigma_1 - sigma_2 = n (l1^2 - l2^2)/J."""
        l1, l2 = self._stretches(u)
        return self.desc.rate(l1, l2, self.rho, c)

    def recovered_fields(self) -> tuple[str, ...]:
        """The profiles that come from the equilibrium stress, not from pointwise values."""
        return ("pore_pressure_Pa",) + tuple(dict.fromkeys(f"sigma_{d}_Pa"
                                                           for d in self.directions))

    # ---- the bath face (numbers or UFL) ----
    def face_stretch(self, u):
        """Outward stretch of the bath face (r/R; h/H for the slab): 1 + u there."""
        return 1 + u

    def volume_ratio(self, stretch, r_inner=0.0):
        """Gel volume over dry volume when the bath face has the outward stretch ``stretch``
        (and a hollow shape's inner face the current radius ``r_inner``): exact, the volume
        follows the faces."""
        return self.desc.volume_ratio(stretch, r_inner)

    def membrane_traction(self, u, c):
        """Nominal Robin traction of the membrane on the bath face (per reference area)."""
        return self.desc.membrane_traction(self.face_stretch(u), c)

    def surface_stress(self, stretch, c):
        """True normal stress on the bath face of outward stretch ``stretch`` (kT/Omega)."""
        return -self.desc.membrane_pressure(stretch, c)

    def warnings(self, final_J: float, c=None) -> list[str]:
        """What a user must know about the 1-D answer for this shape."""
        return self.desc.warnings(final_J, c)


def shape_of(params):
    """The shape of ``params.geometry.shape`` (a RadialShape of its description in
    :data:`gelswell.model.shapes.SHAPES`, or a MeshShape of :mod:`gelswell.geometry.meshed`),
    holding l0 = J0^(1/3)."""
    l0 = params.material.J0 ** (1.0 / 3.0)
    if params.geometry.shape in SHAPES:
        return RadialShape(shape(params.geometry.shape, l0, params.geometry.inner_radius))
    return MESH_SHAPES[params.geometry.shape](l0)


__all__ = ["RadialShape", "shape_of"]
