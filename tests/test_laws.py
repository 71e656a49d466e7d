"""The laws as objects (gelswell.model.laws): the registry, a user's own law on both solvers,
and the generic derivations against the closed forms of the paper's laws."""
from __future__ import annotations

import numpy as np
import pytest

from gelswell.api import simulate
from gelswell.errors import ParameterError
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, laws
from gelswell.model.presets import preset

J = np.geomspace(1.001, 60.0, 41)


class GenericPaperMixing(laws.PaperMixing):
    """The paper's chi with the chemical-potential terms derived from chi, chi', chi''
    (the base class's formulas) instead of the closed forms."""

    name = "paper-generic-test"
    mu_chi = laws.Mixing.mu_chi
    dmu_chi = laws.Mixing.dmu_chi
    mu_mix = laws.Mixing.mu_mix
    dmu_mix_dJ = laws.Mixing.dmu_mix_dJ


class GenericPaperMembrane(laws.PaperMembrane):
    """The paper's membrane with the sphere's pressure derived from its energy."""

    name = "paper-generic-test"
    pressure = laws.MembraneLaw.pressure
    pressure_dlam = laws.MembraneLaw.pressure_dlam


class Quadratic(laws.Mixing):
    """chi = chi0 + chi1 phi^2, phi = 1/J: a law of the user's, with its derivatives."""

    name = "quadratic-test"

    def chi(self, J, c):
        return c.chi0 + c.chi1 / J**2

    def dchi(self, J, c):
        return -2 * c.chi1 / J**3

    def d2chi(self, J, c):
        return 6 * c.chi1 / J**4


for _law, _kind in ((GenericPaperMixing(), "mixing"), (GenericPaperMembrane(), "membrane"),
                    (Quadratic(), "mixing")):
    laws.register(_law, _kind)


def test_the_generic_mixing_terms_are_the_closed_forms(coeffs):
    """d/dJ [chi (J - 1)/J] and its derivative from chi, chi', chi'' equal eq. 11's terms."""
    g, p = laws.get("paper-generic-test", "mixing"), laws.get("paper", "mixing")
    for a, b in ((g.mu_chi(J, coeffs), p.mu_chi(J, coeffs)),
                 (g.dmu_chi(J, coeffs), p.dmu_chi(J, coeffs))):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_the_generic_membrane_pressure_is_eq_21(coeffs):
    lam = np.linspace(1.0, 3.0, 21)
    k = coeffs.g_m * coeffs.h_over_a
    g, p = laws.get("paper-generic-test", "membrane"), laws.get("paper", "membrane")
    np.testing.assert_allclose(g.pressure(lam, k), p.pressure(lam, k), rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(g.pressure_dlam(lam, k), p.pressure_dlam(lam, k), rtol=1e-10)


@pytest.mark.parametrize("case", ["free", "membrane-2.24MPa"])
def test_a_law_written_differently_gives_the_same_run(case):
    """The paper's chi through the generic derivation: the same root to 1e-13 and the same FD
    history to 1e-9 (round-off apart, the same law)."""
    a = preset(case).with_values({"numerics.stepping": "geometric", "numerics.n_steps": 60})
    b = a.with_values({"material.mixing": "paper-generic-test"})
    assert equilibrium.solve(b).stretch == pytest.approx(equilibrium.solve(a).stretch,
                                                         rel=1e-13)
    ra, rb = (simulate(p, solver="fd", hours=5, n_points=60) for p in (a, b))
    np.testing.assert_allclose(rb.stretch, ra.stretch, rtol=1e-9)


def test_a_users_mixing_law_on_both_solvers():
    """chi = chi0 + chi1 phi^2: the root solves the equilibrium equation typed here from the
    law (mu_mix with the chi term differentiated numerically), and the FEM and the FD runs
    agree (as for the paper's law, tests/test_cross.py)."""
    p = preset("membrane-2.24MPa").with_values({"material.mixing": "quadratic-test",
                                                "material.chi1": 0.3})
    c = cl.Coefficients.from_parameters(p)
    st = equilibrium.solve(p)
    lam, Jq = st.stretch, st.J

    def term(x):
        return (c.chi0 + c.chi1 / x**2) * (x - 1) / x

    h = 1e-5 * Jq
    mu = (np.log((Jq - 1) / Jq) + (1 - 1 / c.alpha) / Jq
          + (term(Jq + h) - term(Jq - h)) / (2 * h))
    P = 2 * c.g_m * c.h_over_a * (lam**2 - lam**-4)
    assert abs(mu + c.n * (lam**2 - 1) / Jq + P) < 1e-8
    assert st.stretch != pytest.approx(equilibrium.solve(
        p.with_values({"material.mixing": "paper"})).stretch, rel=1e-3)
    fem, fd = simulate(p, solver="fem", hours=10), simulate(p, solver="fd", hours=10)
    hours = np.array([0.5, 1, 2, 5, 10])
    a, b = fem.stretch_at(hours * 3600), fd.stretch_at(hours * 3600)
    assert np.max(np.abs(a - b) / b) < 5e-4
    assert b[-1] - b[0] > 0.05


@pytest.mark.parametrize("key,value,words", [
    ("material.mixing", "flory", "material.mixing = 'flory' is not allowed"),
    ("material.permeability", 3, "material.permeability = 3 is not allowed"),
    ("membrane.law", "no:such", "membrane.law = 'no:such' cannot be imported")])
def test_a_bad_law_is_one_sentence(key, value, words):
    with pytest.raises(ParameterError, match=words):
        preset("membrane-2.24MPa").with_values({key: value})


def test_a_taken_name_is_refused():
    class Other(laws.Permeability):
        name = "paper"

        def __call__(self, J, c):
            return J

    with pytest.raises(ParameterError, match="is taken"):
        laws.register(Other())
    with pytest.raises(ParameterError, match="an instance of"):
        laws.register(object(), "mixing")
