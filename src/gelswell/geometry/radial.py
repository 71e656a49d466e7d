"""One-dimensional shapes on a radial (or thickness) mesh of [0, 1].

The reference coordinate is dimensionless (the dry radius ``rho`` in units of
``geometry.a``), the unknown a scalar displacement ``u`` in the same unit.  A shape tells the
solvers everything that depends on the geometry (docs/model.md sections 4 and 11):

* the measure weight of volume integrals, F(u) as a full 3x3 matrix (so the constitutive
  law of docs/model.md section 3 serves every shape), the variation of F and the reference
  gradient of a scalar;
* the named boundaries, as points of [0, 1]: ``bath`` (mu = 0, the membrane),
  ``symmetry`` (u = 0, no flux) or ``substrate``;
* the surface observables: the outward stretch of the bath face, the nominal membrane
  traction (the Robin term of the weak form), the true normal stress on the bath face, and
  the surface-to-volume ratio that turns the flux through the bath face into water uptake
  per dry volume.

Only the sphere exists so far.  Its UFL expressions need the mesh's spatial coordinate,
given to :meth:`Sphere.bind`; the numeric observables need nothing.
"""
from __future__ import annotations

import ufl

from gelswell.model import constitutive as cl
from gelswell.model import membrane


class Sphere:
    """Spherically symmetric kinematics: F = diag(1 + u', 1 + u/rho, 1 + u/rho), weight rho^2."""

    name = "sphere"
    coord_name = "rho"
    #: boundary name -> reference coordinate of that end of [0, 1]
    boundaries = {"bath": 1.0, "symmetry": 0.0}
    #: area / volume of the dry unit sphere: bath inflow -> uptake per dry volume
    surface_to_volume = 3.0

    def __init__(self, x=None):
        self.rho = x

    def bind(self, msh) -> "Sphere":
        """The same shape with the UFL coordinate of ``msh`` (for the weak form)."""
        return type(self)(ufl.SpatialCoordinate(msh)[0])

    # ---- UFL: measure and kinematics ----
    def weight(self):
        """Spherical weighting of the volume measure."""
        return self.rho**2

    def F(self, u):
        """Deformation gradient of the radial displacement ``u``."""
        lr, lt = self.stretches(u)
        return ufl.as_matrix([[lr, 0, 0], [0, lt, 0], [0, 0, lt]])

    def dF(self, v):
        """Variation of F in the direction of the test function ``v``."""
        return ufl.as_matrix([[v.dx(0), 0, 0], [0, v / self.rho, 0], [0, 0, v / self.rho]])

    def grad(self, q):
        """Reference gradient of a scalar field as a 3-vector (radial component only)."""
        return ufl.as_vector([q.dx(0), 0, 0])

    def stretches(self, u, at_centre: bool = False):
        """(lambda_r, lambda_t) as UFL expressions.

        ``at_centre=True``: lambda_t takes its limit lambda_r at rho = 0, for evaluating at
        mesh vertices (outputs); the weak form itself is only evaluated inside cells.
        """
        lr = 1 + u.dx(0)
        if not at_centre:
            return lr, 1 + u / self.rho
        off = ufl.gt(self.rho, 1e-12)
        return lr, ufl.conditional(off, 1 + u / ufl.conditional(off, self.rho, 1.0), lr)

    def inflow_rate(self, mobility_rr, mu):
        """Inflow through the bath face per dry volume and unit tau (on ``ds(bath)``)."""
        return self.surface_to_volume * mobility_rr * mu.dx(0)

    def profile_fields(self, u, mu, c, unit: float) -> dict:
        """The profiles of :data:`gelswell.results.result.PROFILE_FIELDS` as UFL expressions
        (stresses times ``unit`` = kT/Omega in Pa), defined up to the centre."""
        lr, lt = self.stretches(u, at_centre=True)
        J = lr * lt**2
        se_r, se_t = cl.radial_effective_stresses(lr, lt, c)
        p = cl.pore_pressure(J, mu, c)
        return {
            "stretch_t": lt, "stretch_r": lr, "J": J, "fluid_fraction": 1 - 1 / J,
            "mu_normalised": mu / c.n, "sigma_eff_r_Pa": se_r * unit,
            "sigma_eff_t_Pa": se_t * unit, "pore_pressure_Pa": p * unit,
            "osmotic_normalised": cl.mu_mix(J, c) / c.n,
            "sigma_r_Pa": (se_r - p) * unit, "sigma_t_Pa": (se_t - p) * unit,
        }

    # ---- the bath face ----
    def face_stretch(self, u):
        """Outward stretch r/R of the bath face (rho = 1): 1 + u there (UFL or float)."""
        return 1 + u

    def membrane_traction(self, u, c):
        """Nominal Robin traction of the membrane on the bath face: lambda^2 P_m(lambda)
        (docs/model.md section 4: lambda^2 turns the true pressure into a nominal one)."""
        lam = self.face_stretch(u)
        return lam**2 * membrane.pressure(lam, c)

    def surface_stress(self, stretch, c):
        """True normal stress on the bath face of outward stretch ``stretch``: -P_m (kT/Omega)."""
        return -membrane.pressure(stretch, c)


SHAPES = {"sphere": Sphere}


def shape_of(params) -> Sphere:
    """The shape of ``params.geometry.shape``."""
    return SHAPES[params.geometry.shape]()
