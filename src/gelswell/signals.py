"""SIGINT and SIGTERM during a run: both raise :class:`~gelswell.errors.RunInterrupted`, so
that a run keeps what it computed (``complete: false``), and both are remembered: a signal
that arrives inside a PETSc callback may reach the caller as a PETSc error instead (petsc4py
3.22 wraps the Python exception), and :func:`received` tells the two apart."""
from __future__ import annotations

import signal
from contextlib import contextmanager

from gelswell.errors import RunInterrupted

_received: list[str] = []
_deferring = [0]      # depth of nested deferred() blocks
_pending: list[str] = []
_stopping = [False]   # a RunInterrupted has been raised: the run is on its way out


def interrupt(signum, frame) -> None:
    """The handler: remember the signal, raise RunInterrupted (or, inside a
    :func:`deferred` block, raise it when the block ends).  Only the first signal raises:
    the ones that follow (Ctrl-C pressed again, SIGTERM in a burst) are remembered, and the
    stopping run writes its last files undisturbed."""
    name = signal.Signals(signum).name
    _received.append(name)
    if _stopping[0]:
        return
    if _deferring[0]:
        _pending.append(name)
        return
    _stopping[0] = True
    raise RunInterrupted(name)


@contextmanager
def deferred():
    """A block that a signal does not cut short (a file being written stays whole): a
    SIGINT or SIGTERM that arrives inside it raises RunInterrupted when the block ends."""
    _deferring[0] += 1
    try:
        yield
    except BaseException:
        if _deferring[0] == 1:
            _pending.clear()    # the block failed on its own; that error is the one told
        raise
    finally:
        _deferring[0] -= 1
    if not _deferring[0] and _pending:
        name = _pending[-1]
        _pending.clear()
        _stopping[0] = True
        raise RunInterrupted(name)


def received() -> str | None:
    """The last signal received since :func:`install`, or None."""
    return _received[-1] if _received else None


def count() -> int:
    """How many signals were received since :func:`install` (a run compares it with the
    count at its start: a signal of an earlier run of the process is not its own)."""
    return len(_received)


def ignore() -> None:
    """Ignore SIGINT and SIGTERM from here on (an interrupted command on its way out)."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)


def install():
    """Handle SIGINT and SIGTERM (main thread only); returns a function that puts the previous
    handlers back."""
    _received.clear()
    _pending.clear()
    _stopping[0] = False
    previous = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)
    return restore
