"""The reduced finite-volume solver (gelswell.reduced.fd) for the cylinder and the slab
(docs/model.md section 11), against independent references:

* the exact equilibrium root of each shape (late-time limit) and its own equation;
* the homogeneous late profiles, the held stresses (cylinder axial, slab in-plane) of
  ``equilibrium.solve``;
* the water balance (volume change from the bath face's stretch vs. time integral of the
  inflow) for every shape;
* measured orders in time (Crank-Nicolson with start-up: 2) and space (2);
* the cylinder's equilibrium in nominal stresses (a form the solver does not use), the
  slab's sigma_zz = 0;
* the slab's early-time one-sided diffusion (uptake ~ t^0.5, an exact similarity law);
* the Jacobian against finite differences; the profile names, coordinate and files of the
  FEM for the same shape; bad combinations refused before computing.

Coarse grids throughout (the file runs in well under a minute).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import (
    assert_banded_jacobian_is_exact,
    fd_space_orders,
    fd_time_orders,
)

import gelswell
from gelswell.geometry.radial import shape_of
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium
from gelswell.model.presets import preset
from gelswell.reduced import fd, fd_shapes
from gelswell.results import SwellingResult

#: case -> (preset, overrides, tau after which the stretch is within 1e-4 of the root;
#: measured at n_points = 50, 120 steps: 1e-10, 3e-11, 5e-11, 1e-8)
CASES = {
    "cylinder-free": ("free", {"geometry.shape": "cylinder"}, 1000.0),
    "cylinder-paper": ("membrane-2.24MPa", {"geometry.shape": "cylinder"}, 200.0),
    "cylinder-thin-shell": ("membrane-2.24MPa", {"geometry.shape": "cylinder",
                                                 "membrane.law": "thin-shell"}, 200.0),
    "slab-free": ("free", {"geometry.shape": "slab"}, 2000.0),
}


def case(name: str):
    base, values, _ = CASES[name]
    return preset(base).with_values(values, name=name)


def profile_names(shape) -> set[str]:
    """The FEM's profile names of a shape (RadialShape.profile_fields), typed here."""
    out = {"J", "fluid_fraction", "mu_normalised", "pore_pressure_Pa", "osmotic_normalised"}
    for d in shape.directions:
        out |= {f"stretch_{d}", f"sigma_eff_{d}_Pa", f"sigma_{d}_Pa"}
    return out


@pytest.fixture(scope="module")
def late_runs():
    """One coarse run per case, long enough to reach equilibrium."""
    return {name: gelswell.simulate(case(name), solver="fd", tau_end=CASES[name][2],
                                    n_points=50, n_steps=120)
            for name in CASES}


# ------------------------------------------------------------ (a) equilibrium ----
@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_late_time_stretch_is_the_shapes_equilibrium_root(late_runs, name):
    params = case(name)
    res = late_runs[name]
    st = gelswell.equilibrium_state(params)
    assert st.shape == params.geometry.shape
    c = cl.Coefficients.from_parameters(params)
    l0 = params.material.J0 ** (1 / 3)
    # the root solves its own equation (mu_mix(J) + n (l^2 - 1)/J + P = 0, J of the shape)
    assert abs(equilibrium.residual(st.stretch, c, st.shape, l0)) < 1e-12
    assert st.J == pytest.approx(shape_of(params).volume_ratio(st.stretch), rel=1e-14)
    assert res.equilibrium_stretch == st.stretch
    assert res.final_stretch == pytest.approx(st.stretch, rel=1e-4)
    assert res.complete and res.stats["cutbacks"] == 0
    # monotone approach up to Crank-Nicolson's small overshoot at the last, large steps
    assert np.all(np.diff(res.stretch) > -1e-6 * st.stretch)
    # surface stress: minus the shape's membrane pressure at the bath face's stretch
    P = equilibrium.membrane_pressure(res.stretch, c, st.shape, l0)
    assert np.allclose(res.surface_stress_Pa, -P * params.material.stress_unit, rtol=1e-14)
    assert res.surface_stress_Pa[-1] == pytest.approx(st.surface_stress_Pa, rel=1e-3, abs=1e-9)


@pytest.mark.parametrize("name", CASES)
def test_late_profiles_are_homogeneous_and_carry_the_held_stress(late_runs, name):
    params = case(name)
    st = equilibrium.solve(params)
    shape = shape_of(params)
    res = late_runs[name]
    prof = {k: v[-1] for k, v in res.profiles.items()}
    first, second, third = shape.directions
    assert np.allclose(prof[f"stretch_{first}"], st.stretch, rtol=1e-4)
    held = [d for d in (second, third) if d != "t"]          # cylinder z, slab x
    for d in held:
        assert np.all(prof[f"stretch_{d}"] == shape.l0)
        # the stress the axis (cylinder) or the substrate (slab) holds: equilibrium.solve's
        assert np.allclose(prof[f"sigma_{d}_Pa"], st.held_stress_Pa,
                           rtol=1e-3, atol=1e-6 * abs(st.held_stress_Pa))
    if shape.name == "cylinder":
        assert np.allclose(prof["stretch_t"], st.stretch, rtol=1e-4)
    assert np.allclose(prof["J"], st.J, rtol=1e-4)
    assert np.allclose(prof["mu_normalised"] * params.n, 0.0, atol=1e-6)
    unit = params.material.stress_unit
    assert np.allclose(prof[f"sigma_{first}_Pa"], st.surface_stress_Pa,
                       atol=1e-3 * unit * params.n)
    assert np.allclose(prof["pore_pressure_Pa"], st.pore_pressure_Pa, rtol=1e-3)


