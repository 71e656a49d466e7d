"""The final homogeneous state (docs/model.md section 6) against an independent root and
the paper."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, timescale
from gelswell.model.parameters import K_B
from gelswell.model.presets import PRESETS, preset

MEMBRANE_PRESETS = [p for p in PRESETS if p.startswith("membrane")]


def _with_law(name, law):
    return preset(name).with_values({"membrane.law": law})


def _with_G_m(name, G_m, law="paper"):
    return preset(name).with_values({"membrane.law": law, "membrane.G_m": G_m})


def _all_cases():
    cases = [(name, preset(name)) for name in PRESETS]
    cases += [(f"{name}/thin-shell", _with_law(name, "thin-shell")) for name in MEMBRANE_PRESETS]
    return cases


CASES = _all_cases()


def _typed_residual(lam, params, ref):
    """docs/model.md section 6 from the SI parameters, without the library's Coefficients."""
    m = params.material
    kT = K_B * m.T
    n = m.N * m.Omega
    law = params.membrane.law
    g_m = params.membrane.G_m * m.Omega / kT if law != "none" else 0.0
    h_over_a = params.membrane.h / params.geometry.a
    return ref.equilibrium_residual(lam, n, m.alpha, m.chi0, m.chi1, law, g_m, h_over_a)


def _independent_stretch(params, ref):
    lo, hi = 1.0 + 1e-9, 10.0
    grid = np.geomspace(lo, hi, 2000)
    vals = _typed_residual(grid, params, ref)
    changes = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    assert changes.size == 1, "the scalar equation should have one root in (1, 10]"
    i = changes[0]
    return brentq(_typed_residual, grid[i], grid[i + 1], args=(params, ref),
                  xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=500)


@pytest.mark.parametrize("name,params", CASES, ids=[c[0] for c in CASES])
def test_residual_is_at_machine_precision(name, params, ref):
    st = equilibrium.solve(params)
    assert abs(st.residual) < 1e-12
    assert abs(_typed_residual(st.stretch, params, ref)) < 1e-12
    assert st.stretch > 1.0


@pytest.mark.parametrize("name,params", CASES, ids=[c[0] for c in CASES])
def test_stretch_equals_independent_brentq_root(name, params, ref):
    st = equilibrium.solve(params)
    assert st.stretch == pytest.approx(_independent_stretch(params, ref), rel=1e-12)
    assert st.J == pytest.approx(st.stretch**3, rel=1e-14)


@pytest.mark.parametrize("name,params", CASES, ids=[c[0] for c in CASES])
def test_state_is_mechanically_consistent(name, params, ref):
    """At the root, mu = 0 and the total true radial stress balances the membrane pressure."""
    st = equilibrium.solve(params)
    c = cl.Coefficients.from_parameters(params)
    m = params.material
    unit = K_B * m.T / m.Omega
    lam, J = st.stretch, st.J
    P_m = ref.membrane_pressure(lam, params.membrane.law, c.g_m, c.h_over_a)
    sigma = cl.true_stress(lam * np.eye(3), 0.0, c)
    np.testing.assert_allclose(sigma, -P_m * np.eye(3), rtol=1e-9, atol=1e-13)
    assert st.surface_stress_Pa == pytest.approx(-P_m * unit, rel=1e-12, abs=1e-12)
    assert st.membrane_pressure_Pa == pytest.approx(P_m * unit, rel=1e-12, abs=1e-12)
    mix = ref.mu_mix(J, m.alpha, m.chi0, m.chi1)
    assert st.osmotic_pressure_Pa == pytest.approx(mix * unit, rel=1e-12)
    assert st.pore_pressure_Pa == pytest.approx(-mix * unit, rel=1e-12)
    assert st.effective_stress_Pa == pytest.approx(m.N * K_B * m.T * (lam**2 - 1) / J,
                                                   rel=1e-12, abs=1e-9)
    assert st.fluid_fraction == pytest.approx(1 - 1 / J, rel=1e-14)
    assert st.polymer_fraction == pytest.approx(1 / J, rel=1e-14)
    assert st.D_inf_m2_s == pytest.approx(m.D0 * (J - 1) / J * J**m.beta, rel=1e-13)
    assert st.chi == pytest.approx(m.chi0 + m.chi1 * (J - 1) / J**2, rel=1e-14)


