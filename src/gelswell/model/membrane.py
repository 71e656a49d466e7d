"""Membrane laws (docs/model.md section 5): the true pressure a membrane of thickness h and
shear modulus G_m exerts on a sphere of dry radius a, in units of kT/Omega.

``paper`` (eq. 21, the default): P_m = 2 G_m (h/a) (lambda^2 - lambda^-4);
``thin-shell``: P_m = 2 G_m (h/a) (lambda^-1 - lambda^-7); ``none``: free swelling.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .constitutive import Coefficients


def pressure(lam, c: Coefficients):
    """True pressure P_m(lambda) that the membrane exerts on the gel (docs/model.md section 5).

    ``paper`` (eq. 21): 2 G_m (h/a) (lambda^2 - lambda^-4);
    ``thin-shell``: 2 G_m (h/a) (lambda^-1 - lambda^-7); ``none``: 0.
    """
    if c.law == "none":
        return 0.0 * lam
    if c.law == "paper":
        return 2 * c.g_m * c.h_over_a * (lam**2 - lam**-4)
    if c.law == "thin-shell":
        return 2 * c.g_m * c.h_over_a * (lam**-1 - lam**-7)
    raise ValueError(f"unknown membrane law {c.law!r}")


def pressure_dlam(lam, c: Coefficients):
    """d P_m / d lambda."""
    if c.law == "none":
        return 0.0 * lam
    if c.law == "paper":
        return 2 * c.g_m * c.h_over_a * (2 * lam + 4 * lam**-5)
    if c.law == "thin-shell":
        return 2 * c.g_m * c.h_over_a * (-lam**-2 + 7 * lam**-8)
    raise ValueError(f"unknown membrane law {c.law!r}")
