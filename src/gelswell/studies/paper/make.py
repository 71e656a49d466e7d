"""The whole reproduction of the paper: run the cases, fit, draw, tabulate.

:func:`make_paper` runs the paper's three cases and their constant-chi variants with the FEM
solver to 20 h (paper time scale, docs/model.md section 7), saves each into ``out/CASE``, fits
the Tanaka-Fillmore model to the full-model histories, runs the parametric study of Fig. 7
(:func:`gelswell.studies.paper.fig7.paper_fig7`), draws ``fig3`` ... ``fig8`` (PNG and PDF)
and writes ``paper_table.md`` / ``paper_table.csv``.  :func:`make_figures` redraws Figs. 3-6
from saved outputs.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

from gelswell.mpi import is_root
from gelswell.results import SwellingResult
from gelswell.studies.drawing import Drawer
from gelswell.studies.paper.cases import CONSTANT_CHI_CASES, run_cases
from gelswell.studies.paper.kinetics import fig6, fig8
from gelswell.studies.paper.profiles import fig3, fig4, fig5
from gelswell.studies.paper.table import paper_table, write_table
from gelswell.studies.paper.tf import tf_fits

FIGURES = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8")
#: Figures drawn by :func:`make_figures` from the three paper cases alone.
CASE_FIGURES = ("fig3", "fig4", "fig5", "fig6")


def make_figures(results: Mapping[str, SwellingResult], out: str | Path) -> list[Path]:
    """Draw Figs. 3-6 (PNG + PDF) into ``out`` (Fig. 8:
    :func:`gelswell.studies.paper.kinetics.fig8`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for f in (fig3, fig4, fig5, fig6):
        paths += f(results, out)
    return paths


#: the time steps of the six cases that the figures and the table are made from when
#: ``stepping`` is not given: version 0.2.0's geometric grid, so that the table is 0.2.0's to
#: round-off (its rows read at early times and its fits move by up to 4e-3 with the grid, and
#: neither grid is the closer to a converged run on all of them: docs/paper.md); the Fig. 7
#: sweep runs with the default (adaptive) steps
CASES_STEPPING = "geometric"


def make_paper(out: str | Path = "results/paper", *, quick: bool = False,
               progress: bool = True, fig7: bool = True, jobs: int = 1,
               stepping: str | None = None, background: bool | None = None) -> dict:
    """Run the three cases and their constant-chi variants, save them, fit the TF model, run
    the parametric study (``fig7``), draw the figures, write the table.

    Figs. 3-6 and 7 are drawn in a second process while the next runs compute
    (``background``; None: when there is more than one CPU and no mpirun,
    :class:`gelswell.studies.drawing.Drawer`).  Returns ``results``, ``constant_chi`` (the
    runs), ``tf`` (the fits) and ``paths`` (the files written; figures and table on the root
    rank only).  ``stepping`` (adaptive or geometric) sets the time steps of every run;
    None: :data:`CASES_STEPPING` for the six cases, the default for Fig. 7."""
    out = Path(out)
    root = is_root()
    cases_stepping = stepping or CASES_STEPPING
    with Drawer(background) as drawer:
        results = run_cases(out, quick=quick, progress=progress, stepping=cases_stepping)
        figs36 = drawer.submit(make_figures, results, out) if root else None
        cchi = run_cases(out, quick=quick, progress=progress, cases=CONSTANT_CHI_CASES,
                         stepping=cases_stepping)
        made7 = {}
        if fig7:
            from gelswell.studies.paper.fig7 import paper_fig7
            made7 = paper_fig7(out, quick=quick, progress=progress, jobs=jobs,
                               stepping=stepping, drawer=drawer)
        tf, paths = {}, []
        if root:
            tf = tf_fits(results)
            paths8 = fig8(results, cchi, tf, out)
            table = write_table(paper_table(results, cchi, tf, list(made7.get("rows", []))),
                                out)
            paths = (figs36.result() + (made7["figure"].result() if made7 else [])
                     + paths8 + list(table))
    return dict(results=results, constant_chi=cchi, tf=tf, paths=paths)
