"""``gelswell fit``: fit model parameters to measured swelling curves (docs/fitting.md)."""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from gelswell.cli.common import (
    EXIT_NOT_CONVERGED,
    add_param_args,
    check_out,
    out_arg,
    params_from_args,
)
from gelswell.errors import ParameterError
from gelswell.mpi import launched_size
from gelswell.studies.fit import (
    PLATEAU_FRACTION,
    FitError,
    fit,
    parse_keys,
    parse_spec,
    read_curve,
)


def add(sub) -> None:
    """Register ``gelswell fit``."""
    q = sub.add_parser(
        "fit", help="fit model parameters to measured swelling curves",
        description="Fit parameters (--fit) to one or more measured curves, jointly: the "
        "material is shared. Each DATA is a CSV file with a header naming one time column "
        "(time_s, time_min, time_h) and one size column (diameter_ratio = d/d0 with d0 at "
        "t = 0, or diameter_mm), optionally followed by :SPEC, comma-separated preset names "
        "(their membrane settings) and KEY=VALUE items (membrane.G_m=2.24e6, name=coated, "
        "reference=first|dry for diameter_mm); '# KEY = VALUE' lines at the top of the file "
        "do the same (SPEC wins). Writes fit.json, fitted.toml, CURVE.toml and fit.png into "
        "--out, only when the fit has succeeded (docs/fitting.md).")
    q.add_argument("data", nargs="+", metavar="DATA[:SPEC]", help="a curve: CSV file and "
                   "optional case, e.g. coated.csv:membrane-2.24MPa or "
                   "bead.csv:membrane.law=paper,membrane.G_m=1.5e6")
    q.add_argument("--fit", required=True, metavar="KEY[,KEY...]", dest="fit_keys",
                   help="parameters to fit, e.g. material.chi0,material.chi1,material.D0; "
                   "KEY@CURVE fits a value of that curve only")
    add_param_args(q)
    q.add_argument("--solver", default="fem", choices=["fem", "fd"],
                   help="transient solver (default fem)")
    q.add_argument("--solver-option", action="append", metavar="KEY=VALUE", default=[],
                   help="option of the solver, e.g. n_points=100 for fd (repeatable)")
    q.add_argument("--refine", action="store_true",
                   help="after the staged estimate, refine every key jointly against the "
                   "transient model (least squares on every point)")
    q.add_argument("--bounds", action="append", metavar="KEY=LO:HI", default=[],
                   help="bounds of a fitted key (repeatable); defaults in docs/fitting.md")
    q.add_argument("--plateau-fraction", type=float, default=PLATEAU_FRACTION, metavar="F",
                   help=f"the plateau points are the last F of each curve's time span "
                   f"(default {PLATEAU_FRACTION})")
    q.add_argument("--out", default=str(Path("results") / "fit"), metavar="DIR",
                   help="output folder (default results/fit)")
    q.add_argument("--no-plot", action="store_true", help="do not draw fit.png")
    q.add_argument("--quiet", action="store_true", help="print only the result")
    q.set_defaults(func=cmd_fit)


def cmd_fit(args) -> int:
    if launched_size() > 1:
        raise ParameterError(
            f"gelswell fit runs serially (its many small 1-D runs gain nothing from "
            f"{launched_size()} MPI processes): run it without mpirun.")
    base = params_from_args(args)
    keys = parse_keys(args.fit_keys)
    curves = [read_data_arg(arg) for arg in args.data]
    bounds = parse_bounds(args.bounds)
    opts = parse_solver_options(args.solver_option)
    out = check_out(out_arg(args.out, None))
    say = None if args.quiet else (lambda msg: print("  " + msg, flush=True))
    if not args.quiet:
        print(f"fitting {', '.join(k.label for k in keys)} to {len(curves)} curve(s) "
              f"({', '.join(f'{c.name}: {c.time_s.size} points' for c in curves)}) with the "
              f"{args.solver} solver ...", flush=True)
    try:
        res = fit(curves, base, keys, solver=args.solver, solver_options=opts,
                  refine=args.refine, bounds=bounds, plateau_fraction=args.plateau_fraction,
                  with_start=not args.no_plot, progress=say)
    except FitError as exc:
        sys.stderr.write(f"gelswell fit: {exc}\n")
        return EXIT_NOT_CONVERGED
    res.save(out, plot=not args.no_plot)
    print_result(res, len(curves), args.solver)
    print(f"  outputs in {out}/")
    return 0


def data_arg(arg: str) -> tuple[str, dict[str, Any] | None]:
    """``FILE[:SPEC]`` -> (file, the parsed SPEC or None)."""
    if Path(arg).exists() or ":" not in arg:
        return arg, None
    path, _, spec = arg.rpartition(":")
    if not Path(path).exists():
        raise ParameterError(f"the data file {path!r} does not exist.")
    return path, parse_spec(spec, f"{arg!r}")


def read_data_arg(arg: str):
    """The curve of a ``DATA[:SPEC]`` argument."""
    path, spec = data_arg(arg)
    spec = spec or {"keys": {}}
    return read_curve(path, spec["keys"], preset=spec.get("preset"), name=spec.get("name"),
                      reference=spec.get("reference"))


def parse_bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    """``--bounds KEY=LO:HI`` items -> ``{KEY: (LO, HI)}``."""
    bounds = {}
    for item in items:
        k, eq, rng = item.partition("=")
        lo_s, colon, hi_s = rng.partition(":")
        if not eq or not colon:
            raise ParameterError(f"--bounds {item!r} is not allowed: write it as KEY=LO:HI.")
        try:
            bounds[k.strip()] = (float(lo_s), float(hi_s))
        except ValueError:
            raise ParameterError(f"--bounds {item!r}: LO and HI must be numbers.") from None
    return bounds


def parse_solver_options(items: list[str]) -> dict[str, Any]:
    """``--solver-option KEY=VALUE`` items -> ``{KEY: value}`` (bool, int, float or text)."""
    opts = {}
    for item in items:
        k, eq, v = item.partition("=")
        if not eq or not k.strip():
            raise ParameterError(f"--solver-option {item!r} is not allowed: write it as "
                                 "KEY=VALUE.")
        opts[k.strip()] = parse_value(v)
    return opts


def parse_value(text: str):
    """``true``/``false``, an int, a float, else the text."""
    t = text.strip()
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def print_result(res, n_curves: int, solver: str) -> None:
    """The fitted values, correlations, curves, notes and warnings."""
    print(f"fit of {n_curves} curve(s), {res.n_points} points, {res.estimator} estimate, "
          f"{solver} solver: {res.transient_solves} transient solves, "
          f"{res.seconds:.1f} s")
    print(res.table())
    print(f"  residual RMS {res.residual_rms:.4g} in ln(diameter ratio), {res.n_points} points, "
          f"{res.n_points - res.n_params} degrees of freedom")
    if res.n_params > 1:
        pairs = [f"{res.keys[a]} / {res.keys[b]} {res.correlation[a, b]:+.3f}"
                 for a in range(res.n_params) for b in range(a + 1, res.n_params)]
        print("  correlations: " + "; ".join(pairs))
    for c in res.curves:
        print(f"  curve {c.name}: RMS {c.residual_rms:.3g}, model at {c.completion:.2%} of its "
              f"swelling at the last point, final ratio {c.equilibrium_ratio:.5g}")
    for w in res.notes:
        print(f"  note: {w}")
    for w in res.warnings:
        print(f"  warning: {w}")