# ------------------------------------------------------------ (b) conservation ----
@pytest.mark.parametrize("name", ["sphere-free", "sphere-2.24MPa", *CASES])
def test_volume_change_equals_time_integral_of_the_inflow(name):
    """uptake = shape.volume_ratio(stretch) - J0 = the theta-weighted inflow (round-off).

    (tau_end = 20: over the huge last steps of a run far into equilibrium, the round-off of
    the surface flux, which grows like dt / surface cell, raises this to about 1e-9.)"""
    params = {"sphere-free": preset("free"),
              "sphere-2.24MPa": preset("membrane-2.24MPa")}.get(name) or case(name)
    res = fd.solve(params, 20.0, seconds_per_tau=1.0, n_points=50, n_steps=80)
    shape = shape_of(params)
    uptake, flux = res.water_uptake, res.flux_integral
    assert uptake[0] == 0.0 and flux[0] == 0.0 and uptake[-1] > 0.5
    assert np.max(np.abs(uptake - flux)) <= 1e-10 * uptake[-1]
    vol = shape.volume_ratio(res.stretch) - params.material.J0
    assert np.allclose(uptake, vol, rtol=1e-12, atol=1e-12)
    assert np.allclose(res.mean_swelling_ratio, params.material.J0 + uptake)
    # and the profile of J integrates to the same volume (weight rho^(d-1), cell averages)
    grid = fd.ReducedProblem(params, 50).grid
    J_cells = res.profiles["J"][-1, :-1]
    assert np.sum(grid.w * J_cells) == pytest.approx(params.material.J0 + uptake[-1],
                                                     rel=1e-12)


# --------------------------------------------------------- (c) convergence orders ----
@pytest.mark.parametrize("name", ["cylinder-free", "cylinder-paper", "slab-free"])
def test_time_order_two(name):
    """Refine n_steps at fixed growth parameter c (nested grids): order 2."""
    orders = fd_time_orders(case(name))
    assert np.all((orders > 1.8) & (orders < 2.4)), orders


@pytest.mark.parametrize("name", ["cylinder-free", "cylinder-paper", "slab-free"])
def test_space_order_two(name):
    """Refine n_points (graded grid) on one time grid: order 2."""
    orders = fd_space_orders(case(name))
    assert np.all((orders > 1.7) & (orders < 2.5)), orders


# ------------------------------------------------------ (d) independent checks ----
def test_cylinder_nominal_stress_equilibrium_holds_to_second_order():
    """d(rho s_r)/drho = s_t, s_i = sigma_i J / l_i the nominal stresses (docs/model.md
    section 3.4 on F = diag(lr, lt, l0)); the solver uses the true-stress form."""
    params = case("cylinder-paper")
    rel = []
    for n in (80, 160):        # (the error, at the bath face, is 1.2e-2 at n = 40)
        res = fd.solve(params, 0.1, seconds_per_tau=1.0, n_points=n, n_steps=40,
                       profile_tau=[0.1])
        prof = {k: v[-1] for k, v in res.profiles.items()}
        rho = res.rho
        lr, lt, lz = prof["stretch_r"], prof["stretch_t"], prof["stretch_z"]
        J = prof["J"]
        assert np.allclose(J, lr * lt * lz, rtol=1e-12)
        s_r = prof["sigma_r_Pa"] * J / lr
        s_t = prof["sigma_t_Pa"] * J / lt
        lhs = np.diff(rho * s_r) / np.diff(rho)
        rhs = 0.5 * (s_t[1:] + s_t[:-1])
        rel.append(np.max(np.abs(lhs - rhs)) / np.max(np.abs(rhs)))
        assert prof["sigma_r_Pa"][-1] == pytest.approx(res.surface_stress_Pa[-1], rel=1e-10)
        assert prof["mu_normalised"][-1] == 0.0
    assert rel[0] < 5e-3
    assert np.log2(rel[0] / rel[1]) > 1.8


def test_slab_normal_stress_vanishes_everywhere():
    """d sigma_zz/dZ = 0 with sigma_zz(1) = 0: the reconstructed sigma_zz is zero at every
    time, although mu, p and the in-plane stress are not."""
    params = case("slab-free")
    res = fd.solve(params, 1.0, seconds_per_tau=1.0, n_points=40, n_steps=40)
    unit = params.material.stress_unit
    s_z = res.profiles["sigma_z_Pa"][1:]
    assert np.max(np.abs(s_z)) < 1e-9 * unit * params.n
    assert np.max(np.abs(res.profiles["pore_pressure_Pa"][1:])) > 1e-3 * unit * params.n
    # in-plane: compressive where the gel has swollen (held by the substrate), zero where the
    # front has not arrived (stress-free J0)
    s_x = res.profiles["sigma_x_Pa"][1:]
    assert np.all(s_x < 1e-9 * unit * params.n) and np.all(s_x[:, -1] < -1e-2 * unit * params.n)
    assert np.all(res.surface_stress_Pa == 0.0)


