"""The FEniCSx solver: mixed (u, mu) sphere, PETSc SNES, theta-method (Crank-Nicolson)."""
