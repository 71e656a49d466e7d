"""The constitutive law (docs/model.md sections 3-5) against derivatives and formulas typed here."""
from __future__ import annotations

import numpy as np
import pytest

from gelswell.model import constitutive as cl
from gelswell.model import membrane
from gelswell.model.presets import preset

#: Deformation gradients: general (non-diagonal, one close to J = 1, one far) and diagonal.
F_STATES = {
    "general": np.array([[1.30, 0.20, 0.10],
                         [0.05, 1.10, -0.15],
                         [0.10, 0.02, 1.20]]),
    "general-near-dry": np.array([[1.02, 0.03, 0.00],
                                  [0.01, 1.01, 0.02],
                                  [-0.02, 0.00, 1.03]]),
    "general-large": np.array([[3.1, 0.4, -0.2],
                               [0.3, 2.9, 0.5],
                               [-0.1, 0.2, 3.4]]),
    "diagonal": np.diag([1.2, 1.5, 1.5]),
    "diagonal-compressed-radially": np.diag([0.9, 1.6, 1.6]),
}
MUS = (0.0, -0.3, -2.48, 0.01)
J_VALUES = (1.05, 1.5, 3.8, 32.0)


def test_states_are_swollen():
    for name, F in F_STATES.items():
        assert np.linalg.det(F) > 1.05, name


# ------------------------------------------------------------------ mixing ----
@pytest.mark.parametrize("J", J_VALUES)
def test_mu_mix_is_derivative_of_W_mix(J, coeffs, ref):
    h = 1e-4 * (J - 1)
    fd = ref.central_diff(lambda x: cl.W_mix(x, coeffs), J, h)
    assert cl.mu_mix(J, coeffs) == pytest.approx(fd, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("J", J_VALUES)
def test_W_mix_and_mu_mix_match_model_formulas(J, coeffs, ref):
    args = (coeffs.alpha, coeffs.chi0, coeffs.chi1)
    assert cl.W_mix(J, coeffs) == pytest.approx(ref.W_mix(J, *args), rel=1e-14, abs=1e-15)
    assert cl.mu_mix(J, coeffs) == pytest.approx(ref.mu_mix(J, *args), rel=1e-13, abs=1e-15)
    # chi = chi0 + chi1 phi (1 - phi), phi = 1/J
    phi = 1 / J
    assert cl.chi(J, coeffs) == pytest.approx(coeffs.chi0 + coeffs.chi1 * phi * (1 - phi),
                                              rel=1e-14)


@pytest.mark.parametrize("J", J_VALUES)
def test_dmu_mix_dJ_is_derivative_of_mu_mix(J, coeffs, ref):
    h = 1e-4 * (J - 1)
    fd = ref.central_diff(lambda x: cl.mu_mix(x, coeffs), J, h)
    assert cl.dmu_mix_dJ(J, coeffs) == pytest.approx(fd, rel=1e-8, abs=1e-12)


# ------------------------------------------------------------- tensor form ----
def _fd_dW_dF(F, mu, c, h=1e-5):
    grad = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            def w(x, i=i, j=j):
                G = F.copy()
                G[i, j] = x
                return cl.W_hat(G, mu, c)
            grad[i, j] = _central(w, F[i, j], h)
    return grad


def _central(f, x, h):
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h)


