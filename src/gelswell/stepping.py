"""Geometrically growing time steps, shared by the transient solvers.

The grid is the image of a uniform grid s_k = k/N under the smooth map

    tau(s) = tau_end (exp(c s) - 1) / (exp(c) - 1),

so that steps grow geometrically (ratio exp(c/N)) from a tiny first step to the end time.
``c`` is solved so that tau_1 equals the requested first step.  Refining N at fixed ``c``
is a smooth refinement: every step halves, and the time-integration order is observable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from time import monotonic as clock
from typing import Protocol

import numpy as np
from scipy.optimize import brentq


def growth_rate(tau_end: float, n_steps: int, first_step: float) -> float:
    """The ``c`` of the map for which tau_1 = first_step (0 for a uniform grid)."""
    if first_step >= tau_end / n_steps:
        return 0.0

    def f(c):
        return math.log(math.expm1(c / n_steps)) - math.log(math.expm1(c)) \
            - math.log(first_step / tau_end)

    hi = 1.0
    while f(hi) > 0:
        hi *= 2.0
    return brentq(f, 1e-12, hi, xtol=1e-14)


def time_grid_c(tau_end: float, n_steps: int, c: float) -> np.ndarray:
    """n_steps + 1 times from 0 to tau_end for the growth parameter ``c``."""
    s = np.arange(n_steps + 1) / n_steps
    if c == 0.0:
        return tau_end * s
    tau = tau_end * np.expm1(c * s) / math.expm1(c)
    tau[-1] = tau_end
    return tau


def time_grid(tau_end: float, n_steps: int, first_step: float) -> np.ndarray:
    """n_steps + 1 times from 0 to tau_end, the first step ``first_step``."""
    return time_grid_c(tau_end, n_steps, growth_rate(tau_end, n_steps, first_step))


def output_times(grid: np.ndarray, n: int) -> np.ndarray:
    """``n`` log-spaced output times from the first step (at least 1e-6 tau_end) to the end."""
    tau_end = float(grid[-1])
    return np.geomspace(max(grid[1], tau_end * 1e-6), tau_end, n)


def profile_times(tau_end: float, grid, first_step: float, n: int, given=None) -> np.ndarray:
    """The sorted profile output times of a run: ``given``, else :func:`output_times` of
    the geometric ``grid`` (adaptive steps, ``grid`` None: of ``[0, first_step, tau_end]``)."""
    if given is None:
        given = output_times(np.array([0.0, first_step, tau_end]) if grid is None else grid, n)
    return np.sort(np.asarray(given, dtype=float))


# ------------------------------------------------------------------ ringing ----
#: stretch increments smaller than this are not counted as ringing (round-off, plateaus)
RINGING_TOL = 1e-6
#: ringing: this many successive stretch increments, each of the opposite sign to the last
RINGING_STEPS = 4


def ringing_amplitude(values, steps: int = RINGING_STEPS, tol: float = RINGING_TOL):
    """The largest of the last ``steps`` increments of ``values`` if they alternate in sign
    and each exceeds ``tol`` (the step-to-step oscillation of Crank-Nicolson on steps much
    longer than the local relaxation time), else None."""
    if len(values) < steps + 1:
        return None
    d = np.diff(np.asarray(values[-(steps + 1):], dtype=float))
    if np.all(np.abs(d) > tol) and np.all(d[1:] * d[:-1] < 0):
        return float(np.max(np.abs(d)))
    return None


# ------------------------------------------------------------- the step loop ----
#: step-size controller: safety factor and the limits of the step ratio
SAFETY, GROW_MAX, SHRINK_MIN = 0.9, 2.0, 0.2
#: the longest step as a fraction of the time reached, by default (numerics.max_step_ratio:
#: Newton needs many iterations for steps that move the swelling front across many cells)
MAX_STEP_RATIO = 0.5
#: an output time this close beyond a proposed step (as a fraction of it) is taken in one step
STRETCH = 0.2
#: accepted adaptive steps in a row that may each need a halving before the run gives up
MAX_CRAWL = 100
#: Newton failures that a first step may answer by doubling itself (the FEM's MERGE)
MAX_MERGES = 20
#: a run stalls when, for STALL_S seconds of wall time (so that it gives up within a minute
#: after its last progress, its attempts taking seconds; or STALL_STEPS times its slowest
#: step attempt, failed or not, if longer: a big mesh's attempts take minutes) and at least
#: STALL_ATTEMPTS completed step attempts, its time has not grown by STALL_PROGRESS of itself
#: (nor reached an output time): it then gives up (steps that are accepted but far too
#: small, or alternately halved and grown, escape the crawl rule; a first step that never
#: converges too)
STALL_S = 40.0
STALL_STEPS = 3.0
STALL_ATTEMPTS = 4
STALL_PROGRESS = 1e-3
#: the words that end a stall's reason (the solvers' give-up sentences tell it apart)
STALLED = "the run has stalled"


class StepRejected(Exception):
    """Raised by a stepper's ``solve_step``: the step failed and is to be halved."""


