"""Fit the model to measured swelling curves (``gelswell fit``; docs/fitting.md).

Several curves (the diameter of one bead against time, one case each) are fitted jointly:
the material is shared.  The modules:

* :mod:`~gelswell.studies.fit.data`: :class:`Curve`, :func:`read_curve` (CSV files) and
  the case of a curve (:func:`parse_spec`, :func:`membrane_section`);
* :mod:`~gelswell.studies.fit.keys`: what can be fitted, :class:`FitKey`,
  :func:`parse_keys`, bounds and the optimiser's variables;
* :mod:`~gelswell.studies.fit.model`: the model of the curves (plateaus from the exact
  equilibrium, transients rescaled in time), :func:`solve_transient`,
  :func:`synthetic_curve`;
* :mod:`~gelswell.studies.fit.stages`: :func:`fit`, the staged estimate and the refinement;
* :mod:`~gelswell.studies.fit.stats`: Jacobians, covariance, what is not determined;
* :mod:`~gelswell.studies.fit.result`: :class:`FitResult`, :class:`CurveFit` and the files.
"""
from gelswell.studies.fit.data import Curve, membrane_section, parse_spec, read_curve
from gelswell.studies.fit.keys import (
    FINAL_STATE_KEYS,
    FITTABLE_KEYS,
    KINETIC_KEYS,
    FitKey,
    parse_keys,
)
from gelswell.studies.fit.model import (
    PLATEAU_FRACTION,
    FitError,
    equilibrium_stretch,
    seconds_per_tau,
    solve_transient,
    synthetic_curve,
    tau_end_for,
)
from gelswell.studies.fit.result import CurveFit, FitResult
from gelswell.studies.fit.stages import fit
from gelswell.studies.fit.stats import CORRELATION_WARNING

__all__ = [
    "Curve", "CurveFit", "FitKey", "FitResult", "FitError", "read_curve", "parse_keys",
    "parse_spec", "membrane_section", "fit", "equilibrium_stretch", "synthetic_curve",
    "solve_transient", "seconds_per_tau", "tau_end_for", "FINAL_STATE_KEYS", "KINETIC_KEYS",
    "FITTABLE_KEYS", "PLATEAU_FRACTION", "CORRELATION_WARNING",
]
