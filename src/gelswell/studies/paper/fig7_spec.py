"""What the paper's Fig. 7 covers: the parameter ranges, the cases, their colours and the
reference exponents; shared by the runs and fits (:mod:`gelswell.studies.paper.fig7`) and the
drawing (:mod:`gelswell.studies.paper.fig7_plot`)."""
from __future__ import annotations

import numpy as np

from gelswell.model import equilibrium
from gelswell.model.parameters import Parameters
from gelswell.model.presets import preset
from gelswell.studies.sweep.result import SweepResult

FIT_RANGE_GM = (1e6, 1e7)
FIT_POINTS = 11
#: A wider fit range (three decades), reported beside: it happens to give the paper's -0.102.
FIT_RANGE_GM_WIDE = (1e4, 1e7)
#: Exponent of lambda in eq. (23) of the paper (lambda^8 ~ T/G_m).
EQ23_EXPONENT = -1.0 / 8.0
PAPER_EXPONENT_STRETCH = -0.102
PAPER_EXPONENT_STRESS = 0.796
#: End time (tau = D0 t / a^2) of the Fig. 7 kinetics: every case reaches its equilibrium.
FIG7_TAU_END = 2000.0
#: Reduced numerics of ``quick`` (adaptive steps, the default; geometric steps, 0.2.0's).
FIG7_QUICK_VALUES = {"numerics.time_tol": 1e-3}
FIG7_QUICK_GEOMETRIC_VALUES = {"numerics.n_steps": 120}
FIG7_CASES = ("free", "membrane-2.24MPa")
#: Left end of the kinetics axes (tau): nothing visible happens before.
FIG7_TAU_MIN = 1e-4
FIG7_COLORS = {"free": "tab:blue", "membrane-2.24MPa": "tab:red"}
FIG7_CMAPS = {"free": "Blues", "membrane-2.24MPa": "Reds"}
#: The parameters varied for both gels: key, panel letter of its kinetics, symbol.
FIG7_PANELS = (("material.N", "(b)", r"$N$"), ("material.alpha", "(c)", r"$\alpha$"),
               ("material.chi0", "(d)", r"$\chi_0$"))
#: The paper's statement on each of them (the table's comments).
FIG7_STATEMENTS = {
    "material.N": "N matters for free swelling, hardly for constrained (Fig. 7f)",
    "material.alpha": "alpha matters for free swelling, hardly for constrained (Fig. 7g)",
    "material.chi0": "chi0 non-negligible in both cases, less relevant than N and alpha in the "
                     "free case (Fig. 7h)",
}


def fig7_ranges(quick: bool = False) -> dict:
    """Kinetics values and dense equilibrium values of the four parameters of Fig. 7.

    G_m from 1 kPa to 10 MPa (the paper's range); N and alpha a decade either side of the
    preset (the paper: 'centered on the previously fixed value'); chi0 from 0.49 to 0.51.
    The preset value is always one of the kinetics values (exactly)."""
    base = preset("free").material
    nk, nd, ngk, ng = (3, 11, 5, 17) if quick else (5, 21, 9, 41)
    dec = 10.0 ** np.linspace(-1.0, 1.0, nk)
    dense = 10.0 ** np.linspace(-1.0, 1.0, nd)
    return {
        "membrane.G_m": dict(kinetics=[float(x) for x in 10.0 ** np.linspace(3, 7, ngk)],
                             dense=[float(x) for x in 10.0 ** np.linspace(3, 7, ng)],
                             preset=(1.14e6, 2.24e6), label=r"$G_m$ (Pa)"),
        "material.N": dict(kinetics=[float(base.N * x) for x in dec],
                           dense=[float(base.N * x) for x in dense], preset=(base.N,),
                           label=r"$N$ (m$^{-3}$)"),
        "material.alpha": dict(kinetics=[float(base.alpha * x) for x in dec],
                               dense=[float(base.alpha * x) for x in dense],
                               preset=(base.alpha,), label=r"$\alpha$"),
        "material.chi0": dict(kinetics=[float(x) for x in np.linspace(0.49, 0.51, nk)],
                              dense=[float(x) for x in np.linspace(0.49, 0.51, nd)],
                              preset=(base.chi0,), label=r"$\chi_0$"),
    }


# -------------------------------------------------------------- power laws ----

def equilibrium_stress(params: Parameters) -> float:
    """The surface stress of the exact equilibrium (Pa)."""
    return equilibrium.solve(params).surface_stress_Pa


def ok_rows(s: SweepResult) -> list[int]:
    return [i for i, r in enumerate(s.rows) if r["status"] == "ok"]
