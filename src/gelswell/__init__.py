"""gelswell: swelling of free and membrane-constrained hydrogel spheres.

Nonlinear poroelasticity (Flory-Huggins mixing with concentration-dependent chi,
neo-Hookean network, deformation-dependent Darcy permeability), solved in FEniCSx as a mixed
displacement / chemical-potential problem, and cross-checked by a reduced finite-difference
solver and the exact equilibrium.
"""
__version__ = "0.2.0"

from .parameters import (PAPER_CASES, PRESETS, Parameters, ParameterError, load,  # noqa: F401
                         preset)
from .equilibrium import solve as equilibrium_state  # noqa: F401
from .results import SwellingResult  # noqa: F401
from .api import simulate  # noqa: F401
