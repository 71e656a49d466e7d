"""Fits of the Tanaka-Fillmore linear model to a surface stretch history (docs/linear.md
section 5): :func:`fit_tf` (``D``, and for a membrane-constrained gel ``E_m/K``; the kinetics
only determine ``D`` and ``beta``, see :mod:`gelswell.reduced.tanaka_fillmore`) and
:func:`read_stretch_history` (the ``time_s`` and ``stretch`` columns of a history.csv or of a
measured CSV).  CLI: ``gelswell linear --fit``.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq, least_squares

from gelswell.errors import ParameterError
from gelswell.reduced.tanaka_fillmore import (
    BETA_MAX,
    Modes,
    TFParameters,
    beta_of,
    check_non_negative,
    check_positive,
    check_radii,
    fit_n_modes,
    solve_tf,
    surface_modes,
)
from gelswell.results.io import jsonable
from gelswell.results.outdir import write_atomic
from gelswell.results.result import SwellingResult

WEIGHTINGS = ("relative", "absolute")


# ================================================================ the fit ====
@dataclass
class TFFit:
    """Result of :func:`fit_tf`.  Lengths in the unit of the radii given (D in unit^2/s)."""

    D: float
    D_stderr: float
    constrained: bool
    membrane_ratio: float
    membrane_ratio_stderr: float
    beta: float
    beta_stderr: float
    shear_ratio: float
    membrane_modulus: float              # Pa, NaN without bulk_modulus
    membrane_modulus_stderr: float
    initial_radius: float
    final_radius: float
    residual_norm: float                 # sqrt(RSS) of the (log) residuals
    rss: float
    n_points: int
    n_params: int
    s2: float                            # RSS / (m - p)
    covariance: np.ndarray               # of (D, E_m/K) (or D alone)
    correlation: float                   # of D and E_m/K (NaN if free)
    weighting: str
    success: bool
    message: str
    nfev: int
    time_s: np.ndarray
    stretch: np.ndarray
    fitted_stretch: np.ndarray
    params: TFParameters = field(repr=False, default=None)

    def history(self, **kwargs) -> SwellingResult:
        """The fitted model's history (numerical solver), including the data times."""
        kwargs.setdefault("times_s", self.time_s)
        if "hours" not in kwargs and "t_end" not in kwargs and "tau_end" not in kwargs:
            kwargs["t_end"] = max(float(self.time_s.max()), 1e-300)
        return solve_tf(self.params, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        return jsonable({
            "model": "Tanaka-Fillmore linear (gelswell.studies.tf_fit.fit_tf)",
            "constrained": self.constrained,
            "D": self.D, "D_stderr": self.D_stderr,
            "membrane_ratio": self.membrane_ratio,
            "membrane_ratio_stderr": self.membrane_ratio_stderr,
            "beta": self.beta, "beta_stderr": self.beta_stderr,
            "shear_ratio": self.shear_ratio,
            "membrane_modulus_Pa": self.membrane_modulus,
            "membrane_modulus_stderr_Pa": self.membrane_modulus_stderr,
            "initial_radius": self.initial_radius, "final_radius": self.final_radius,
            "residual_norm": self.residual_norm, "rss": self.rss, "s2": self.s2,
            "n_points": self.n_points, "n_params": self.n_params,
            "covariance": self.covariance, "correlation_D_membrane": self.correlation,
            "weighting": self.weighting, "success": self.success, "message": self.message,
            "nfev": self.nfev,
            "standard_errors": "cov = s^2 (J^T J)^-1, s^2 = RSS/(m - p), J the Jacobian at the "
                               "optimum (of the natural parameters D and E_m/K)",
            "time_s": self.time_s, "stretch": self.stretch,
            "fitted_stretch": self.fitted_stretch,
        })


    def save(self, out: str | Path, **extra) -> Path:
        """Write :meth:`to_dict` (plus the entries ``extra``) to ``out/fit.json``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        d = self.to_dict()
        d.update(extra)
        path = out / "fit.json"
        write_atomic(path, lambda fh: json.dump(jsonable(d), fh, indent=2))
        return path


@dataclass(frozen=True)
class _Objective:
    """The model and the residuals of a fit to the data ``(t, lam)`` (radii and mu_s/K fixed)."""

    t: np.ndarray
    lam: np.ndarray
    final_radius: float
    final_stretch: float            # X = a/a0
    shear_ratio: float
    weighting: str

    def beta(self, e: float) -> float:
        return beta_of(e, self.shear_ratio, self.final_stretch)

    def model(self, D: float, e: float) -> np.ndarray:
        """The stretch at the data times (eigen-expansion, :func:`fit_n_modes` modes)."""
        beta = self.beta(e)
        v = surface_modes(beta, fit_n_modes(beta))(D * self.t / self.final_radius**2)
        X = self.final_stretch
        return X + (X - 1.0) * v

    def residuals(self, D: float, e: float) -> np.ndarray:
        """In the natural parameters D and E_m/K."""
        m = self.model(D, e)
        if self.weighting == "relative":
            return np.log(m) - np.log(self.lam)
        return m - self.lam


def fit_tf(time_s, stretch, initial_radius: float | None = None,
           final_radius: float | None = None, constrained: bool = False, *,
           shear_ratio: float = 0.0, bulk_modulus: float | None = None,
           D_guess: float | None = None, membrane_ratio_guess: float | None = None,
           weighting: str = "relative") -> TFFit:
    """Least-squares fit of the TF model to a surface stretch history.

    ``stretch`` is radius / initial radius.  Radii: if neither is given the initial radius is
    1 (stretch units) and the final radius the last stretch; if one is given the other follows
    from the last stretch.  ``D`` is then in (radius unit)^2/s.

    Parameters: ``log D`` and, if ``constrained``, ``log(E_m/K)`` (``mu_s/K = shear_ratio`` held
    fixed: the kinetics only determine ``beta``, see :mod:`gelswell.reduced.tanaka_fillmore`).
    Residuals: ``weighting="relative"`` (default) ``ln(model) - ln(data)`` (right for
    multiplicative noise) or ``"absolute"`` ``model - data``.  Standard errors:
    ``cov = s^2 (J^T J)^-1``, ``s^2 = RSS/(m - p)``, ``J`` the Jacobian of the residuals in the
    natural parameters ``(D, E_m/K)`` at the optimum (central differences).  The model is the
    exact eigen-expansion (:func:`~gelswell.reduced.tanaka_fillmore.surface_modes`,
    :func:`~gelswell.reduced.tanaka_fillmore.fit_n_modes` modes: ~1e-8), which the numerical
    solver matches to ~1e-6.
    """
    if weighting not in WEIGHTINGS:
        raise ParameterError(f"unknown weighting {weighting!r}: choose 'relative' or 'absolute'.")
    t, lam = _validate_series(time_s, stretch, 2 if constrained else 1)
    shear_ratio = check_non_negative("the shear ratio mu_s/K", shear_ratio)
    a0, a = _fit_radii(initial_radius, final_radius, lam)
    if bulk_modulus is not None:
        bulk_modulus = check_positive("the bulk modulus", bulk_modulus, " Pa")
    obj = _Objective(t, lam, a, a / a0, shear_ratio, weighting)
    D0, e0 = _starting_point(obj, constrained, D_guess, membrane_ratio_guess)
    sol = _least_squares(obj, D0, e0, constrained)
    return _fit_result(obj, sol, constrained, a0, bulk_modulus)


def _fit_radii(initial_radius, final_radius, lam: np.ndarray) -> tuple[float, float]:
    """(a0, a): the radii given, the missing ones from the last stretch (a0 = 1 if none)."""
    if initial_radius is None and final_radius is None:
        a0, a = 1.0, float(lam[-1])
    elif final_radius is None:
        a0 = check_positive("the initial radius", initial_radius)
        a = a0 * float(lam[-1])
    elif initial_radius is None:
        a = check_positive("the final radius", final_radius)
        a0 = a / float(lam[-1])
    else:
        a0 = check_positive("the initial radius", initial_radius)
        a = check_positive("the final radius", final_radius)
    check_radii(a0, a)
    return a0, a


def _starting_point(obj: _Objective, constrained: bool, D_guess,
                    membrane_ratio_guess) -> tuple[float, float]:
    """(D, E_m/K) to start from: D from the half-time of the data, for a few membrane values."""
    t_half = _half_time(obj.t, obj.lam, obj.final_stretch)
    if not constrained:
        candidates = [0.0]
    elif membrane_ratio_guess is not None:
        candidates = [check_positive("the membrane-ratio guess", membrane_ratio_guess)]
    else:
        candidates = list(np.geomspace(3e-2, 30.0, 7))
    best = None
    for e in candidates:
        beta = obj.beta(e)
        if not -3 < beta < BETA_MAX:
            continue
        D0 = D_guess if D_guess is not None else _tau_half(surface_modes(beta, 200)) \
            * obj.final_radius**2 / t_half
        D0 = check_positive("the D guess", D0)
        cost = float(np.sum(obj.residuals(D0, e)**2))
        if best is None or cost < best[0]:
            best = (cost, D0, e)
    _, D0, e0 = best
    return D0, e0


def _least_squares(obj: _Objective, D0: float, e0: float, constrained: bool):
    """The optimum in ``log D`` (and ``log(E_m/K)``): scipy's trust-region reflective."""
    x0 = [math.log(D0)] + ([math.log(e0)] if constrained else [])

    def fun(x):
        D = math.exp(x[0])
        e = math.exp(x[1]) if constrained else 0.0
        if not -3 < obj.beta(e) < BETA_MAX:
            return np.full(obj.t.size, 1e3)
        return obj.residuals(D, e)

    return least_squares(fun, x0, method="trf", jac="3-point", x_scale=1.0,
                         xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=500)


def _covariance(obj: _Objective, nat: list[float], s2: float) -> np.ndarray:
    """``s^2 (J^T J)^-1`` with J in the natural parameters ``nat`` (central differences)."""
    m, p = obj.t.size, len(nat)
    J = np.empty((m, p))
    for j in range(p):
        h = 1e-5 * nat[j]
        up, dn = list(nat), list(nat)
        up[j] += h
        dn[j] -= h
        ru = obj.residuals(up[0], up[1] if p == 2 else 0.0)
        rd = obj.residuals(dn[0], dn[1] if p == 2 else 0.0)
        J[:, j] = (ru - rd) / (2 * h)
    try:
        return s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return np.full((p, p), math.nan)


def _in_pa(ratio: float, bulk_modulus: float | None, e: float) -> float:
    """A ratio to K in Pa (0 for a free fit, NaN without the bulk modulus)."""
    if bulk_modulus:
        return ratio * bulk_modulus
    return 0.0 if e == 0 else math.nan


def _fit_result(obj: _Objective, sol, constrained: bool, a0: float,
                bulk_modulus: float | None) -> TFFit:
    """The TFFit of the optimum ``sol``: standard errors, beta, E_m in Pa, the fitted curve."""
    D = math.exp(sol.x[0])
    e = math.exp(sol.x[1]) if constrained else 0.0
    r = obj.residuals(D, e)
    rss = float(r @ r)
    m, p = obj.t.size, 2 if constrained else 1
    s2 = rss / (m - p)
    cov = _covariance(obj, [D] + ([e] if constrained else []), s2)
    se = np.sqrt(np.abs(np.diag(cov)))
    # d beta / d e = X / (1 + 4 s/3)
    dbeta = obj.final_stretch / (1.0 + 4.0 * obj.shear_ratio / 3.0)
    if constrained:
        corr = float(cov[0, 1] / (se[0] * se[1])) if se[0] > 0 and se[1] > 0 else math.nan
        e_se, beta_se = float(se[1]), float(se[1] * dbeta)
    else:
        corr, e_se, beta_se = math.nan, 0.0, 0.0
    params = TFParameters(a0, obj.final_radius, D, shear_ratio=obj.shear_ratio,
                          membrane_ratio=e, bulk_modulus=bulk_modulus)
    return TFFit(
        D=D, D_stderr=float(se[0]), constrained=constrained, membrane_ratio=e,
        membrane_ratio_stderr=e_se, beta=obj.beta(e), beta_stderr=beta_se,
        shear_ratio=obj.shear_ratio, membrane_modulus=_in_pa(e, bulk_modulus, e),
        membrane_modulus_stderr=_in_pa(e_se, bulk_modulus, e), initial_radius=a0,
        final_radius=obj.final_radius, residual_norm=math.sqrt(rss), rss=rss, n_points=m,
        n_params=p, s2=s2, covariance=cov, correlation=corr, weighting=obj.weighting,
        success=bool(sol.success), message=str(sol.message), nfev=int(sol.nfev), time_s=obj.t,
        stretch=obj.lam, fitted_stretch=obj.model(D, e), params=params)


def _validate_series(time_s, stretch, n_params: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time_s, dtype=float).ravel()
    lam = np.asarray(stretch, dtype=float).ravel()
    if t.size != lam.size:
        raise ParameterError(f"time_s has {t.size} values but stretch has {lam.size}.")
    if t.size < n_params + 2:
        raise ParameterError(f"the fit needs at least {n_params + 2} data points, got {t.size}.")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(lam))):
        raise ParameterError("the times and stretches must be finite numbers.")
    if np.any(t < 0):
        raise ParameterError(f"time {float(t[t < 0][0])!r} s is negative: times must be >= 0.")
    d = np.diff(t)
    if np.any(d < 0):
        i = int(np.nonzero(d < 0)[0][0])
        raise ParameterError(f"the times are not sorted: {float(t[i + 1])!r} s comes after "
                             f"{float(t[i])!r} s (data point {i + 2}).")
    if not t[-1] > 0:
        raise ParameterError("all times are zero: the fit needs times after the start.")
    if np.any(lam <= 0):
        raise ParameterError("the stretches must be positive.")
    return t, lam


