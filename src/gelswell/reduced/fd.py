"""The paper's reduced J-form, as a finite-volume solver independent of FEniCSx.

An independent check of the FEM solver: same ``Parameters`` in, same
:class:`~gelswell.results.SwellingResult` out (``solver="fd"``), for every 1-D shape of
``geometry.shape``.  Below the sphere's formulas; the cylinder (plane strain at the axial
stretch l0 = J0^(1/3)) and the bonded slab replace the closure, the equilibrium rate, the
mobility, the membrane pressure and the bath-face observables by their own
(:mod:`gelswell.reduced.fd_shapes`, one strategy class per shape, with the table of what
differs); the scheme, the time stepping and Newton are shared.

Formulation (docs/model.md sections 3-4 and 11, paper sections 2.4-2.8)
-----------------------------------------------------------------------
The only field is the swelling ratio ``J(rho, tau)`` on the dry coordinate ``rho`` in [0, 1]
(the radius; the height ``Z`` of the slab).

* Closure (eq. 19): ``lambda_t^3 rho^3 = V(rho) = int_0^rho 3 x^2 J dx``;
  ``lambda_r = J / lambda_t^2``.
* Mechanical equilibrium (paper section 2.5) in true stresses,
  ``d sigma_r/dr + 2 (sigma_r - sigma_t)/r = 0``.  The pore pressure cancels from
  ``sigma_r - sigma_t = n (lambda_r^2 - lambda_t^2)/J``, so in the reference coordinate
  ``d sigma_r / d rho = -2 n (lambda_r^2 - lambda_t^2) / (lambda_t^3 rho)``.  With
  ``mu = g - sigma_r``, ``g(J, lambda_t) = mu_mix(J) + n (lambda_r^2 - 1)/J`` (docs/model.md
  section 3: ``p = mu - mu_mix``, ``sigma_r = sigma'_r - p``) this gives eq. 17 as

      d mu / d rho = d g / d rho + 2 n (lambda_r^2 - lambda_t^2) / (lambda_t^3 rho),

  a local expression: ``mu`` itself is never an unknown.
* Surface (eq. 20/21): ``mu(1) = 0`` and ``sigma_r(1) = -P_m(lambda_t(1))`` give the
  algebraic equation ``g(J_s, lambda_t(1)) + P_m(lambda_t(1)) = 0`` for the surface value
  ``J_s``.  Centre: no flux.
* Conservation (eq. 16/18): ``dJ/dtau = rho^-2 d/drho (rho^2 m dmu/drho)`` with
  ``m = (D(J)/D0) (J - 1) lambda_t^4 / J^2`` (eq. 14-15 with the section 2.8 shift).

Discretisation
--------------
Cell-centred finite volumes on ``N`` cells whose faces are ``rho = 1 - (1 - xi)^grading``
of a uniform ``xi`` (the FEM mesh map): cells shrink toward the surface, where the front
starts.  Default ``grading = numerics.grading`` (2) and ``N = 200``: a uniform grid
(``grading = 1``) is only first-order-like until the early, steep front is resolved
(relative error 1e-3 at N = 400), the graded one is second order from N = 50 (relative
error about 1e-4 at N = 200 at every time; docs/verification-fd.md).  The surface cell is
``(1/N)^grading`` wide; keep it above about 1e-7 (round-off of the surface flux grows like
``dt / width``).

* Unknowns, interleaved so that the Jacobian is banded (3 sub-, 2 super-diagonals):
  ``x = [J_0, L_0, J_1, L_1, ..., J_{N-1}, L_{N-1}, J_s]`` with ``J_i`` the cell average and
  ``L_i = lambda_t^3`` at the outer face ``rho_{i+1/2}`` of cell ``i`` (the cylinder:
  ``l0 lambda_t^2``; the slab has no closure, ``x = [J_0, ..., J_{N-1}, J_s]``, one band
  each side).
* Closure, exact for cell averages: ``L_i rho_{i+1/2}^3 - L_{i-1} rho_{i-1/2}^3 = w_i J_i``,
  ``w_i = rho_{i+1/2}^3 - rho_{i-1/2}^3`` (the discrete ``dV/drho = 3 rho^2 J``).  At a cell
  centre ``V(rho_i) = V_{i-1/2} + J_i (rho_i^3 - rho_{i-1/2}^3)`` (second order).
* Face flux ``F = rho^2 m dmu/drho``: ``dg/drho`` by the difference of the cell-centre values
  of ``g`` (the surface face: ``(g_s - g_{N-1}) / (1 - rho_{N-1})``, the half-cell difference
  that keeps the scheme monotone and second order, as for any cell-centred Dirichlet
  condition), ``J`` at the face linearly interpolated, ``lambda_t`` at the face exact from
  ``L``.  Second order in space (asymptotically on a uniform grid, see above).
* Cell balance ``w_i dJ_i/dtau = 3 (F_{i+1/2} - F_{i-1/2})``: summed over the cells it
  telescopes to the surface inflow, so ``lambda_t(1)^3 - J0 = sum_i w_i (J_i - J0)`` equals
  the theta-weighted time integral of ``3 F(1)`` to round-off (discrete conservation).
* Time: theta-method on the flux (theta = 1/2, Crank-Nicolson), the closure and the surface
  equation at the new time level; ``numerics.n_startup`` backward-Euler steps first
  (Rannacher start-up); geometric steps from :mod:`gelswell.stepping`; a failed step is
  halved up to ``numerics.max_cutbacks`` times.
* Newton at each step with the exact banded Jacobian, obtained by complex-step
  differentiation with 6 column colours (exact to round-off, no step-size error; 6 complex
  residual evaluations, vectorised) and factorised by LAPACK's banded LU
  (:func:`scipy.linalg.solve_banded`): the cost per step is linear in ``N``.  The Newton
  update is taken in ``log(J - 1)`` and ``log(lambda_t^3)`` (``J > 1`` by construction, the
  log-singularity of mu_mix at J = 1 tamed), from a guess extrapolated from the last two
  steps.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.linalg import solve_banded

from gelswell.driver import Run
from gelswell.errors import (
    ParameterError,
    SolverFailure,  # noqa: F401  (re-exported)
)
from gelswell.geometry.radial import shape_of
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium
from gelswell.model.parameters import STEPPINGS, Parameters, from_dict
from gelswell.reduced.fd_shapes import RADIAL_BANDS, fv_shape, radial_faces
from gelswell.results import PROFILE_FIELDS, SwellingResult
from gelswell.stepping import STALLED, Schedule, StepRejected, profile_times, time_grid_c
from gelswell.stepping import growth_rate as _growth_rate

#: Bandwidths of the sphere's and the cylinder's Jacobian (lower, upper); the slab's are
#: (1, 1) (``ReducedProblem.bands``).
BANDS = RADIAL_BANDS
_CS_STEP = 1e-30          # complex-step size (no cancellation: any tiny value works)
#: Largest change of log(J - 1) or log(lambda_t^3) in one Newton update.
_MAX_LOG_STEP = 3.0


class ReducedProblem:
    """The discrete reduced J-form of one parameter set on one grid, for the shape of
    ``params.geometry.shape`` (its parts: :mod:`gelswell.reduced.fd_shapes`).

    All methods accept a state ``x`` of shape ``(..., size)`` (leading axes are broadcast,
    which vectorises the complex-step Jacobian over the colours).
    """

    def __init__(self, params: Parameters, n_points: int = 200, grading: float = 2.0):
        if not (isinstance(n_points, (int, np.integer)) and n_points >= 3):
            raise ParameterError(f"n_points = {n_points!r} is not allowed: it must be an "
                                 "integer of at least 3.")
        if not (math.isfinite(grading) and grading >= 1.0):
            raise ParameterError(f"grading = {grading!r} is not allowed: it must be at least 1 "
                                 "(1 = uniform grid).")
        self.params = params
        self.c = cl.Coefficients.from_parameters(params)
        self.shape = shape_of(params)
        self.kind = fv_shape(params, self.shape, self.c, int(n_points), grading)
        self.grid = self.kind.grid
        self.N = self.grid.N
        self.size = self.kind.size
        self.bands = self.kind.bands
        self.shift = self.kind.shift
        #: the unknowns updated linearly (a stress; None: every unknown is positive)
        self.linear = self.kind.linear
        self.s2v = self.shape.surface_to_volume
        self.J0 = params.material.J0

    # ------------------------------------------------------------ state ----
    def initial_state(self) -> np.ndarray:
        """Uniform J0, stress-free (docs/model.md section 4.6)."""
        return self.kind.initial_state()

    def split(self, x):
        """(cell values of J, closure unknowns L or None, J_s)."""
        return self.kind.split(x)

    def _fluxes(self, J, L, Js):
        """Face fluxes ``F = rho^(d-1) m dmu/drho`` and the node values behind them."""
        k, gr, c = self.kind, self.grid, self.c
        l1, l2, aux = k.nodes(J, L, Js)                           # N centres + rho = 1
        Jall = np.concatenate([J, Js[..., None]], axis=-1)
        # mu_mix + sigma'_1 (section 3)
        g = cl.mu_mix(Jall, c) + cl.principal_effective(l1, k.desc.principal(l1, l2), Jall, c)
        # interior faces: J linearly interpolated, the stretches from it (and the closure)
        J_f = J[..., :-1] + (J[..., 1:] - J[..., :-1]) * gr.ai
        l1_f, l2_f = k.faces(J_f, L)
        # dmu/drho = dg/drho - dsigma_1/drho (equilibrium)
        G = (g[..., 1:-1] - g[..., :-2]) / gr.dri + k.rate(l1_f, l2_f, gr.rfi)
        F_int = gr.area_i * k.mobility(l1_f, l2_f, J_f) * G
        # bath face (rho = 1): half-cell difference to the surface value J_s
        l1_s, l2_s = l1[..., -1:], l2[..., -1:]
        G_s = (g[..., -1:] - g[..., -2:-1]) / gr.dr_s + k.rate(l1_s, l2_s, 1.0)
        F_s = k.mobility(l1_s, l2_s, Jall[..., -1:]) * G_s
        zero = np.zeros_like(F_s)
        F = np.concatenate([zero, F_int, F_s], axis=-1)
        return F, (l1, l2, g, aux, G, G_s)

    def fluxes(self, x):
        """Face fluxes ``F = rho^(d-1) m dmu/drho`` at the N + 1 faces (F[0] = 0)."""
        return self._fluxes(*self.split(x))[0]

    def residual(self, x, J_old, F_old, dt, theta):
        """Scaled residual (each row O(1)): cell balances, closure, surface equation."""
        k = self.kind
        J, L, Js = self.split(x)
        F, (_, l2, g, aux, _, _) = self._fluxes(J, L, Js)
        r = np.empty(x.shape, dtype=np.result_type(x, float))
        div = theta * (F[..., 1:] - F[..., :-1]) + (1 - theta) * (F_old[1:] - F_old[:-1])
        r[..., k.j_rows] = (J - J_old) - k.dim * dt / self.grid.w * div   # theta-method
        k.closure(r, J, L, aux)
        r[..., -1] = g[..., -1] + k.surface_pressure(l2[..., -1])   # mu(1) = 0, sigma_1 = -P
        return r

    def jacobian_banded(self, x, J_old, F_old, dt, theta) -> np.ndarray:
        """Exact Jacobian in LAPACK banded storage (complex step, column colouring)."""
        lo, up = self.bands
        n_colours = lo + up + 1
        n = self.size
        cols = np.arange(n)
        colour = cols % n_colours
        X = np.repeat(x[None, :].astype(complex), n_colours, axis=0)
        X[colour, cols] += 1j * _CS_STEP
        R = self.residual(X, J_old, F_old, dt, theta).imag / _CS_STEP   # (colours, n)
        ab = np.zeros((lo + up + 1, n))
        for d in range(-up, lo + 1):          # row = col + d
            j = cols[max(0, -d):n - max(0, d)]
            ab[up + d, j] = R[colour[j], j + d]
        return ab

    # ---------------------------------------------------------- outputs ----
    def surface(self, x):
        """(outward stretch of the bath face, J_s)."""
        return self.kind.bath(x)[:2]

    def surface_ratio(self, x) -> float:
        """The bath face's normal over its smaller in-plane stretch
        (:mod:`gelswell.model.stability`)."""
        l1, l2, _ = self.kind.nodes(*self.split(x))
        return float(self.kind.desc.surface_ratio(l1[-1], l2[-1]))

    def bath(self, x):
        """(outward stretch of the bath face, J_s, water uptake = volume ratio - J0)."""
        return self.kind.bath(x)

    def profiles(self, x) -> dict[str, np.ndarray]:
        """The shape's fields of :data:`gelswell.results.PROFILE_FIELDS` (the FEM's names:
        ``stretch_d``, ``sigma_eff_d_Pa``, ``sigma_d_Pa`` per principal direction d, ...) at
        the cell centres and rho = 1."""
        c, n, gr = self.c, self.c.n, self.grid      # n: the unit of mu_normalised
        unit = self.params.material.stress_unit
        J, L, Js = self.split(x)
        _, (l1, l2, _, _, G, G_s) = self._fluxes(J, L, Js)
        # mu: the discrete potential of the fluxes, mu(1) = 0 (boundary condition)
        steps = np.concatenate([G * gr.dri, G_s * gr.dr_s])
        mu = np.concatenate([-np.cumsum(steps[::-1])[::-1], [0.0]])
        Jp = np.concatenate([J, [Js]])
        mix = cl.mu_mix(Jp, c)
        p = mu - mix                                  # pore pressure, docs/model.md section 3
        out = {}
        stretches = self.kind.principal(l1, l2)
        for d, li in zip(self.shape.directions, stretches):
            if f"stretch_{d}" not in out:
                s_eff = cl.principal_effective(li, stretches, Jp, c)   # sigma'_i
                out.update({f"stretch_{d}": li, f"sigma_eff_{d}_Pa": s_eff * unit,
                            f"sigma_{d}_Pa": (s_eff - p) * unit})
        out.update({"J": Jp, "fluid_fraction": 1 - 1 / Jp, "mu_normalised": mu / n,
                    "pore_pressure_Pa": p * unit, "osmotic_normalised": mix / n})
        assert set(out) <= set(PROFILE_FIELDS)
        return {k: out[k] for k in PROFILE_FIELDS if k in out}

    @property
    def rho(self) -> np.ndarray:
        """The coordinate of the profiles (``shape.coord_name``): centres and 1."""
        return np.concatenate([self.grid.rc, [1.0]])


# ---------------------------------------------------------------- Newton ----
class _NewtonFailure(Exception):
    pass


def _update(x, dx, alpha, shift, linear=None):
    """x moved by alpha dx, with the Newton step taken in log(J - 1) and log(L) (``shift``:
    1 at the J-like unknowns, 0 at L), and plainly at the ``linear`` unknowns (a stress).

    The linearised step in ``y = log(J - 1)`` is ``dJ / (J - 1)`` (the same linear solve,
    columns rescaled), so ``J_new = 1 + (J - 1) exp(alpha dJ / (J - 1))``: ``J > 1`` and
    ``lambda_t > 0`` hold by construction, and the log-singularity of mu_mix at J = 1 and
    the jump of J over orders of magnitude in ``J - 1`` at the front become mild.
    """
    base = x - shift
    if linear is None:
        step = np.clip(alpha * dx / base, -_MAX_LOG_STEP, _MAX_LOG_STEP)
        return base * np.exp(step) + shift
    with np.errstate(divide="ignore", invalid="ignore"):
        step = np.clip(alpha * dx / base, -_MAX_LOG_STEP, _MAX_LOG_STEP)
        out = base * np.exp(step) + shift
    out[linear] = x[linear] + alpha * dx[linear]
    return out


def _extrapolate(x_prev, x, ratio, shift, linear=None):
    """Linear extrapolation in log(J - 1), log(L) (plain at the ``linear`` unknowns) by
    ``ratio`` of the last step (the guess)."""
    a, b = x_prev - shift, x - shift
    if linear is None:
        return b * np.exp(np.clip(ratio * np.log(b / a), -_MAX_LOG_STEP, _MAX_LOG_STEP)) + shift
    with np.errstate(divide="ignore", invalid="ignore"):
        out = b * np.exp(np.clip(ratio * np.log(b / a), -_MAX_LOG_STEP, _MAX_LOG_STEP)) + shift
    out[linear] = x[linear] + ratio * (x[linear] - x_prev[linear])
    return out


def _positive(x, shift, linear=None) -> bool:
    """Whether the log-updated unknowns of ``x`` lie in their domain (J > 1, L > 0)."""
    base = x - shift
    return bool(np.all(base > 0) if linear is None else np.all(base[~linear] > 0))


def newton(prob: ReducedProblem, x, J_old, F_old, dt, theta, *, atol, xtol, max_it):
    """Solve one step; returns (x, iterations).  Raises _NewtonFailure.

    Full Newton steps in ``log(J - 1)`` and ``log(lambda_t^3)`` (:func:`_update`), halved
    only if the residual would not be finite.  Converged when the scaled residual is below
    ``atol`` or when the error left after an update, estimated from the size ``dy`` of the
    update in ``log(J - 1)``, ``log(lambda_t^3)`` and its contraction ``q`` (``dy`` itself,
    or ``dy q / (1 - q)`` once ``q < 1/2``) is below ``xtol``.  The residual alone cannot
    be the test: it has a round-off floor that grows with ``dt / cell volume`` (stiff rows
    of the small cells at large steps).
    """
    shift, linear = prob.shift, prob.linear
    logs = slice(None) if linear is None else ~linear
    r = prob.residual(x, J_old, F_old, dt, theta)
    nr = float(np.max(np.abs(r)))
    if not math.isfinite(nr):
        raise _NewtonFailure("non-finite residual at the initial guess")
    dy_prev = 0.0
    for it in range(max_it):
        if nr <= atol:
            return x, it
        ab = prob.jacobian_banded(x, J_old, F_old, dt, theta)
        try:
            dx = solve_banded(prob.bands, ab, -r, check_finite=False)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise _NewtonFailure(f"singular Jacobian ({exc})") from None
        if not np.all(np.isfinite(dx)):
            raise _NewtonFailure("non-finite Newton update")
        # size of the step in log(J - 1), log(L) (a linear unknown is slaved to these)
        dy = float(np.max(np.abs(dx[logs] / (x - shift)[logs])))
        alpha = 1.0
        for _ in range(8):
            x_try = _update(x, dx, alpha, shift, linear)
            r_try = prob.residual(x_try, J_old, F_old, dt, theta)
            nr_try = float(np.max(np.abs(r_try)))
            if math.isfinite(nr_try):
                break
            alpha *= 0.5
        else:
            raise _NewtonFailure("non-finite residual along the Newton direction")
        x, r, nr = x_try, r_try, nr_try
        # error left after this update: dy itself, or dy * q / (1 - q) with the observed
        # contraction q = dy / dy_prev (conservative for quadratic convergence)
        q = dy / dy_prev if dy_prev > 0 else 1.0
        if alpha == 1.0 and (dy <= xtol or (q < 0.5 and dy * q / (1 - q) <= xtol)):
            return x, it + 1
        dy_prev = dy
    if nr <= atol:
        return x, max_it
    raise _NewtonFailure(f"no convergence in {max_it} iterations (|r| = {nr:.3g}, "
                         f"last log-step {dy:.3g})")


# ----------------------------------------------------------------- solve ----
class FdStepper:
    """The reduced problem of one run and its state: the :class:`gelswell.driver.Solver` of
    the FD solver."""

    name = "fd"

    def __init__(self, params: Parameters, opts: dict, seconds_per_tau: float):
        self.params, self.num, self.opts = params, params.numerics, opts
        self.seconds_per_tau = seconds_per_tau
        self.prob = ReducedProblem(params, opts["n_points"], opts["grading"])
        self.coord = self.prob.rho
        self.J0 = params.material.J0
        eq = equilibrium.solve(params)
        self.equilibrium_stretch = eq.stretch
        self.J_size = eq.J           # the size of the J-like unknowns over the run
        self.x = self.prob.initial_state()
        self.F = self.prob.fluxes(self.x)   # zero: uniform stress-free state
        self.x_prev = self.dt_prev = None
        self.flux_integral = 0.0
        self._weights = None                # volume of each unknown (error_norm)
        self.rejections: list = []          # (tau, dt, reason) of the first 20 failed attempts
        self.newton_iterations = 0

    def observe(self, tau) -> dict:
        lam, Js, uptake = self.prob.bath(self.x)     # uptake: volume ratio - J0
        return dict(stretch=lam, J_surface=Js, uptake=uptake, flux_integral=self.flux_integral,
                    extra={"surface_stretch_ratio": self.prob.surface_ratio(self.x)})

    def profiles(self) -> dict:
        return self.prob.profiles(self.x)

    def stats(self) -> dict:
        o = self.opts
        return {"newton_iterations": self.newton_iterations, "n_points": self.prob.N,
                "grading": o["grading"], "theta": o["theta"], "n_startup": o["n_startup"],
                "growth_rate": o["growth_rate"], "rejections": self.rejections}

    def annotate(self, res) -> None:
        pass

    def verdict(self, tau) -> str | None:
        return None          # a 1-D run reports its surface windows, never stops for them

    def state(self) -> tuple[dict, dict]:
        values = {"flux_integral": self.flux_integral, "dt_prev": self.dt_prev,
                  "newton_iterations": self.newton_iterations, "rejections": self.rejections}
        arrays = {"x": self.x, "F": self.F}
        if self.x_prev is not None:
            arrays["x_prev"] = self.x_prev
        return values, arrays

    def restore(self, values: dict, arrays: dict) -> None:
        if arrays["x"].shape != self.x.shape:
            raise ParameterError("the checkpoint does not fit this grid (another n_points?).")
        self.x, self.F = arrays["x"].copy(), arrays["F"].copy()
        self.x_prev = arrays["x_prev"].copy() if "x_prev" in arrays else None
        self.dt_prev = values["dt_prev"]
        self.flux_integral = values["flux_integral"]
        self.newton_iterations = values["newton_iterations"]
        self.rejections = [tuple(r) for r in values["rejections"]]

    def translate(self, exc: Exception) -> Exception | None:
        return None

    def close(self, completed: bool) -> list[str]:
        return []

    def _newton(self, dt, th, guess=None):
        prob, x, o = self.prob, self.x, self.opts
        J_old = prob.split(x)[0].copy()
        guesses = [x]
        if o["predictor"] and self.x_prev is not None:
            guesses.insert(0, _extrapolate(self.x_prev, x, dt / self.dt_prev, prob.shift,
                                           prob.linear))
        if guess is not None and _positive(guess, prob.shift, prob.linear):
            guesses.insert(0, guess)      # the adaptive loop's predictor
        for i, guess in enumerate(guesses):
            try:
                return newton(prob, guess.copy(), J_old, self.F, dt, th, atol=o["newton_atol"],
                              xtol=o["newton_xtol"], max_it=o["newton_max_it"])
            except _NewtonFailure:
                if i == len(guesses) - 1:     # the last guess is the old state itself
                    raise

    def solve_step(self, tau, dt, th, guess, may_merge=False):
        """Solve the step from ``tau`` into the trial state (stepping.march_adaptive)."""
        try:
            self._trial, its = self._newton(dt, th, guess)
        except _NewtonFailure as exc:
            if len(self.rejections) < 20:
                self.rejections.append((tau, dt, str(exc)))
            raise StepRejected(str(exc)) from None
        self.newton_iterations += its

    def trial(self):
        return self._trial.copy()

    def error_norm(self, est, x_new, x_old) -> float:
        """max over J and the closure unknowns L of the volume-weighted RMS of ``est``
        relative to the field's size: its largest value in the two states, at least the
        final J (stepping.march_adaptive)."""
        if self._weights is None:
            self._weights = self.prob.kind.weights()
        out = 0.0
        lin = self.prob.linear
        for sel in (self.prob.shift > 0, self.prob.shift == 0):
            if lin is not None:
                sel = sel & ~lin             # a stress unknown is slaved to J and L
            if np.any(sel):
                w = self._weights[sel]
                rms = math.sqrt(float(np.sum(w * est[sel] ** 2) / np.sum(w)))
                scale = max(np.max(np.abs(x_new[sel])), np.max(np.abs(x_old[sel])),
                            self.J_size)
                out = max(out, rms / scale)
        return out

    def commit(self, tau, dt, th):
        x_new = self._trial
        F_new = self.prob.fluxes(x_new)
        # theta-weighted surface inflow: the same weights as the cell balances, so the
        # discrete water balance is exact
        self.flux_integral += self.prob.s2v * dt * (th * F_new[-1] + (1 - th) * self.F[-1])
        # the initial state is no solution of the scheme (J_s jumps at 0+): extrapolate only
        # from computed steps
        self.x_prev, self.dt_prev = (self.x, dt) if tau > 0 else (None, None)
        self.x, self.F = x_new, F_new

    def give_up(self, tau, dt, reason, where):
        hours = tau * self.seconds_per_tau / 3600
        why = (f"{reason} (last step {dt:.3g})" if STALLED in reason else
               f"Newton did not converge after {self.num.max_cutbacks} step halvings (last "
               f"step {dt:.3g}: {reason})")
        return (f"the fd solver stopped at tau = {tau:.6g} (t = {hours:.6g} h): {why}; the "
                f"result up to that time is kept{where}. Try a "
                "smaller numerics.first_step, "
                + ("a smaller numerics.time_tol" if self.opts["stepping"] == "adaptive"
                   else "more numerics.n_steps") + " or more n_points.")


def _options(params: Parameters, tau_end: float, given: dict) -> dict:
    """The run options: keyword values, else ``params.numerics``; checked."""
    num = params.numerics
    o = dict(given)
    defaults = {"theta": num.theta, "grading": num.grading, "n_steps": num.n_steps,
                "n_startup": num.n_startup, "newton_max_it": num.snes_max_it,
                "first_step": num.first_step}
    for k, v in defaults.items():
        if o.get(k) is None:
            o[k] = v
    o["theta"], o["grading"] = float(o["theta"]), float(o["grading"])
    for k in ("n_steps", "n_startup", "newton_max_it"):
        o[k] = int(o[k])
    if not 0.5 <= o["theta"] <= 1.0:
        raise ParameterError(f"theta = {o['theta']!r} is not allowed: it must lie in [0.5, 1].")
    if not (math.isfinite(tau_end) and tau_end > 0):
        raise ParameterError(f"tau_end = {tau_end!r} is not allowed: it must be positive.")
    if o.get("growth_rate") is None:
        fs = float(o["first_step"])
        if not fs < tau_end:
            raise ParameterError(f"first_step = {fs!r} is not allowed: it must be smaller than "
                                 f"tau_end = {tau_end!r}.")
        o["growth_rate"] = _growth_rate(tau_end, o["n_steps"], fs)
    return o


def solve(params: Parameters, tau_end: float, *, seconds_per_tau: float,
          out_dir: str | Path | None = None, progress: bool = False, comm=None,
          n_points: int = 200, grading: float | None = None, theta: float | None = None,
          n_steps: int | None = None, first_step: float | None = None,
          growth_rate: float | None = None, n_startup: int | None = None,
          profile_tau: np.ndarray | None = None, newton_atol: float = 1e-10,
          newton_xtol: float = 1e-12, newton_max_it: int | None = None,
          predictor: bool = True, stepping: str | None = None,
          ringing_check: bool = False) -> SwellingResult:
    """Run the reduced J-form solver from tau = 0 to ``tau_end`` (tau = D0 t / a^2).

    Options (keyword, default from ``params.numerics`` where one exists): ``n_points`` cells
    (200), ``grading`` (``numerics.grading``; 1 = uniform), ``theta``, ``n_steps``,
    ``first_step``, ``growth_rate`` (the ``c`` of :mod:`gelswell.stepping`; overrides
    ``first_step``), ``n_startup`` backward-Euler steps, ``profile_tau`` (output times of
    the profiles; default ``numerics.n_profiles`` log-spaced, plus tau = 0), Newton
    tolerances ``newton_atol`` (scaled residual, 1e-10), ``newton_xtol`` (estimated error
    in log(J - 1) left after the last update, 1e-12) and ``newton_max_it``
    (``numerics.snes_max_it``), ``predictor`` (extrapolated initial guess, True),
    ``ringing_check`` (:class:`gelswell.driver.Run`, False),
    ``stepping`` (``numerics.stepping``, but ``"geometric"`` when ``n_steps`` or
    ``growth_rate`` is given).

    Serial; under MPI every rank computes the same cheap run and rank 0 writes ``out_dir``.
    Raises :class:`SolverFailure` (with the partial result) if a step fails after
    ``numerics.max_cutbacks`` halvings.
    """
    o = _options(params, tau_end, dict(
        n_points=n_points, grading=grading, theta=theta, n_steps=n_steps,
        first_step=first_step, growth_rate=growth_rate, n_startup=n_startup,
        newton_atol=newton_atol, newton_xtol=newton_xtol, newton_max_it=newton_max_it,
        predictor=predictor))
    num = params.numerics
    if stepping is None:      # a grid given by keyword asks for the geometric grid
        explicit = n_steps is not None or growth_rate is not None
        stepping = "geometric" if explicit else num.stepping
    if stepping not in STEPPINGS:
        raise ParameterError(f"stepping = {stepping!r} is not allowed: choose 'adaptive' or "
                             "'geometric'.")
    o["stepping"] = stepping
    return _run(params, tau_end, seconds_per_tau, out_dir, comm, o, profile_tau,
                progress, ringing_check).execute()


def _run(params, tau_end, seconds_per_tau, out_dir, comm, o: dict, profile_tau,
         progress: bool, ringing_check: bool = False) -> Run:
    num = params.numerics
    adaptive = o["stepping"] == "adaptive"
    grid = None if adaptive else time_grid_c(tau_end, o["n_steps"], o["growth_rate"])
    outputs = profile_times(tau_end, grid, o["first_step"], num.n_profiles, profile_tau)
    schedule = Schedule(float(tau_end), outputs, o["theta"], o["n_startup"],
                        num.max_cutbacks, grid=grid, first_step=o["first_step"], tol=num.time_tol,
                        max_step_ratio=num.max_step_ratio)
    stepper = FdStepper(params, o, seconds_per_tau)
    return Run(stepper, schedule, params, seconds_per_tau=seconds_per_tau,
               equilibrium_stretch=stepper.equilibrium_stretch, shape=stepper.prob.shape,
               out_dir=out_dir, comm=comm, progress=progress, meta={"options": o},
               ringing_check=ringing_check)


def resume(out_dir, data: dict, *, progress: bool = False, comm=None):
    """Continue the interrupted serial fd run whose checkpoint ``data``
    (:func:`gelswell.results.checkpoint.load`) is in ``out_dir`` to its end time; the same
    result as the uninterrupted run."""
    meta = data["meta"]
    run = _run(from_dict(meta["parameters"]), meta["tau_end"], meta["seconds_per_tau"],
               out_dir, comm, meta["options"], data["profile_tau"], progress,
               ringing_check=True)
    return run.execute(start=run.restore(data))


__all__ = ["solve", "resume", "FdStepper", "ReducedProblem", "SolverFailure", "radial_faces",
           "newton", "BANDS"]
