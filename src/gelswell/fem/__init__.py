"""The FEniCSx solver: mixed (u, mu) problem, PETSc SNES, theta-method (Crank-Nicolson)."""
