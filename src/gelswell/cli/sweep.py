"""``gelswell sweep``: one preset for every value of one parameter (gelswell.studies.sweep)."""
from __future__ import annotations

import sys
from pathlib import Path

from gelswell.cli.common import (
    EXIT_NOT_CONVERGED,
    add_param_args,
    check_out,
    out_arg,
    params_from_args,
)
from gelswell.errors import ParameterError
from gelswell.studies.sweep import DEFAULT_HOURS, SOLVERS, run_sweep
from gelswell.studies.sweep.values import parse_values, value_text


def _report_failures(sweep, args, out: Path) -> None:
    bad = [r for r in sweep.rows if r["status"] != "ok"]
    sys.stderr.write(f"gelswell sweep: {len(bad)} of {len(sweep.rows)} cases failed (see the "
                     f"message column of {out / 'sweep.csv'}); first: case {bad[0]['case']} "
                     f"({args.param}={value_text(bad[0][args.param])}): "
                     f"{bad[0]['message']}\n")


def cmd_sweep(args) -> int:
    from mpi4py import MPI
    comm = MPI.COMM_WORLD
    params = params_from_args(args)
    values = parse_values(params, args.param, values=args.values, logspace=args.logspace,
                          linspace=args.linspace)
    if args.jobs < 1:
        raise ParameterError(f"--jobs {args.jobs} is not allowed: it must be at least 1.")
    if comm.size > 1 and args.jobs > 1:
        raise ParameterError(f"--jobs {args.jobs} cannot be combined with mpirun -n "
                             f"{comm.size}: under mpirun the cases are split across the ranks, "
                             "so drop --jobs.")
    out = check_out(out_arg(args.out, Path("results") / f"sweep-{params.name}-{args.param}"))
    sweep = run_sweep(params, args.param, values, solver=args.solver, out=out, jobs=args.jobs,
                      comm=comm, hours=args.hours, tau_end=args.tau_end,
                      progress=not args.quiet, plots=not args.no_plots)
    if comm.rank != 0:
        return EXIT_NOT_CONVERGED if sweep.failed else 0
    n = len(sweep.rows)
    print(f"sweep of {args.param} over {n} values ({args.solver}): {n - sweep.failed} ok "
          f"({sweep.reused} reused from {out}/cases), {sweep.failed} failed; "
          f"{sweep.wall_s:.1f} s with {sweep.info['jobs']} job(s) x {sweep.info['mpi_size']} "
          f"rank(s); sweep.csv{'' if args.no_plots else ' and plots'} in {out}/", flush=True)
    if sweep.failed:
        _report_failures(sweep, args, out)
        return EXIT_NOT_CONVERGED
    return 0


def add(subparsers) -> None:
    """Register ``gelswell sweep``."""
    q = subparsers.add_parser(
        "sweep", help="parameter sweep: every case, sweep.csv and plots",
        description="Run the preset (with --config/--set) for every value of one parameter "
        "and write sweep.csv (one row per case), sweep.json (timings), the plots "
        "sweep_kinetics and sweep_final, and each case's outputs into OUT/cases/ (a cache: "
        "a restarted sweep reuses the finished cases). Cases run in --jobs processes, or "
        "split across the ranks under mpirun. Exit status 3 if some case failed.")
    add_param_args(q)
    q.add_argument("--param", required=True, metavar="KEY",
                   help="the swept key, e.g. membrane.G_m, material.N, material.chi0")
    g = q.add_mutually_exclusive_group(required=True)
    g.add_argument("--values", metavar="V1,V2,...", help="the values, comma-separated")
    g.add_argument("--logspace", metavar="LO,HI,N", help="N log-spaced values from LO to HI")
    g.add_argument("--linspace", metavar="LO,HI,N", help="N evenly spaced values from LO to HI")
    q.add_argument("--solver", default="fem", choices=list(SOLVERS),
                   help="fem (default), fd, or equilibrium (the exact final state only)")
    e = q.add_mutually_exclusive_group()
    e.add_argument("--hours", type=float, default=None,
                   help=f"end time in hours (default {DEFAULT_HOURS:g}: the time grid is "
                   "geometric, so a long end time is cheap and the cases reach equilibrium)")
    e.add_argument("--tau-end", type=float, default=None, dest="tau_end",
                   help="end time in tau = D0 t / a^2 instead of --hours")
    q.add_argument("--out", metavar="DIR",
                   help="output folder (default results/sweep-PRESET-KEY)")
    q.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="processes on this machine (default 1); not with mpirun -n K > 1")
    q.add_argument("--no-plots", action="store_true", help="write sweep.csv only")
    q.add_argument("--quiet", action="store_true", help="no progress lines")
    q.set_defaults(func=cmd_sweep)
