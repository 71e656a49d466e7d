"""The one-dimensional shapes, each described once (docs/model.md section 11).

A shape resolves one direction, the dry coordinate ``rho`` in [0, 1] (the radius of the
sphere and of the cylinder, the height ``Z`` of the bonded slab), and holds the others it
does not follow at the prepared stretch ``l0 = J0^(1/3)``.  Its description is written in
terms of the two stretches ``l1`` (the resolved one) and ``l2`` (the hoop stretch ``r/R``, or
``l0`` for the slab), which NumPy values (the FD solver, the exact root) and UFL expressions
(the FEM's weak form, built from ``l1 = 1 + u'``, ``l2 = 1 + u/rho`` by
:mod:`gelswell.geometry.radial`) both are:

==================  ============================  ============================  ===============
                    sphere                        cylinder (plane strain)       slab (bonded)
==================  ============================  ============================  ===============
principal stretches (l1, l2, l2)                  (l1, l2, l0)                  (l1, l0, l0)
measure weight      rho^2                         rho                           1
homogeneous J       lambda^3                      l0 lambda^2                   l0^2 lambda
volume closure      lt = L^(1/3)                  lt = (L / l0)^(1/2)           none
-d sigma_1/d rho    2 n (l1^2 - l2^2)/(l2^3 rho)  n (l1^2 - l2^2)/(l0 l2^2 rho)  0
membrane, true      P_m(lambda) (sphere)          (dw/dl1)(lambda, l0)/(lambda l0)  none
==================  ============================  ============================  ===============

The FEM residual and post-processing (:mod:`gelswell.geometry.radial`), the FD scheme
(:mod:`gelswell.reduced.fd_shapes`), the exact final state (:mod:`gelswell.model.equilibrium`)
and the recorder read a shape from :data:`SHAPES` (the one registry) and switch on nothing
else: a new 1-D shape is one class here.
"""
from __future__ import annotations

from . import constitutive as cl
from . import membrane


class Shape1D:
    """What every 1-D shape has; subclasses set the class attributes and the formulas."""

    name = ""
    coord_name = "rho"
    #: the shape's dimension d: the measure weight is rho^(d - 1), the surface-to-volume
    #: ratio (reference area / volume: bath inflow -> uptake per dry volume) is d
    dim = 3
    #: boundary name -> reference coordinate of that end of [0, 1]
    boundaries: dict = {"bath": 1.0, "symmetry": 0.0}
    #: the boundary where u = 0 (and no flux)
    fixed = "symmetry"
    #: names of the three principal directions (the first is the resolved one)
    directions = ("r", "t", "t")
    #: whether the second and the third principal stretch follow the hoop stretch l2 (else
    #: they stay at l0)
    follows = (True, True)
    #: the second stretch is the hoop stretch r/R (False: held at l0, no closure)
    has_hoop = True
    #: a hollow shape: [inner, 1] with a free inner face (``geometry.inner_radius``)
    hollow = False

    def __init__(self, l0: float = 1.0, inner: float = 0.0):
        self.l0 = l0
        #: the dry inner radius (0: the solid shape on [0, 1])
        self.inner = inner

    @property
    def surface_to_volume(self) -> float:
        """Reference area of the bath face over the dry volume (units of a)."""
        return float(self.dim)

    def volume_ratio(self, r_bath, r_inner=0.0):
        """Gel volume over dry volume when the bath face and the inner face (a hollow shape's)
        sit at the current radii ``r_bath`` and ``r_inner``; the volume follows the bath face
        alone for a solid shape."""
        return self.homogeneous_J(r_bath)

    def equilibrium(self, c, start: float):
        """The final state where it is not the homogeneous one of :meth:`homogeneous_J` (a
        dict: see :func:`gelswell.model.equilibrium.solve`; ``start``: the solid sphere's
        root), or None."""
        return None

    def principal(self, l1, l2):
        """The three principal stretches, in the order of :attr:`directions`."""
        return (l1, l2 if self.follows[0] else self.l0, l2 if self.follows[1] else self.l0)

    def J(self, l1, l2):
        """Swelling ratio det F."""
        a, b, c = self.principal(l1, l2)
        return a * b * c

    def rate(self, l1, l2, rho, c):
        """-d sigma_1 / d rho, the rate of the resolved true stress from equilibrium: the
        pore pressure cancels from sigma_1 - sigma_2 = n (l1^2 - l2^2)/J."""
        raise NotImplementedError

    def mobility(self, l1, l2, J, c):
        """The resolved component of the mobility, (D/D0) (J - 1) / l1^2."""
        return cl.permeability(J, c) * (J - 1) / l1**2

    def homogeneous_J(self, lam):
        """Swelling ratio of the homogeneous state whose bath face has the stretch ``lam``."""
        raise NotImplementedError

    def hoop_of_volume(self, L):
        """The hoop stretch of the part below a face whose volume ratio is ``L`` (the
        inverse of :meth:`homogeneous_J`: the FD solver's closure)."""
        raise NotImplementedError

    def resolved(self, J, l2):
        """l1 from J and the hoop stretch (J = l1 l2 l3)."""
        raise NotImplementedError

    def membrane_pressure(self, lam, c):
        """True pressure of the membrane on the bath face of hoop stretch ``lam`` (kT/Omega)."""
        return 0.0 * lam

    def membrane_traction(self, lam, c):
        """Nominal Robin traction of the membrane per reference area of the bath face (the
        first variation of its surface energy)."""
        return 0.0 * lam

    def residual_dlam(self, lam, c):
        """d/d lam of the equilibrium residual in closed form, or None (complex step)."""
        return None

    def warnings(self, final_J: float) -> list[str]:
        """What a user must know about the 1-D answer for this shape (none by default)."""
        return []


