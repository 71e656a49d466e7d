"""MPI helpers that work with or without mpi4py initialised by dolfinx."""
from __future__ import annotations


def world():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def is_root(comm=None) -> bool:
    """True on rank 0 (and in a serial run)."""
    try:
        comm = comm or world()
    except ImportError:  # pragma: no cover
        return True
    return comm.rank == 0
