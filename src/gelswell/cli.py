"""Command-line interface: ``gelswell COMMAND --help``.

Bad input gets one sentence on stderr and exit status 2; a run that cannot converge says
where it stopped and keeps what it computed (exit status 3).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__
from .parameters import PRESETS, ParameterError, load, parse_set

EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one sentence (exit status 2)."""

    def error(self, message):  # noqa: D102
        sys.stderr.write(f"{self.prog}: error: {message} (see --help).\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _add_param_args(p: argparse.ArgumentParser, default_preset: str | None = "free") -> None:
    p.add_argument("--preset", default=default_preset, metavar="NAME",
                   help="parameter preset: " + ", ".join(PRESETS) + f" (default: {default_preset})")
    p.add_argument("--config", metavar="FILE", help="TOML file with [material], [geometry], "
                   "[membrane], [numerics] tables, applied after the preset")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="set",
                   help="override one value, e.g. --set material.chi0=0.5 (repeatable)")


def _params(args):
    return load(args.preset, args.config, parse_set(args.set))


def _print_table(rows: list[tuple[str, str, str]]) -> None:
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    for name, value, unit in rows:
        print(f"  {name:<{w0}}  {value:>{w1}}  {unit}")


# ----------------------------------------------------------------- commands ----
def cmd_equilibrium(args) -> int:
    from . import equilibrium
    params = _params(args)
    st = equilibrium.solve(params)
    if args.json:
        d = st.as_dict()
        d["preset"] = params.name
        print(json.dumps(d, indent=2))
        return 0
    print(f"final homogeneous state of '{params.name}' (membrane law: {params.membrane.law})")
    _print_table(_state_rows(st))
    return 0


def _state_rows(st):
    return [
        ("stretch", f"{st.stretch:.6f}", "-"),
        ("J", f"{st.J:.5f}", "-"),
        ("fluid fraction", f"{st.fluid_fraction:.5f}", "-"),
        ("surface radial stress", f"{st.surface_stress_Pa / 1e6:.5f}", "MPa"),
        ("pore pressure", f"{st.pore_pressure_Pa / 1e6:.5f}", "MPa"),
        ("osmotic pressure", f"{st.osmotic_pressure_Pa / 1e6:.5f}", "MPa"),
        ("D(J_inf)", f"{st.D_inf_m2_s:.4e}", "m^2/s"),
        ("residual", f"{st.residual:.2e}", "kT"),
    ]


def cmd_presets(args) -> int:
    from . import equilibrium
    from .parameters import preset
    head = f"{'preset':<32} {'stretch':>9} {'J':>9} {'fluid':>7} {'sigma_r MPa':>12} " \
           f"{'p MPa':>9} {'D_inf m2/s':>11}"
    print(head)
    print("-" * len(head))
    for name in PRESETS:
        st = equilibrium.solve(preset(name))
        print(f"{name:<32} {st.stretch:9.5f} {st.J:9.4f} {st.fluid_fraction:7.4f} "
              f"{st.surface_stress_Pa / 1e6:12.5f} {st.pore_pressure_Pa / 1e6:9.5f} "
              f"{st.D_inf_m2_s:11.4e}")
    return 0


def cmd_run(args) -> int:
    params = _params(args)
    from .api import simulate
    from .mpi import is_root
    from .results import SolverFailure
    if args.time_scale:
        params = params.with_values({"numerics.time_scale": args.time_scale})
    out = Path(args.out) if args.out else Path("results") / params.name
    try:
        res = simulate(params, solver=args.solver, hours=args.hours, out_dir=out,
                       progress=not args.quiet)
    except SolverFailure as exc:
        if is_root():
            sys.stderr.write(f"gelswell run: {exc}\n")
        return EXIT_NOT_CONVERGED
    if is_root():
        s = res.summary()
        t95 = s["time_to_95pct_h"]
        t95_text = f"after {t95:.3g} h" if t95 is not None else "not reached yet"
        print(f"{params.name} ({args.solver}, time scale '{res.time_scale}'): "
              f"final stretch {s['final_stretch']:.6f} at {s['t_end_h']:.3g} h "
              f"(equilibrium {s['equilibrium_stretch']:.6f}); "
              f"95 % of the change {t95_text}; outputs in {out}/")
    return 0


# --------------------------------------------------------------------- main ----
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gelswell", description="Swelling of free and membrane-constrained "
                "hydrogel spheres (nonlinear poroelasticity, FEniCSx).",
                epilog="PETSc options of the FEM solver pass through with their prefix, "
                "e.g. gelswell run --preset free -gelswell_snes_monitor.")
    p.add_argument("--version", action="version", version=f"gelswell {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    q = sub.add_parser("equilibrium", help="final homogeneous state (exact root)",
                       description="Print the final homogeneous state (MODEL.md section 6).")
    _add_param_args(q)
    q.add_argument("--json", action="store_true", help="print JSON instead of a table")
    q.set_defaults(func=cmd_equilibrium)

    q = sub.add_parser("presets", help="final states of every preset",
                       description="Print the final state of every preset (a table).")
    q.set_defaults(func=cmd_presets)

    q = sub.add_parser("run", help="transient swelling simulation",
                       description="Run a transient simulation and write history.csv, "
                       "profiles.npz, summary.json and an XDMF file into --out.")
    _add_param_args(q)
    q.add_argument("--solver", default="fem", choices=["fem", "fd"],
                   help="fem: FEniCSx mixed (u, mu) solver (default); fd: reduced J-form")
    q.add_argument("--hours", type=float, default=20.0, help="end time in hours (default 20)")
    q.add_argument("--time-scale", choices=["paper", "physical"], default=None,
                   help="mapping of tau to seconds (default: numerics.time_scale, 'paper')")
    q.add_argument("--out", metavar="DIR", help="output folder (default results/PRESET)")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    q.set_defaults(func=cmd_run)

    for extra in _EXTRA_COMMANDS:
        extra(sub)
    return p


#: functions ``add(subparsers)`` registering further commands (paper, sweep, fit, linear).
_EXTRA_COMMANDS: list = []


def _register_extra() -> None:
    import importlib
    _EXTRA_COMMANDS.clear()
    for mod in ("gelswell.figures", "gelswell.linear", "gelswell.sweep", "gelswell.fitting"):
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name == mod:
                continue
            raise
        if hasattr(m, "add_cli"):
            _EXTRA_COMMANDS.append(m.add_cli)


def _split_petsc_options(argv: list[str]) -> tuple[list[str], dict[str, str | None]]:
    """Take PETSc options of the solver prefix (``-gelswell_snes_monitor``, ...) out of argv."""
    rest, petsc = [], {}
    i = 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("-gelswell_"):
            value = None
            if i + 1 < len(argv) and not argv[i + 1].startswith("-"):
                value = argv[i + 1]
                i += 1
            petsc[a[len("-gelswell_"):]] = value
        else:
            rest.append(a)
        i += 1
    return rest, petsc


def main(argv: list[str] | None = None) -> int:
    _register_extra()
    parser = build_parser()
    argv, petsc = _split_petsc_options(list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    if petsc:
        from petsc4py import PETSc
        opts = PETSc.Options()
        for k, v in petsc.items():
            opts["gelswell_" + k] = v
    try:
        return int(args.func(args) or 0)
    except ParameterError as exc:
        sys.stderr.write(f"gelswell {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("gelswell: interrupted; files already written are kept.\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