class Sphere(Shape1D):
    """F = diag(l1, l2, l2), weight rho^2, symmetry at the centre."""

    name = "sphere"

    def J(self, l1, l2):
        return l1 * l2**2

    def rate(self, l1, l2, rho, c):
        """d sigma_r/dr + 2 (sigma_r - sigma_t)/r = 0 with dr = lambda_r drho, r = lambda_t rho:
        -d sigma_r/drho = 2 n (lambda_r^2 - lambda_t^2) / (lambda_t^3 rho)."""
        return 2 * c.n * (l1**2 - l2**2) / (l2**3 * rho)

    def mobility(self, l1, l2, J, c):
        return cl.radial_mobility(l1, l2, c)   # (D/D0)(J - 1) lt^4/J^2, J = lr lt^2

    def homogeneous_J(self, lam):
        return lam**3

    def hoop_of_volume(self, L):
        return L ** (1.0 / 3.0)

    def resolved(self, J, l2):
        return J / l2**2

    def membrane_pressure(self, lam, c):
        return membrane.pressure(lam, c)

    def membrane_traction(self, lam, c):
        """lambda^2 P_m(lambda): the variation of the surface energy at l1 = l2 = lambda
        (docs/model.md section 5.2)."""
        return lam**2 * membrane.pressure(lam, c)

    def residual_dlam(self, lam, c):
        return (cl.dmu_mix_dJ(lam**3, c) * 3 * lam**2 + c.n * (-lam**-2 + 3 * lam**-4)
                + membrane.pressure_dlam(lam, c))


class Cylinder(Shape1D):
    """A long cylinder in plane strain at its prepared axial stretch l0:
    F = diag(l1, l2, l0), weight rho, symmetry on the axis."""

    name = "cylinder"
    dim = 2
    directions = ("r", "t", "z")
    follows = (True, False)

    def rate(self, l1, l2, rho, c):
        """d sigma_r/dr + (sigma_r - sigma_t)/r = 0 with dr = lambda_r drho, r = lambda_t rho:
        -d sigma_r/drho = n (lambda_r^2 - lambda_t^2) / (l0 lambda_t^2 rho)."""
        return c.n * (l1**2 - l2**2) / (self.l0 * l2**2 * rho)

    def homogeneous_J(self, lam):
        return self.l0 * lam**2

    def hoop_of_volume(self, L):
        return (L / self.l0) ** 0.5

    def resolved(self, J, l2):
        return J / (self.l0 * l2)

    def membrane_pressure(self, lam, c):
        return membrane.cylinder_pressure(lam, self.l0, c)

    def membrane_traction(self, lam, c):
        """d w / d l1 at (lambda, l0): only the hoop stretch of the bath face follows u."""
        return membrane.energy_dl1(lam, self.l0, c)


#: the lowest swelling ratio at which a bonded layer is reported to crease (docs/geometries.md)
CREASE_SWELLING_RATIO = 2.5


class Slab(Shape1D):
    """A layer bonded at Z = 0 to a rigid, impermeable substrate, bath at Z = 1:
    F = diag(l1, l0, l0), weight 1; sigma_zz = 0 everywhere."""

    name = "slab"
    coord_name = "Z"
    dim = 1
    boundaries = {"bath": 1.0, "substrate": 0.0}
    fixed = "substrate"
    directions = ("z", "x", "x")
    follows = (False, False)
    has_hoop = False

    def rate(self, l1, l2, rho, c):
        return 0.0 * l1

    def homogeneous_J(self, lam):
        return self.l0**2 * lam

    def resolved(self, J, l2):
        return J / self.l0**2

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


#: the one registry of the 1-D shapes: ``geometry.shape`` -> description
SHAPES = {cls.name: cls for cls in (Sphere, Cylinder, Slab)}


def shape(name: str, l0: float = 1.0, inner: float = 0.0) -> Shape1D:
    """The description of the 1-D shape ``name`` at the prepared stretch ``l0`` (and the dry
    inner radius ``inner`` of a hollow shape)."""
    return SHAPES[name](l0, inner)


__all__ = ["Shape1D", "Sphere", "Cylinder", "Slab", "SHAPES", "shape",
           "CREASE_SWELLING_RATIO"]
