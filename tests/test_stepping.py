"""Error-controlled adaptive time steps (gelswell.stepping.march_adaptive), FEM and FD.

The references are independent of the controller's own estimate: the exact local error of
the theta-method on polynomial solutions, and runs of the same spatial discretisation with
a 100x tighter ``numerics.time_tol`` (so that the measured error is the time error alone).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from gelswell import simulate
from gelswell.api import end_tau
from gelswell.errors import ParameterError, SolverFailure
from gelswell.model.presets import preset
from gelswell.stepping import error_factor, predict, time_grid

HOURS = np.array([0.5, 1, 2, 5, 10, 15])


def test_predictor_is_exact_for_polynomials():
    times = [0.3, 0.5, 0.9]
    states = [np.array([t**2 - 3 * t + 1, 2.0]) for t in times]
    np.testing.assert_allclose(predict(times, states, 1.7), [1.7**2 - 3 * 1.7 + 1, 2.0],
                               rtol=1e-13)
    line = [np.array([2 * t - 1]) for t in times[-2:]]
    np.testing.assert_allclose(predict(times[-2:], line, 1.2), [2 * 1.2 - 1], rtol=1e-13)


@pytest.mark.parametrize("h", [0.1, 0.37, 1.3])
def test_error_factor_gives_the_exact_local_error(h):
    # x' = f(t): Crank-Nicolson is the trapezoidal rule; for x = t^3 (x''' constant) the
    # local error and the predictor's miss are exactly the leading terms
    times = [0.2, 0.5, 1.1]
    x = lambda t: t**3                                          # noqa: E731
    t, t1 = times[-1], times[-1] + h
    x_cn = x(t) + h / 2 * (3 * t**2 + 3 * t1**2)
    pred = predict(times, [np.array([x(s)]) for s in times], t1)[0]
    assert error_factor(times, h, 2) * (x_cn - pred) == pytest.approx(x_cn - x(t1), rel=1e-10)
    # backward Euler on x = t^2 with the linear predictor
    x2 = lambda t: t**2                                         # noqa: E731
    x_be = x2(t) + h * 2 * t1
    pred = predict(times[-2:], [np.array([x2(s)]) for s in times[-2:]], t1)[0]
    assert error_factor(times[-2:], h, 1) * (x_be - pred) == pytest.approx(x_be - x2(t1),
                                                                           rel=1e-10)


def _run(solver, tol, name="membrane-2.24MPa", **extra):
    space = {"numerics.n_elements": 30} if solver == "fem" else {"numerics.fd_points": 50}
    p = preset(name).with_values({"numerics.time_tol": tol, **space, **extra})
    tau_end, spt = end_tau(p, hours=15)
    opts = {"xdmf": False} if solver == "fem" else {}
    return simulate(p, solver=solver, hours=15, profile_tau=HOURS * 3600 / spt, **opts)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["fem", "fd"])
def test_the_error_follows_time_tol(solver):
    """10x tighter than the default (3e-4 -> 3e-5): the time error falls at least 5-fold
    (measured on these meshes: 6.4 FEM, 6.6 FD).  The error goes about as time_tol^0.75;
    from 1e-3 to 1e-4 the measured ratios are 5.0 (FEM) and 5.3 (FD)."""
    ref = _run(solver, 1e-6).stretch_at(HOURS * 3600)
    errs = [np.max(np.abs(_run(solver, tol).stretch_at(HOURS * 3600) / ref - 1))
            for tol in (3e-4, 3e-5)]
    assert errs[0] / errs[1] >= 5, errs
    assert errs[0] < 1e-4, errs


@pytest.mark.parametrize("solver", ["fem", "fd"])
def test_output_times_are_hit_exactly(solver):
    res = _run(solver, 1e-3)
    spt = end_tau(preset("membrane-2.24MPa"), hours=15)[1]
    t = np.asarray(res.time_s)
    for h in HOURS:
        assert np.min(np.abs(t - 3600 * h)) <= 1e-9 * 3600 * h, h
    assert res.tau[-1] == pytest.approx(15 * 3600 / spt, rel=1e-14)
    assert np.all(np.diff(res.tau) > 0)
    assert res.stats["steps"] == len(res.tau) - 1


def test_geometric_keeps_its_grid():
    p = preset("membrane-2.24MPa").with_values({"numerics.stepping": "geometric",
                                                "numerics.n_steps": 40})
    tau_end = end_tau(p, hours=5)[0]
    grid = time_grid(tau_end, 40, p.numerics.first_step)
    for res in (simulate(p, solver="fem", hours=5, xdmf=False),
                simulate(p, solver="fd", hours=5, n_points=50)):
        assert res.stats["steps"] == 40
        np.testing.assert_allclose(res.tau, grid, rtol=1e-12, atol=0)


def test_a_forced_failure_under_adaptive_steps_keeps_the_partial_result(tmp_path):
    # one Newton iteration per step cannot converge once the swelling front moves
    p = preset("free").with_values({"numerics.snes_max_it": 1, "numerics.max_cutbacks": 2,
                                    "numerics.n_elements": 20})
    with pytest.raises(SolverFailure, match=r"did not converge at tau = .*time_tol") as info:
        simulate(p, solver="fem", hours=5, out_dir=tmp_path, xdmf=False)
    part = info.value.result
    assert part is not None and not part.complete
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] is False and "did not converge" in summary["message"]
    assert summary["stats"]["rejected"] >= 3


def test_parameters_the_stepping_would_ignore_are_refused():
    with pytest.raises(ParameterError, match="n_steps .* does not use"):
        simulate(preset("free").with_values({"numerics.n_steps": 60}), solver="fd", hours=1)
    with pytest.raises(ParameterError, match="time_tol .*'geometric' does not use"):
        simulate(preset("free").with_values({"numerics.stepping": "geometric",
                                             "numerics.time_tol": 1e-3}), solver="fd",
                 hours=1)
    for bad in (0.0, 1.0, -1e-3, float("nan")):
        with pytest.raises(ParameterError, match="time_tol"):
            preset("free").with_values({"numerics.time_tol": bad})
    with pytest.raises(ParameterError, match="stepping"):
        preset("free").with_values({"numerics.stepping": "bdf"})


@pytest.mark.parametrize("name", ["free", "membrane-2.24MPa"])
def test_newton_accepted_early_gives_the_results_of_newton_to_round_off(name, monkeypatch):
    """Adaptive FEM steps accept a Newton iterate once its estimated error is 1e-2 of the
    step's tolerance (fem/snes.py AdaptiveNewtonTest): against the same runs with Newton to
    the residual tolerance, the stretch at 0.5-15 h moves by less than 2e-6 (measured:
    1-3e-7), a thirtieth of the run's time error (about 7e-5, docs/performance.md), with
    fewer Newton iterations, and the water balance to a few 1e-6 instead of round-off."""
    import gelswell.fem.snes as fem_snes
    early = simulate(preset(name), solver="fem", hours=15, xdmf=False)
    monkeypatch.setattr(fem_snes, "ACCEPT_ERROR_FRACTION", 0.0)
    full = simulate(preset(name), solver="fem", hours=15, xdmf=False)
    assert full.stats["newton_accepted_early"] == 0
    assert early.stats["newton_accepted_early"] > 0.3 * early.stats["steps"]
    assert early.stats["newton_iterations"] < 0.8 * full.stats["newton_iterations"]
    T = HOURS * 3600
    assert np.max(np.abs(early.stretch_at(T) / full.stretch_at(T) - 1)) < 2e-6
    # the discrete water balance holds to Newton's own tolerance: to round-off when it runs
    # to the residual test, to a few 1e-6 of the uptake when it stops at the time tolerance
    # (measured: 3.3e-6 free, 3.2e-6 2.24 MPa)
    uptake = full.water_uptake[-1]
    assert np.max(np.abs(full.flux_integral - full.water_uptake)) < 1e-10 * uptake
    assert np.max(np.abs(early.flux_integral - early.water_uptake)) < 2e-5 * uptake


def test_a_coarse_mesh_starts_without_newton_failures(monkeypatch):
    """Adaptive 1-D runs start with a step of at least the surface cell's thickness squared
    (fem/solver.py FemStepper._first_step; 30 cells: 1.2e-6 instead of 1e-8).  From 1e-8 the
    first step of 30 cells has no solution with J > 1 and doubles five times, for 524
    failed Newton iterations and about 11000 guard halvings: more than the rest of the run.
    The reference is the same run with numerics.first_step as it is: the stretch at
    0.5-15 h agrees to a tenth of the run's time error (measured 6.5e-6 and 7.3e-6,
    against a time error of about 8e-5)."""
    import gelswell.fem.solver as fem_solver
    for name in ("free", "membrane-2.24MPa"):
        new = _run("fem", 5e-4, name)
        assert new.stats["first_step"] == pytest.approx((1 / 30) ** 4, rel=1e-12)
        assert new.stats.get("newton_iterations_failed", 0) == 0
        assert new.stats["rejected"] == 0 and new.stats["newton_step_halvings"] == 0
        with monkeypatch.context() as m:
            m.setattr(fem_solver.FemStepper, "_first_step", lambda self: self.num.first_step)
            old = _run("fem", 5e-4, name)
        assert old.stats["newton_iterations_failed"] > 100 and old.stats["rejected"] >= 3
        T = HOURS * 3600
        assert np.max(np.abs(new.stretch_at(T) / old.stretch_at(T) - 1)) < 2e-5


def test_newton_from_a_poor_predictor_restarts_from_the_last_state_at_once():
    """With steps up to the time reached (numerics.max_step_ratio 1), the quadratic
    predictor is a poor start while the swelling front crosses the surface cells: Newton from
    it gives up at the first update that leaves the physical states (or after
    fem.snes.PREDICTOR_MAX_IT iterations) and the step restarts from the last state.
    Measured: 7 (free) and 3 (2.24 MPa) failed iterations and no guard halvings; before,
    each such step spent snes_max_it = 30 iterations and about 750 halvings.  The stretch
    agrees with the run of steps up to half the time reached (the default) to a tenth of
    the time error (measured 7.4e-6 and 2.6e-6)."""
    from gelswell.fem.snes import PREDICTOR_MAX_IT
    for name in ("free", "membrane-2.24MPa"):
        res = _run("fem", 5e-4, name, **{"numerics.max_step_ratio": 1.0})
        failed = res.stats.get("newton_iterations_failed", 0)
        assert 0 < failed <= 2 * PREDICTOR_MAX_IT, res.stats
        assert res.stats["newton_step_halvings"] == 0 and res.stats["rejected"] == 0
        ref = _run("fem", 5e-4, name)
        T = HOURS * 3600
        assert np.max(np.abs(res.stretch_at(T) / ref.stretch_at(T) - 1)) < 2e-5
