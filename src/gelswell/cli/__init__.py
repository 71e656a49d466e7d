"""Command-line interface: ``gelswell COMMAND --help``.

Each command is a thin module of this package over the library: ``equilibrium`` (and
``presets``), ``run``, ``stability``, ``paper``, ``linear``, ``sweep`` and ``fit``; each has
``add(subparsers)``.
Bad input gets one sentence on stderr and exit status 2; a run that cannot converge says
where it stopped and keeps what it computed (exit status 3).
"""
from __future__ import annotations

import contextlib
import errno
import importlib
import os
import sys
import threading

from gelswell import __version__, signals
from gelswell.cli.common import EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, Parser  # noqa: F401
from gelswell.errors import EquilibriumError, ParameterError
from gelswell.mpi import launched_rank, launched_size

#: the command modules, in the order of ``gelswell --help``
COMMANDS = ("equilibrium", "run", "stability", "paper", "linear", "sweep", "fit")
PETSC_PREFIX = "-gelswell_"
#: the errors of a write to a full, over-quota or read-only disk
DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG}


def build_parser() -> Parser:
    p = Parser(prog="gelswell", description="Swelling of free and membrane-constrained "
               "hydrogel spheres (nonlinear poroelasticity, FEniCSx).",
               epilog="PETSc options of the FEM solver pass through with their prefix, "
               "e.g. gelswell run --preset free -gelswell_snes_monitor.")
    p.add_argument("--version", action="version", version=f"gelswell {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"gelswell.cli.{name}").add(sub)
    return p


def split_petsc_options(argv: list[str]) -> tuple[list[str], dict[str, str | None]]:
    """Take PETSc options of the solver prefix (``-gelswell_snes_monitor``, ...) out of argv."""
    rest, petsc = [], {}
    i = 0
    while i < len(argv):
        a = argv[i]
        if a.startswith(PETSC_PREFIX):
            value = None
            if i + 1 < len(argv) and not argv[i + 1].startswith("-"):
                value = argv[i + 1]
                i += 1
            petsc[a[len(PETSC_PREFIX):]] = value
        else:
            rest.append(a)
        i += 1
    return rest, petsc


def _say(text: str) -> None:
    """One line on stderr, from rank 0 only under mpirun (every rank reaches the same
    verdict on bad input, so one line is enough)."""
    if launched_rank() == 0:
        sys.stderr.write(text + "\n")
        sys.stderr.flush()


def _abort_the_job() -> None:
    """An unexpected exception on one rank of an mpirun job: its traceback, then the whole
    job ends (exit status 1).  The other ranks would otherwise wait in their next collective
    call for this one, for ever.  Bad input and failed runs are not this: every rank reaches
    the same verdict and exits with its status."""
    import traceback
    traceback.print_exc()
    sys.stderr.write(f"gelswell: rank {launched_rank()} failed (above); ending the mpirun "
                     "job.\n")
    sys.stderr.flush()
    from mpi4py import MPI
    MPI.COMM_WORLD.Abort(1)


def _interrupted(exc) -> int:
    name = getattr(exc, "signal", "SIGINT")
    _say(f"gelswell: interrupted by {name}; what was computed is kept (complete: false).")
    return 130 if name == "SIGINT" else 143


def _disk_full(exc: OSError, command: str) -> int:
    """A write that no command wrapped: a full or read-only disk is still one sentence."""
    where = f" {exc.filename!r}" if exc.filename else ""
    _say(f"gelswell {command}: error: cannot write{where} ({exc.strerror}).")
    return EXIT_BAD_INPUT


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv, petsc = split_petsc_options(list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    with _petsc_options(petsc):
        return _dispatch(args)


@contextlib.contextmanager
def _petsc_options(petsc: dict):
    """The command line's -gelswell_ options in PETSc's database for the command, taken out
    after it (in-process callers, the tests, must not inherit them)."""
    if not petsc:
        yield
        return
    from petsc4py import PETSc
    opts = PETSc.Options()
    for k, v in petsc.items():
        opts[PETSC_PREFIX[1:] + k] = v
    try:
        yield
    finally:
        for k in petsc:
            opts.delValue(PETSC_PREFIX[1:] + k)


def _dispatch(args) -> int:
    """Run the command; its exit status (the one-sentence errors and signals told here)."""
    handlers = threading.current_thread() is threading.main_thread()
    # SIGTERM as SIGINT: a run keeps what it computed (complete: false)
    restore_handlers = signals.install() if handlers else None
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()   # a closed pipe shows here, not at the interpreter's exit
        return status
    except (ParameterError, EquilibriumError) as exc:
        _say(f"gelswell {args.command}: error: {exc}")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        if restore_handlers is not None:
            # the rest of a burst of signals must not kill the process on its way out (the
            # interpreter's shutdown would put the default handlers back)
            signals.ignore()
            restore_handlers = None
        return _interrupted(exc)
    except BrokenPipeError:
        # the reader of stdout went away (gelswell ... | head): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as exc:
        if exc.errno not in DISK_ERRNOS:
            raise
        return _disk_full(exc, args.command)
    except Exception:
        if launched_size() > 1:
            _abort_the_job()
        raise
    finally:
        if restore_handlers is not None:
            restore_handlers()


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
