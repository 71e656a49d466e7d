"""``gelswell linear``: simulate the Tanaka-Fillmore linear model
(:mod:`gelswell.reduced.tanaka_fillmore`) or fit it to a history
(:mod:`gelswell.studies.tf_fit`); docs/linear.md."""
from __future__ import annotations

import math
import re
from pathlib import Path

from gelswell.cli.common import check_out, out_arg
from gelswell.errors import ParameterError
from gelswell.reduced import tanaka_fillmore as tf
from gelswell.reduced.tanaka_fillmore import check_non_negative, check_positive
from gelswell.studies import tf_fit


def add(subparsers) -> None:
    """Register ``gelswell linear`` (called by :func:`gelswell.cli.build_parser`)."""
    q = subparsers.add_parser(
        "linear", help="Tanaka-Fillmore linear model: simulate or fit a history",
        description="Tanaka-Fillmore linear model of a swelling sphere (docs/linear.md). "
        "Simulate: --initial-radius, --final-radius and --D are required; writes "
        "history.csv and summary.json into --out. Fit: --fit FILE fits D (and with "
        "--constrained the membrane ratio E_m/K) to the time_s and stretch columns of FILE "
        "(stretch = radius / initial radius).")
    q.add_argument("--initial-radius", type=float, metavar="R0", help="initial radius a0 (m)")
    q.add_argument("--final-radius", type=float, metavar="R1", help="final radius a (m)")
    q.add_argument("--D", type=float, metavar="D",
                   help="TF diffusivity (K + 4/3 mu_s)/f (m^2/s); with --fit: starting guess")
    q.add_argument("--bulk-modulus", type=float, metavar="K",
                   help="bulk modulus K (Pa): needed for moduli in Pa and stresses in Pa")
    q.add_argument("--shear-modulus", type=float, metavar="MU", help="shear modulus (Pa)")
    q.add_argument("--shear-ratio", type=float, metavar="S", help="mu_s/K (default 0)")
    q.add_argument("--membrane-modulus", type=float, metavar="E",
                   help="membrane modulus E_m (Pa; needs --bulk-modulus)")
    q.add_argument("--membrane-ratio", type=float, metavar="E_K", help="E_m/K (default 0: free)")
    q.add_argument("--hours", type=float, metavar="H",
                   help="end time (h); default: when 1e-6 of the change is left")
    q.add_argument("--method", choices=list(tf.METHODS), default="numerical",
                   help="numerical: FE + Crank-Nicolson (default); modes: eigen-expansion")
    q.add_argument("--elements", type=int, default=tf.N_ELEMENTS, metavar="N",
                   help=f"radial elements (default {tf.N_ELEMENTS})")
    q.add_argument("--steps", type=int, default=tf.N_STEPS, metavar="N",
                   help=f"time steps (default {tf.N_STEPS})")
    q.add_argument("--fit", metavar="FILE", help="fit the model to FILE (a history.csv or a "
                   "CSV with columns time_s and stretch; a folder means its history.csv)")
    q.add_argument("--constrained", action="store_true",
                   help="with --fit: also fit the membrane ratio E_m/K")
    q.add_argument("--reference-radius", type=float, metavar="R",
                   help="with --fit and no radii: the radius (m) of stretch 1, to report D in "
                   "m^2/s (default: from summary.json next to FILE, if any)")
    q.add_argument("--weighting", choices=list(tf_fit.WEIGHTINGS), default="relative",
                   help="fit residuals: relative (log stretch, default) or absolute")
    q.add_argument("--convergence", action="store_true",
                   help="print the measured orders of the numerical solver and exit")
    q.add_argument("--out", metavar="DIR", help="output folder (simulate: default "
                   "results/linear; fit: fit.json is written only if given)")
    q.set_defaults(func=cmd_linear)
    # argparse takes "-1e-9" for an option name (its negative-number pattern has no exponent);
    # accept it as a number so that the value check can say what is wrong with it.
    q._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def cmd_linear(args) -> int:
    if args.convergence:
        return _cmd_convergence()
    if args.fit:
        return _cmd_fit(args)
    return _cmd_simulate(args)


