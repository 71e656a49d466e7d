"""Drawing figures beside the computation: :class:`Drawer`.

matplotlib takes about as long to draw and save the paper's figures as the solvers take to
compute them (docs/performance.md).  A :class:`Drawer` in the background mode hands each
figure to one spawned process (never ``fork`` after MPI/PETSc initialisation), so the
figures of the first cases are drawn while the next cases run; in the inline mode it draws
in this process.  Either way :meth:`Drawer.submit` returns a handle whose ``result()`` is the
list of files written (or raises what the drawing raised), and leaving the ``with`` block
waits for every figure.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Callable


@contextmanager
def _sigint_ignored():
    """SIGINT ignored while the drawing process is started (in the main thread only)."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _draw(fn: Callable, formats: tuple, args: tuple, kwargs: dict) -> list:
    """In the drawing process: the caller's file formats, then the figure."""
    from gelswell.studies import plotting
    plotting.FORMATS = formats
    return fn(*args, **kwargs)


class _Done:
    """The handle of a figure drawn inline."""

    def __init__(self, value):
        self._value = value

    def result(self):
        return self._value


class _Pending:
    """The handle of a figure given to the drawing process; if that process died (killed,
    out of memory), the figure is drawn here instead."""

    def __init__(self, future, call):
        self._future, self._call = future, call

    def result(self):
        from concurrent.futures.process import BrokenProcessPool
        try:
            return self._future.result()
        except BrokenProcessPool:
            fn, args, kwargs = self._call
            return fn(*args, **kwargs)


def background_possible() -> bool:
    """A second process helps: more than one CPU and a serial run (under mpirun every rank
    is already busy and only rank 0 draws)."""
    from gelswell.mpi import launched_size
    return (os.cpu_count() or 1) > 1 and launched_size() == 1


class Drawer:
    """``with Drawer(background) as d: h = d.submit(fig, *args)``; ``h.result()`` the paths.

    ``fn`` must be a module-level function (it is sent to the drawing process by name) and
    its arguments picklable.  ``background=None`` chooses it when :func:`background_possible`.
    If the drawing process cannot start or dies, figures are drawn inline."""

    def __init__(self, background: bool | None = None):
        self.background = background_possible() if background is None else bool(background)
        self._pool = None

    def __enter__(self) -> "Drawer":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(wait=exc_type is None)

    def _executor(self):
        if self._pool is None and self.background:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor
            try:
                self._pool = ProcessPoolExecutor(max_workers=1,
                                                 mp_context=mp.get_context("spawn"))
            except (OSError, ValueError):
                self.background = False
        return self._pool

    def submit(self, fn: Callable, *args, **kwargs):
        """Draw ``fn(*args, **kwargs)`` (in the background process if there is one)."""
        from gelswell.studies import plotting
        pool = self._executor()
        if pool is None:
            return _Done(fn(*args, **kwargs))
        from concurrent.futures.process import BrokenProcessPool

        from gelswell.mpi import without_launcher_env
        try:
            # the process starts at the first submit: a stand-alone program (not a member of
            # an MPI job), with Ctrl-C ignored from its first instruction (an ignored signal
            # stays ignored across exec; its parent stops it)
            with without_launcher_env(), _sigint_ignored():
                future = pool.submit(_draw, fn, tuple(plotting.FORMATS), args, kwargs)
        except (BrokenProcessPool, OSError):   # it died drawing an earlier figure, or
            self.close(wait=False)             # could not be started
            self.background = False
            return _Done(fn(*args, **kwargs))
        return _Pending(future, (fn, args, kwargs))

    def close(self, wait: bool = True) -> None:
        """Wait for the figures (``wait``), or stop the drawing process at once (an
        interrupted or failed run: the figure being drawn is dropped)."""
        if self._pool is None:
            return
        if not wait:
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=not wait)
        self._pool = None