#: Returned by a stepper's ``solve_step``: give up the current grid time and merge what is
#: left of its step into the next one (the FEM solver's first steps on coarse meshes).
MERGE = object()


class Stepper(Protocol):
    """What the step loops (:func:`march`, :func:`march_adaptive`) need of a solver; the
    FEM's :class:`gelswell.fem.solver.FemStepper` and the FD's
    :class:`gelswell.reduced.fd.FdStepper` implement it, the run driver
    (:mod:`gelswell.driver`) adds what it needs for the outputs and checkpoints."""

    def solve_step(self, tau: float, dt: float, th: float, guess, may_merge: bool):
        """Solve the step from ``tau`` to ``tau + dt`` with the theta-weight ``th`` into the
        trial state, from the initial iterate ``guess`` (the adaptive loop's predictor, or
        None).  None on success, :data:`MERGE` (only if ``may_merge``), or raises
        :class:`StepRejected`."""

    def trial(self) -> np.ndarray:
        """A copy of the trial state of the last solved step."""

    def commit(self, tau: float, dt: float, th: float) -> None:
        """The trial state becomes the current state (the step from ``tau`` taken)."""

    def error_norm(self, est, x_new, x_old) -> float:
        """The size of the error estimate ``est`` relative to the state's (the same on
        every process)."""


class Listener(Protocol):
    """What the step loops tell the run that drives them (:class:`gelswell.driver.Run`)."""

    def accepted(self, tau: float) -> None:
        """A step was accepted; ``tau`` is the new time."""

    def output(self, tau: float) -> None:
        """An output time (or the end) is reached: the profiles at ``tau``."""

    def checkpoint(self, position: dict) -> None:
        """The loop's position after an output (``start=position`` continues from it)."""

    def give_up(self, tau: float, dt: float, reason: str) -> str:
        """The sentence of the :class:`SolverFailure` after the last halving."""


@dataclass(frozen=True)
class Schedule:
    """When a run steps: the end time, the output times, the theta-method, the halvings
    allowed and either the geometric ``grid`` or (``grid`` None) the adaptive steps'
    ``first_step``, ``tol`` and ``max_step_ratio``.  ``damp_ringing`` (geometric steps):
    backward Euler from the first Crank-Nicolson ringing of the stretch on (the run's
    :class:`Counts` ``damped_from``)."""

    tau_end: float
    outputs: np.ndarray
    theta: float
    n_startup: int
    max_cutbacks: int
    grid: np.ndarray | None = None
    first_step: float = 0.0
    tol: float = 0.0
    max_step_ratio: float = MAX_STEP_RATIO
    damp_ringing: bool = False

    @property
    def adaptive(self) -> bool:
        return self.grid is None


