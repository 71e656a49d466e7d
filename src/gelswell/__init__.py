"""gelswell: swelling of free and membrane-constrained hydrogels.

Nonlinear poroelasticity (Flory-Huggins mixing with concentration-dependent chi,
neo-Hookean network, deformation-dependent Darcy permeability), solved in FEniCSx as a mixed
displacement / chemical-potential problem, and cross-checked by a reduced finite-difference
solver and the exact equilibrium.  The model: docs/model.md; the map of the code:
docs/design.md.
"""
__version__ = "0.4.0"

from gelswell.api import simulate
from gelswell.errors import ParameterError, SolverFailure
from gelswell.model.equilibrium import solve as equilibrium_state
from gelswell.model.parameters import Parameters
from gelswell.model.presets import PAPER_CASES, PRESETS, load, preset
from gelswell.results import SwellingResult
from gelswell.results.fields import Fields, read_fields

__all__ = ["PAPER_CASES", "PRESETS", "Fields", "ParameterError", "Parameters", "SolverFailure",
           "SwellingResult", "equilibrium_state", "load", "preset", "read_fields", "simulate"]
