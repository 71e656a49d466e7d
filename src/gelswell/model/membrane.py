"""Membrane laws (docs/model.md section 5): a membrane of thickness h and shear modulus G_m
on the bath surface, as a surface energy and as the pressure it exerts.

A law is a surface energy per reference area of the bath surface, ``h w(l1, l2)``, of the
in-plane stretches l1, l2 of that surface; its first variation is the Robin traction of the
weak form.  In units of (kT/Omega) a (``a`` = ``geometry.a``), with g_m = G_m Omega / kT:

* ``paper``: w = 2 G_m (l^5/5 + 1/l), l = sqrt(l1 l2); on a sphere its pressure is eq. 21,
  P_m = 2 G_m (h/a) (lambda^2 - lambda^-4);
* ``thin-shell``: the incompressible neo-Hookean membrane
  w = G_m/2 (l1^2 + l2^2 + (l1 l2)^-2 - 3); on a sphere P_m = 2 G_m (h/a) (lambda^-1 - lambda^-7);
* ``none``: free swelling.

Every function works on floats, NumPy arrays and UFL expressions; the laws are the objects
of :mod:`gelswell.model.laws` (``laws.MembraneLaw``), chosen by ``membrane.law``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from gelswell.model import laws

if TYPE_CHECKING:
    from gelswell.model.constitutive import Coefficients


def law(c: Coefficients) -> laws.MembraneLaw:
    """The membrane law of the Coefficients (``membrane.law``, :mod:`gelswell.model.laws`)."""
    return laws.get(c.law, "membrane")


def energy(l1, l2, c: Coefficients):
    """Surface energy per reference area, (h/a) w(l1, l2), in (kT/Omega) a."""
    return law(c).energy(l1, l2, c.g_m * c.h_over_a)


def energy_dl1(l1, l2, c: Coefficients):
    """d/dl1 of :func:`energy` (the law is symmetric: swap the arguments for d/dl2)."""
    return law(c).energy_dl1(l1, l2, c.g_m * c.h_over_a)


def energy_invariants(I1, Js, c: Coefficients):
    """:func:`energy` as a function of the surface invariants I1 = l1^2 + l2^2 and the area
    stretch Js = l1 l2 (what a curved 2-D or 3-D bath surface gives directly:
    I1 = tr C - N.C.N, Js = J |F^-T N|)."""
    return law(c).energy_invariants(I1, Js, c.g_m * c.h_over_a)


def pressure(lam, c: Coefficients):
    """True pressure P_m(lambda) of the membrane on a sphere of stretch lambda
    (docs/model.md section 5): the variation of :func:`energy` at l1 = l2 = lambda divided by
    the area stretch lambda^2.

    ``paper`` (eq. 21): 2 G_m (h/a) (lambda^2 - lambda^-4);
    ``thin-shell``: 2 G_m (h/a) (lambda^-1 - lambda^-7); ``none``: 0.
    """
    return law(c).pressure(lam, c.g_m * c.h_over_a)


def pressure_dlam(lam, c: Coefficients):
    """d P_m / d lambda (sphere)."""
    return law(c).pressure_dlam(lam, c.g_m * c.h_over_a)


def cylinder_pressure(lam, lam_z, c: Coefficients):
    """True pressure of the membrane on a long cylinder of hoop stretch ``lam`` held at the
    axial stretch ``lam_z``: (d w / d l1)(lam, lam_z) / (lam lam_z) (only the hoop stretch
    follows the radial displacement; lam lam_z is the area stretch)."""
    return energy_dl1(lam, lam_z, c) / (lam * lam_z)
