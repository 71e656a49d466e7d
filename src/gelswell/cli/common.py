"""What every command of the CLI shares: the one-sentence argument errors, the exit
statuses, the parameter options (--preset, --config, --set) and the run of a command."""
from __future__ import annotations

import argparse
import sys

from gelswell.model.parameters import parse_set
from gelswell.model.presets import PRESETS, load

EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 3


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one sentence (exit status 2)."""

    def error(self, message):  # noqa: D102
        sys.stderr.write(f"{self.prog}: error: {message} (see --help).\n")
        raise SystemExit(EXIT_BAD_INPUT)


def add_param_args(p: argparse.ArgumentParser, default_preset: str | None = "free") -> None:
    """--preset, --config and --set (applied in this order)."""
    p.add_argument("--preset", default=default_preset, metavar="NAME",
                   help="parameter preset: " + ", ".join(PRESETS) + f" (default: {default_preset})")
    p.add_argument("--config", metavar="FILE", help="TOML file with [material], [geometry], "
                   "[membrane], [numerics] tables, applied after the preset")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="set",
                   help="override one value, e.g. --set material.chi0=0.5 (repeatable)")


def params_from_args(args):
    """The Parameters of --preset, --config and --set."""
    return load(args.preset, args.config, parse_set(args.set))


def print_table(rows: list[tuple[str, str, str]]) -> None:
    """Aligned ``name  value  unit`` lines."""
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    for name, value, unit in rows:
        print(f"  {name:<{w0}}  {value:>{w1}}  {unit}")
