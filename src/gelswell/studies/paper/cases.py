"""The paper's cases: their parameters, running them with the FEM solver, reading them back.

The three cases are :data:`gelswell.model.presets.PAPER_CASES` (free, G_m = 1.14 and 2.24 MPa);
:data:`CONSTANT_CHI_CASES` are their constant-chi variants (chi1 = 0, alpha = 220, paper
section 7.1).  Each case runs to 20 h under the paper's time scale (docs/model.md section 7).
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Mapping

from gelswell.api import simulate
from gelswell.errors import ParameterError
from gelswell.model import equilibrium
from gelswell.model.parameters import STEPPINGS
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.mpi import is_root
from gelswell.results import SwellingResult

#: Reduced resolution of ``--quick`` (coarser meshes struggle with the initial jump), with
#: adaptive steps (the default) and with geometric steps (0.2.0's ``--quick``).
QUICK_VALUES = {"numerics.n_elements": 120, "numerics.time_tol": 1e-3}
QUICK_GEOMETRIC_VALUES = {"numerics.n_elements": 120, "numerics.n_steps": 120}


def resolution(quick: bool, stepping: str | None, adaptive_quick: dict,
               geometric_quick: dict) -> dict:
    """The parameter values of a paper run: ``stepping`` (None: the default, adaptive) and,
    if ``quick``, the reduced resolution of that stepping."""
    if stepping is not None and stepping not in STEPPINGS:
        raise ParameterError(f"stepping {stepping!r} is not allowed: choose adaptive or "
                             "geometric.")
    values = {} if stepping is None else {"numerics.stepping": stepping}
    if quick:
        values.update(geometric_quick if stepping == "geometric" else adaptive_quick)
    return values
#: Fig. 8: the constant-chi variants of the paper's cases (paper section 7.1).
CONSTANT_CHI_CASES = tuple(f"{c}-constant-chi" for c in PAPER_CASES)
#: Labels and line colours of the three cases.
CASE_LABELS = {"free": "free", "membrane-1.14MPa": r"$G_m$ = 1.14 MPa",
               "membrane-2.24MPa": r"$G_m$ = 2.24 MPa"}
CASE_COLORS = {"free": "tab:blue", "membrane-1.14MPa": "tab:orange",
               "membrane-2.24MPa": "tab:green"}


def case_parameters(name: str, quick: bool = False, stepping: str | None = None):
    """The preset ``name``, at the ``--quick`` resolution if ``quick``, with the time steps
    ``stepping`` (None: the default)."""
    values = resolution(quick, stepping, QUICK_VALUES, QUICK_GEOMETRIC_VALUES)
    return preset(name).with_values(values) if values else preset(name)


def run_cases(out: str | Path | None = None, *, quick: bool = False, hours: float = 20.0,
              progress: bool = True, cases=PAPER_CASES,
              stepping: str | None = None) -> dict[str, SwellingResult]:
    """Run the paper's cases with the FEM solver; save each into ``out/CASE`` if given."""
    results = {}
    for i, name in enumerate(cases, 1):
        t0 = time.perf_counter()
        res = simulate(case_parameters(name, quick, stepping), solver="fem", hours=hours,
                       out_dir=None if out is None else Path(out) / name, progress=progress)
        results[name] = res
        if progress and is_root():
            print(f"[{i}/{len(cases)}] {name}: final stretch {res.final_stretch:.5f} at "
                  f"{res.time_h[-1]:.3g} h (equilibrium {res.equilibrium_stretch:.5f}), "
                  f"{time.perf_counter() - t0:.1f} s", flush=True)
    return results


def load_cases(out: str | Path, cases=PAPER_CASES) -> dict[str, SwellingResult]:
    """Read back the outputs :func:`run_cases` saved."""
    return {name: SwellingResult.load(Path(out) / name) for name in cases}


def equilibria(results: Mapping[str, SwellingResult]) -> dict:
    """Exact final states of the cases (the root does not depend on the numerics)."""
    for name in results:
        if name not in PAPER_CASES + CONSTANT_CHI_CASES:
            raise ParameterError(f"unknown case {name!r}: the paper table needs one of "
                                 + ", ".join(PAPER_CASES + CONSTANT_CHI_CASES) + ".")
    return {name: equilibrium.solve(preset(name)) for name in results}


def dry_radius(res: SwellingResult) -> float:
    """The dry radius ``geometry.a`` (m) of a result (the preset's if the result lacks it)."""
    a = res.parameters.get("geometry.a") if res.parameters else None
    return float(a) if a is not None else preset("free").geometry.a
