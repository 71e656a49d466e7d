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

Directions a shape does not resolve keep their prepared stretch ``l0 = J0^(1/3)``.  The UFL
expressions need the mesh's spatial coordinate, given to :meth:`RadialShape.bind`; the
numeric observables need nothing.
"""
from __future__ import annotations

import ufl

from gelswell.geometry.meshed import MESH_SHAPES
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, membrane


class RadialShape:
    """What the three 1-D shapes share; subclasses set the class attributes and
    :meth:`hoop`."""

    name = ""
    coord_name = "rho"
    #: boundary name -> reference coordinate of that end of [0, 1]
    boundaries: dict = {}
    #: the boundary where u = 0 (and no flux)
    fixed = "symmetry"
    #: names of the three principal directions (the first is the resolved one)
    directions = ("r", "t", "t")
    #: reference area / volume: bath inflow -> uptake per dry volume
    surface_to_volume = 1.0
    on_mesh = False

    def __init__(self, l0: float = 1.0, x=None):
        self.l0 = l0
        self.rho = x

    def bind(self, msh) -> "RadialShape":
        """The same shape with the UFL coordinate of ``msh`` (for the weak form)."""
        return type(self)(self.l0, ufl.SpatialCoordinate(msh)[0])

    # ---- UFL: measure and kinematics ----
    def weight(self):
        raise NotImplementedError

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

    def principal(self, u, at_centre: bool = False):
        """The three principal stretches (UFL)."""
        raise NotImplementedError

    def F(self, u):
        """Deformation gradient of the displacement ``u``."""
        a, b, c = self.principal(u)
        return ufl.as_matrix([[a, 0, 0], [0, b, 0], [0, 0, c]])

    def dF(self, v):
        """Variation of F in the direction of the test function ``v``."""
        a, b, c = self.principal_variation(v)
        return ufl.as_matrix([[a, 0, 0], [0, b, 0], [0, 0, c]])

    def principal_variation(self, v):
        raise NotImplementedError

    def grad(self, q):
        """Reference gradient of a scalar field as a 3-vector (resolved component only)."""
        return ufl.as_vector([q.dx(0), 0, 0])

    def stretches(self, u, at_centre: bool = False):
        """(first, second) principal stretches, as the sphere's (lambda_r, lambda_t)."""
        p = self.principal(u, at_centre)
        return p[0], p[1]

    def J(self, u, at_centre: bool = False):
        """Swelling ratio det F (UFL)."""
        a, b, d = self.principal(u, at_centre)
        return a * b * d

    def normal_mobility(self, u, c):
        """M_00 = (D/D0) (J - 1) / lambda_1^2 (the resolved component of the mobility)."""
        a = self.principal(u)[0]
        J = self.J(u)
        return cl.permeability(J, c) * (J - 1) / a**2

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
            se = c.n * (li**2 - 1) / J
            out[f"stretch_{d}"] = li
            out[f"sigma_eff_{d}_Pa"] = se * unit
            out[f"sigma_{d}_Pa"] = (se - p) * unit
        out.update({"J": J, "fluid_fraction": 1 - 1 / J, "mu_normalised": mu / c.n,
                    "pore_pressure_Pa": p * unit, "osmotic_normalised": cl.mu_mix(J, c) / c.n})
        return out

    def stress_rate(self, u, c):
        """-d sigma_1 / d rho, the rate of the normal true stress from radial equilibrium
        (UFL): the pore pressure cancels from sigma_1 - sigma_2 = n (l1^2 - l2^2)/J."""
        return 0.0 * u

    def recovered_fields(self) -> tuple[str, ...]:
        """The profiles that come from the equilibrium stress, not from pointwise values."""
        return ("pore_pressure_Pa",) + tuple(dict.fromkeys(f"sigma_{d}_Pa"
                                                           for d in self.directions))

    # ---- the bath face (numbers or UFL) ----
    def face_stretch(self, u):
        """Outward stretch of the bath face (r/R; h/H for the slab): 1 + u there."""
        return 1 + u

    def volume_ratio(self, stretch):
        """Gel volume over dry volume when the bath face has the outward stretch ``stretch``
        (exact: the volume follows the bath face)."""
        return equilibrium.homogeneous_J(stretch, self.name, self.l0)

    def membrane_traction(self, u, c):
        """Nominal Robin traction of the membrane on the bath face (per reference area)."""
        return 0.0 * u

    def surface_stress(self, stretch, c):
        """True normal stress on the bath face of outward stretch ``stretch`` (kT/Omega)."""
        return -equilibrium.membrane_pressure(stretch, c, self.name, self.l0)

    def warnings(self, final_J: float) -> list[str]:
        """What a user must know about the 1-D answer for this shape (none by default)."""
        return []


