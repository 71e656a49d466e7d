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

Every function works on floats, NumPy arrays and UFL expressions.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gelswell.model.constitutive import Coefficients

LAWS = ("none", "paper", "thin-shell")


def _unknown(c) -> ValueError:
    return ValueError(f"unknown membrane law {c.law!r}")


def energy(l1, l2, c: Coefficients):
    """Surface energy per reference area, (h/a) w(l1, l2), in (kT/Omega) a."""
    k = c.g_m * c.h_over_a
    if c.law == "none":
        return 0.0 * l1
    if c.law == "paper":
        L = (l1 * l2) ** 0.5
        return 2 * k * (L**5 / 5 + 1 / L)
    if c.law == "thin-shell":
        return k / 2 * (l1**2 + l2**2 + (l1 * l2) ** -2 - 3)
    raise _unknown(c)


def energy_dl1(l1, l2, c: Coefficients):
    """d/dl1 of :func:`energy` (the law is symmetric: swap the arguments for d/dl2)."""
    k = c.g_m * c.h_over_a
    if c.law == "none":
        return 0.0 * l1
    if c.law == "paper":
        L = (l1 * l2) ** 0.5
        return k * (L**5 - 1 / L) / l1
    if c.law == "thin-shell":
        return k * (l1 - l1**-3 * l2**-2)
    raise _unknown(c)


def energy_invariants(I1, Js, c: Coefficients):
    """:func:`energy` as a function of the surface invariants I1 = l1^2 + l2^2 and the area
    stretch Js = l1 l2 (what a curved 2-D or 3-D bath surface gives directly:
    I1 = tr C - N.C.N, Js = J |F^-T N|)."""
    k = c.g_m * c.h_over_a
    if c.law == "none":
        return 0.0 * Js
    if c.law == "paper":
        return 2 * k * (Js**2.5 / 5 + Js**-0.5)
    if c.law == "thin-shell":
        return k / 2 * (I1 + Js**-2 - 3)
    raise _unknown(c)


def pressure(lam, c: Coefficients):
    """True pressure P_m(lambda) of the membrane on a sphere of stretch lambda
    (docs/model.md section 5): the variation of :func:`energy` at l1 = l2 = lambda divided by
    the area stretch lambda^2.

    ``paper`` (eq. 21): 2 G_m (h/a) (lambda^2 - lambda^-4);
    ``thin-shell``: 2 G_m (h/a) (lambda^-1 - lambda^-7); ``none``: 0.
    """
    if c.law == "none":
        return 0.0 * lam
    if c.law == "paper":
        return 2 * c.g_m * c.h_over_a * (lam**2 - lam**-4)
    if c.law == "thin-shell":
        return 2 * c.g_m * c.h_over_a * (lam**-1 - lam**-7)
    raise _unknown(c)


def pressure_dlam(lam, c: Coefficients):
    """d P_m / d lambda (sphere)."""
    if c.law == "none":
        return 0.0 * lam
    if c.law == "paper":
        return 2 * c.g_m * c.h_over_a * (2 * lam + 4 * lam**-5)
    if c.law == "thin-shell":
        return 2 * c.g_m * c.h_over_a * (-lam**-2 + 7 * lam**-8)
    raise _unknown(c)


def cylinder_pressure(lam, lam_z, c: Coefficients):
    """True pressure of the membrane on a long cylinder of hoop stretch ``lam`` held at the
    axial stretch ``lam_z``: (d w / d l1)(lam, lam_z) / (lam lam_z) (only the hoop stretch
    follows the radial displacement; lam lam_z is the area stretch)."""
    return energy_dl1(lam, lam_z, c) / (lam * lam_z)
