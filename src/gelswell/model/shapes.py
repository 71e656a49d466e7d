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

The hollow shapes (:class:`Hollow`: the shell and the tube) are the sphere and the cylinder
on [inner, 1] with a free, impermeable inner face (``fixed = None``); their volume counts the
faces' radii, and their final state in a membrane is not homogeneous (:meth:`Hollow.equilibrium`
shoots on the inner face's hoop stretch).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from . import constitutive as cl
from . import membrane, stability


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

    def surface_ratio(self, l1, l2):
        """The bath face's normal stretch over its smaller in-plane stretch (the resolved
        direction is the normal; :mod:`gelswell.model.stability`)."""
        return stability.surface_ratio(self.principal(l1, l2))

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

    def warnings(self, final_J: float, c=None) -> list[str]:
        """What a user must know about the 1-D answer for this shape, ``c`` the laws'
        coefficients (none by default)."""
        return []


class Sphere(Shape1D):
    """F = diag(l1, l2, l2), weight rho^2, symmetry at the centre."""

    name = "sphere"

    def J(self, l1, l2):
        return l1 * l2**2

    def rate(self, l1, l2, rho, c):
        """d sigma_r/dr + 2 (sigma_r - sigma_t)/r = 0 with dr = lambda_r drho, r = lambda_t rho:
        -d sigma_r/drho = 2 n (lambda_r^2 - lambda_t^2) / (lambda_t^3 rho)."""
        G = c.network.modulus(self.principal(l1, l2), self.J(l1, l2), c)   # n: neo-Hookean
        return 2 * G * (l1**2 - l2**2) / (l2**3 * rho)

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
        dnet = c.network.isotropic_dlam(lam, c)
        if dnet is None:
            return None
        return cl.dmu_mix_dJ(lam**3, c) * 3 * lam**2 + dnet + membrane.pressure_dlam(lam, c)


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
        G = c.network.modulus(self.principal(l1, l2), self.J(l1, l2), c)   # n: neo-Hookean
        return G * (l1**2 - l2**2) / (self.l0 * l2**2 * rho)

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

    def warnings(self, final_J: float, c=None) -> list[str]:
        """A bonded layer whose swollen equilibrium state is unstable by the linear analysis
        (docs/stability.md): the homogeneous layer, stretched l0 in plane and J / l0^2 across,
        is unstable at short waves where the half-space in that state is
        (:func:`gelswell.model.linear_stability.half_space_margins`, the drained limit: the
        state is a drained equilibrium).  Its threshold depends on the material (Kang and
        Huang's critical chi); a fixed J has none.  The 1-D solution is then the homogeneous
        branch, and the layer creases or wrinkles in 2-D and 3-D."""
        if c is None:
            return []
        from gelswell.model.linear_stability import half_space_margins
        face = (final_J / self.l0**2, self.l0, self.l0)
        margin = half_space_margins(face, 0.0, c, 1.0)["drained"]
        if margin >= 0.0:
            return []
        return [f"the bonded layer's swollen equilibrium state (J = {final_J:.3g}) is unstable "
                f"by the linear analysis (drained margin {margin:.3g}, docs/stability.md): a "
                "real layer creases or wrinkles at its surface; this 1-D run gives the "
                "homogeneous (uncreased) branch."]


