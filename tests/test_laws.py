"""The laws as objects (gelswell.model.laws): the registry, a user's own law on both solvers
(a chi(J), a network), and the generic derivations against the closed forms of the paper's
laws (mixing, membrane, the neo-Hookean network's stresses from its energy)."""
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


class GenericNeoHookean(laws.Network):
    """The neo-Hookean network given only by its energy and its two derivatives: every
    stress from the base class's derivation."""

    name = "neo-hookean-generic-test"

    def energy(self, I1, J, c):
        return c.n / 2 * (I1 - 3 - 2 * laws.ops(J).ln(J))

    def shear(self, I1, J, c):
        return c.n + 0 * I1

    def volumetric(self, I1, J, c):
        return -c.n / J


class Gent(laws.Network):
    """Gent's strain-stiffening network, W = -(n/2) Jm ln(1 - (I1 - 3)/Jm) - n ln J (Jm = 60):
    a law of the user's."""

    name = "gent-test"
    Jm = 60.0

    def energy(self, I1, J, c):
        o = laws.ops(I1, J)
        return -c.n / 2 * self.Jm * o.ln(1 - (I1 - 3) / self.Jm) - c.n * o.ln(J)

    def shear(self, I1, J, c):
        return c.n / (1 - (I1 - 3) / self.Jm)

    def volumetric(self, I1, J, c):
        return -c.n / J


for _law, _kind in ((GenericPaperMixing(), "mixing"), (GenericPaperMembrane(), "membrane"),
                    (Quadratic(), "mixing"), (GenericNeoHookean(), "network"),
                    (Gent(), "network")):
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


@pytest.mark.parametrize("case, key, generic", [
    ("free", "material.mixing", "paper-generic-test"),
    ("membrane-2.24MPa", "material.mixing", "paper-generic-test"),
    ("membrane-2.24MPa", "material.network", "neo-hookean-generic-test")])
def test_a_law_written_differently_gives_the_same_run(case, key, generic):
    """The paper's chi and the neo-Hookean network through the generic derivations: the same
    root to 1e-13 and the same FD history to 1e-9 (round-off apart, the same law)."""
    a = preset(case).with_values({"numerics.stepping": "geometric", "numerics.n_steps": 60})
    b = a.with_values({key: generic})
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


def _deformations(count=20, seed=5):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        F = np.eye(3) * rng.uniform(1.0, 2.5) + 0.3 * rng.standard_normal((3, 3))
        if np.linalg.det(F) > 1.05:
            out.append(F)
    return out