def test_slab_early_uptake_is_one_sided_diffusion():
    """Before the front reaches the substrate the slab is a semi-infinite medium with a fixed
    surface value J_s (g(J_s) = 0 does not depend on the interior), so the similarity law
    h/H - l0 ~ t^0.5 holds exactly: the fitted exponent is 0.5."""
    params = case("slab-free")
    res = fd.solve(params, 1e-2, seconds_per_tau=1.0, n_points=400, n_steps=80)
    l0 = params.material.J0 ** (1 / 3)
    t = np.geomspace(1e-5, 1e-3, 9)
    d = np.interp(t, res.tau, res.stretch) - l0
    slope = np.polyfit(np.log(t), np.log(d), 1)[0]
    assert slope == pytest.approx(0.5, abs=0.1)
    # measured 0.498 (0.483 at n_points = 100: the early front is a few surface cells thick)
    assert slope == pytest.approx(0.5, abs=0.01)
    # the substrate has not seen the front yet at tau = 1e-3
    i = int(np.argmin(np.abs(res.profile_tau - 1e-3)))
    assert res.profile_tau[i] < 2e-3
    assert res.profiles["J"][i, 0] == pytest.approx(params.material.J0, rel=1e-6)


@pytest.mark.parametrize("name", ["cylinder-thin-shell", "slab-free"])
def test_jacobian_matches_finite_differences(name):
    params = case(name)
    prob = fd.ReducedProblem(params, 8, 1.7)
    rng = np.random.default_rng(2)
    x = prob.initial_state() * (1 + 0.8 * rng.random(prob.size))
    J_old = prob.split(x)[0] * 0.95
    F_old = 0.3 * prob.fluxes(x)
    args = (J_old, F_old, 0.02, 0.5)
    assert_banded_jacobian_is_exact(prob, x, args, prob.bands)


# ------------------------------------------------------------ (e) the contract ----
@pytest.mark.parametrize("name", ["cylinder-paper", "slab-free"])
def test_profiles_coordinate_and_files_are_the_fems(name, tmp_path):
    params = case(name)
    shape = shape_of(params)
    res = gelswell.simulate(params, solver="fd", tau_end=1.0, out_dir=tmp_path, n_points=30,
                            n_steps=30)
    assert set(res.profiles) == profile_names(shape)
    assert res.coord_name == shape.coord_name == ("Z" if shape.name == "slab" else "rho")
    for k, v in res.profiles.items():
        assert v.shape == (len(res.profile_tau), res.rho.size), k
    prof = {k: v[-1] for k, v in res.profiles.items()}
    unit, c = params.material.stress_unit, cl.Coefficients.from_parameters(params)
    lam = np.prod([prof[f"stretch_{d}"] for d in shape.directions], axis=0)
    assert np.allclose(prof["J"], lam, rtol=1e-12)
    p = prof["pore_pressure_Pa"]
    assert np.allclose(p, (prof["mu_normalised"] * params.n - cl.mu_mix(prof["J"], c)) * unit)
    for d in shape.directions:
        assert np.allclose(prof[f"sigma_{d}_Pa"], prof[f"sigma_eff_{d}_Pa"] - p)
    back = SwellingResult.load(tmp_path)
    assert back.coord_name == shape.coord_name and np.allclose(back.rho, res.rho)
    assert set(back.profiles) == set(res.profiles) and np.allclose(back.stretch, res.stretch)
    assert back.parameters["geometry.shape"] == shape.name


def test_bad_combinations_are_refused_before_computing():
    with pytest.raises(gelswell.ParameterError, match="axial"):
        preset("free").with_values({"geometry.shape": "slab", "geometry.axial": "held"})
    with pytest.raises(gelswell.ParameterError, match="axial"):
        preset("free").with_values({"geometry.axial": "held"})          # a sphere
    with pytest.raises(gelswell.ParameterError, match="slab"):
        preset("membrane-2.24MPa").with_values({"geometry.shape": "slab"})
    with pytest.raises(gelswell.ParameterError, match="axial"):
        preset("free").with_values({"geometry.shape": "cylinder", "geometry.axial": "free"})
    # the fd solver itself solves only the held cylinder, should Parameters ever allow more
    params = case("cylinder-free")
    fake = SimpleNamespace(geometry=SimpleNamespace(axial="free"), material=params.material)
    with pytest.raises(gelswell.ParameterError, match="plane strain"):
        fd_shapes.fv_shape(fake, shape_of(params), cl.Coefficients.from_parameters(params),
                           10, 2.0)
