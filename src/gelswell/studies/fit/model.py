"""The model of the measured curves during a fit: each curve's fitted points and plateau
(:func:`prepare_curves`), the plateaus from the exact equilibrium and the transients from one
cached solve rescaled in time (:class:`CurveModel`).

Quantity fitted: ``r_i = ln(model_i) - ln(measured_i)`` of the diameter ratio, the right
residual for a relative (multiplicative) measurement error, the same weight for every point.

* ``diameter_ratio`` = d/d0, d0 the diameter at t = 0: the model is
  ``lambda(t) / lambda(0)`` (``lambda(0) = J0^(1/3)``, the not perfectly dry start).
* ``diameter_mm`` with ``reference = first``: the model ``lambda(t) / lambda(t_first)``;
  ``reference = dry``: the model is ``2 a lambda(t)`` with the dry radius ``geometry.a``.

``D0`` is a pure time-scale factor (docs/model.md section 7: the dimensionless solution
``lambda(tau)`` does not depend on it, ``t = tau a^2 / D``, ``D`` proportional to ``D0``), so
a transient is cached by every parameter except ``D0`` and a new ``D0`` rescales its time.
"""
from __future__ import annotations

import importlib
import inspect
import math
import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from gelswell.api import SOLVERS
from gelswell.errors import ParameterError, SolverFailure
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, timescale
from gelswell.model.parameters import Numerics, Parameters
from gelswell.studies.fit.data import Curve
from gelswell.studies.fit.keys import FitKey

#: Fraction of a curve's time span (at its end) whose points are its plateau (stage 1).
PLATEAU_FRACTION = 0.25
PLATEAU_MIN_POINTS = 3
#: The transient is solved to this multiple of the largest data time (in tau).
TAU_MARGIN = 3.0


class FitError(RuntimeError):
    """The model could not be evaluated during a fit (the message is one sentence)."""


def equilibrium_stretch(params: Parameters) -> float:
    """The equilibrium stretch of ``params``
    (:func:`gelswell.model.equilibrium.equilibrium_stretch`)."""
    return equilibrium.equilibrium_stretch(cl.Coefficients.from_parameters(params))


def tau_end_for(tau_needed: float) -> float:
    """End time (tau) of the transient runs of a fit: a power of 2 above TAU_MARGIN times the
    largest data time, so that nearby parameter values share one time grid."""
    return float(2.0 ** math.ceil(math.log2(TAU_MARGIN * tau_needed)))


def seconds_per_tau(p: Parameters) -> float:
    """Seconds per tau unit: :func:`gelswell.model.timescale.time_unit_s` (docs/model.md
    section 7).  Proportional to 1/D0 under both time scales, which is why D0 is fitted by
    rescaling time."""
    return timescale.time_unit_s(p)