def test_the_generic_network_stresses_are_the_closed_forms(coeffs):
    """The neo-Hookean stresses in closed form (n (F - F^-T), n (F F^T - I)/J,
    n (l^2 - 1)/J) equal the base class's derivation from W(I1, J), for general F."""
    g, nh = laws.get("neo-hookean-generic-test", "network"), laws.get("neo-hookean", "network")
    for F in _deformations():
        np.testing.assert_allclose(g.nominal(F, coeffs), nh.nominal(F, coeffs),
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(g.tensor(F, coeffs), nh.tensor(F, coeffs),
                                   rtol=1e-12, atol=1e-15)
        lam = tuple(np.linalg.svd(F, compute_uv=False))
        Jf = float(np.prod(lam))
        for li in lam:
            assert g.principal(li, lam, Jf, coeffs) == pytest.approx(
                nh.principal(li, lam, Jf, coeffs), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("name", ["neo-hookean", "gent-test"])
def test_network_derivatives_are_the_energys(coeffs, name):
    """shear = 2 dW/dI1 and volumetric = dW/dJ of each law against the complex-step
    derivatives of its energy; and the nominal stress against central differences of
    W(I1(F), det F) in F."""
    law = laws.get(name, "network")
    h = 1e-30
    for I1, Jv in ((3.0, 1.2), (10.0, 4.0), (30.0, 30.0)):
        assert law.shear(I1, Jv, coeffs) == pytest.approx(
            2 * np.imag(law.energy(I1 + 1j * h, Jv, coeffs)) / h, rel=1e-12)
        assert law.volumetric(I1, Jv, coeffs) == pytest.approx(
            np.imag(law.energy(I1, Jv + 1j * h, coeffs)) / h, rel=1e-12)
    for F in _deformations(5):
        P = law.nominal(F, coeffs)
        for i in range(3):
            for j in range(3):
                d = np.zeros((3, 3))
                d[i, j] = 1e-6

                def W(A):
                    return law.energy(np.sum(A * A), np.linalg.det(A), coeffs)

                fd = (W(F + d) - W(F - d)) / 2e-6
                assert P[i, j] == pytest.approx(fd, rel=1e-6, abs=1e-9 * coeffs.n)


def test_a_users_network_on_both_solvers():
    """Gent's network: the root solves the free-swelling equation typed here from its
    energy (sigma'_1 = (l1/J) dW/dl1 by central differences in the principal stretches),
    it swells less than the neo-Hookean gel (it stiffens), and the FEM and FD runs agree."""
    p = preset("free").with_values({"material.network": "gent-test"})
    c = cl.Coefficients.from_parameters(p)
    law = laws.get("gent-test", "network")
    st = equilibrium.solve(p)
    lam = st.stretch

    def W(l1, l2, l3):
        return law.energy(l1**2 + l2**2 + l3**2, l1 * l2 * l3, c)

    Jl = lam**3
    h = 1e-6 * lam
    sigma1 = lam / Jl * (W(lam + h, lam, lam) - W(lam - h, lam, lam)) / (2 * h)
    assert abs(float(cl.mu_mix(Jl, c)) + sigma1) < 1e-9
    nh = equilibrium.solve(preset("free")).stretch
    assert lam < nh * (1 - 1e-2)
    fem, fd = simulate(p, solver="fem", hours=10), simulate(p, solver="fd", hours=10)
    hours = np.array([0.5, 1, 2, 5, 10])
    a, b = fem.stretch_at(hours * 3600), fd.stretch_at(hours * 3600)
    assert np.max(np.abs(a - b) / b) < 5e-4
    assert b[-1] - b[0] > 0.5


@pytest.mark.parametrize("key,value,words", [
    ("material.mixing", "flory", "material.mixing = 'flory' is not allowed"),
    ("material.permeability", 3, "material.permeability = 3 is not allowed"),
    ("membrane.law", "no:such", "membrane.law = 'no:such' cannot be imported"),
    ("material.network", "mooney", "material.network = 'mooney' is not allowed")])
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


class _DchiFiveTimes(laws.PaperMixing):
    """The probe's law: chi of the paper, its dchi five times too large."""
    name = "dchi-five-times"

    def dchi(self, J, c):
        return 5 * super().dchi(J, c)


class _Stiff(laws.NeoHookean):
    """A variant: a network whose volumetric stress is not its energy's (a sign slip)."""
    name = "sign-slip"

    def volumetric(self, I1, J, c):
        return c.n / J


class _Membrane(laws.PaperMembrane):
    """A membrane whose energy_dl1 is half its energy's derivative."""
    name = "half-dl1"

    def energy_dl1(self, l1, l2, k):
        return 0.5 * super().energy_dl1(l1, l2, k)


@pytest.mark.parametrize("law,kind,what", [(_DchiFiveTimes(), "mixing", "its dchi at J"),
                                           (_Stiff(), "network", "its volumetric at"),
                                           (_Membrane(), "membrane", "its energy_dl1 at")])
def test_a_law_whose_derivatives_are_not_its_functions_is_refused(law, kind, what):
    """A user's law is checked when it is registered (or imported as module:attribute): its
    derivatives against a complex step of the function they derive.  The probe's mixing law
    with dchi 5x too large was accepted, and run and equilibrium agreed on 3.7517 while its
    own chi gives 3.1886; it is refused in one sentence, as are a network and a membrane
    variant.  The built-in laws pass the same check."""
    with pytest.raises(ParameterError, match=what) as exc:
        laws.register(law, kind)
    assert "inconsistent" in str(exc.value) and "\n" not in str(exc.value)
    assert law.name not in laws.names(kind)
    for name in laws.names(kind):
        laws.check(laws.get(name, kind), kind)
