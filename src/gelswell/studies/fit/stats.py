"""Standard errors of a fit: forward-difference Jacobians, the covariance of the estimate
actually reported, and the warnings about what the data do not determine.

From one Jacobian ``J`` of the full transient model with respect to every fitted key on
every point at the estimate (forward differences).  An estimate defined by estimating
equations ``M r = 0`` has ``cov = s^2 H^-1 M M^T H^-T`` with ``H = M J`` and
``s^2 = RSS / (n - p)``; least squares (the refinement) has ``M = J^T`` and this is
``s^2 (J^T J)^-1``; the staged estimate has the plateau equations and the kinetic normal
equations in ``M`` (:func:`staged_equations`).  So the reported errors belong to the estimate
actually reported.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

#: A pair of keys correlated more than this is reported as not separately determined.
CORRELATION_WARNING = 0.98      # each standard error >= 5x what it is with the other fixed
#: Column-normalised Jacobian with a larger condition number: the keys are not determined.
SINGULAR_CONDITION = 1e10


def fd_jacobian(fun: Callable[[np.ndarray], np.ndarray], u: np.ndarray, cols: Sequence[int],
                steps: np.ndarray, f0: np.ndarray | None = None,
                upper: np.ndarray | None = None) -> np.ndarray:
    """Forward differences of ``fun`` (of the internal variables ``u``) in columns ``cols``;
    a step that would leave the upper bound is taken backwards."""
    f0 = fun(u) if f0 is None else f0
    Jm = np.empty((f0.size, len(cols)))
    for jj, j in enumerate(cols):
        h = steps[j]
        if upper is not None and u[j] + h > upper[j]:
            h = -h
        uu = u.copy()
        uu[j] += h
        Jm[:, jj] = (fun(uu) - f0) / h
    return Jm


def staged_equations(J: np.ndarray, A: np.ndarray, plateaus: Sequence[np.ndarray],
                     jf: Sequence[int], jk: Sequence[int]) -> np.ndarray:
    """``M`` of the staged estimate: the plateau equations ``A^T S r = 0`` for the
    final-state keys ``jf`` (``A`` the plateau Jacobian, ``S`` the sum over each curve's
    plateau points, ``plateaus[c]`` their positions in the residual vector) and the kinetic
    normal equations ``J_k^T r = 0`` for the keys ``jk``."""
    p, n = J.shape[1], J.shape[0]
    S = np.zeros((len(plateaus), n))
    for ci, rows in enumerate(plateaus):
        S[ci, rows] = 1.0
    M = np.empty((p, n))
    for jj, j in enumerate(jf):
        M[j] = A[:, jj] @ S
    for j in jk:
        M[j] = J[:, j]
    return M


def covariance(J: np.ndarray, M: np.ndarray, s2: float):
    """cov = s2 H^-1 M M^T H^-T with H = M J; (cov, correlation, singular)."""
    p = J.shape[1]
    norms = np.linalg.norm(J, axis=0)
    if np.any(norms == 0) or not np.all(np.isfinite(J)):
        return np.full((p, p), math.nan), np.full((p, p), math.nan), True
    cond = np.linalg.cond(J / norms)
    if not math.isfinite(cond) or cond > SINGULAR_CONDITION:
        return np.full((p, p), math.nan), np.full((p, p), math.nan), True
    H = M @ J
    try:
        Hi = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full((p, p), math.nan), np.full((p, p), math.nan), True
    cov = s2 * Hi @ (M @ M.T) @ Hi.T
    cov = 0.5 * (cov + cov.T)
    se = np.sqrt(np.abs(np.diag(cov)))
    corr = cov / np.outer(se, se)
    return cov, corr, False


def correlation_warnings(labels: Sequence[str], corr: np.ndarray) -> list[str]:
    """A warning for every pair of keys correlated more than :data:`CORRELATION_WARNING`."""
    out = []
    p = len(labels)
    for a_ in range(p):
        for b_ in range(a_ + 1, p):
            if math.isfinite(corr[a_, b_]) and abs(corr[a_, b_]) > CORRELATION_WARNING:
                out.append(
                    f"{labels[a_]} and {labels[b_]} are not separately determined by "
                    f"these data (correlation {corr[a_, b_]:+.4f}, which makes each standard "
                    f"error {1 / math.sqrt(1 - corr[a_, b_]**2):.0f} times what it is with the "
                    "other fixed): mainly a combination of them is; add a curve with another "
                    "final state (e.g. a constrained bead) or fix one of them.")
    return out


def bound_warnings(labels: Sequence[str], theta: np.ndarray, lo: np.ndarray,
                   hi: np.ndarray) -> list[str]:
    """A warning for every estimate that ends on one of its bounds."""
    out = []
    for j, label in enumerate(labels):
        if abs(theta[j] - lo[j]) <= 1e-6 * max(abs(lo[j]), 1e-12) or \
                abs(theta[j] - hi[j]) <= 1e-6 * max(abs(hi[j]), 1e-12):
            out.append(f"{label} = {theta[j]:.6g} is at its bound: the estimate and its "
                       "standard error are not meaningful; widen the bounds (--bounds).")
    return out
