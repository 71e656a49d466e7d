"""The paper's Figs. 3-8 and its table of reported numbers (``gelswell paper``).

Modules: :mod:`~gelswell.studies.paper.cases` (the cases: parameters, running, loading),
:mod:`~gelswell.studies.paper.table` (the table of the paper's numbers, the early-time power
law), :mod:`~gelswell.studies.paper.tf` (the Tanaka-Fillmore fits of Fig. 8),
:mod:`~gelswell.studies.paper.profiles` (Figs. 3-5), :mod:`~gelswell.studies.paper.kinetics`
(Figs. 6 and 8), :mod:`~gelswell.studies.paper.fig7` (Fig. 7, the parametric study) and
:mod:`~gelswell.studies.paper.make` (the whole reproduction).  The figures can be rebuilt
from saved outputs without re-running the solver::

    from gelswell.studies import paper
    results = paper.load_cases("results/paper")
    paper.make_figures(results, "results/paper")          # Figs. 3-6
    cchi = paper.load_cases("results/paper", paper.CONSTANT_CHI_CASES)
    paper.fig8(results, cchi, paper.tf_fits(results), Path("results/paper"))
"""
from gelswell.studies.paper.cases import (
    CASE_COLORS,
    CASE_LABELS,
    CONSTANT_CHI_CASES,
    QUICK_VALUES,
    case_parameters,
    dry_radius,
    equilibria,
    load_cases,
    run_cases,
)
from gelswell.studies.paper.kinetics import FIT_SHIFT, fig6, fig8
from gelswell.studies.paper.make import CASE_FIGURES, FIGURES, make_figures, make_paper
from gelswell.studies.paper.profiles import PROFILE_CASES, RESOLVED_FROM_H, fig3, fig4, fig5
from gelswell.studies.paper.table import (
    EQ_FRACTION,
    FIT_END_FRACTION,
    FIT_START_FACTOR,
    FIT_WINDOW_TEXT,
    INTERPOLATION,
    PAPER_STRETCH,
    RATIO_TIMES_H,
    constant_chi_rows,
    paper_table,
    power_law_fit,
    read_table,
    tf_rows,
    write_table,
)
from gelswell.studies.paper.tf import TF_FINAL_RADIUS, TF_FIT_POINTS, tf_fit, tf_fits, tf_stretch

__all__ = ["CASE_COLORS", "CASE_LABELS", "CONSTANT_CHI_CASES", "QUICK_VALUES", "case_parameters",
           "dry_radius", "equilibria", "load_cases", "run_cases", "FIT_SHIFT", "fig6", "fig8",
           "CASE_FIGURES", "FIGURES", "make_figures", "make_paper", "RESOLVED_FROM_H",
           "PROFILE_CASES", "fig3", "fig4", "fig5", "EQ_FRACTION", "FIT_END_FRACTION",
           "FIT_START_FACTOR", "FIT_WINDOW_TEXT", "INTERPOLATION", "PAPER_STRETCH",
           "RATIO_TIMES_H", "constant_chi_rows", "paper_table", "power_law_fit", "read_table",
           "tf_rows", "write_table", "TF_FINAL_RADIUS", "TF_FIT_POINTS", "tf_fit", "tf_fits",
           "tf_stretch"]
