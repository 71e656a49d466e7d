"""The math backend of the laws: NumPy or UFL, picked from the arguments (``ops``), so that
one formula serves the FEniCSx solver, the finite-difference solver and the exact roots."""
from __future__ import annotations

from typing import Any

import numpy as np

# ---------------------------------------------------------------- backend ----
_UFL_EXPR: type | None = None


def _is_ufl(*xs: Any) -> bool:
    global _UFL_EXPR
    if _UFL_EXPR is None:  # import once: this is called for every constitutive evaluation
        try:
            from ufl.core.expr import Expr as _UFL_EXPR
        except ImportError:  # pragma: no cover - ufl always present with dolfinx
            return False
    return any(isinstance(x, _UFL_EXPR) for x in xs)


class _NumpyOps:
    ln = staticmethod(np.log)
    exp = staticmethod(np.exp)
    det = staticmethod(np.linalg.det)
    inv = staticmethod(np.linalg.inv)
    tr = staticmethod(np.trace)

    @staticmethod
    def transpose(A):
        return np.swapaxes(A, -1, -2)

    @staticmethod
    def inner(A, B):
        return np.sum(A * B)

    @staticmethod
    def dot(A, B):
        return A @ B

    @staticmethod
    def identity(A):
        return np.eye(A.shape[-1])


class _UflOps:
    def __init__(self):
        import ufl
        self.ufl = ufl
        self.ln = ufl.ln
        self.exp = ufl.exp
        self.det = ufl.det
        self.inv = ufl.inv
        self.tr = ufl.tr
        self.inner = ufl.inner
        self.dot = ufl.dot

    @staticmethod
    def transpose(A):
        return A.T

    def identity(self, A):
        return self.ufl.Identity(A.ufl_shape[0])


NUMPY_OPS = _NumpyOps()
_UFL: _UflOps | None = None


def ops(*xs: Any):
    """The math backend for these arguments (UFL if any is a UFL expression)."""
    global _UFL
    if _is_ufl(*xs):
        if _UFL is None:
            _UFL = _UflOps()
        return _UFL
    return NUMPY_OPS