def check_solver_options(solver: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """The options of ``solver`` (keyword-only arguments of its ``solve``), checked."""
    if solver not in SOLVERS:
        raise ParameterError(f"unknown solver {solver!r}: choose one of " + ", ".join(SOLVERS)
                             + ".")
    options = dict(options or {})
    if not options:
        return options
    mod = importlib.import_module(SOLVERS[solver])
    sig = inspect.signature(mod.solve)
    reserved = {"params", "tau_end", "seconds_per_tau", "out_dir", "progress", "comm"}
    allowed = [n for n, prm in sig.parameters.items()
               if prm.kind == prm.KEYWORD_ONLY and n not in reserved]
    for k in options:
        if k not in allowed:
            raise ParameterError(f"unknown option {k!r} of the {solver} solver: its options are "
                                 + ", ".join(allowed) + ".")
    return options


# -------------------------------------------------------------- transients ----
@dataclass
class Transient:
    """The surface stretch of one transient run, interpolated in tau."""

    tau: np.ndarray
    lam: np.ndarray
    spline: CubicSpline     # lambda against ln(tau) (tau > 0)
    tau_end: float
    flat: bool              # reached its plateau within the run (safe to hold beyond tau_end)

    def at(self, tau: np.ndarray) -> np.ndarray:
        tau = np.asarray(tau, dtype=float)
        out = np.empty_like(tau)
        early = tau <= self.tau[1]
        late = tau >= self.tau_end
        mid = ~(early | late)
        out[early] = np.interp(tau[early], self.tau[:2], self.lam[:2])
        out[late] = self.lam[-1]
        if np.any(mid):
            out[mid] = self.spline(np.log(tau[mid]))
        return out


def on_fixed_grid(p: Parameters) -> Parameters:
    """The parameters of a fit's transient solve: on the geometric time grid, so that the
    model is a smooth function of the fitted parameters (adaptive steps change with them,
    and their jumps would spoil the finite-difference derivatives of the fit)."""
    num, default = p.numerics, Numerics()
    if num.stepping == "geometric":
        return p
    for key in ("time_tol", "max_step_ratio"):
        if getattr(num, key) != getattr(default, key):
            raise FitError(f"numerics.{key} does not apply to fits: they solve on the "
                           "geometric time grid (numerics.n_steps), on which the model is a "
                           "smooth function of the fitted parameters.")
    return p.with_values({"numerics.stepping": "geometric"})


def solve_transient(p: Parameters, tau_end: float, solver: str = "fem",
                    options: Mapping[str, Any] | None = None) -> Transient:
    """One transient run to ``tau_end``, as an interpolant of the surface stretch in tau."""
    module = importlib.import_module(SOLVERS[solver])   # as api.simulate, time unit known
    p = on_fixed_grid(p)
    opts = dict(options or {})
    opts.setdefault("profile_tau", np.array([tau_end]))
    try:
        res = module.solve(p, tau_end, seconds_per_tau=seconds_per_tau(p), **opts)
    except SolverFailure as exc:
        # nothing of a fit's solve is kept: drop the solver's note about partial results
        msg = re.sub(r"; the result up to that time is kept( in [^.]*)?", "", str(exc))
        raise FitError(f"the {solver} solver failed: {msg}") from None
    except equilibrium.EquilibriumError as exc:
        raise FitError(str(exc)) from None
    tau, lam = np.asarray(res.tau, float), np.asarray(res.series["stretch"], float)
    keep = np.concatenate([[True], np.diff(tau) > 0])
    tau, lam = tau[keep], lam[keep]
    spline = CubicSpline(np.log(tau[1:]), lam[1:])
    change = abs(lam[-1] - lam[0]) or 1.0
    half = float(spline(math.log(tau[-1] / 2.0)))
    flat = abs(lam[-1] - half) < 1e-8 * change
    return Transient(tau=tau, lam=lam, spline=spline, tau_end=float(tau[-1]), flat=flat)


def synthetic_curve(params: Parameters, times_s, *, noise: float = 0.01, seed: int | None = 0,
                    solver: str = "fem", solver_options: Mapping[str, Any] | None = None,
                    name: str = "synthetic", case: Mapping[str, Any] | None = None,
                    case_preset: str | None = None) -> Curve:
    """A ``diameter_ratio`` curve of ``params`` (which should include the ``case``) at
    ``times_s``, with multiplicative noise: ``ratio (1 + noise * N(0, 1))`` at t > 0 (the
    t = 0 rows are exactly 1, d0 being the diameter at t = 0).  Uses the time grid a fit
    uses, so that a noise-free curve is the fitted model exactly."""
    t = np.asarray(times_s, dtype=float)
    spt = seconds_per_tau(params)
    tr = solve_transient(params, tau_end_for(t.max() / spt), solver, solver_options)
    ratio = tr.at(t / spt) / tr.lam[0]
    ratio[t == 0] = 1.0
    if noise:
        eps = np.random.default_rng(seed).standard_normal(t.size)
        ratio = np.where(t > 0, ratio * (1.0 + noise * eps), 1.0)
    return Curve(time_s=t, size=ratio, name=name, size_column="diameter_ratio",
                 case=dict(case or {}), case_preset=case_preset)


# ----------------------------------------------------- the curves of a fit ----
@dataclass
class PreparedCurve:
    """A curve as the fit uses it."""

    curve: Curve
    params0: Parameters              # base + case (the starting point of this curve)
    y: np.ndarray                    # measured ratio, all points
    mask: np.ndarray                 # fitted points
    t_fit: np.ndarray
    ln_y: np.ndarray                 # ln(measured) at the fitted points
    plateau: np.ndarray              # indices into the fitted points
    keys: list[int]                  # indices of the fitted keys that apply to this curve
    offset: int = 0                  # position of its residuals in the full vector


def prepare_curves(curves: Sequence[Curve], base: Parameters, keys: list[FitKey],
                   plateau_fraction: float) -> list[PreparedCurve]:
    """Each curve with its parameters, fitted points and plateau; checks that the curves
    and the keys go together."""
    if not curves:
        raise ParameterError("give at least one data curve to fit.")
    names = [c.name for c in curves]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"two curves are named {dup[0]!r}: give each curve its own name "
                             "(name=... after the file name or '# name = ...' in the file).")
    for k in keys:
        if k.curve is not None and k.curve not in names:
            raise ParameterError(f"{k.label}: there is no curve named {k.curve!r} (the curves: "
                                 + ", ".join(names) + ").")
    preps = [_prepare_curve(c, base, keys, plateau_fraction) for c in curves]
    for j, k in enumerate(keys):
        _check_users(j, k, preps)
    return preps