@pytest.mark.parametrize("law", ["paper", "thin-shell"])
def test_stretch_decreases_as_membrane_stiffens(law):
    G = np.logspace(2, 8, 30)
    lam = np.array([equilibrium.solve(_with_G_m("membrane-2.24MPa", g, law)).stretch
                    for g in G])
    assert np.all(np.diff(lam) < 0)
    free = equilibrium.solve(preset("free")).stretch
    assert lam[0] < free
    assert lam[-1] > 1.0


@pytest.mark.parametrize("law", ["paper", "thin-shell"])
def test_soft_membrane_tends_to_free_swelling(law):
    free = equilibrium.solve(preset("free")).stretch
    soft = equilibrium.solve(_with_G_m("membrane-2.24MPa", 1e-3, law)).stretch
    assert soft == pytest.approx(free, rel=1e-6)
    assert soft < free  # still constrained, only a little


def test_paper_values():
    """docs/model.md section 9 (the paper's reported values)."""
    free = equilibrium.solve(preset("free"))
    m114 = equilibrium.solve(preset("membrane-1.14MPa"))
    m224 = equilibrium.solve(preset("membrane-2.24MPa"))
    assert free.stretch == pytest.approx(3.18, rel=0.01)
    assert m224.stretch == pytest.approx(1.56, rel=0.01)
    assert m114.stretch == pytest.approx(1.64, rel=0.02)  # the paper says "about 1.64"
    assert free.D_inf_m2_s == pytest.approx(1.02e-8, rel=0.02)
    assert m114.D_inf_m2_s == pytest.approx(4.53e-10, rel=0.02)
    assert m224.D_inf_m2_s == pytest.approx(3.19e-10, rel=0.02)
    assert round(free.fluid_fraction, 2) == 0.97
    assert round(m224.fluid_fraction, 2) == 0.74
    # a MPa-scale compressive actuation stress (the measured blocking stress is 1.44 MPa)
    assert -1.5e6 < m224.surface_stress_Pa < -1.0e6
    assert free.surface_stress_Pa == 0.0


@pytest.mark.parametrize("name", MEMBRANE_PRESETS)
def test_thin_shell_swells_more_than_paper_law(name):
    paper = equilibrium.solve(_with_law(name, "paper")).stretch
    shell = equilibrium.solve(_with_law(name, "thin-shell")).stretch
    free = equilibrium.solve(preset("free")).stretch
    assert paper < shell < free
    assert shell - paper > 0.1  # "much larger final stretches for the same G_m"


def test_thin_shell_larger_over_a_range_of_moduli():
    for G in np.logspace(4, 8, 9):
        paper = equilibrium.solve(_with_G_m("membrane-2.24MPa", G, "paper")).stretch
        shell = equilibrium.solve(_with_G_m("membrane-2.24MPa", G, "thin-shell")).stretch
        assert shell > paper


@pytest.mark.parametrize("name", PRESETS)
def test_time_units(name):
    """docs/model.md section 7: a^2/D0 (physical) and a^2/D(J_inf) (paper)."""
    params = preset(name)
    a, D0, beta = params.geometry.a, params.material.D0, params.material.beta
    J = equilibrium.solve(params).J
    D_inf = D0 * (J - 1) / J * J**beta
    assert timescale.time_unit_s(params, "physical") == pytest.approx(a**2 / D0, rel=1e-14)
    assert timescale.time_unit_s(params, "paper") == pytest.approx(a**2 / D_inf, rel=1e-12)
    # the default is numerics.time_scale ("paper")
    assert params.numerics.time_scale == "paper"
    assert timescale.time_unit_s(params) == timescale.time_unit_s(params, "paper")
    phys = params.with_values({"numerics.time_scale": "physical"})
    assert timescale.time_unit_s(phys) == timescale.time_unit_s(params, "physical")


def test_time_unit_values():
    free = preset("free")
    # a^2/D0 = (2 mm)^2 / 5.76e-11 m^2/s = 6.94e4 s, about 19.3 h
    assert timescale.time_unit_s(free, "physical") == pytest.approx(4e-6 / 5.76e-11, rel=1e-12)
    # a^2/D_inf with the paper's D_inf = 1.02e-8 m^2/s: about 392 s
    assert timescale.time_unit_s(free, "paper") == pytest.approx(4e-6 / 1.02e-8, rel=0.02)
    with pytest.raises(ValueError, match="bogus"):
        timescale.time_unit_s(free, "bogus")
