"""``gelswell run``: one transient simulation into an output folder."""
from __future__ import annotations

import math
import sys
from pathlib import Path

from gelswell.api import resume, simulate
from gelswell.cli.common import (
    EXIT_NOT_CONVERGED,
    add_param_args,
    check_compiler_cache,
    mpi_comm,
    out_arg,
    params_from_args,
    progress_wanted,
)
from gelswell.errors import ParameterError, SolverFailure
from gelswell.model import stability
from gelswell.mpi import is_root


def cmd_resume(args) -> int:
    given = [name for name, v in (("--preset", args.preset is not None),
                                  ("--set", args.set), ("--config", args.config is not None),
                                  ("--hours", args.hours is not None),
                                  ("--time-scale", args.time_scale),
                                  ("--out", args.out is not None),
                                  ("--no-fields", args.no_fields)) if v]
    if args.solver != "fem":
        given.append("--solver")
    if given:
        raise ParameterError("--resume continues a run with its own parameters, end time and "
                             "folder: drop " + ", ".join(given) + ".")
    check_compiler_cache()
    try:
        res = resume(args.resume, progress=progress_wanted(args), comm=mpi_comm())
    except SolverFailure as exc:
        if is_root():
            sys.stderr.write(f"gelswell run: {exc}\n")
        return EXIT_NOT_CONVERGED
    return _report(res, res.parameters.get("name", "run"), res.solver, Path(args.resume))


def _report(res, name: str, solver: str, out: Path) -> int:
    if is_root():
        for w in res.warnings:
            sys.stderr.write(f"gelswell run: warning: {w}\n")
        s = res.summary()
        t95 = s["time_to_95pct_h"]
        t95_text = f"after {t95:.3g} h" if t95 is not None else "not reached yet"
        eq = s["equilibrium_stretch"]
        eq_text = (f"equilibrium {eq:.6f}" if eq is not None and math.isfinite(eq) else
                   "no homogeneous equilibrium: the change is measured to the last stretch")
        print(f"{name} ({solver}, time scale '{res.time_scale}'): "
              f"final stretch {s['final_stretch']:.6f} at {s['t_end_h']:.3g} h "
              f"({eq_text}); 95 % of the change {t95_text}; outputs in {out}/")
        least = (res.stats.get("surface_margin_min") or {}).get("value")
        covered = res.parameters.get("membrane.law", "none") != "none"
        words = stability.describe(s.get("surface_stability", {}), covered=covered,
                                   least_margin=least)
        if words is not None:
            print(f"surface: {words}")
    return 0


def cmd_run(args) -> int:
    if args.resume is not None:
        return cmd_resume(args)
    params = params_from_args(args)
    if args.time_scale:
        params = params.with_values({"numerics.time_scale": args.time_scale})
    out = out_arg(args.out, Path("results") / params.name)
    if args.solver == "fem":
        check_compiler_cache()
    try:
        extra = {"xdmf": False} if args.no_fields and args.solver == "fem" else {}
        res = simulate(params, solver=args.solver, hours=args.hours, out_dir=out,
                       progress=progress_wanted(args), comm=mpi_comm(), **extra)
    except SolverFailure as exc:
        if is_root():
            sys.stderr.write(f"gelswell run: {exc}\n")
        return EXIT_NOT_CONVERGED
    return _report(res, params.name, args.solver, out)


def add(sub) -> None:
    q = sub.add_parser("run", help="transient swelling simulation",
                       description="Run a transient simulation and write history.csv, "
                       "profiles.npz, summary.json and an XDMF file into --out.")
    add_param_args(q)
    q.add_argument("--solver", default="fem", choices=["fem", "fd"],
                   help="fem: FEniCSx mixed (u, mu) solver (default); fd: reduced J-form")
    q.add_argument("--hours", type=float, default=None, help="end time in hours (default 20)")
    q.add_argument("--time-scale", choices=["paper", "physical"], default=None,
                   help="mapping of tau to seconds (default: numerics.time_scale, 'paper')")
    q.add_argument("--out", metavar="DIR", help="output folder (default results/PRESET)")
    q.add_argument("--quiet", action="store_true", help="no progress bar (there is none "
                   "either when stderr is not a terminal)")
    q.add_argument("--no-fields", action="store_true", help="fem: no fields.xdmf/fields.h5 "
                   "(the one output HDF5 writes as the run goes, not whole-or-nothing)")
    q.add_argument("--resume", metavar="DIR", help="continue the interrupted serial run (fem "
                   "or fd) in DIR from its last checkpoint (DIR/checkpoint.npz, written at every "
                   "profile output time), with its own parameters and end time")
    q.set_defaults(func=cmd_run)
