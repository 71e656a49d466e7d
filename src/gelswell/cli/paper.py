"""``gelswell paper``: reproduce the paper's Figs. 3-8 and its table
(:func:`gelswell.studies.paper.make_paper`)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from gelswell.cli.common import EXIT_NOT_CONVERGED, check_out, out_arg
from gelswell.errors import SolverFailure
from gelswell.mpi import is_root
from gelswell.studies.paper import make_paper


def cmd_paper(args) -> int:
    out = check_out(out_arg(args.out, None))
    t0 = time.perf_counter()
    try:
        made = make_paper(out, quick=args.quick, progress=not args.quiet,
                          fig7=not args.no_fig7, jobs=args.jobs, stepping=args.stepping)
    except SolverFailure as exc:
        if is_root():
            sys.stderr.write(f"gelswell paper: {exc}\n")
        return EXIT_NOT_CONVERGED
    if is_root():
        print(f"paper figures and table written to {out}/ ({len(made['paths'])} files, "
              f"{time.perf_counter() - t0:.1f} s): "
              + ", ".join(p.name for p in made["paths"]))
    return 0


def add(subparsers) -> None:
    """Register ``gelswell paper``."""
    q = subparsers.add_parser(
        "paper", help="reproduce the paper's Figs. 3-8 and its numbers",
        description="Run the paper's three cases (free, G_m = 1.14 and 2.24 MPa) and their "
        "constant-chi variants with the FEM solver to 20 h (paper time scale), save each case "
        "into DIR/CASE, fit the Tanaka-Fillmore model, run the parametric study (Fig. 7), "
        "draw fig3-fig8 (PNG and PDF) and write paper_table.md / paper_table.csv.")
    q.add_argument("--out", default=str(Path("results") / "paper"), metavar="DIR",
                   help="output folder (default results/paper)")
    q.add_argument("--quick", action="store_true",
                   help="reduced resolution (adaptive runs n_elements=120, time_tol=1e-3; "
                   "geometric ones n_steps=120)")
    q.add_argument("--stepping", choices=("adaptive", "geometric"), default=None,
                   help="time steps of every run (default: the six cases of the figures and "
                   "the table geometric, version 0.2.0's grid, so that the table is 0.2.0's "
                   "to round-off; the Fig. 7 sweep adaptive)")
    q.add_argument("--quiet", action="store_true", help="no progress output")
    q.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="processes for the Fig. 7 cases (default 1)")
    q.add_argument("--no-fig7", action="store_true",
                   help="skip Fig. 7 (the parametric study) and its table rows")
    q.set_defaults(func=cmd_paper)
