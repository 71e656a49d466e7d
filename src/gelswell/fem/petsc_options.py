"""Which PETSc options of the solver's prefix were never read (typos such as
``-gelswell_snes_monitr``), from PETSc's own bookkeeping (``PetscOptionsUsed``, the function
behind ``-options_left``), which petsc4py does not wrap."""
from __future__ import annotations

import ctypes
import functools

from petsc4py import PETSc


@functools.lru_cache(maxsize=1)
def _options_used():
    """PetscOptionsUsed of the PETSc library this process has loaded, or None."""
    try:
        with open("/proc/self/maps") as fh:
            paths = [ln.split()[-1] for ln in fh if "libpetsc" in ln and ".so" in ln]
        if not paths:
            return None
        fn = ctypes.CDLL(paths[0]).PetscOptionsUsed
    except (OSError, AttributeError):  # pragma: no cover - not Linux, or a static PETSc
        return None
    fn.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.POINTER(ctypes.c_int)]
    fn.restype = ctypes.c_int
    return fn


def unused(prefix: str, skip: tuple[str, ...] = ()) -> list[str] | None:
    """The options of the global database under ``prefix`` that PETSc has not read (names
    without the prefix; those starting with one of ``skip`` are not checked), or None when
    PETSc's bookkeeping cannot be reached."""
    fn = _options_used()
    if fn is None:
        return None
    out = []
    for name in PETSc.Options().getAll():
        if not name.startswith(prefix):
            continue
        short = name[len(prefix):]
        if short.startswith(skip):
            continue
        used = ctypes.c_int(0)
        if fn(None, name.encode(), ctypes.byref(used)) == 0 and not used.value:
            out.append(short)
    return sorted(out)