def _cmd_convergence() -> int:
    """Print the measured orders of the numerical solver (time and space refinement)."""
    for kind in ("time", "space"):
        st = tf.convergence_study(kind)
        what = "time steps" if kind == "time" else "elements"
        print(f"{kind} refinement (free, shear-free sphere vs the series; max error at tau = "
              + ", ".join(f"{x:.4g}" for x in st["check_tau"]) + "):")
        for i, (L, e) in enumerate(zip(st["levels"], st["errors"])):
            order = f"   order {st['orders'][i - 1]:.3f}" if i else ""
            print(f"  {L:6d} {what:<11} error {e:.3e}{order}")
    return 0


# ---------------------------------------------------------------- simulate ----
def _cmd_simulate(args) -> int:
    for opt, name in ((args.constrained, "--constrained"),
                      (args.reference_radius is not None, "--reference-radius")):
        if opt:
            raise ParameterError(f"{name} only applies with --fit FILE.")
    missing = [o for o, v in (("--initial-radius", args.initial_radius),
                              ("--final-radius", args.final_radius), ("--D", args.D)) if v is None]
    if missing:
        raise ParameterError("a simulation needs " + ", ".join(missing)
                             + " (or use --fit FILE to fit a history).")
    s, e, K = _moduli_ratios(args)
    params = tf.TFParameters(check_positive("--initial-radius", args.initial_radius, " m"),
                             check_positive("--final-radius", args.final_radius, " m"),
                             check_positive("--D", args.D, " m^2/s"), shear_ratio=s,
                             membrane_ratio=e, bulk_modulus=K)
    out = check_out(out_arg(args.out, Path("results") / "linear"), clear_run_files=True)
    res = tf.solve_tf(params, hours=args.hours, method=args.method, n_elements=args.elements,
                      n_steps=args.steps)
    res.save(out)
    s95 = res.time_to_fraction(0.95)
    s95_txt = f"{s95 / 3600:.4g} h" if math.isfinite(s95) else "not reached by the end time"
    stress = params.final_surface_stress
    stress_txt = (f"{stress / 1e6:.4g} MPa" if math.isfinite(stress)
                  else "unknown (give --bulk-modulus in Pa)")
    print(f"TF linear model ({'free' if e == 0 else 'membrane'}, beta = {params.beta:.4g}): "
          f"stretch 1 -> {params.final_stretch:.6g}, D = {params.D:.4g} m^2/s, tau_TF = "
          f"{params.tau_TF / 3600:.4g} h; stretch {res.final_stretch:.6g} at "
          f"{res.time_h[-1]:.4g} h; 95 % of the change after {s95_txt}; final surface "
          f"stress {stress_txt}; outputs in {out}/")
    return 0


def _modulus_or_ratio(kind: str, modulus, ratio, K) -> float:
    """The ratio to the bulk modulus from ``--KIND-modulus`` (Pa, needs K) or ``--KIND-ratio``."""
    if modulus is not None and ratio is not None:
        raise ParameterError(f"give --{kind}-modulus or --{kind}-ratio, not both.")
    if modulus is not None:
        if K is None:
            raise ParameterError(f"--{kind}-modulus (Pa) needs --bulk-modulus (Pa); or give "
                                 f"--{kind}-ratio.")
        return check_non_negative(f"--{kind}-modulus", modulus) / K
    return check_non_negative(f"--{kind}-ratio", 0.0 if ratio is None else ratio)


def _moduli_ratios(args) -> tuple[float, float, float | None]:
    """(shear ratio, membrane ratio, bulk modulus) from the CLI options."""
    K = args.bulk_modulus
    if K is not None:
        K = check_positive("--bulk-modulus", K, " Pa")
    s = _modulus_or_ratio("shear", args.shear_modulus, args.shear_ratio, K)
    e = _modulus_or_ratio("membrane", args.membrane_modulus, args.membrane_ratio, K)
    return s, e, K


