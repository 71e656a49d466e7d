"""SIGINT and SIGTERM during a run: both raise :class:`~gelswell.errors.RunInterrupted`, so
that a run keeps what it computed (``complete: false``), and both are remembered: a signal
that arrives inside a PETSc callback may reach the caller as a PETSc error instead (petsc4py
3.22 wraps the Python exception), and :func:`received` tells the two apart."""
from __future__ import annotations

import signal

from gelswell.errors import RunInterrupted

_received: list[str] = []


def interrupt(signum, frame) -> None:
    """The handler: remember the signal, raise RunInterrupted."""
    name = signal.Signals(signum).name
    _received.append(name)
    raise RunInterrupted(name)


def received() -> str | None:
    """The last signal received since :func:`install`, or None."""
    return _received[-1] if _received else None


def install():
    """Handle SIGINT and SIGTERM (main thread only); returns a function that puts the previous
    handlers back."""
    _received.clear()
    previous = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)
    return restore
