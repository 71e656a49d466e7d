"""The reduced J-form finite-volume solver (gelswell.reduced.fd) against independent references.

* the exact equilibrium root (late-time limit, docs/model.md section 6);
* the water balance (absorbed volume from the hoop stretch vs. time integral of the
  surface flux);
* the measured orders of convergence in time (Crank-Nicolson with start-up: 2) and space
  (cell-centred finite volumes: 2);
* mechanical equilibrium in the nominal-stress form of docs/model.md section 3, which the solver
  does not use (it uses the true-stress form);
* the Jacobian against a finite-difference one; the early-time t^0.5 law of the paper.

Small grids and few steps throughout: the whole file runs in well under a minute.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    assert_banded_jacobian_is_exact,
    fd_space_orders,
    fd_time_orders,
    observed_orders,
)

import gelswell
from gelswell import stepping as timegrid
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, membrane, timescale
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.reduced import fd
from gelswell.results import SwellingResult

#: tau (= D0 t / a^2) after which the surface stretch has converged to better than 1e-6
#: (measured: free 4.6e-8 at tau = 400; constrained 3.2e-6 at tau = 20, 1e-8 at 40).
TAU_CONVERGED = {"free": 400.0, "membrane-1.14MPa": 40.0, "membrane-2.24MPa": 40.0}


@pytest.fixture(scope="module")
def late_runs():
    """One coarse run per paper case, long enough to reach equilibrium."""
    return {name: fd.solve(preset(name), TAU_CONVERGED[name], seconds_per_tau=1.0,
                           n_points=50, n_steps=120)
            for name in PAPER_CASES}


# ------------------------------------------------------------ (a) equilibrium ----
@pytest.mark.parametrize("name", PAPER_CASES)
def test_late_time_stretch_is_equilibrium_root(late_runs, name):
    res = late_runs[name]
    lam_eq = equilibrium.solve(preset(name)).stretch
    assert res.equilibrium_stretch == lam_eq
    assert res.final_stretch == pytest.approx(lam_eq, rel=1e-4)
    # the approach is monotone up to Crank-Nicolson's small overshoot at the last, large
    # steps (amplification factor < 0 for the slowest mode when its rate * dt > 2)
    assert np.all(np.diff(res.stretch) > -1e-6 * lam_eq)
    assert res.complete and res.stats["cutbacks"] == 0


@pytest.mark.parametrize("name", PAPER_CASES)
def test_late_profiles_are_homogeneous_equilibrium(late_runs, name):
    params = preset(name)
    st = equilibrium.solve(params)
    prof = {k: v[-1] for k, v in late_runs[name].profiles.items()}
    assert np.allclose(prof["stretch_t"], st.stretch, rtol=1e-4)
    assert np.allclose(prof["stretch_r"], st.stretch, rtol=1e-4)
    assert np.allclose(prof["mu_normalised"] * params.n, 0.0, atol=1e-6)
    unit = params.material.stress_unit
    assert np.allclose(prof["sigma_r_Pa"], st.surface_stress_Pa, atol=1e-3 * unit * params.n)
    assert np.allclose(prof["pore_pressure_Pa"], st.pore_pressure_Pa, rtol=1e-3)


# ------------------------------------------------------------ (b) conservation ----
@pytest.mark.parametrize("name", PAPER_CASES)
def test_water_uptake_equals_time_integral_of_surface_flux(late_runs, name):
    res = late_runs[name]
    uptake, flux = res.water_uptake, res.flux_integral
    assert uptake[-1] > 1.0 and uptake[0] == 0.0 and flux[0] == 0.0
    # required 1e-3; the scheme is conservative to round-off (about 1e-10 here)
    assert flux[-1] == pytest.approx(uptake[-1], rel=1e-8)
    assert np.max(np.abs(flux - uptake)) <= 1e-8 * uptake[-1]
    # and the uptake is the volume change: lambda_t(1)^3 - J0
    J0 = preset(name).material.J0
    assert np.allclose(uptake, res.stretch**3 - J0, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------- (c) convergence orders ----
def test_time_order_crank_nicolson_with_startup():
    """Refine n_steps at fixed growth parameter c (nested grids): order 2."""
    orders = fd_time_orders(preset("membrane-2.24MPa"))
    assert np.all((orders > 1.8) & (orders < 2.4)), orders


def test_space_order_cell_centred_finite_volumes():
    """Refine n_points (graded grid) on one time grid: order 2."""
    orders = fd_space_orders(preset("free"))
    assert np.all((orders > 1.7) & (orders < 2.5)), orders


def test_nominal_stress_equilibrium_holds_to_second_order():
    """d(rho^2 s_r)/drho = 2 rho s_t (docs/model.md section 3 nominal stresses, not used by fd)."""
    params = preset("membrane-2.24MPa")
    c = cl.Coefficients.from_parameters(params)
    rel = []
    for n in (40, 80):
        res = fd.solve(params, 0.1, seconds_per_tau=1.0, n_points=n, n_steps=40,
                       profile_tau=[0.1])
        assert res.profile_tau[-1] == pytest.approx(0.1)
        prof = {k: v[-1] for k, v in res.profiles.items()}
        rho = res.rho
        s_r, s_t = cl.radial_nominal_stresses(prof["stretch_r"], prof["stretch_t"],
                                              prof["mu_normalised"] * c.n, c)
        lhs = np.diff(rho**2 * s_r) / np.diff(rho)
        rhs = rho[1:] * s_t[1:] + rho[:-1] * s_t[:-1]    # 2 rho s_t at the midpoints
        rel.append(np.max(np.abs(lhs - rhs)) / np.max(np.abs(rhs)))
        # boundary: total true radial stress = -P_m, mu = 0
        assert prof["sigma_r_Pa"][-1] == pytest.approx(res.surface_stress_Pa[-1], rel=1e-10)
        assert prof["mu_normalised"][-1] == 0.0
    assert rel[0] < 5e-3
    assert np.log2(rel[0] / rel[1]) > 1.8


def test_backward_euler_is_first_order():
    """theta = 1 throughout: the same test gives order 1 (the theta option is honoured)."""
    params = preset("membrane-2.24MPa")
    c = timegrid.growth_rate(1.0, 240, params.numerics.first_step)
    values = {}
    for m in (24, 48, 96, 384):
        res = fd.solve(params, 1.0, seconds_per_tau=1.0, n_points=40, n_steps=m,
                       growth_rate=c, theta=1.0)
        values[m] = res.stretch[-1:]
    orders = observed_orders(values)
    assert np.all((orders > 0.8) & (orders < 1.3)), orders


# ------------------------------------------------------------------- details ----
def test_jacobian_matches_finite_differences():
    """Complex-step colouring gives the full Jacobian (no entry outside the band)."""
    params = preset("membrane-2.24MPa")
    prob = fd.ReducedProblem(params, 8, 1.7)
    rng = np.random.default_rng(1)
    x = prob.initial_state() * (1 + 0.8 * rng.random(prob.size))
    J_old = x[0:2 * prob.N:2] * 0.95
    F_old = 0.3 * prob.fluxes(x)
    args = (J_old, F_old, 0.02, 0.5)
    assert_banded_jacobian_is_exact(prob, x, args, fd.BANDS)


def test_early_swelling_grows_like_sqrt_time():
    """Paper section 3 / docs/model.md section 9: lambda - 1 ~ t^0.5 at early times."""
    params = preset("membrane-2.24MPa")
    res = fd.solve(params, 1e-2, seconds_per_tau=1.0, n_points=100, n_steps=80)
    lam0 = params.material.J0 ** (1 / 3)
    t1, t2 = 1e-5, 1e-3
    d1, d2 = (np.interp([t1, t2], res.tau, res.stretch) - lam0)
    slope = np.log(d2 / d1) / np.log(t2 / t1)
    assert 0.4 < slope < 0.6


#: the profiles of a sphere (0.2.0's profiles.npz)
SPHERE_PROFILES = {"stretch_t", "stretch_r", "J", "fluid_fraction", "mu_normalised",
                   "sigma_eff_r_Pa", "sigma_eff_t_Pa", "pore_pressure_Pa", "osmotic_normalised",
                   "sigma_r_Pa", "sigma_t_Pa"}


def test_result_contract_api_dispatch_and_files(tmp_path):
    params = preset("membrane-1.14MPa")
    res = gelswell.simulate(params, solver="fd", hours=2.0, out_dir=tmp_path, n_points=30,
                            n_steps=30)
    spt = timescale.time_unit_s(params)
    assert res.solver == "fd" and res.time_scale == "paper"
    assert res.seconds_per_tau == spt
    assert res.time_s[-1] == pytest.approx(2 * 3600.0)
    assert np.allclose(res.time_s, res.tau * spt)
    assert set(res.profiles) == SPHERE_PROFILES
    n_prof = len(res.profile_tau)
    assert params.numerics.n_profiles <= n_prof <= params.numerics.n_profiles + 1
    for k, v in res.profiles.items():
        assert v.shape == (n_prof, res.rho.size), k
    assert res.rho[0] > 0 and res.rho[-1] == 1.0 and np.all(np.diff(res.rho) > 0)
    c = cl.Coefficients.from_parameters(params)
    unit = params.material.stress_unit
    lam = res.stretch
    assert np.allclose(res.surface_stress_Pa, -membrane.pressure(lam, c) * unit)
    assert np.allclose(res.surface_osmotic_normalised, -res.surface_pore_normalised)
    prof = {k: v[-1] for k, v in res.profiles.items()}
    mix = cl.mu_mix(prof["J"], c)
    assert np.allclose(prof["osmotic_normalised"], mix / params.n)
    assert np.allclose(prof["pore_pressure_Pa"], (prof["mu_normalised"] * params.n - mix) * unit)
    assert np.allclose(prof["sigma_t_Pa"], prof["sigma_eff_t_Pa"] - prof["pore_pressure_Pa"])
    assert np.allclose(prof["J"], prof["stretch_r"] * prof["stretch_t"]**2)
    assert res.surface_osmotic_normalised[-1] == pytest.approx(
        float(cl.mu_mix(prof["J"][-1], c)) / params.n)
    assert res.stats["steps"] == 30 and res.stats["newton_iterations"] > 30
    back = SwellingResult.load(tmp_path)
    assert np.allclose(back.stretch, res.stretch) and np.allclose(back.rho, res.rho)
    assert back.solver == "fd" and back.complete


def test_failure_says_where_and_keeps_partial_result(tmp_path):
    params = preset("free").with_values({"numerics.max_cutbacks": 1})
    with pytest.raises(fd.SolverFailure, match=r"stopped at tau = .* \(t = .* h\)") as info:
        fd.solve(params, 10.0, seconds_per_tau=100.0, out_dir=tmp_path, n_points=20,
                 n_steps=20, newton_max_it=1)
    part = info.value.result
    assert part is not None and not part.complete
    assert part.message == str(info.value)
    saved = SwellingResult.load(tmp_path)
    assert not saved.complete and saved.tau[-1] == part.tau[-1]


def test_bad_options_are_parameter_errors():
    params = preset("free")
    with pytest.raises(gelswell.ParameterError, match="n_points"):
        fd.solve(params, 1.0, seconds_per_tau=1.0, n_points=2)
    with pytest.raises(gelswell.ParameterError, match="grading"):
        fd.solve(params, 1.0, seconds_per_tau=1.0, grading=0.5)
    with pytest.raises(gelswell.ParameterError, match="theta"):
        fd.solve(params, 1.0, seconds_per_tau=1.0, theta=0.3)
    with pytest.raises(gelswell.ParameterError, match="first_step"):
        fd.solve(params, 1e-9, seconds_per_tau=1.0)


def test_time_grid_first_step_and_nesting():
    tau = timegrid.time_grid(5.0, 120, 1e-8)
    assert tau.shape == (121,) and tau[0] == 0.0 and tau[-1] == 5.0
    assert tau[1] == pytest.approx(1e-8, rel=1e-10)
    assert np.all(np.diff(tau) > 0) and np.all(np.diff(tau, 2) > 0)   # growing steps
    c = timegrid.growth_rate(5.0, 120, 1e-8)
    fine = timegrid.time_grid_c(5.0, 240, c)
    assert np.allclose(fine[::2], tau, rtol=1e-12, atol=0)