@dataclass
class Counts:
    """The step loop's counters: accepted ``steps``, ``rejected`` attempts (of them
    ``rejected_error`` by the adaptive error estimate), ``cutbacks`` (halvings after failed
    Newton iterations), and ``damped_from`` (the time from which ringing is damped)."""

    steps: int = 0
    rejected: int = 0
    cutbacks: int = 0
    rejected_error: int | None = None
    damped_from: float | None = None

    def stats(self) -> dict:
        out = {"steps": self.steps, "cutbacks": self.cutbacks, "rejected": self.rejected}
        if self.rejected_error is not None:
            out["rejected_error"] = self.rejected_error
        if self.damped_from is not None:
            out["ringing_damped_from_tau"] = self.damped_from
        return out


def run_loop(schedule: Schedule, stepper: Stepper, listener: Listener, counts: Counts,
             start: dict | None = None) -> float:
    """:func:`march_adaptive` or :func:`march`, as ``schedule`` says; returns the end time."""
    if schedule.adaptive:
        return march_adaptive(schedule, stepper, listener, counts, start)
    return march(schedule, stepper, listener, counts, start)


def march(schedule: Schedule, stepper: Stepper, listener: Listener, counts: Counts,
          start: dict | None = None) -> float:
    """Step from ``grid[0] = 0`` through every time of ``schedule.grid`` to its last;
    returns the end time.

    The theta-method weight is 1 (backward Euler, the Rannacher start-up) for the first
    ``n_startup`` grid steps and after ringing was found (``counts.damped_from``), and
    ``theta`` otherwise.  A failed step is halved, up to ``max_cutbacks`` times in a row,
    and then the run stops (:class:`SolverFailure` with the listener's ``give_up``).  The
    listener hears of every accepted step, of the output at ``tau = 0``, then at the first
    grid time at or past each of the sorted output times (once, however many it passes)
    and at the end if the last output was earlier; ``checkpoint(position)`` follows every
    output after ``tau = 0``, and ``start=position`` continues from such a position (no
    output at its time: it was made before the checkpoint).
    """
    grid, outputs = schedule.grid, schedule.outputs
    if start is None:
        tau = 0.0
        listener.output(tau)
        last_output, next_output, k0 = tau, 0, 1
    else:
        tau, last_output = float(start["tau"]), float(start["last_snapshot"])
        next_output, k0 = int(start["next_output"]), int(start["k"]) + 1
    watch = _GridWatch(counts)
    for k in range(k0, len(grid)):
        th = 1.0 if k <= schedule.n_startup else schedule.theta
        tau, merged = _grid_step(schedule, k, tau, th, stepper, listener, counts, watch)
        if merged:
            continue
        due = False
        while next_output < len(outputs) and tau >= outputs[next_output] * (1 - 1e-12):
            next_output += 1
            due = True
        if due:
            listener.output(tau)
            last_output = tau
            listener.checkpoint({"k": k, "tau": tau, "next_output": next_output,
                                 "last_snapshot": last_output})
    if last_output < tau:
        listener.output(tau)
    return tau


class _GridWatch:
    """The stall rule of geometric steps: the run gives up when no step has been accepted
    for :data:`STALL_S` of wall time (and :data:`STALL_STEPS` times its slowest attempt)
    over at least :data:`STALL_ATTEMPTS` attempts (a first step that no grid time after it
    solves, merged from one grid time to the next, made no step in 200 s before)."""

    def __init__(self, counts):
        self.counts, self.steps = counts, counts.steps
        self.mark = self.last = clock()
        self.attempts, self.slowest = 0, 0.0

    def attempt(self, tau, dt, listener) -> None:
        """Called as each attempt starts."""
        from gelswell.errors import SolverFailure
        now = clock()
        if self.attempts:
            self.slowest = max(self.slowest, now - self.last)
        self.last = now
        if self.counts.steps > self.steps:      # a step was accepted since the mark
            self.steps, self.mark, self.attempts = self.counts.steps, now, 1
            return
        self.attempts += 1
        waited = now - self.mark
        if waited >= max(STALL_S, STALL_STEPS * self.slowest) \
                and self.attempts > STALL_ATTEMPTS:
            raise SolverFailure(listener.give_up(
                tau, dt, f"no step was accepted over {waited:.0f} s of wall time and "
                f"{self.attempts - 1} step attempts: " + STALLED))