def _half_time(t: np.ndarray, lam: np.ndarray, lam_final: float) -> float:
    """First time the data made half of the change 1 -> lam_final (linear interpolation)."""
    prog = (lam - 1.0) / (lam_final - 1.0)
    idx = np.nonzero(prog >= 0.5)[0]
    if idx.size == 0 or idx[0] == 0:
        return float(t[-1] if idx.size == 0 else max(t[idx[0]], t[-1] * 1e-3))
    i = int(idx[0])
    t0, t1, p0, p1 = t[i - 1], t[i], prog[i - 1], prog[i]
    return float(t0 + (0.5 - p0) * (t1 - t0) / (p1 - p0)) if p1 > p0 else float(t1)


def _tau_half(modes: Modes) -> float:
    """tau at which v(1) = -1/2."""
    f = lambda tau: float(modes(np.array([tau]))[0]) + 0.5  # noqa: E731
    hi = 1.0
    while f(hi) < 0:
        hi *= 4.0
    return brentq(f, 0.0, hi, xtol=1e-14)


def stretch_radii(stretch, reference_radius: float | None = None) -> tuple[float, float, str]:
    """(initial radius, final radius, length unit) of a history known only by its stretch.

    With ``reference_radius`` (the radius of stretch 1, m) the radii are ``R`` and
    ``R lambda_last`` in m; without it 1 and ``lambda_last`` in units of the initial radius
    (``"a0"``; the fitted ``D`` is then in a0^2/s).
    """
    last = float(np.asarray(stretch, dtype=float)[-1])
    if reference_radius is not None:
        return reference_radius, reference_radius * last, "m"
    return 1.0, last, "a0"


