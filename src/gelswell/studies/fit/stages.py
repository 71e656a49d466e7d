"""The joint fit of several curves (:func:`fit`): the staged estimate, the optional
refinement and the standard errors of the estimate reported.

The fitted parameters are shared by every curve they apply to (the material), unless a key
is written ``KEY@CURVE`` (then it belongs to that curve only).

Strategy (the *staged* estimate, the default)
---------------------------------------------
1. *Plateau*: the final-state keys (:data:`~gelswell.studies.fit.keys.FINAL_STATE_KEYS`:
   chi0, chi1, N, alpha, J0, G_m, ...) from the exact equilibrium (a scalar root, ~1 ms)
   against the mean of ``ln(measured)`` over each curve's plateau points (the last
   ``plateau_fraction`` of its time span).
2. *Kinetics*: the kinetic keys (``D0``, ``beta``, ``delta``) by least squares on every point
   with the transient solver.  ``D0`` is a pure time-scale factor (docs/model.md section 7),
   so it is fitted by rescaling time on one cached solve.
3. The curves need not have reached their plateau: after stage 2 the transient model gives
   each curve's *gap* (mean of ``ln model`` over its plateau points minus the equilibrium
   value) and stage 1 is repeated with the gap taken into account, until the gaps settle.
   At the fixed point the plateau-averaged model matches the plateau-averaged data.
4. Optional *refinement* (``refine=True``): ordinary least squares of every key against the
   transient model on every point, from the staged estimate.  It is done automatically
   when the plateaus cannot determine the final-state keys (fewer curves than such keys, or
   a singular plateau Jacobian).

The standard errors come from one Jacobian of the full transient model
(:mod:`gelswell.studies.fit.stats`).
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from gelswell.errors import ParameterError
from gelswell.model.parameters import Parameters
from gelswell.studies.fit.data import Curve
from gelswell.studies.fit.keys import fd_steps, key_bounds, parse_keys, to_internal, to_natural
from gelswell.studies.fit.model import (
    PLATEAU_FRACTION,
    CurveModel,
    check_solver_options,
    prepare_curves,
)
from gelswell.studies.fit.result import CurveFit, FitResult
from gelswell.studies.fit.stats import (
    bound_warnings,
    correlation_warnings,
    covariance,
    fd_jacobian,
    staged_equations,
)

MAX_CYCLES = 8
#: The plateau/kinetics cycles stop when one moves every final-state key by less than this
#: fraction of its standard error.
CYCLE_TOL = 0.05


def fit(curves: Sequence[Curve], base_params: Parameters, keys: str | Sequence[str], *,
        solver: str = "fem", solver_options: Mapping[str, Any] | None = None,
        refine: bool = False, bounds: Mapping[str, tuple[float, float]] | None = None,
        plateau_fraction: float = PLATEAU_FRACTION, with_start: bool = True,
        progress: Callable[[str], None] | None = None,
        max_cycles: int = MAX_CYCLES) -> FitResult:
    """Fit ``keys`` (e.g. ``"material.chi0,material.chi1,material.D0"``) to ``curves``.

    ``base_params``: the shared parameters and the starting values (each curve's ``case`` is
    applied on top).  ``solver``: ``"fem"`` (default) or ``"fd"``, with ``solver_options``
    passed to it (``n_points=...`` for fd).  ``refine``: also do the joint least-squares
    refinement (see the module docstring).  ``bounds``: ``{key: (lo, hi)}``.
    ``with_start``: compute the model at the starting values too (one more solve per curve,
    for the plot).  Raises :class:`ParameterError` for bad input (before any solve) and
    :class:`~gelswell.studies.fit.model.FitError` if the model fails during the fit.
    """
    job = _Fit(curves, base_params, keys, solver=solver, solver_options=solver_options,
               bounds=bounds, plateau_fraction=plateau_fraction, progress=progress)
    return job.run(refine=refine, with_start=with_start, max_cycles=max_cycles)


class _Fit:
    """The state of one fit: the curves' model, the internal variables ``u`` of the fitted
    keys (ln(value) for the log keys), the plateau gaps, the warnings, notes and stages."""

    def __init__(self, curves: Sequence[Curve], base_params: Parameters,
                 keys: str | Sequence[str], *, solver: str,
                 solver_options: Mapping[str, Any] | None,
                 bounds: Mapping[str, tuple[float, float]] | None, plateau_fraction: float,
                 progress: Callable[[str], None] | None):
        self.wall0 = time.perf_counter()
        self.say = progress or (lambda msg: None)
        self.base, self.solver = base_params, solver
        self.options = check_solver_options(solver, solver_options)
        if not (isinstance(plateau_fraction, (int, float)) and 0 < plateau_fraction <= 1):
            raise ParameterError(f"the plateau fraction {plateau_fraction!r} is not allowed: "
                                 "it must lie in (0, 1].")
        self.keys = fkeys = parse_keys(keys)
        self.preps = preps = prepare_curves(curves, base_params, fkeys, plateau_fraction)
        self.n = n = sum(pr.t_fit.size for pr in preps)
        self.p = p = len(fkeys)
        if n <= p:
            raise ParameterError(f"{n} fitted data points cannot determine {p} parameters: the "
                                 f"fit needs at least {p + 1} (rows at t = 0 and reference rows "
                                 "are not fitted).")
        self.theta0 = np.array([
            float(next(pr.params0 for pr in preps if j in pr.keys).to_dict()[k.key])
            for j, k in enumerate(fkeys)])
        self.lo, self.hi = key_bounds(fkeys, self.theta0, bounds,
                                      min(pr.params0.geometry.a for pr in preps))
        self.ulo, self.uhi = to_internal(fkeys, self.lo), to_internal(fkeys, self.hi)
        self.model = CurveModel(preps, fkeys, solver, self.options)
        self.jf = [j for j, k in enumerate(fkeys) if k.final_state]
        self.jk = [j for j, k in enumerate(fkeys) if not k.final_state]
        self.warnings: list[str] = []
        self.notes: list[str] = []
        self.stages: list[dict[str, Any]] = []
        self.u = to_internal(fkeys, self.theta0)
        self.ybar = np.array([pr.ln_y[pr.plateau].mean() for pr in preps])
        self.nP = np.array([pr.plateau.size for pr in preps], dtype=float)
        self.gap = np.zeros(len(preps))
        self.cycles = 0

    # ---- the pieces ----
    def stage(self, name: str, t0: float, solves0: int, **extra) -> None:
        self.stages.append({"name": name, "seconds": time.perf_counter() - t0,
                            "transient_solves": self.model.n_solves - solves0, **extra})

    def clock(self) -> tuple[float, int]:
        return time.perf_counter(), self.model.n_solves

    def steps(self, uu: np.ndarray) -> np.ndarray:
        return fd_steps(self.keys, to_natural(self.keys, uu))

    def plateau_res(self, uf: np.ndarray, u_all: np.ndarray, gap) -> np.ndarray:
        """Stage 1 residuals: sqrt(n_plateau) (E + gap - mean ln(measured)) per curve."""
        uu = u_all.copy()
        uu[self.jf] = uf
        th = to_natural(self.keys, uu)
        E = np.array([self.model.plateau_model(ci, th) for ci in range(len(self.preps))])
        return np.sqrt(self.nP) * (E + gap - self.ybar)

    def full_res(self, uu: np.ndarray) -> np.ndarray:
        return self.model.residuals(to_natural(self.keys, uu))

    def plateau_jacobian(self, gap) -> np.ndarray:
        u, jf = self.u, self.jf
        return fd_jacobian(lambda uf: self.plateau_res(uf, u, gap), u[jf], range(len(jf)),
                           self.steps(u)[jf])

    def solve_plateaus(self):
        u, jf = self.u, self.jf
        return least_squares(lambda uf: self.plateau_res(uf, u, self.gap), u[jf],
                             bounds=(self.ulo[jf], self.uhi[jf]), method="trf", x_scale="jac",
                             xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * len(jf))

    # ---- the run ----
    def run(self, *, refine: bool, with_start: bool, max_cycles: int) -> FitResult:
        do_refine = bool(refine) or not self.plateaus_determine_keys()
        self.cycle(max_cycles, do_refine)
        if do_refine:
            self.refine()
        estimator = "refined" if do_refine else "staged"
        theta = to_natural(self.keys, self.u)
        r, J, M = self.final_jacobian(estimator, theta)
        cov, corr, se, rss, s2 = self.standard_errors(r, J, M, theta)
        cfs = self.curve_fits(theta, r, with_start, estimator)
        labels = [k.label for k in self.keys]
        shared = {k.key: float(theta[j]) for j, k in enumerate(self.keys)
                  if k.curve is None and not k.key.startswith("membrane.")}
        fitted_base = self.base.with_values(shared, name=f"{self.base.name}+fit")
        return FitResult(
            keys=labels, values={lb: float(v) for lb, v in zip(labels, theta)},
            stderr={lb: float(s) for lb, s in zip(labels, se)},
            start={lb: float(v) for lb, v in zip(labels, self.theta0)},
            bounds={lb: (float(a), float(b)) for lb, a, b in zip(labels, self.lo, self.hi)},
            covariance=cov, correlation=corr, residual_norm=math.sqrt(rss), rss=rss, s2=s2,
            n_points=self.n, n_params=self.p, estimator=estimator, solver=self.solver,
            solver_options={k: v for k, v in self.options.items() if k != "profile_tau"},
            time_scale=self.base.numerics.time_scale, warnings=self.warnings,
            notes=self.notes, stages=self.stages, seconds=time.perf_counter() - self.wall0,
            transient_solves=self.model.n_solves, cycles=self.cycles, curves=cfs,
            params=fitted_base, curve_params={c.name: c.params for c in cfs})

    def plateaus_determine_keys(self) -> bool:
        """Whether the plateaus can determine the final-state keys (else: a warning)."""
        jf = self.jf
        if not jf:
            return True
        A0 = self.plateau_jacobian(0.0)
        rows = np.any(A0 != 0, axis=1).sum()
        An = A0 / np.maximum(np.linalg.norm(A0, axis=0), 1e-300)
        sv = np.linalg.svd(An, compute_uv=False)
        if rows < len(jf) or sv[-1] < 1e-6 * sv[0]:
            names = ", ".join(self.keys[j].label for j in jf)
            self.warnings.append(
                f"the plateaus of {len(self.preps)} curve(s) cannot determine the {len(jf)} "
                f"final-state parameters ({names}): they were fitted against the whole "
                "transient curves (refinement), so the kinetics decide; see the correlations.")
            return False
        return True

    def cycle(self, max_cycles: int, do_refine: bool) -> None:
        """Stages 1 and 2, cycled until the plateau gaps settle (twice only before a
        refinement: the cycles then only give its starting point)."""
        jf = self.jf
        converged = not jf
        n_cycles = (2 if do_refine else max_cycles) if jf else 1
        for cycle in range(n_cycles):
            self.cycles += 1
            if jf:
                self.plateau_stage(cycle)
            r = self.kinetic_stage(cycle)
            if not jf:
                break
            change = self.update_gaps(r, cycle)
            if do_refine:
                continue
            if self.settled(r, change):
                converged = True
                break
        if jf and not converged and not do_refine:
            self.warnings.append(f"the staged estimate did not settle within {max_cycles} "
                                 "cycles (plateau gaps still changing); use the refinement "
                                 "(--refine).")

    def plateau_stage(self, cycle: int) -> None:
        t0, s0 = self.clock()
        sol = self.solve_plateaus()
        self.u[self.jf] = sol.x
        self.stage(f"plateau (equilibrium), cycle {cycle + 1}", t0, s0,
                   evaluations=int(sol.nfev))

    def kinetic_stage(self, cycle: int) -> np.ndarray:
        """Stage 2 (the kinetic keys on every point); the residuals after it."""
        t0, s0 = self.clock()
        jk, u = self.jk, self.u
        if not jk:
            r = self.full_res(u)
            self.stage(f"transient at the plateau estimate, cycle {cycle + 1}", t0, s0,
                       evaluations=1)
            return r

        def kin_res(uk):
            uu = u.copy()
            uu[jk] = uk
            return self.full_res(uu)

        def kin_jac(uk):
            uu = u.copy()
            uu[jk] = uk
            f0 = self.full_res(uu)
            return fd_jacobian(kin_res, uk, range(len(jk)), self.steps(uu)[jk], f0,
                               self.uhi[jk])
        sol = least_squares(kin_res, u[jk], jac=kin_jac, bounds=(self.ulo[jk], self.uhi[jk]),
                            method="trf", x_scale="jac", xtol=1e-10, ftol=1e-12,
                            gtol=1e-12, max_nfev=100)
        u[jk] = sol.x
        r = self.full_res(u)
        self.stage(f"kinetics (transient, D0 by time rescaling), cycle {cycle + 1}", t0, s0,
                   evaluations=int(sol.nfev))
        return r

    def update_gaps(self, r: np.ndarray, cycle: int) -> float:
        """The new plateau gaps of the transient model; how much they changed."""
        th = to_natural(self.keys, self.u)
        E = np.array([self.model.plateau_model(ci, th) for ci in range(len(self.preps))])
        mean_r = np.array([r[pr.offset:pr.offset + pr.t_fit.size][pr.plateau].mean()
                           for pr in self.preps])
        new_gap = mean_r + self.ybar - E
        change = float(np.max(np.abs(new_gap - self.gap)))
        self.gap = new_gap
        nat = to_natural(self.keys, self.u)
        self.say(f"cycle {cycle + 1}: " + ", ".join(f"{self.keys[j].label} = {nat[j]:.6g}"
                                                    for j in range(self.p))
                 + "; plateau gaps " + ", ".join(f"{g:+.2e}" for g in self.gap))
        return change

    def settled(self, r: np.ndarray, change: float) -> bool:
        """Settled when the next plateau stage (cheap: equilibrium only) would move the
        final-state keys by less than CYCLE_TOL of their plateau-only standard errors (the
        cycles converge linearly and fast, so what would follow is smaller still), or when
        the gaps no longer change at all.  The estimate then stays where the last transient
        solves were made."""
        jf = self.jf
        s2_now = float(r @ r) / max(self.n - self.p, 1)
        Aw = self.plateau_jacobian(self.gap)
        try:
            se_f = np.sqrt(s2_now * np.abs(np.diag(np.linalg.inv(Aw.T @ Aw))))
        except np.linalg.LinAlgError:
            se_f = np.full(len(jf), np.inf)
        nxt = self.solve_plateaus().x
        moved = np.abs(nxt - self.u[jf]) / np.maximum(se_f, 1e-300)
        return bool(np.all(moved < CYCLE_TOL) or change < 1e-10)

    def refine(self) -> None:
        """The joint refinement.  Tolerances: near the optimum (C - C_min)/C =
        |delta/sigma|^2 / (n - p), so ftol = 1e-6 stops within about 0.01 standard errors; a
        noise-free curve still converges fully (its cost keeps falling by large factors)."""
        t0, s0 = self.clock()

        def ref_jac(uu):
            return fd_jacobian(self.full_res, uu, range(self.p), self.steps(uu),
                               self.full_res(uu), self.uhi)
        sol = least_squares(self.full_res, self.u, jac=ref_jac, bounds=(self.ulo, self.uhi),
                            method="trf", x_scale="jac", xtol=1e-5, ftol=1e-6, gtol=1e-10,
                            max_nfev=40)
        self.u = sol.x
        self.stage("refinement (all keys, transient model)", t0, s0, evaluations=int(sol.nfev),
                   message=str(sol.message))
        if not sol.success:
            self.warnings.append(f"the refinement stopped before converging ({sol.message}).")

    def final_jacobian(self, estimator: str, theta: np.ndarray):
        """(r, J, M): the residuals, one Jacobian of the full model on every point (natural
        parameters) and the estimating equations of the estimator."""
        t0, s0 = self.clock()
        u, jf = self.u, self.jf
        r = self.full_res(u)
        Ju = fd_jacobian(self.full_res, u, range(self.p), self.steps(u), r, self.uhi)
        dnat = np.array([theta[j] if k.log else 1.0 for j, k in enumerate(self.keys)])
        J = Ju / dnat
        if estimator == "staged" and jf:
            Au = fd_jacobian(lambda uf: self.plateau_res(uf, u, self.gap) / np.sqrt(self.nP),
                             u[jf], range(len(jf)), self.steps(u)[jf])
            A = Au / dnat[jf]
            M = staged_equations(J, A, [pr.offset + pr.plateau for pr in self.preps], jf,
                                 self.jk)
        else:
            M = J.T
        self.stage("final Jacobian (full model, all keys, all points)", t0, s0)
        return r, J, M

    def standard_errors(self, r: np.ndarray, J: np.ndarray, M: np.ndarray,
                        theta: np.ndarray):
        """(cov, corr, stderr, RSS, s^2), with the warnings about what is not determined."""
        rss = float(r @ r)
        s2 = rss / (self.n - self.p)
        cov, corr, singular = covariance(J, M, s2)
        if singular:
            self.warnings.append("the data cannot determine every fitted parameter (the "
                                 "Jacobian is singular): the standard errors are not "
                                 "determined; fit fewer keys or add curves of other cases.")
        se = np.sqrt(np.abs(np.diag(cov))) if not singular else np.full(self.p, math.nan)
        labels = [k.label for k in self.keys]
        self.warnings.extend(correlation_warnings(labels, corr))
        self.warnings.extend(bound_warnings(labels, theta, self.lo, self.hi))
        return cov, corr, se, rss, s2

    def curve_fits(self, theta: np.ndarray, r: np.ndarray, with_start: bool,
                   estimator: str) -> list[CurveFit]:
        """Data and model of every curve, with the notes on their completion and noise."""
        t0, s0 = self.clock()
        cfs = [self.curve_fit(ci, theta, r, with_start, estimator)
               for ci in range(len(self.preps))]
        rms_all = [c.residual_rms for c in cfs]
        if len(rms_all) > 1 and max(rms_all) > 3 * min(rms_all):
            self.notes.append("the curves' residual RMS differ by more than a factor 3 ("
                              + ", ".join(f"{c.name}: {x:.3g}" for c, x in zip(cfs, rms_all))
                              + "): the pooled s^2 is a compromise; the standard errors assume "
                              "one relative noise level for all points.")
        if with_start:
            self.stage("model at the starting values (for the plot)", t0, s0)
        return cfs

    def curve_fit(self, ci: int, theta: np.ndarray, r: np.ndarray, with_start: bool,
                  estimator: str) -> CurveFit:
        model, pr = self.model, self.preps[ci]
        c = pr.curve
        pc = model.params(ci, theta)
        mfull = model.curve_ratio(ci, theta, c.time_s)
        dense_t = np.linspace(0.0, 1.02 * float(c.time_s[-1]), 300)
        dense = model.curve_ratio(ci, theta, dense_t)
        mstart = dstart = None
        if with_start:
            mstart = model.curve_ratio(ci, self.theta0, c.time_s)
            dstart = model.curve_ratio(ci, self.theta0, dense_t)
        rc = r[pr.offset:pr.offset + pr.t_fit.size]
        rms_c = math.sqrt(float(rc @ rc) / rc.size)
        comp = model.completion(ci, theta)
        final = model.lam_inf(pc) / model.ref_stretch(ci, theta)
        plat_mask = np.zeros(c.time_s.size, dtype=bool)
        plat_mask[np.nonzero(pr.mask)[0][pr.plateau]] = True
        self.completion_note(c, comp, estimator)
        return CurveFit(
            name=c.name, source=c.source, case=dict(c.case), case_preset=c.case_preset,
            size_column=c.size_column, reference=c.reference, quantity=c.quantity,
            time_s=c.time_s, measured=pr.y, fitted_mask=pr.mask, plateau_mask=plat_mask,
            model=mfull, model_start=mstart, residual_rms=rms_c, completion=comp,
            equilibrium_ratio=final, dense_time_s=dense_t, dense_model=dense,
            dense_start=dstart, params=pc)

    def completion_note(self, c: Curve, comp: float, estimator: str) -> None:
        if comp < 0.9:
            self.warnings.append(
                f"curve {c.name!r} is far from its plateau at its last point (the fitted model "
                f"has made {comp:.1%} of its swelling): its final size is extrapolated by the "
                "model's kinetics.")
        elif comp < 0.995:
            self.notes.append(
                f"curve {c.name!r}: the fitted model has made {comp:.2%} of its swelling at the "
                f"last point ({c.time_s[-1] / 3600:.3g} h); "
                + ("the plateau stage corrected for this with the transient model."
                   if estimator == "staged" else "the refinement fitted the whole curve."))
