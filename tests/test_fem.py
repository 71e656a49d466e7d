"""FEM solver: against the exact equilibrium, water conservation, measured orders, failure."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mpi4py import MPI

from gelswell.api import end_tau, simulate
from gelswell.errors import SolverFailure
from gelswell.fem.solver import solve
from gelswell.model import equilibrium
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.stepping import growth_rate


def _coarse(name, **extra):
    vals = {"numerics.n_elements": 120, "numerics.stepping": "geometric", "numerics.n_steps": 120}
    vals.update(extra)
    return preset(name).with_values(vals)


@pytest.mark.parametrize("name,tau_end", [("free", 2000.0), ("membrane-1.14MPa", 80.0),
                                          ("membrane-2.24MPa", 80.0)])
def test_late_time_stretch_is_the_equilibrium_root(name, tau_end):
    params = _coarse(name)
    res = solve(params, tau_end, seconds_per_tau=1.0, xdmf=False)
    eq = equilibrium.solve(params).stretch
    assert res.complete
    assert abs(res.final_stretch - eq) / eq < 1e-4
    # the homogeneous final state: stretch profile flat, fluid fraction uniform
    lam_t = res.profiles["stretch_t"][-1]
    assert np.max(np.abs(lam_t - eq)) / eq < 1e-3


@pytest.mark.parametrize("name", PAPER_CASES)
def test_water_is_conserved(name):
    params = _coarse(name)
    res = simulate(params, hours=20)
    uptake, flux = res.water_uptake[-1], res.flux_integral[-1]
    # consistent (residual-based) surface flux against the volume change
    assert abs(uptake - flux) / uptake < 1e-3
    assert np.allclose(res.water_uptake, res.flux_integral, rtol=1e-6, atol=1e-9)
    # pointwise Darcy flux at the surface (from the P1 gradient): an independent, less
    # accurate measurement that must still agree
    pointwise = res.stats["flux_integral_pointwise"]
    assert abs(uptake - pointwise) / uptake < 1e-2
    # the water uptake is the volume change: lambda^3 - J0
    assert np.allclose(res.water_uptake, res.stretch**3 - params.material.J0)


def _probe(params, tau_end, n_steps, c, n_el):
    first = tau_end * math.expm1(c / n_steps) / math.expm1(c)
    p = params.with_values({"numerics.stepping": "geometric", "numerics.n_steps": n_steps,
                            "numerics.first_step": first,
                            "numerics.n_elements": n_el})
    res = solve(p, tau_end, seconds_per_tau=1.0, xdmf=False)
    s = np.array([0.25, 0.5, 0.75, 1.0])
    tau_probe = tau_end * np.expm1(c * s) / math.expm1(c)
    # exact at grid times (np.interp hits the stored nodes); robust to merged first steps
    return np.interp(tau_probe, res.tau, res.stretch)


@pytest.mark.slow
def test_time_convergence_is_second_order():
    params = preset("membrane-2.24MPa")
    tau_end, _ = end_tau(params, hours=5)
    c = growth_rate(tau_end, 240, 1e-8)
    ref = _probe(params, tau_end, 960, c, 120)
    errs = [np.max(np.abs(_probe(params, tau_end, N, c, 120) - ref)) for N in (120, 240)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.7), (errs, orders)


@pytest.mark.slow
def test_space_convergence_order():
    params = preset("membrane-2.24MPa")
    tau_end, _ = end_tau(params, hours=5)
    c = growth_rate(tau_end, 100, 1e-8)
    ref = _probe(params, tau_end, 100, c, 640)
    errs = [np.max(np.abs(_probe(params, tau_end, 100, c, M) - ref)) for M in (80, 160)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # P2/P1 with the surface front: at least second order in the surface stretch
    assert np.all(orders > 1.8), (errs, orders)


@pytest.mark.slow
def test_backward_euler_is_first_order_for_comparison():
    """theta = 1 is an option and is (only) first order: the CN gain is real."""
    params = preset("membrane-2.24MPa").with_values({"numerics.theta": 1.0})
    tau_end, _ = end_tau(params, hours=5)
    c = growth_rate(tau_end, 240, 1e-8)
    ref = _probe(params, tau_end, 960, c, 120)
    errs = [np.max(np.abs(_probe(params, tau_end, N, c, 120) - ref)) for N in (120, 240)]
    order = math.log2(errs[0] / errs[1])
    assert 0.8 < order < 1.3, (errs, order)


def test_failure_stops_with_message_and_keeps_partial_results(tmp_path):
    # a membrane a million times stiffer than the paper's, with a far too large first step
    params = preset("membrane-2.24MPa").with_values({
        "membrane.G_m": 2.24e14, "numerics.first_step": 0.5, "numerics.max_cutbacks": 2,
        "numerics.stepping": "geometric", "numerics.n_steps": 20, "numerics.n_elements": 20,
        "numerics.snes_max_it": 8})
    with pytest.raises(SolverFailure) as info:
        solve(params, 5.0, seconds_per_tau=3600.0, out_dir=tmp_path, xdmf=False)
    msg = str(info.value)
    assert "did not converge at tau = " in msg and " h)" in msg
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] is False and "did not converge" in summary["message"]
    hist = (tmp_path / "history.csv").read_text().splitlines()
    assert len(hist) >= 3  # comment, header, the initial state
    assert "nan" not in (tmp_path / "history.csv").read_text().lower()


def test_cli_run_writes_the_outputs(tmp_path, capsys):
    from gelswell.cli import main
    out = tmp_path / "run"
    rc = main(["run", "--preset", "membrane-2.24MPa", "--hours", "2", "--out", str(out),
               "--quiet", "--set", "numerics.stepping=geometric", "--set", "numerics.n_steps=60"])
    assert rc == 0
    for f in ("history.csv", "profiles.npz", "summary.json", "fields.xdmf", "fields.h5"):
        assert (out / f).exists(), f
    header = [ln for ln in (out / "history.csv").read_text().splitlines()
              if not ln.startswith("#")][0].split(",")
    for col in ("time_s", "time_h", "tau", "stretch", "surface_stress_Pa"):
        assert col in header
    s = json.loads((out / "summary.json").read_text())
    for key in ("final_stretch", "equilibrium_stretch", "time_to_90pct_h", "time_to_95pct_h",
                "time_to_99pct_h", "parameters", "time_scale"):
        assert key in s
    assert s["time_scale"] == "paper"
    root = equilibrium.solve(preset("membrane-2.24MPa")).stretch
    assert abs(s["equilibrium_stretch"] - root) < 1e-14
    assert "time_scale=paper" in (out / "history.csv").read_text().splitlines()[0]


def test_cli_failure_is_one_sentence_and_exit_3(tmp_path, capsys):
    from gelswell.cli import main
    # (G_m = 2.24e14 Pa, used before, is now refused: its equilibrium J is below J0)
    rc = main(["run", "--preset", "membrane-2.24MPa", "--quiet", "--out", str(tmp_path),
               "--set", "numerics.max_cutbacks=2", "--set", "numerics.stepping=geometric",
               "--set", "numerics.n_steps=20",
               "--set", "numerics.n_elements=20", "--set", "numerics.snes_max_it=2"])
    err = capsys.readouterr().err
    assert rc == 3
    assert "did not converge" in err and "Traceback" not in err
    assert (tmp_path / "history.csv").exists()


def test_time_scales_map_the_same_solution():
    params = _coarse("membrane-2.24MPa")
    phys = params.with_values({"numerics.time_scale": "physical"})
    tau_end = 2.0
    a = simulate(params, tau_end=tau_end)
    b = simulate(phys, tau_end=tau_end)
    assert np.allclose(a.stretch, b.stretch, rtol=0, atol=1e-12)
    D_inf = equilibrium.solve(params).D_inf_m2_s
    a2 = params.geometry.a**2
    assert np.isclose(a.time_s[-1], tau_end * a2 / D_inf)
    assert np.isclose(b.time_s[-1], tau_end * a2 / params.material.D0)
    assert a.time_scale == "paper" and b.time_scale == "physical"


@pytest.mark.slow
def test_petsc_options_of_one_run_do_not_leak_into_the_next():
    from petsc4py import PETSc

    from gelswell.fem.snes import OPTIONS_PREFIX
    p = preset("free").with_values({"numerics.n_elements": 30, "numerics.stepping": "geometric",
                                    "numerics.n_steps": 30})
    tau, spt = end_tau(p, hours=0.5)
    opts = PETSc.Options()
    for given in ({"pc_factor_mat_solver_type": "petsc", "pc_factor_mat_ordering_type": "rcm"},
                  {"pc_factor_mat_solver_type": "mumps"}, None):
        solve(p, tau, seconds_per_tau=spt, xdmf=False, petsc_options=given)
        # neither the run's own options nor the defaults it put in stay behind
        assert not [k for k in opts.getAll() if k.startswith(OPTIONS_PREFIX)], given
    opts[OPTIONS_PREFIX + "pc_factor_mat_solver_type"] = "mumps"    # the user's own stay
    try:
        solve(p, tau, seconds_per_tau=spt, xdmf=False)
        assert opts.getString(OPTIONS_PREFIX + "pc_factor_mat_solver_type") == "mumps"
    finally:
        opts.delValue(OPTIONS_PREFIX + "pc_factor_mat_solver_type")


def test_a_run_that_reuses_the_forms_of_an_earlier_one_gives_the_same_result():
    from gelswell.fem import reuse
    base = preset("membrane-2.24MPa").with_values({"numerics.n_elements": 30,
                                                   "numerics.time_tol": 1e-3})
    other = base.with_values({"material.chi1": 0.1, "membrane.G_m": 3e6})
    reuse.clear()
    simulate(base, solver="fem", hours=2, xdmf=False)
    built = reuse.get(other, MPI.COMM_WORLD)
    assert built is not None                    # only the material Constants differ
    reused = simulate(other, solver="fem", hours=2, xdmf=False)
    assert reuse.get(other, MPI.COMM_WORLD) is built
    reuse.clear()
    fresh = simulate(other, solver="fem", hours=2, xdmf=False)
    np.testing.assert_array_equal(reused.tau, fresh.tau)
    np.testing.assert_array_equal(reused.stretch, fresh.stretch)
    np.testing.assert_array_equal(reused.series["surface_stress_Pa"],
                                  fresh.series["surface_stress_Pa"])
    assert reuse.key(base.with_values({"material.J0": 1.05})) != reuse.key(base)