# ======================================================== reading data ====
def read_stretch_history(path: str | Path) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``time_s`` and ``stretch`` columns of a history CSV (a folder means its history.csv).

    The format of :func:`gelswell.results.read_history_csv`: ``#`` lines and blank lines are
    skipped, the first other line is the header; other columns may hold anything.  Every
    problem is a :class:`ParameterError` naming the file and the line.  The third value is the
    metadata found next to the file: ``{"reference_radius_m": ...}`` from a ``summary.json``
    (``reference_radius_m`` in the summaries of the TF model, ``geometry.a`` in those of the
    nonlinear solvers).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "history.csv"
    lines = _data_lines(p)
    header = [h.strip() for h in next(csv.reader([lines[0][1]]))]
    missing = [c for c in ("time_s", "stretch") if c not in header]
    if missing:
        raise ParameterError(
            f"{str(p)!r} has no {' and no '.join(repr(c) for c in missing)} column (its "
            f"columns: {', '.join(header)}); the fit needs 'time_s' (seconds) and 'stretch'.")
    t_arr, lam_arr = _columns(p, lines[1:], header)
    _check_times(p, t_arr)
    meta: dict[str, Any] = {"path": str(p)}
    meta.update(_reference_radius(p.parent / "summary.json"))
    return t_arr, lam_arr, meta