@pytest.mark.parametrize("state", sorted(F_STATES))
@pytest.mark.parametrize("mu", MUS)
def test_nominal_stress_is_dW_hat_dF(state, mu, coeffs):
    F = F_STATES[state]
    s = cl.nominal_stress(F, mu, coeffs)
    fd = _fd_dW_dF(F, mu, coeffs)
    np.testing.assert_allclose(s, fd, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("state", sorted(F_STATES))
def test_minus_dW_hat_dmu_is_water_content(state, coeffs):
    F = F_STATES[state]
    J = np.linalg.det(F)
    for mu in MUS:
        fd = _central(lambda m: cl.W_hat(F, m, coeffs), mu, 1e-3)
        assert -fd == pytest.approx(J - 1, rel=1e-10)


def test_W_hat_matches_model_formula(coeffs, ref):
    F = F_STATES["general"]
    mu = -0.3
    J = np.linalg.det(F)
    I1 = np.trace(F.T @ F)
    expected = (coeffs.n / 2 * (I1 - 3 - 2 * np.log(J))
                + ref.W_mix(J, coeffs.alpha, coeffs.chi0, coeffs.chi1) - mu * (J - 1))
    assert cl.W_hat(F, mu, coeffs) == pytest.approx(expected, rel=1e-13)


def _typed_radial_nominal(lr, lt, mu, c, ref):
    """docs/model.md section 3: s_r = n (lr - 1/lr) - p lt^2, s_t = n (lt - 1/lt) - p lr lt."""
    J = lr * lt**2
    p = mu - ref.mu_mix(J, c.alpha, c.chi0, c.chi1)
    return c.n * (lr - 1 / lr) - p * lt**2, c.n * (lt - 1 / lt) - p * lr * lt


@pytest.mark.parametrize("lr,lt", [(1.2, 1.5), (0.9, 1.6), (1.0066, 1.0066), (3.1, 3.2)])
@pytest.mark.parametrize("mu", MUS)
def test_tensor_form_on_diagonal_F_is_radial_form(lr, lt, mu, coeffs, ref):
    s = cl.nominal_stress(np.diag([lr, lt, lt]), mu, coeffs)
    s_r, s_t = cl.radial_nominal_stresses(lr, lt, mu, coeffs)
    np.testing.assert_allclose(np.diag(s), [s_r, s_t, s_t], rtol=1e-12, atol=1e-15)
    assert np.abs(s - np.diag(np.diag(s))).max() == 0.0
    e_r, e_t = _typed_radial_nominal(lr, lt, mu, coeffs, ref)
    np.testing.assert_allclose([s_r, s_t], [e_r, e_t], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("lr,lt", [(1.2, 1.5), (0.9, 1.6), (3.1, 3.2)])
@pytest.mark.parametrize("mu", MUS)
def test_true_and_effective_stress_on_diagonal_F(lr, lt, mu, coeffs, ref):
    c = coeffs
    F = np.diag([lr, lt, lt])
    J = lr * lt**2
    # docs/model.md section 3: sigma'_i = n (lambda_i^2 - 1)/J ; sigma_i = sigma'_i - p
    eff = [c.n * (lr**2 - 1) / J, c.n * (lt**2 - 1) / J, c.n * (lt**2 - 1) / J]
    p = mu - ref.mu_mix(J, c.alpha, c.chi0, c.chi1)
    np.testing.assert_allclose(cl.effective_stress(F, c), np.diag(eff), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(cl.true_stress(F, mu, c), np.diag(eff) - p * np.eye(3),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(cl.radial_effective_stresses(lr, lt, c), eff[:2], rtol=1e-12)
    assert cl.pore_pressure(J, mu, c) == pytest.approx(p, rel=1e-13, abs=1e-15)


@pytest.mark.parametrize("state", sorted(F_STATES))
def test_true_stress_is_push_forward_of_nominal_stress(state, coeffs):
    """Cauchy stress = J^-1 s F^T (an identity of continuum mechanics, independent of the code)."""
    F = F_STATES[state]
    J = np.linalg.det(F)
    for mu in MUS:
        sigma = cl.true_stress(F, mu, coeffs)
        np.testing.assert_allclose(sigma, cl.nominal_stress(F, mu, coeffs) @ F.T / J,
                                   rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(sigma, sigma.T, rtol=0, atol=1e-13)


@pytest.mark.parametrize("lr,lt", [(1.2, 1.5), (0.9, 1.6), (1.0066, 1.0066), (3.1, 3.2)])
def test_mobility_on_diagonal_F(lr, lt, coeffs, ref):
    c = coeffs
    F = np.diag([lr, lt, lt])
    J = lr * lt**2
    D = ref.permeability(J, c.beta, c.delta)
    # docs/model.md section 4: m = (D/D0) (J - 1) lambda_t^4 / J^2 ; tensor (D/D0)(J - 1) C^-1
    m_r = D * (J - 1) * lt**4 / J**2
    M_expected = np.diag([D * (J - 1) / lr**2, D * (J - 1) / lt**2, D * (J - 1) / lt**2])
    np.testing.assert_allclose(cl.mobility(F, c), M_expected, rtol=1e-12, atol=1e-18)
    assert cl.mobility(F, c)[0, 0] == pytest.approx(m_r, rel=1e-12)
    assert cl.radial_mobility(lr, lt, c) == pytest.approx(m_r, rel=1e-12)
    assert cl.permeability(J, c) == pytest.approx(D, rel=1e-13)


@pytest.mark.parametrize("state", sorted(F_STATES))
def test_mobility_is_pull_back_of_isotropic_darcy(state, coeffs, ref):
    """docs/model.md section 4, tensor form: M = (D/D0)(J - 1) C^-1 with C = F^T F.  Pushed forward,
    F M F^T / J is the isotropic current-configuration mobility (D/D0)(J - 1)/J I."""
    c = coeffs
    F = F_STATES[state]
    J = np.linalg.det(F)
    k = ref.permeability(J, c.beta, c.delta) * (J - 1)
    M = cl.mobility(F, c)
    np.testing.assert_allclose(M @ (F.T @ F), k * np.eye(3), rtol=1e-12, atol=1e-14 * k)
    np.testing.assert_allclose(F @ M @ F.T / J, k / J * np.eye(3), rtol=1e-12,
                               atol=1e-14 * k)
    np.testing.assert_allclose(M, M.T, rtol=1e-13, atol=1e-16)


def test_permeability_unshifted_is_eq15(coeffs):
    for J in J_VALUES:
        assert cl.permeability_unshifted(J, coeffs) == pytest.approx(
            (J - 1) / J * J**coeffs.beta, rel=1e-13)


def test_initial_state_is_stress_free(ref):
    """The uniform state J0 with mu0 of docs/model.md section 4 carries no stress."""
    p = preset("free")
    c = cl.Coefficients.from_parameters(p)
    J0 = p.material.J0
    lam0 = J0 ** (1 / 3)
    mu0 = cl.initial_chemical_potential(J0, c)
    assert mu0 == pytest.approx(-2.48, abs=0.01)  # "about -2.48 for the paper's values"
    assert lam0 == pytest.approx(1.0066, abs=5e-5)
    np.testing.assert_allclose(cl.nominal_stress(lam0 * np.eye(3), mu0, c), 0.0, atol=1e-13)
    np.testing.assert_allclose(cl.true_stress(lam0 * np.eye(3), mu0, c), 0.0, atol=1e-13)


# --------------------------------------------------------------- membrane ----
LAMS = (1.0, 1.05, 1.3, 1.56, 2.0, 3.18)


@pytest.mark.parametrize("law", ["none", "paper", "thin-shell"])
def test_membrane_pressure_matches_model(law, ref, strong_values):
    c = cl.Coefficients(**{**strong_values, "law": law})
    for lam in LAMS:
        expected = ref.membrane_pressure(lam, law, c.g_m, c.h_over_a)
        assert membrane.pressure(lam, c) == pytest.approx(expected, rel=1e-14, abs=1e-300)
    assert membrane.pressure(1.0, c) == 0.0  # no pressure at the reference radius


@pytest.mark.parametrize("law", ["none", "paper", "thin-shell"])
def test_membrane_pressure_derivative(law, strong_values):
    c = cl.Coefficients(**{**strong_values, "law": law})
    for lam in LAMS:
        fd = _central(lambda x: membrane.pressure(x, c), lam, 1e-4)
        assert membrane.pressure_dlam(lam, c) == pytest.approx(fd, rel=1e-9, abs=1e-14)


def test_unknown_membrane_law_in_coefficients(strong_values):
    c = cl.Coefficients(**{**strong_values, "law": "rubber"})
    with pytest.raises(ValueError, match="rubber"):
        membrane.pressure(1.2, c)


def test_thin_shell_law_is_virtual_work_of_neo_hookean_shell(strong_values):
    """Thin incompressible neo-Hookean shell, reference volume 4 pi a^2 h, energy per membrane
    volume W(lambda) = g_m/2 (2 lambda^2 + lambda^-4 - 3).  The pressure P on the deformed inner
    surface 4 pi a^2 lambda^2 does the work P dV = P 4 pi a^3 lambda^2 d lambda, so
    P 4 pi a^3 lambda^2 = 4 pi a^2 h dW/dlambda, i.e. P = (h/a) W'(lambda) / lambda^2."""
    g_m, h_over_a = 0.0163, 0.125
    c = cl.Coefficients(**{**strong_values, "g_m": g_m, "h_over_a": h_over_a, "law": "thin-shell"})
    a, h = 2e-3, 2e-3 * h_over_a

    def W(lam):
        return g_m / 2 * (2 * lam**2 + lam**-4 - 3)

    def shell_energy(lam):
        return 4 * np.pi * a**2 * h * W(lam)

    for lam in (1.02, 1.3, 1.56, 1.9, 3.0):
        dE = _central(shell_energy, lam, 1e-4)
        P = dE / (4 * np.pi * a**3 * lam**2)
        assert membrane.pressure(lam, c) == pytest.approx(P, rel=1e-9)
        assert P == pytest.approx(h_over_a * _central(W, lam, 1e-4) / lam**2, rel=1e-12)


def test_paper_law_is_not_the_thin_shell_virtual_work(strong_values):
    """The default ``paper`` law is eq. 21 of the paper, P = 2 G_m (h/a)(lambda^2 - lambda^-4):
    Laplace's law with the Cauchy hoop stress of the shell but the *reference* thickness h and
    radius a.  With the thinned thickness h lambda^-2 and radius a lambda one gets the thin-shell
    law instead, so eq. 21 exceeds the virtual-work pressure by the factor lambda^3 (and is not
    consistent with the energy).  It is kept as default because it reproduces the paper."""
    g_m, h_over_a = 0.0163, 0.125
    paper = cl.Coefficients(**{**strong_values, "g_m": g_m, "h_over_a": h_over_a, "law": "paper"})
    shell = cl.Coefficients(**{**strong_values, "g_m": g_m, "h_over_a": h_over_a,
                               "law": "thin-shell"})
    for lam in (1.3, 1.56, 1.9, 3.0):
        P_vw = h_over_a * _central(lambda x: g_m / 2 * (2 * x**2 + x**-4 - 3), lam, 1e-4) / lam**2
        P_paper = membrane.pressure(lam, paper)
        assert P_paper != pytest.approx(P_vw, rel=1e-2)
        assert P_paper == pytest.approx(lam**3 * P_vw, rel=1e-9)
        assert membrane.pressure(lam, shell) == pytest.approx(P_vw, rel=1e-9)


# ------------------------------------------------------------------- UFL ----
@pytest.fixture(scope="module")
def dolfinx_mesh():
    from dolfinx import mesh
    from mpi4py import MPI
    return mesh.create_unit_interval(MPI.COMM_WORLD, 2)


def _assemble_scalar(msh, expr):
    import ufl
    from dolfinx import fem
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2})
    return msh.comm.allreduce(fem.assemble_scalar(fem.form(expr * dx)))


def _assemble_tensor(msh, expr):
    """Integral over the unit interval of a 3x3 UFL tensor, via a DG0 tensor space."""
    import ufl
    from dolfinx import fem
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2})
    from gelswell.fem import compat
    V = compat.tensor_space(msh, "DG", 0, (3, 3))
    vec = fem.assemble_vector(fem.form(ufl.inner(expr, ufl.TestFunction(V)) * dx))
    n_owned = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
    local = vec.array[:n_owned].reshape(-1, 9).sum(axis=0)
    return msh.comm.allreduce(local).reshape(3, 3)


def test_constitutive_functions_work_with_ufl(dolfinx_mesh, paper_coeffs):
    """The same functions on UFL expressions (constant F over the unit interval, so the integral
    is the value) give the NumPy values."""
    import ufl
    from dolfinx import fem
    msh = dolfinx_mesh
    Fn = F_STATES["general"]
    mu = -0.3
    c = paper_coeffs
    F = ufl.as_matrix(Fn.tolist())
    mu_c = fem.Constant(msh, mu)
    J = ufl.det(F)
    lam = ufl.as_ufl(1.56)

    scalars = {
        "W_hat": (cl.W_hat(F, mu_c, c), cl.W_hat(Fn, mu, c)),
        "mu_mix": (cl.mu_mix(J, c), cl.mu_mix(np.linalg.det(Fn), c)),
        "permeability": (cl.permeability(J, c), cl.permeability(np.linalg.det(Fn), c)),
        "membrane": (membrane.pressure(lam, c), membrane.pressure(1.56, c)),
    }
    for name, (u_expr, value) in scalars.items():
        assert _assemble_scalar(msh, u_expr) == pytest.approx(value, rel=1e-12), name

    tensors = {
        "nominal_stress": (cl.nominal_stress(F, mu_c, c), cl.nominal_stress(Fn, mu, c)),
        "true_stress": (cl.true_stress(F, mu_c, c), cl.true_stress(Fn, mu, c)),
        "mobility": (cl.mobility(F, c), cl.mobility(Fn, c)),
    }
    for name, (u_expr, value) in tensors.items():
        np.testing.assert_allclose(_assemble_tensor(msh, u_expr), value, rtol=1e-11,
                                   atol=1e-14, err_msg=name)


def test_ufl_coefficients_as_constants(dolfinx_mesh, paper_coeffs):
    """Coefficients may themselves be dolfinx Constants (so a sweep need not recompile)."""
    import ufl
    from dolfinx import fem
    msh = dolfinx_mesh
    c = paper_coeffs
    cu = cl.Coefficients(**{k: fem.Constant(msh, float(getattr(c, k)))
                            for k in ("n", "alpha", "chi0", "chi1", "beta", "delta", "g_m",
                                      "h_over_a")}, law=c.law)
    Fn = F_STATES["general-large"]
    F = ufl.as_matrix(Fn.tolist())
    mu = -0.01
    assert _assemble_scalar(msh, cl.W_hat(F, mu, cu)) == pytest.approx(cl.W_hat(Fn, mu, c),
                                                                       rel=1e-12)
    np.testing.assert_allclose(_assemble_tensor(msh, cl.nominal_stress(F, mu, cu)),
                               cl.nominal_stress(Fn, mu, c), rtol=1e-11, atol=1e-14)
    assert _assemble_scalar(msh, membrane.pressure(ufl.as_ufl(1.7), cu)) == pytest.approx(
        membrane.pressure(1.7, c), rel=1e-12)


def test_ufl_log_floor_guard(dolfinx_mesh, paper_coeffs):
    """With ``log_floor`` > 0 the UFL mu_mix is exact above the floor (J - 1 > floor) and is
    eq. 11 with ln(J - 1) replaced by its quadratic Taylor continuation below it (finite even
    for J <= 1, as a Newton iterate may be)."""
    import dataclasses
    import math

    import ufl
    from dolfinx import fem
    msh = dolfinx_mesh
    floor = 1e-4
    c = dataclasses.replace(paper_coeffs, log_floor=floor)
    a, c0, c1 = c.alpha, c.chi0, c.chi1
    J_c = fem.Constant(msh, 2.0)  # one compiled form, evaluated at several J
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 2})
    form = fem.form(cl.mu_mix(J_c, c) * dx)

    def value(J):
        J_c.value = J
        return msh.comm.allreduce(fem.assemble_scalar(form))

    for J in (1.05, 1.0 + 2 * floor, 3.8):
        assert value(J) == pytest.approx(cl.mu_mix(J, paper_coeffs), rel=1e-12)
    for J in (1.0 + floor / 2, 1.0, 0.99):
        y = (J - 1 - floor) / floor
        ln_continued = math.log(floor) + y - y**2 / 2
        expected = (ln_continued - math.log(J) + (1 - 1 / a) / J + (c0 - c1) / J**2
                    + 4 * c1 / J**3 - 3 * c1 / J**4)
        assert value(J) == pytest.approx(expected, rel=1e-12)
