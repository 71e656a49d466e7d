"""What every command of the CLI shares: the one-sentence argument errors, the exit
statuses, the parameter options (--preset, --config, --set) and the run of a command."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from gelswell.errors import ParameterError
from gelswell.model.parameters import parse_set
from gelswell.model.presets import PRESETS, load
from gelswell.mpi import agree, launched_rank, launched_size, world

EXIT_BAD_INPUT = 2
EXIT_NOT_CONVERGED = 3


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one sentence (exit status 2)."""

    def error(self, message):  # noqa: D102
        if launched_rank() == 0:
            sys.stderr.write(f"{self.prog}: error: {message} (see --help).\n")
        raise SystemExit(EXIT_BAD_INPUT)


def add_param_args(p: argparse.ArgumentParser, default_preset: str | None = "free") -> None:
    """--preset, --config and --set (applied in this order).  The preset's default is
    applied by :func:`params_from_args`, so that a command can tell whether one was given."""
    p.add_argument("--preset", default=None, metavar="NAME",
                   help="parameter preset: " + ", ".join(PRESETS) + f" (default: {default_preset})")
    p.set_defaults(default_preset=default_preset)
    p.add_argument("--config", metavar="FILE", help="TOML file with [material], [geometry], "
                   "[membrane], [numerics] tables, applied after the preset")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="set",
                   help="override one value, e.g. --set material.chi0=0.5 (repeatable)")


def params_from_args(args):
    """The Parameters of --preset, --config and --set."""
    if args.preset is not None and not args.preset.strip():
        raise ParameterError("--preset '' is not allowed: name one of " + ", ".join(PRESETS)
                             + ".")
    if args.config is not None and not args.config.strip():
        raise ParameterError("--config '' is not allowed: give the path of a TOML file.")
    name = args.preset if args.preset is not None else getattr(args, "default_preset", "free")
    return load(name, args.config, parse_set(args.set))


def out_arg(value, default: Path) -> Path:
    """The --out folder: ``default`` when not given; an empty name is refused."""
    if value is None:
        return default
    if not str(value).strip():
        raise ParameterError("--out '' is not allowed: give the name of a folder.")
    return Path(value)


def progress_wanted(args) -> bool:
    """Progress unless --quiet: a bar on a terminal, a line every 30 s into a log file
    (:data:`gelswell.driver.EVERY_S`)."""
    return not getattr(args, "quiet", False)


def check_compiler_cache() -> None:
    """Refuse, before any computation, a DOLFINx/FFCx compiler cache that cannot be written
    (dolfinx.jit keeps it in $XDG_CACHE_HOME/fenics, default ~/.cache/fenics)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    cache = base / "fenics"
    message = None
    if launched_rank() == 0:
        try:
            cache.mkdir(parents=True, exist_ok=True)
            probe = cache / f".gelswell-write-test-{os.getpid()}"
            probe.write_bytes(b"0")
            probe.unlink()
        except OSError as exc:
            message = (f"the compiler cache {str(cache)!r} of DOLFINx cannot be written "
                       f"({exc.strerror or type(exc).__name__}): set XDG_CACHE_HOME to a "
                       "writable folder.")
    message = agree(message)
    if message:
        raise ParameterError(message)


def mpi_comm():
    """COMM_WORLD under mpirun, None in a serial run (no MPI initialised for nothing)."""
    return world() if launched_size() > 1 else None


def print_table(rows: list[tuple[str, str, str]]) -> None:
    """Aligned ``name  value  unit`` lines."""
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    for name, value, unit in rows:
        print(f"  {name:<{w0}}  {value:>{w1}}  {unit}")


def check_out(path, clear_run_files: bool = False) -> Path:
    """The output folder ``path``, checked before any computation (a folder, or one that
    can be made: it is not made here; writable; with ``clear_run_files`` the files of an
    earlier run removed); every rank raises the same one-sentence OutputError if it cannot
    be used."""
    from gelswell.results.outdir import RUN_FILES, prepare
    return prepare(path, clear_files=RUN_FILES if clear_run_files else (), make=False)