def _grid_step(schedule, k, tau, th, stepper, listener, counts, watch=None):
    """The steps from ``tau`` to grid time ``k`` (halved on failure); (new tau, merged)."""
    from gelswell.errors import SolverFailure
    grid = schedule.grid
    target = float(grid[k])
    halvings = 0
    while tau < target * (1 - 1e-14):
        dt = min(target - tau, (target - float(grid[k - 1])) / 2**halvings)
        if watch is not None:
            watch.attempt(tau, dt, listener)
        th_step = 1.0 if counts.damped_from is not None else th
        try:
            outcome = stepper.solve_step(tau, dt, th_step, None, k < len(grid) // 4)
        except StepRejected as exc:
            counts.rejected += 1
            halvings += 1
            if halvings > schedule.max_cutbacks:
                raise SolverFailure(listener.give_up(tau, dt, str(exc))) from None
            counts.cutbacks += 1
            continue
        if outcome is MERGE:
            counts.rejected += 1
            return tau, True
        stepper.commit(tau, dt, th_step)
        tau += dt
        counts.steps += 1
        listener.accepted(tau)
    return tau, False


# ---------------------------------------------------------- adaptive steps ----
def predict(times, states, tau_new):
    """Lagrange extrapolation of the last ``len(times)`` (1 to 3) states to ``tau_new``."""
    out = np.zeros_like(states[-1])
    for i, (ti, xi) in enumerate(zip(times, states)):
        w = 1.0
        for j, tj in enumerate(times):
            if j != i:
                w *= (tau_new - tj) / (ti - tj)
        out += w * xi
    return out


def step_tolerance(tol: float, tau: float, step: float) -> float:
    """The error allowed in the step from ``tau`` to ``tau + step``: ``tol`` per unit of
    log-time, i.e. the step's share ``step / (tau + step)`` of the run's logarithmic progress
    (the global error then follows ``tol`` proportionally)."""
    return tol * step / (tau + step)


def error_factor(times, dt: float, order: int) -> float:
    """The local error of a theta-step as a multiple of (solution - predictor).

    ``order`` 1: backward Euler with the linear predictor through the last two states
    (error h^2/2 x''; predictor misses x''/2 h (h + h1)); ``order`` 2: Crank-Nicolson with
    the quadratic predictor through the last three (error h^3/12 x'''; predictor misses
    x'''/6 h (h + h1)(h + h1 + h2)).  Step sizes h1, h2 the previous ones.
    """
    h = dt
    if order == 1:
        h1 = times[-1] - times[-2]
        return h / (2 * h + h1)
    h1, h2 = times[-1] - times[-2], times[-2] - times[-3]
    return h * h / (2 * (h + h1) * (h + h1 + h2) + h * h)


def march_adaptive(schedule: Schedule, stepper: Stepper, listener: Listener, counts: Counts,
                   start: dict | None = None) -> float:
    """Error-controlled steps from 0 to ``schedule.tau_end``, landing exactly on every
    output time; returns the end time.

    The first ``max(n_startup, 2)`` steps are backward Euler; the first two have the size
    ``first_step`` (the state at tau = 0 is no solution of the scheme: the jump at 0+), the
    later start-up steps are controlled by the linear-predictor estimate of backward Euler's
    error.  Then theta-steps (Crank-Nicolson), controlled by the quadratic-predictor
    estimate (:func:`error_factor`); the predictor is also Newton's initial guess.  The
    estimate, relative to each field's size (``stepper.error_norm``), is held below ``tol``
    per unit of log-time (``tol h / (tau + h)`` per step), so that the error follows ``tol``
    proportionally.  A step over the limit is retried with the step the controller proposes;
    a step whose Newton iteration fails is halved, up to ``max_cutbacks`` times in a row, and
    then the run stops (``listener.give_up``).  Steps grow at most :data:`GROW_MAX`-fold and
    to at most ``max_step_ratio`` of the time reached.  The listener hears of every accepted
    step and of the outputs at 0, at every output time and at the end;
    ``checkpoint(position)`` follows every output after 0 but the last, and
    ``start=position`` continues from such a position (the same steps after).
    """
    loop = _Adaptive(schedule, stepper, listener, counts, start)
    if start is None:
        listener.output(0.0)
    while loop.tau < schedule.tau_end * (1 - 1e-14):
        landing = loop.attempt()
        if landing is None:
            continue
        listener.accepted(loop.tau)
        if landing:
            loop.next_stop += 1
            listener.output(loop.tau)
            if loop.next_stop < len(loop.stops):
                listener.checkpoint(loop.position())
    return loop.tau


class _Adaptive:
    """The state of :func:`march_adaptive`: time, proposed step, predictor history."""

    def __init__(self, schedule, stepper, listener, counts, start):
        tau_end = schedule.tau_end
        self.tol, self.theta = schedule.tol, schedule.theta
        self.n_be, self.max_cutbacks = max(schedule.n_startup, 2), schedule.max_cutbacks
        self.max_step_ratio = schedule.max_step_ratio
        self.stepper, self.give_up, self.counts = stepper, listener.give_up, counts
        self.first_step = float(schedule.first_step)
        if counts.rejected_error is None:
            counts.rejected_error = 0
        outputs = np.asarray(schedule.outputs, dtype=float)
        self.stops = np.unique(np.concatenate([outputs[(outputs > 0) & (outputs < tau_end)],
                                               [tau_end]]))
        if start is None:
            self.tau, self.dt, self.done, self.next_stop = 0.0, self.first_step, 0, 0
            self.times, self.states = [], []
        else:
            self.tau, self.dt = float(start["tau"]), float(start["dt"])
            self.done, self.next_stop = int(start["steps_done"]), int(start["next_stop"])
            self.times = [float(t) for t in start["times"]]
            self.states = [np.array(x) for x in start["states"]]
        self.failures = self.merges = 0
        self.halved = False         # the step being tried was halved after a Newton failure
        self.crawl = 0              # accepted steps in a row that each needed a halving
        self._progress_mark()
        self.slowest = 0.0          # the longest wall time of a step attempt
        self.attempt_wall, self.attempted = self.mark_wall, False

    def position(self) -> dict:
        return {"tau": self.tau, "dt": self.dt, "steps_done": self.done,
                "next_stop": self.next_stop, "times": list(self.times),
                "states": [x.copy() for x in self.states]}

    def _step(self):
        """(step, landing on the next stop) of the next attempt."""
        target = float(self.stops[self.next_stop])
        step = self.dt if self.done >= 2 else self.first_step
        # an output time just beyond the step is reached in one (slightly longer) step, but
        # never by a step longer than the one a rejection asked for
        stretch = STRETCH if self.failures == 0 else 0.0
        if self.tau + step * (1 + stretch) >= target:
            return target - self.tau, True
        return step, False

    def _progress_mark(self, now=None):
        """Remember the time reached, the output time aimed at and the wall time; no attempt
        completed since."""
        self.mark_tau, self.mark_stop, self.mark_attempts = self.tau, self.next_stop, 0
        self.mark_wall = clock() if now is None else now

    def _stalled(self, step) -> None:
        """Give up when the run has stalled (:data:`STALL_S`); called as each attempt
        starts."""
        from gelswell.errors import SolverFailure
        now = clock()
        if self.attempted:      # the attempt before this one has ended: how long it took
            self.slowest = max(self.slowest, now - self.attempt_wall)
            self.mark_attempts += 1             # attempts completed since the mark
        self.attempt_wall, self.attempted = now, True
        if (self.tau > self.mark_tau and self.tau >= self.mark_tau * (1 + STALL_PROGRESS)) \
                or self.next_stop != self.mark_stop:
            self._progress_mark(now)
            return
        waited = now - self.mark_wall
        if waited >= max(STALL_S, STALL_STEPS * self.slowest) \
                and self.mark_attempts >= STALL_ATTEMPTS:
            raise SolverFailure(self.give_up(
                self.tau, step, f"its time grew by less than {STALL_PROGRESS:g} of itself over "
                f"{waited:.0f} s of wall time and {self.mark_attempts} step attempts: "
                + STALLED))

    def attempt(self):
        """Try one step; True/False (accepted, landing on an output time or not), None if
        it is to be tried again."""
        from gelswell.errors import SolverFailure
        step, landing = self._step()
        self._stalled(step)
        if not self.tau + step > self.tau:
            # halved below the resolution of the time reached: no step can be taken
            raise SolverFailure(self.give_up(self.tau, step, "the step fell below the "
                                             "resolution of the time reached"))
        th = 1.0 if self.done < self.n_be else self.theta
        order = 1 if th == 1.0 else 2
        need = order + 1
        guess = (predict(self.times[-need:], self.states[-need:], self.tau + step)
                 if len(self.times) >= need and self.done >= 2 else None)
        try:
            outcome = self.stepper.solve_step(self.tau, step, th, guess, self.counts.steps == 0)
        except StepRejected as exc:
            self._newton_failed(step, str(exc))
            return None
        if outcome is MERGE:
            self.counts.rejected += 1
            self.merges += 1
            if self.merges > MAX_MERGES:
                raise SolverFailure(self.give_up(self.tau, step, "no solution of the first "
                                                 "step"))
            self.first_step = min(2 * self.first_step, float(self.stops[self.next_stop])
                                  - self.tau)
            return None
        x_new = self.stepper.trial()
        err = None
        if guess is not None:
            est = error_factor(self.times[-need:], step, order) * (x_new - guess)
            err = self.stepper.error_norm(est, x_new, self.states[-1]) / step_tolerance(
                self.tol, self.tau, step)
            if err > 1.0:
                self._too_large(step, err, order)
                return None
        self._accept(step, th, landing, x_new, err, order)
        return landing

    def _newton_failed(self, step, reason):
        from gelswell.errors import SolverFailure
        self.counts.rejected += 1
        self.failures += 1
        if self.failures > self.max_cutbacks:
            raise SolverFailure(self.give_up(self.tau, step, reason)) from None
        self.counts.cutbacks += 1
        self.halved = True
        if self.done < 2:
            self.first_step = step / 2
        else:
            self.dt = step / 2

    def _too_large(self, step, err, order):
        from gelswell.errors import SolverFailure
        self.counts.rejected += 1
        self.counts.rejected_error += 1
        self.failures += 1
        if self.failures > self.max_cutbacks + 8:
            raise SolverFailure(self.give_up(
                self.tau, step, f"the error estimate stays {err:.3g} times numerics.time_tol"))
        self.dt = step * max(SHRINK_MIN, SAFETY * err ** (-1.0 / order))

    def _accept(self, step, th, landing, x_new, err, order):
        from gelswell.errors import SolverFailure
        self.crawl = self.crawl + 1 if self.halved else 0
        self.halved = False
        if self.crawl > MAX_CRAWL:
            raise SolverFailure(self.give_up(
                self.tau, step, f"{MAX_CRAWL} steps in a row each needed a halving: the run "
                "crawls on steps that Newton barely solves"))
        self.failures = 0
        self.stepper.commit(self.tau, step, th)
        self.tau = float(self.stops[self.next_stop]) if landing else self.tau + step
        self.done += 1
        self.counts.steps += 1
        self.times.append(self.tau)
        self.states.append(x_new)
        del self.times[:-3], self.states[:-3]
        if err is not None:
            factor = SAFETY * err ** (-1.0 / order) if err > 0 else GROW_MAX
            grown = step * min(GROW_MAX, max(SHRINK_MIN, factor))
            self.dt = min(grown if not landing else max(self.dt, grown),
                          self.max_step_ratio * self.tau)
        elif self.done >= 2:
            self.dt = step