class Hollow:
    """The hollow version of a shape with a hoop stretch (mixed in before it): the shape on
    [inner, 1] with the inner face impermeable and free of traction (no u fixed), the outer
    face the bath (and the membrane).

    Its free final state is the solid shape's (homogeneous, stress free).  In a membrane it
    is not homogeneous: the outer pressure is carried by a hoop stress that grows toward the
    inner face (the Lame problem of the swollen gel), so :meth:`equilibrium` solves the
    radial equilibrium at mu = 0 as a boundary value problem, by shooting on the inner face's
    hoop stretch.
    """

    hollow = True
    fixed = None
    #: the solid shape whose root starts the shooting
    solid = ""

    def __init__(self, l0: float = 1.0, inner: float = 0.0):
        super().__init__(l0, inner)
        self.boundaries = {"bath": 1.0, "inner": inner}

    @property
    def surface_to_volume(self) -> float:
        return self.dim / (1.0 - self.inner**self.dim)

    def volume_ratio(self, r_bath, r_inner=0.0):
        """(V(r_bath) - V(r_inner)) / dry volume, V(r) = homogeneous_J(r) the current volume
        below the current radius r (per dry volume of the solid shape)."""
        return ((self.homogeneous_J(r_bath) - self.homogeneous_J(r_inner))
                / (1.0 - self.inner**self.dim))

    # ---- the final state at mu = 0: sigma_1 = g(l1, l2) = mu_mix(J) + n (l1^2 - 1)/J ----
    def _g(self, l1, l2, c):
        J = self.J(l1, l2)
        return cl.mu_mix(J, c) + cl.principal_effective(l1, self.principal(l1, l2), J, c)

    def _rhs(self, rho, y, c):
        """d(l2, l1)/d rho: l2' = (l1 - l2)/rho from r = l2 rho, r' = l1; l1' from
        d sigma_1/d rho = -rate with sigma_1 = g(l1, l2) (its partial derivatives by complex
        step: exact to round-off)."""
        l2, l1 = y
        h = 1e-30
        g1 = np.imag(self._g(l1 + 1j * h, l2, c)) / h
        g2 = np.imag(self._g(l1, l2 + 1j * h, c)) / h
        dl2 = (l1 - l2) / rho
        return [dl2, (-self.rate(l1, l2, rho, c) - g2 * dl2) / g1]

    def _radial_of(self, l2, c):
        """l1 with sigma_1 = g(l1, l2) = 0 (the free inner face), the smallest root."""
        lo = (1.0 + 1e-12) / self.J(1.0, l2)      # J = 1 there (J is linear in l1)
        grid = lo * np.geomspace(1.0, 1e4, 400)
        with np.errstate(all="ignore"):
            vals = self._g(grid, l2, c)
        k = np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0]
        if k.size == 0:
            return None
        return brentq(self._g, grid[k[0]], grid[k[0] + 1], args=(l2, c), xtol=1e-15,
                      rtol=1e-15)

    def shoot(self, a, c):
        """(residual at the bath face in kT, l2(1), l1(1)) for the inner hoop stretch ``a``;
        the residual is sigma_1(1) + P_m(l2(1)), zero at equilibrium (nan: no solution)."""
        nan = (float("nan"),) * 3
        l1 = self._radial_of(a, c)
        if l1 is None:
            return nan
        with np.errstate(all="ignore"):
            sol = solve_ivp(self._rhs, (self.inner, 1.0), [a, l1], method="DOP853",
                            rtol=1e-13, atol=1e-15, args=(c,))
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            return nan
        l2s, l1s = sol.y[:, -1]
        return float(self._g(l1s, l2s, c) + self.membrane_pressure(l2s, c)), l2s, l1s

    def equilibrium(self, c, start: float):
        """The final state: the inner hoop stretch ``a`` whose free inner face
        (sigma_1 = 0) carries the equilibrium to sigma_1(1) = -P_m at the bath face,
        bracketed outward from ``start`` (the solid shape's root) and found by Brent's
        method.  Returns stretch (of the bath face), J (the gel's volume ratio), J_surface,
        l1_surface, inner_stretch and the residual with its scale (kT)."""
        lam = start
        f0 = self.shoot(lam, c)[0]
        a = lam
        if f0 != 0.0:
            step, lo, hi = 1e-3, lam, lam
            for _ in range(60):
                trial = lam * (1 + step) if f0 < 0 else lam / (1 + step)
                ft = self.shoot(trial, c)[0]
                if math.isnan(ft):
                    step *= 0.5
                    continue
                if (ft > 0) == (f0 < 0) or ft == 0.0:
                    lo, hi = sorted((lam, trial))
                    break
                step *= 2
            else:
                raise ValueError(f"no bracket of the {self.name}'s inner stretch")
            a = brentq(lambda x: self.shoot(x, c)[0], lo, hi, xtol=1e-15, rtol=1e-15)
        res, l2s, l1s = self.shoot(a, c)
        Js = self.J(l1s, l2s)
        eff = cl.principal_effective(l1s, self.principal(l1s, l2s), Js, c)
        scale = (abs(float(cl.mu_mix(Js, c))) + abs(float(eff))
                 + abs(float(self.membrane_pressure(l2s, c))))
        return {"stretch": float(l2s), "J": float(self.volume_ratio(l2s, a * self.inner)),
                "J_surface": float(Js), "l1_surface": float(l1s), "inner_stretch": float(a),
                "residual": res, "scale": scale}


class HollowSphere(Hollow, Sphere):
    """A spherical shell of dry radii ``inner`` and 1 (``geometry.inner_radius``)."""

    name = "hollow-sphere"
    solid = "sphere"


class HollowCylinder(Hollow, Cylinder):
    """A long tube of dry radii ``inner`` and 1 in plane strain at its prepared axial stretch
    (``geometry.inner_radius``)."""

    name = "hollow-cylinder"
    solid = "cylinder"


#: the one registry of the 1-D shapes: ``geometry.shape`` -> description
SHAPES = {cls.name: cls for cls in (Sphere, Cylinder, Slab, HollowSphere, HollowCylinder)}


def shape(name: str, l0: float = 1.0, inner: float = 0.0) -> Shape1D:
    """The description of the 1-D shape ``name`` at the prepared stretch ``l0`` (and the dry
    inner radius ``inner`` of a hollow shape)."""
    return SHAPES[name](l0, inner)


__all__ = ["Shape1D", "Sphere", "Cylinder", "Slab", "Hollow", "HollowSphere", "HollowCylinder",
           "SHAPES", "shape"]
