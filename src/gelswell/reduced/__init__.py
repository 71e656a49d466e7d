"""Solvers independent of FEniCSx: the paper's reduced J-form by finite volumes (``fd``)
and the Tanaka-Fillmore linear model (``tanaka_fillmore``)."""