def _data_lines(p: Path) -> list[tuple[int, str]]:
    """(line number, text) of the lines that are neither blank nor ``#`` comments."""
    if not p.is_file():
        raise ParameterError(f"the history file {str(p)!r} does not exist.")
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            raw = fh.readlines()
    except UnicodeDecodeError:
        raise ParameterError(f"{str(p)!r} is not a text CSV file.") from None
    lines = [(i + 1, ln) for i, ln in enumerate(raw)
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ParameterError(f"{str(p)!r} has no header line (it is empty).")
    return lines


def _columns(p: Path, rows: list[tuple[int, str]],
             header: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The ``time_s`` and ``stretch`` values of the data rows."""
    it, il = header.index("time_s"), header.index("stretch")
    t, lam = [], []
    for (lineno, _), row in zip(rows, csv.reader([ln for _, ln in rows])):
        if len(row) != len(header):
            raise ParameterError(f"line {lineno} of {str(p)!r} has {len(row)} fields but the "
                                 f"header has {len(header)}.")
        for col, idx, dest in (("time_s", it, t), ("stretch", il, lam)):
            dest.append(_number(p, lineno, col, row[idx].strip()))
    if not t:
        raise ParameterError(f"{str(p)!r} has a header but no data rows.")
    return np.array(t), np.array(lam)


def _number(p: Path, lineno: int, col: str, field_text: str) -> float:
    try:
        x = float(field_text)
    except ValueError:
        raise ParameterError(f"line {lineno} of {str(p)!r}: the {col} field "
                             f"{field_text!r} is not a number.") from None
    if not math.isfinite(x):
        raise ParameterError(f"line {lineno} of {str(p)!r}: the {col} field "
                             f"{field_text!r} is not a finite number.")
    return x


def _check_times(p: Path, t_arr: np.ndarray) -> None:
    if np.any(t_arr < 0):
        i = int(np.nonzero(t_arr < 0)[0][0])
        raise ParameterError(f"{str(p)!r}: time_s = {float(t_arr[i])!r} in data row {i + 1} is "
                             "negative; times must be >= 0.")
    d = np.diff(t_arr)
    if np.any(d < 0):
        i = int(np.nonzero(d < 0)[0][0])
        raise ParameterError(f"{str(p)!r}: the times are not sorted (data row {i + 2} has "
                             f"time_s = {float(t_arr[i + 1])!r} after {float(t_arr[i])!r}).")


def _reference_radius(summ: Path) -> dict[str, Any]:
    """``reference_radius_m`` (and where it came from) from a summary.json, if it has one."""
    if not summ.is_file():
        return {}
    try:
        pars = json.loads(summ.read_text()).get("parameters", {}) or {}
    except (ValueError, OSError, AttributeError):
        pars = {}
    for key in ("reference_radius_m", "geometry.a"):
        val = pars.get(key) if isinstance(pars, dict) else None
        if isinstance(val, (int, float)) and math.isfinite(val) and val > 0:
            return {"reference_radius_m": float(val),
                    "reference_radius_source": f"{summ} ({key})"}
    return {}


__all__ = ["TFFit", "WEIGHTINGS", "fit_tf", "read_stretch_history", "stretch_radii"]
