"""MPI helpers that work with or without mpi4py initialised by dolfinx."""
from __future__ import annotations

import os
from contextlib import contextmanager

#: the variables by which an MPI launcher tells a process it is part of a job
LAUNCHER_ENV = ("OMPI_", "PMIX_", "PMI_", "HYDRA_", "MPI_LOCALRANKID", "MPI_LOCALNRANKS")


def world():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def allreduce(comm, value, op):
    """``comm.allreduce(value, op)``, without the call on one process (where it is the
    identity; it costs about 10 us, and the step loop makes several per Newton iteration)."""
    return value if comm.size == 1 else comm.allreduce(value, op=op)


def is_root(comm=None) -> bool:
    """True on rank 0 (and in a serial run)."""
    try:
        comm = comm or world()
    except ImportError:  # pragma: no cover
        return True
    return comm.rank == 0


def launched_size() -> int:
    """The number of ranks the launcher started (from its environment; 1 without mpirun),
    known without initialising MPI."""
    for var in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"):
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 1


def launched_rank() -> int:
    """This process's rank from the launcher's environment (0 without mpirun)."""
    for var in ("OMPI_COMM_WORLD_RANK", "PMI_RANK"):
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 0


def agree(message: str | None, comm=None) -> str | None:
    """The first non-empty error message of any rank, on every rank (None if none); a
    collective call under MPI, a no-op in a serial run."""
    if comm is None:
        if launched_size() == 1:
            return message
        comm = world()
    if comm.size == 1:
        return message
    messages = comm.allgather(message)
    return next((m for m in messages if m), None)


@contextmanager
def without_launcher_env():
    """Spawn worker processes as stand-alone programs even under ``mpirun -n 1``: a child that
    inherits the launcher's variables would try to join the job and abort in MPI_Init."""
    launched = any(k in os.environ for k in ("OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE",
                                             "PMI_RANK"))
    saved = {k: v for k, v in os.environ.items() if k.startswith(LAUNCHER_ENV)} \
        if launched else {}
    for k in saved:
        del os.environ[k]
    try:
        yield
    finally:
        os.environ.update(saved)