def _prepare_curve(c: Curve, base: Parameters, keys: list[FitKey],
                   plateau_fraction: float) -> PreparedCurve:
    try:
        p0 = base.with_values(c.case, name=c.name)
    except ParameterError as exc:
        raise ParameterError(f"curve {c.name!r}"
                             + (f" ({c.source!r})" if c.source else "") + f": {exc}") from None
    applies = _keys_of(c, p0, keys)
    a = p0.geometry.a
    y = c.measured_ratio(a)
    if c.reference == "dry":
        bad = np.nonzero(y < 1.0)[0]
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{c.where(i)}, column diameter_mm: {float(c.size[i])!r} mm is "
                                 f"below the dry diameter 2 geometry.a = {2e3 * a:g} mm.")
    mask = c.fitted_mask
    t_fit = c.time_s[mask]
    t_last = float(c.time_s[-1])
    plat = np.nonzero(t_fit >= (1.0 - plateau_fraction) * t_last)[0]
    if plat.size < min(PLATEAU_MIN_POINTS, t_fit.size):
        plat = np.arange(max(t_fit.size - PLATEAU_MIN_POINTS, 0), t_fit.size)
    return PreparedCurve(curve=c, params0=p0, y=y, mask=mask, t_fit=t_fit,
                         ln_y=np.log(y[mask]), plateau=plat, keys=applies)


def _keys_of(c: Curve, p0: Parameters, keys: list[FitKey]) -> list[int]:
    """Indices of the keys that apply to curve ``c`` (of parameters ``p0``)."""
    applies = []
    for j, k in enumerate(keys):
        if k.curve is not None and k.curve != c.name:
            continue
        if k.key.startswith("membrane.") and not p0.membrane.present:
            if k.curve is not None:
                raise ParameterError(f"{k.label}: curve {c.name!r} has no membrane "
                                     "(membrane.law is 'none').")
            continue
        applies.append(j)
    return applies


def _check_users(j: int, k: FitKey, preps: list[PreparedCurve]) -> None:
    """Key ``k`` (number ``j``) applies to some curve, which all start from one value."""
    users = [pr for pr in preps if j in pr.keys]
    if not users:
        raise ParameterError(f"{k.label} is fitted but applies to no curve (no curve has a "
                             "membrane)." if k.key.startswith("membrane.") else
                             f"{k.label} applies to no curve.")
    starts = {float(pr.params0.to_dict()[k.key]) for pr in users}
    if len(starts) > 1:
        raise ParameterError(
            f"{k.label} is fitted as one value for the curves "
            + ", ".join(pr.curve.name for pr in users) + " but they start from different "
            "values (" + ", ".join(f"{s:g}" for s in sorted(starts)) + "): fit it per curve ("
            + ", ".join(f"{k.key}@{pr.curve.name}" for pr in users) + ").")


