"""Shapes: everything a solver needs to know of the geometry (measure weight, F(u), its
variation, gradients, the named boundaries and the surface observables)."""