# --------------------------------------------------------------------- fit ----
def _cmd_fit(args) -> int:
    if args.hours is not None:
        raise ParameterError("--hours does not apply with --fit (the data set the times).")
    for opt, name in ((args.membrane_modulus is not None, "--membrane-modulus"),
                      (args.membrane_ratio is not None, "--membrane-ratio")):
        if opt:
            raise ParameterError(f"{name} does not apply with --fit (the fit determines the "
                                 "membrane ratio with --constrained).")
    t, lam, meta = tf_fit.read_stretch_history(args.fit)
    if args.out is not None:
        check_out(out_arg(args.out, None))
    s, _, K = _moduli_ratios(args)
    a0, a, unit, note = _fit_radii(args, lam, meta)
    fit = tf_fit.fit_tf(t, lam, a0, a, constrained=args.constrained, shear_ratio=s,
                        bulk_modulus=K, weighting=args.weighting,
                        D_guess=None if args.D is None else check_positive("--D", args.D,
                                                                           " m^2/s"))
    dunit = "m^2/s" if unit == "m" else "a0^2/s"
    _print_fit(fit, f"TF fit of {meta['path']}", note, unit, dunit, K is not None)
    if args.out:
        path = fit.save(args.out, source=meta["path"], length_unit=unit, D_unit=dunit,
                        radii=note)
        print(f"  fit written to {path}")
    return 0


def _fit_radii(args, lam, meta) -> tuple[float | None, float | None, str, str]:
    """(initial radius, final radius, length unit, note) of a fit from the options."""
    if args.initial_radius is not None or args.final_radius is not None:
        if args.reference_radius is not None:
            raise ParameterError("--reference-radius cannot be combined with --initial-radius "
                                 "or --final-radius (the stretch is then radius/initial radius).")
        return (args.initial_radius, args.final_radius, "m",
                "stretch taken as radius / initial radius")
    if args.reference_radius is not None:
        R = check_positive("--reference-radius", args.reference_radius, " m")
        src = "--reference-radius"
    else:
        R, src = meta.get("reference_radius_m"), meta.get("reference_radius_source")
    a0, a, unit = tf_fit.stretch_radii(lam, R)
    if R is not None:
        note = (f"radii from the stretch: initial 1, final {lam[-1]:.6g} (last stretch), "
                f"with stretch 1 = {R:.6g} m from {src}")
    else:
        note = (f"radii from the stretch: initial 1, final {lam[-1]:.6g} (last stretch); "
                "D in units of a0^2/s (give --initial-radius or --reference-radius for m^2/s)")
    return a0, a, unit, note


def _print_fit(fit, title: str, note: str, unit: str, dunit: str, have_K: bool) -> None:
    print(f"{title} ({'constrained' if fit.constrained else 'free'}, "
          f"{fit.n_points} points, {fit.weighting} residuals; {note}):")
    print(f"  D        = {fit.D:.5e} +/- {fit.D_stderr:.2e} {dunit}")
    if fit.constrained:
        print(f"  E_m/K    = {fit.membrane_ratio:.5g} +/- {fit.membrane_ratio_stderr:.2g}   "
              f"(mu_s/K = {fit.shear_ratio:g} held fixed; correlation with D "
              f"{fit.correlation:+.3f})")
        if have_K:
            print(f"  E_m      = {fit.membrane_modulus:.5g} +/- {fit.membrane_modulus_stderr:.2g}"
                  " Pa")
    print(f"  beta     = {fit.beta:.5g}" + (f" +/- {fit.beta_stderr:.2g}" if fit.constrained
                                           else ""))
    print(f"  initial radius {fit.initial_radius:.6g} {unit}, final radius "
          f"{fit.final_radius:.6g} {unit}")
    rms = fit.residual_norm / math.sqrt(fit.n_points)
    print(f"  residual norm {fit.residual_norm:.4g} (RMS {rms:.3g}"
          + (" in ln(stretch)" if fit.weighting == "relative" else "") + f"), {fit.nfev} "
          f"evaluations{'' if fit.success else '; the optimiser did not converge: ' + fit.message}")