# --------------------------------------------------------------- the model ----
class CurveModel:
    """The fitted model of every curve, with a cache of transient solves."""

    def __init__(self, preps: list[PreparedCurve], keys: list[FitKey], solver: str,
                 options: dict[str, Any]):
        self.preps, self.keys = preps, keys
        self.solver, self.options = solver, options
        self.cache: dict[tuple, Transient] = {}
        self.eq_cache: dict[str, float] = {}
        self.tau_end: dict[int, float] = {}
        self.n_solves = 0
        off = 0
        for pr in preps:
            pr.offset = off
            off += pr.t_fit.size
        self.n = off

    # ---- parameters ----
    def params(self, ci: int, theta: np.ndarray) -> Parameters:
        pr = self.preps[ci]
        vals = {self.keys[j].key: float(theta[j]) for j in pr.keys}
        if not vals:
            return pr.params0
        try:
            return pr.params0.with_values(vals)
        except ParameterError as exc:
            raise FitError(f"curve {pr.curve.name!r}: {exc}") from None

    @staticmethod
    def _shape_key(p: Parameters) -> str:
        return p.with_values({"material.D0": 1.0}).key()

    # ---- equilibrium ----
    def lam_inf(self, p: Parameters) -> float:
        k = self._shape_key(p)
        if k not in self.eq_cache:
            try:
                self.eq_cache[k] = equilibrium_stretch(p)
            except equilibrium.EquilibriumError as exc:
                raise FitError(f"{exc} ({describe(p, self.keys)}).") from None
        return self.eq_cache[k]

    def plateau_model(self, ci: int, theta: np.ndarray) -> float:
        """E_c: ln of the final ratio (reference lambda(0) = J0^(1/3), or 1 for 'dry')."""
        p = self.params(ci, theta)
        e = math.log(self.lam_inf(p))
        if self.preps[ci].curve.reference != "dry":
            e -= math.log(p.material.J0) / 3.0
        return e

    # ---- transient ----
    def transient(self, ci: int, p: Parameters, tau_needed: float) -> Transient:
        """The cached transient of ``p`` (its shape: D0 does not matter) up to at least
        ``tau_needed``.  The end time of a curve's runs is kept fixed during a fit (a smooth
        model for the finite differences) unless a larger D0 needs a longer run."""
        if ci not in self.tau_end:
            self.tau_end[ci] = tau_end_for(tau_needed)
        k = (self._shape_key(p), self.tau_end[ci])
        tr = self.cache.get(k)
        if tr is not None and (tau_needed <= tr.tau_end or tr.flat):
            return tr
        if tau_needed > self.tau_end[ci]:      # a later D0 needs a longer run
            self.tau_end[ci] = tau_end_for(tau_needed)
            k = (k[0], self.tau_end[ci])
            tr = self.cache.get(k)
            if tr is not None:
                return tr
        try:
            tr = solve_transient(p, self.tau_end[ci], self.solver, self.options)
        except FitError as exc:
            raise FitError(f"{exc} ({describe(p, self.keys)})") from None
        self.n_solves += 1
        self.cache[k] = tr
        return tr

    def _spt(self, ci: int, p: Parameters) -> float:
        key = ("spt", self._shape_key(p))
        if key not in self.cache:
            self.cache[key] = seconds_per_tau(p) * p.material.D0    # at D0 = 1
        return self.cache[key] / p.material.D0

    def curve_ratio(self, ci: int, theta: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Model ratio (the fitted quantity) of curve ``ci`` at ``times`` (s)."""
        pr = self.preps[ci]
        p = self.params(ci, theta)
        spt = self._spt(ci, p)
        tau = np.asarray(times, float) / spt
        tr = self.transient(ci, p, float(max(np.max(tau), pr.t_fit.max() / spt)))
        lam = tr.at(tau)
        ref = pr.curve.reference
        if ref == "start":
            lam = lam / tr.lam[0]
        elif ref == "first":
            lam = lam / float(tr.at(np.array([pr.curve.time_s[0] / spt]))[0])
        return lam

    def ref_stretch(self, ci: int, theta: np.ndarray) -> float:
        """The stretch the fitted ratio is relative to: lambda(0), lambda(t_first) or 1."""
        pr = self.preps[ci]
        ref = pr.curve.reference
        if ref == "dry":
            return 1.0
        p = self.params(ci, theta)
        spt = self._spt(ci, p)
        tr = self.transient(ci, p, pr.t_fit.max() / spt)
        if ref == "start":
            return float(tr.lam[0])
        return float(tr.at(np.array([pr.curve.time_s[0] / spt]))[0])

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        r = np.empty(self.n)
        for ci, pr in enumerate(self.preps):
            m = self.curve_ratio(ci, theta, pr.t_fit)
            r[pr.offset:pr.offset + pr.t_fit.size] = np.log(m) - pr.ln_y
        return r

    def completion(self, ci: int, theta: np.ndarray) -> float:
        """(lambda(t_last) - lambda(0)) / (lambda_inf - lambda(0)) of curve ``ci``."""
        pr = self.preps[ci]
        p = self.params(ci, theta)
        spt = self._spt(ci, p)
        tr = self.transient(ci, p, pr.t_fit.max() / spt)
        lam_last = float(tr.at(np.array([pr.curve.time_s[-1] / spt]))[0])
        lam_inf = self.lam_inf(p)
        return (lam_last - tr.lam[0]) / (lam_inf - tr.lam[0])


def describe(p: Parameters, keys: list[FitKey]) -> str:
    """The fitted values of ``p`` and its membrane law (for messages)."""
    d = p.to_dict()
    return "at " + ", ".join(f"{k.key} = {d[k.key]:.6g}" for k in dict.fromkeys(
        FitKey(k.key) for k in keys)) + f" with membrane.law {p.membrane.law!r}"