class Sphere(RadialShape):
    """F = diag(1 + u', 1 + u/rho, 1 + u/rho), weight rho^2, symmetry at the centre."""

    name = "sphere"
    boundaries = {"bath": 1.0, "symmetry": 0.0}
    directions = ("r", "t", "t")
    surface_to_volume = 3.0   # area / volume of the unit sphere

    def weight(self):
        return self.rho**2

    def principal(self, u, at_centre: bool = False):
        lr, lt = self.radial_and_hoop(u, at_centre)
        return lr, lt, lt

    def principal_variation(self, v):
        return v.dx(0), v / self.rho, v / self.rho

    def J(self, u, at_centre: bool = False):
        lr, lt, _ = self.principal(u, at_centre)
        return lr * lt**2

    def stress_rate(self, u, c):
        """d sigma_r/dr + 2 (sigma_r - sigma_t)/r = 0 with dr = lambda_r drho, r = lambda_t rho:
        -d sigma_r/drho = 2 n (lambda_r^2 - lambda_t^2) / (lambda_t^3 rho)."""
        lr, lt, _ = self.principal(u)
        return 2 * c.n * (lr**2 - lt**2) / (lt**3 * self.rho)

    def normal_mobility(self, u, c):
        lr, lt, _ = self.principal(u)
        return cl.radial_mobility(lr, lt, c)

    def membrane_traction(self, u, c):
        """lambda^2 P_m(lambda): the variation of the surface energy at l1 = l2 = lambda
        (docs/model.md section 5.2)."""
        lam = self.face_stretch(u)
        return lam**2 * membrane.pressure(lam, c)


class Cylinder(RadialShape):
    """A long cylinder in plane strain at its prepared axial stretch l0:
    F = diag(1 + u', 1 + u/rho, l0), weight rho, symmetry on the axis."""

    name = "cylinder"
    boundaries = {"bath": 1.0, "symmetry": 0.0}
    directions = ("r", "t", "z")
    surface_to_volume = 2.0   # lateral area / volume of the unit cylinder

    def weight(self):
        return self.rho

    def principal(self, u, at_centre: bool = False):
        lr, lt = self.radial_and_hoop(u, at_centre)
        return lr, lt, self.l0

    def principal_variation(self, v):
        return v.dx(0), v / self.rho, 0

    def stress_rate(self, u, c):
        """d sigma_r/dr + (sigma_r - sigma_t)/r = 0 with dr = lambda_r drho, r = lambda_t rho:
        -d sigma_r/drho = n (lambda_r^2 - lambda_t^2) / (l0 lambda_t^2 rho)."""
        lr, lt, _ = self.principal(u)
        return c.n * (lr**2 - lt**2) / (self.l0 * lt**2 * self.rho)

    def membrane_traction(self, u, c):
        """d w / d l1 at (1 + u, l0): only the hoop stretch of the bath face follows u."""
        return membrane.energy_dl1(self.face_stretch(u), self.l0, c)


class Slab(RadialShape):
    """A layer bonded at Z = 0 to a rigid, impermeable substrate, bath at Z = 1:
    F = diag(1 + u', l0, l0), weight 1."""

    name = "slab"
    coord_name = "Z"
    boundaries = {"bath": 1.0, "substrate": 0.0}
    fixed = "substrate"
    directions = ("z", "x", "x")
    surface_to_volume = 1.0

    def weight(self):
        return 1.0

    def principal(self, u, at_centre: bool = False):
        return 1 + u.dx(0), self.l0, self.l0

    def principal_variation(self, v):
        return v.dx(0), 0, 0

    def warnings(self, final_J: float) -> list[str]:
        """A bonded layer swollen beyond about 2.5 (the literature's creasing thresholds of a
        bonded layer lie between about 2.5 and 3.4, e.g. Kang and Huang 2010) creases in 2-D
        and 3-D; the 1-D solution is the homogeneous branch."""
        if final_J <= CREASE_SWELLING_RATIO:
            return []
        return [f"the bonded layer's equilibrium swelling ratio J = {final_J:.3g} exceeds the "
                f"creasing threshold of a bonded layer (about {CREASE_SWELLING_RATIO:g}-3.4): "
                "a real layer creases at its surface; this 1-D run gives the homogeneous "
                "(uncreased) branch."]


#: the lowest swelling ratio at which a bonded layer is reported to crease (docs/geometries.md)
CREASE_SWELLING_RATIO = 2.5


def creasing(on_mesh: bool, swelling: float) -> str | None:
    """For a gel on a 2-D or 3-D mesh that swells ``swelling`` = J_inf/J0-fold beyond
    :data:`CREASE_SWELLING_RATIO`: the words saying so (its surface creases, which the
    symmetric solution cannot follow; docs/meshes.md); None otherwise (a 1-D shape has no
    surface to crease, and a gel below the threshold keeps a smooth one)."""
    if not on_mesh or swelling <= CREASE_SWELLING_RATIO:
        return None
    return (f"the gel swells J_inf/J0 = {swelling:.3g}-fold, beyond the creasing threshold of "
            f"a swelling surface layer (about {CREASE_SWELLING_RATIO:g}), where its surface "
            "creases and the symmetric solution gelswell computes is unstable in 2-D and 3-D")


SHAPES = {"sphere": Sphere, "cylinder": Cylinder, "slab": Slab}


def shape_of(params):
    """The shape of ``params.geometry.shape`` (a RadialShape, or a MeshShape of
    :mod:`gelswell.geometry.meshed`), holding l0 = J0^(1/3)."""
    cls = SHAPES.get(params.geometry.shape) or MESH_SHAPES[params.geometry.shape]
    return cls(params.material.J0 ** (1.0 / 3.0))
