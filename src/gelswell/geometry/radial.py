"""Kinematics and measure per geometry.

Only the sphere on a 1-D radial mesh is implemented: the reference coordinate is the
dimensionless dry radius ``rho`` in [0, 1], the unknown a scalar radial displacement ``u``
(in units of the dry radius ``a``), and every volume integral carries ``rho^2 d rho``.
The constitutive law sees a full 3x3 deformation gradient, so a slab, a cylinder or a 3-D
mesh is a new class here with the same four methods.
"""
from __future__ import annotations

import ufl


class Sphere1D:
    """Spherically symmetric kinematics: F = diag(1 + u', 1 + u/rho, 1 + u/rho)."""

    name = "sphere"

    def __init__(self, msh):
        self.msh = msh
        self.rho = ufl.SpatialCoordinate(msh)[0]

    def weight(self):
        """Spherical weighting of the volume measure."""
        return self.rho**2

    def F(self, u):
        """Deformation gradient of the radial displacement ``u``."""
        lr = 1 + u.dx(0)
        lt = 1 + u / self.rho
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
