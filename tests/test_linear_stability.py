"""The linear stability analysis of the transient 1-D state (gelswell.model.linear_stability,
docs/stability.md), against independent references:

* the tangent against a complex-step derivative of the nominal stress (the solvers' own
  function), for the network and mixing laws;
* the angular integrals' closed forms against Gauss-Legendre quadrature;
* the whole quadratic form (bulk and membrane) against the second derivative of the energy
  of the 3-D displacement field of the mode, built in Cartesian coordinates and
  differentiated numerically, integrated over the body: for the sphere, the cylinder (with an
  axial wavenumber) and the slab;
* the undrained short-wave limit of a homogeneous state against Biot's half-space threshold
  3.383, for every shape; the sphere at large l and the cylinder at large n against the slab;
* the penalty against the exact elimination of the undrained constraint;
* grid convergence of the margins, the windows and the critical mode of a run;
* FEM against FD: the same windows.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from conftest import one_sentence, run_cli
from scipy.optimize import brentq
from scipy.special import eval_legendre

import gelswell
from gelswell.errors import ParameterError
from gelswell.model import constitutive as cl
from gelswell.model import linear_stability as ls
from gelswell.model import membrane
from gelswell.studies import stability as st


def coefficients(preset="membrane-2.24MPa", **values):
    return cl.Coefficients.from_parameters(gelswell.preset(preset).with_values(values))


# ------------------------------------------------------------------ the tangent ----
@pytest.mark.parametrize("network", ["neo-hookean", "gent"])
def test_tangent_is_the_derivative_of_the_nominal_stress(network):
    c = coefficients()
    if network == "gent":
        from test_laws import Gent
        c = cl.Coefficients(**{**c.__dict__, "network": Gent()})
    lam = np.array([[2.3], [1.4], [1.1]])
    mu = np.array([-0.004])
    t = ls.tangent(lam, c, mu=mu)
    F0 = np.diag(lam[:, 0]).astype(complex)
    h = 1e-30
    H = np.empty((3, 3, 3, 3))
    for k in range(3):
        for m in range(3):
            E = np.zeros((3, 3))
            E[k, m] = 1.0
            H[:, :, k, m] = np.imag(cl.nominal_stress(F0 + 1j * h * E, mu[0] + 0j, c)) / h
    scale = np.max(np.abs(H))
    for a in range(3):
        for b in range(3):
            assert H[a, a, b, b] == pytest.approx(t.d[a, b, 0], abs=1e-12 * scale)
            if a != b:
                assert H[a, b, a, b] == pytest.approx(t.shear[0], abs=1e-12 * scale)
                assert H[a, b, b, a] == pytest.approx(t.cross[a, b, 0], abs=1e-12 * scale)
    # and nothing else: an isotropic law at a diagonal F couples no other pairs
    mask = np.zeros((3, 3, 3, 3), bool)
    for a in range(3):
        for b in range(3):
            mask[a, a, b, b] = mask[a, b, a, b] = mask[a, b, b, a] = True
    assert np.max(np.abs(H[~mask])) < 1e-12 * scale
    # the stress form: s = sigma_1 - G l1^2/J gives the same tangent
    sigma = np.real(cl.true_stress(np.diag(lam[:, 0]), mu[0], c))[0, 0]
    t2 = ls.tangent(lam, c, sigma=np.array([sigma]))
    assert np.allclose(t2.d, t.d, rtol=1e-10, atol=1e-12 * scale)


def test_legendre_closed_forms():
    x, w = np.polynomial.legendre.leggauss(200)
    for deg in (2, 3, 7, 30, 91):
        p, q = eval_legendre(deg, x), eval_legendre(deg - 1, x)
        px = deg * (x * p - q) / (x * x - 1)          # (1 - x^2) P' = l (P_(l-1) - x P_l)
        N = np.sum(w * p * p)
        assert N == pytest.approx(2 / (2 * deg + 1), rel=1e-12)
        g = ls._legendre_gram(deg)
        assert np.sum(w * p * x * px) / N == pytest.approx(g[("P", "w")], rel=1e-9)
        assert np.sum(w * (x * px) ** 2) / N == pytest.approx(g[("w", "w")], rel=1e-9)
        assert np.sum(w * (1 - x * x) * px**2) / N == pytest.approx(g[("Pt", "Pt")], rel=1e-9)


# ---------------------------------------------- the form against the 3-D energy ----
def _grad(field, X, h=1e-6):
    """Grad u of a Cartesian field u(X) (3,) by fourth-order central differences."""
    G = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        G[:, j] = (8 * (field(X + e) - field(X - e)) - (field(X + 2 * e) - field(X - 2 * e))) \
            / (12 * h)
    return G


def _frame_and_field(shape, number, k_axial, U, V, W):
    """The mode's Cartesian displacement, its sample points (R, angular coordinates, weight)
    and the principal frame at each point; the angular weight's normalisation."""
    if shape == "sphere":
        deg = int(number)
        P = np.polynomial.legendre.Legendre.basis(deg)
        dP = P.deriv()

        def field(X):
            R = np.linalg.norm(X)
            rho = math.hypot(X[0], X[1])
            ct, st = X[2] / R, rho / R
            eR = X / R
            eT = np.array([ct * X[0] / rho, ct * X[1] / rho, -st])
            return U(R) * P(ct) * eR + V(R) * (-st * dP(ct)) * eT

        xg, wg = np.polynomial.legendre.leggauss(deg + 12)
        pts = []
        for x, w in zip(xg, wg):
            st = math.sqrt(1 - x * x)
            pts.append((lambda R, x=x, st=st: np.array([R * st, 0.0, R * x]),
                        lambda X: _sphere_frame(X), 2 * math.pi * w))
        return field, pts, 2 * math.pi * 2 / (2 * deg + 1)
    if shape == "cylinder":
        n, k = int(number), float(k_axial)

        def field(X):
            R = math.hypot(X[0], X[1])
            th = math.atan2(X[1], X[0])
            eR = np.array([math.cos(th), math.sin(th), 0.0])
            eT = np.array([-math.sin(th), math.cos(th), 0.0])
            ck, sk = math.cos(k * X[2]), math.sin(k * X[2])
            return (U(R) * math.cos(n * th) * ck * eR + V(R) * math.sin(n * th) * ck * eT
                    + W(R) * math.cos(n * th) * sk * np.array([0.0, 0.0, 1.0]))

        nt, nz = 4 * n + 8, (12 if k else 1)
        pts = []
        for th in 2 * math.pi * np.arange(nt) / nt:
            for z in (2 * math.pi / k if k else 0.0) * np.arange(nz) / nz:
                pts.append((lambda R, th=th, z=z: np.array([R * math.cos(th), R * math.sin(th), z]),
                            lambda X: _cylinder_frame(X), 2 * math.pi / nt / nz))
        return field, pts, math.pi * (2.0 if n == 0 else 1.0) * (0.5 if k else 1.0)
    # slab: coordinates (Z, X, Y) are the principal frame
    k = float(number)

    def field(X):
        return np.array([U(X[0]) * math.cos(k * X[1]), V(X[0]) * math.sin(k * X[1]), 0.0])

    nx = 16
    pts = [(lambda Z, x=x: np.array([Z, x, 0.0]), lambda X: np.eye(3), 1.0 / nx)
           for x in (2 * math.pi / k) * np.arange(nx) / nx]
    return field, pts, 0.5


def _sphere_frame(X):
    R = np.linalg.norm(X)
    rho = math.hypot(X[0], X[1])
    ct, st = X[2] / R, rho / R
    eP = np.array([-X[1] / rho, X[0] / rho, 0.0])
    return np.column_stack([X / R, [ct * X[0] / rho, ct * X[1] / rho, -st], eP])


def _cylinder_frame(X):
    th = math.atan2(X[1], X[0])
    return np.column_stack([[math.cos(th), math.sin(th), 0], [-math.sin(th), math.cos(th), 0],
                            [0, 0, 1]])


def _surface_energy(F, c):
    """The membrane's energy per reference area from the 3-D F at the bath (normal e_0)."""
    N = np.array([1.0, 0.0, 0.0])
    I1s = np.sum(F * F) - np.sum((F @ N) ** 2)
    Js = np.linalg.det(F) * np.linalg.norm(np.linalg.solve(F, np.eye(3)).T @ N)
    return membrane.energy_invariants(I1s, Js, c)


#: the radial functions U, V, W of the form's checks: quadratic (exact in the quadratic
#: elements), U and V zero where the centre, axis or substrate holds them
FIELDS = (lambda R: R * (0.7 + 0.2 * R), lambda R: R * (-0.4 + 0.9 * R),
          lambda R: 0.3 + 0.5 * R - 0.6 * R * R)
#: a state of each shape that varies along R (the Hessian is pointwise; equilibrium is not
#: needed): its principal stretches
STATES = {"sphere": lambda R: (1.3 + 0.4 * R**2, 1.2 + 0.1 * R, 1.2 + 0.1 * R),
          "cylinder": lambda R: (1.3 + 0.4 * R**2, 1.2 + 0.1 * R, 1.15 + 0 * R),
          "slab": lambda R: (1.3 + 0.4 * R**2, 1.15 + 0 * R, 1.15 + 0 * R)}

CASES = [("sphere", 3, 0.0), ("sphere", 8, 0.0), ("cylinder", 3, 0.0), ("cylinder", 4, 2.5),
         ("cylinder", 0, 2.0),
         ("slab", 2.0, 0.0)]


@pytest.mark.parametrize("shape,number,k_axial", CASES)
@pytest.mark.parametrize("law", ["paper", "thin-shell"])
def test_the_form_is_the_second_variation_of_the_3d_energy(shape, number, k_axial, law):
    """x^T K x of a mode against d^2/de^2 of the energy of (F0 + e grad u) of that mode's
    Cartesian field, integrated over the body with the same radial points: the bulk by a
    complex step of the nominal stress, the membrane by a five-point stencil."""
    c = coefficients(**{"membrane.law": law})
    disc = ls.Discretisation(shape, np.linspace(0.0, 1.0, 6))
    m = ls.mode(shape, number, axial_k=k_axial)
    x = _nodal(disc, m)
    lam_of = STATES[shape]
    mu_of = lambda R: -0.002 + 0.001 * R       # noqa: E731
    lam = np.array(lam_of(disc.R))
    t = ls.tangent(lam, c, mu=mu_of(disc.R))
    face = np.array(lam_of(np.array(1.0)), dtype=float)
    K, _ = disc.matrices(m, t)
    pr = disc.prepare(m)
    xf = x[pr["free"]]
    q_bulk = xf @ K @ xf
    Km, _ = disc.matrices(m, t, face, c)
    q_mem = xf @ Km @ xf - q_bulk
    field, pts, norm = _frame_and_field(shape, number, k_axial, *FIELDS)
    brute = 0.0
    for R, wR in zip(disc.R, disc.wt):
        l1, l2, l3 = lam_of(R)
        F0 = np.diag([l1, l2, l3]).astype(complex)
        for X_of, frame, wa in pts:
            X = X_of(R)
            Q = frame(X)
            dF = Q.T @ _grad(field, X) @ Q
            P = cl.nominal_stress(F0 + 1e-30j * dF, mu_of(R) + 0j, c)
            brute += wR * wa * np.sum(np.imag(P) * dF) / 1e-30
    assert brute == pytest.approx(norm * q_bulk, rel=1e-7)
    if shape == "slab":
        return
    Fb = np.diag(face)
    e = 1e-3
    mem = 0.0
    for X_of, frame, wa in pts:
        X = X_of(1.0)
        Q = frame(X)
        dF = Q.T @ _grad(field, X) @ Q
        E = [_surface_energy(Fb + s * e * dF, c) for s in (-2, -1, 0, 1, 2)]
        mem += wa * (-E[0] + 16 * E[1] - 30 * E[2] + 16 * E[3] - E[4]) / (12 * e * e)
    assert mem == pytest.approx(norm * q_mem, rel=1e-6, abs=1e-9 * abs(norm * q_bulk))


def disc_nodes(disc):
    """The coordinates of the quadratic elements' nodes (vertices and midpoints)."""
    x = disc.grid
    out = np.empty(2 * disc.E + 1)
    out[0::2] = x
    out[1::2] = 0.5 * (x[:-1] + x[1:])
    return out


def _nodal(disc, m):
    """The nodal values of :data:`FIELDS` for the fields the mode ``m`` moves."""
    named = dict(zip("UVW", FIELDS))
    return np.concatenate([named[f](disc_nodes(disc)) for f in m.fields])


@pytest.mark.parametrize("shape,number,k_axial", CASES)
def test_the_constraint_is_the_volume_change(shape, number, k_axial):
    """The undrained constraint's rows against the integral of tr(F0^-1 grad u) times the
    constrained angular function and the hat functions, from the Cartesian field."""
    disc = ls.Discretisation(shape, np.linspace(0.0, 1.0, 5))
    m = ls.mode(shape, number, axial_k=k_axial)
    x = _nodal(disc, m)
    lam_of = STATES[shape]
    lam = np.array(lam_of(disc.R))
    pr = disc.prepare(m)
    Bc = disc.constraint(m, lam)
    field, pts, norm = _frame_and_field(shape, number, k_axial, *FIELDS)
    # the constrained angular function at each sample point
    brute = np.zeros(disc.E + 1)
    for R, wR, xi, e in zip(disc.R, disc.wt, disc.xi, disc.elem):
        inv = 1 / np.array(lam_of(R), dtype=float)
        psi = ((1 - xi) / 2, (1 + xi) / 2)
        for X_of, frame, wa in pts:
            X = X_of(R)
            Q = frame(X)
            dF = Q.T @ _grad(field, X) @ Q
            a = np.sum(inv * np.diag(dF))
            g = _angular(shape, number, k_axial, X)
            for v in range(2):
                brute[e + v] += wR * wa * psi[v] * a * g
    assert np.allclose(brute, norm * (Bc @ x[pr["free"]]), rtol=1e-7, atol=1e-9)


def _angular(shape, number, k_axial, X):
    if shape == "sphere":
        return np.polynomial.legendre.Legendre.basis(int(number))(X[2] / np.linalg.norm(X))
    if shape == "cylinder":
        return math.cos(number * math.atan2(X[1], X[0])) * math.cos(k_axial * X[2])
    return math.cos(number * X[1])


# ------------------------------------------------------ Biot and the slab limit ----
def _homogeneous(disc, ratio, c, lt=1.3):
    """A homogeneous state of stretches (ratio lt, lt, lt) with no normal stress."""
    lam = np.array([ratio * lt * np.ones_like(disc.R), lt * np.ones_like(disc.R),
                    lt * np.ones_like(disc.R)])
    return ls.tangent(lam, c, sigma=np.zeros_like(disc.R)), lam


def _margin(shape, number, ratio, limit, c, elements=40):
    disc = ls.Discretisation(shape, ls.graded_grid(0.0, elements, 0.05 / number))
    m = ls.mode(shape, number)
    t, lam = _homogeneous(disc, ratio, c)
    K, M = disc.matrices(m, t)
    Z = sla.null_space(disc.constraint(m, lam)) if limit == "undrained" else None
    return ls.smallest(K / c.n, M, Z)


def _critical(shape, number, limit, c):
    return brentq(lambda r: _margin(shape, number, r, limit, c), 1.5, 4.5, xtol=1e-7)


@pytest.mark.parametrize("shape", ["slab", "sphere", "cylinder"])
def test_undrained_short_waves_meet_biot(shape):
    """A homogeneous state of normal-to-surface stretch ratio r: its undrained short waves
    turn unstable at Biot's 3.383 (the neo-Hookean half-space in plane strain; curvature adds
    O(1/l): the sphere and cylinder extrapolated from l, n = 800 and 3200)."""
    c = coefficients("free")
    if shape == "slab":
        r = _critical("slab", 50.0, "undrained", c)
    else:
        r1, r2 = (_critical(shape, k, "undrained", c) for k in (800, 3200))
        assert abs(r1 - ls_biot()) > abs(r2 - ls_biot())          # it approaches
        r = r2 + (r2 - r1) / 3                                        # O(1/l) extrapolated
    assert r == pytest.approx(ls_biot(), abs=1e-3)


def ls_biot():
    from gelswell.model.stability import BIOT_RATIO
    return BIOT_RATIO


def test_sphere_and_cylinder_approach_the_slab():
    """At a matching wavenumber (sqrt(l (l + 1)), n, k H), the sphere's and the cylinder's
    margins tend to the slab's as the mode shortens, the gap falling as about 1/l."""
    c = coefficients("free")
    gaps = {"sphere": [], "cylinder": []}
    for k in (50, 200, 800):
        for shape in gaps:
            kk = math.sqrt(k * (k + 1)) if shape == "sphere" else k
            for limit in ls.LIMITS:
                slab = _margin("slab", kk, 3.0, limit, c)
                gaps[shape].append(abs(_margin(shape, k, 3.0, limit, c) - slab))
    for shape, g in gaps.items():
        g = np.array(g).reshape(3, 2)
        assert np.all(g[1:] < g[:-1] / 2.5), (shape, g)
        assert np.all(g[-1] < 3e-3), (shape, g)


def test_penalty_matches_the_exact_elimination(tmp_path):
    res = gelswell.simulate(gelswell.preset("free").with_values(
        {"numerics.n_profiles": 6, "numerics.fd_points": 80}), "fd", hours=1)
    modes = [3, 30, 300]
    a = st.analyse(res, modes, limits=("undrained",))
    b = st.analyse(res, modes, limits=("undrained",), exact=True)
    assert np.max(np.abs(a.margin["undrained"] - b.margin["undrained"])) < 2e-5


# ----------------------------------------------------------------- runs ----
@pytest.fixture(scope="module")
def ramp_run(tmp_path_factory):
    """The near-dry free gel with a bath ramp tau_r = 1 (1-D FEM): stable at first, it
    crosses at about 0.12 h."""
    out = tmp_path_factory.mktemp("ramp") / "r"
    params = gelswell.preset("free").with_values({"numerics.bath_ramp": 1.0,
                                                  "numerics.n_profiles": 40})
    res = gelswell.simulate(params, "fem", hours=1)
    res.save(out)
    return res


@pytest.mark.slow
def test_grid_convergence_of_a_run(ramp_run):
    """The modes' onset times change by less than 1 % between the two finest analysis grids,
    by less than between the two coarser ones, and the critical modes are the same (the
    face's short-wave limit, which has no grid, left out: with it the onsets at 12 and 24
    elements are the limit's, and 48's within 1.2e-4 of it)."""
    modes = ls.default_modes("sphere", 20)
    ons = {}
    for E in (12, 24, 48):
        an = st.analyse(ramp_run, modes, elements=E)
        with_face = an.summary()["limits"]
        an.face_margin = None
        ons[E] = an.summary()["limits"]
        for lim in ls.LIMITS:
            assert with_face[lim]["onset_h"] <= ons[E][lim]["onset_h"] + 1e-12
            assert with_face[lim]["onset_h"] == pytest.approx(ons[E][lim]["onset_h"], rel=1e-2)
    for lim in ls.LIMITS:
        t = [ons[E][lim]["onset_h"] for E in (12, 24, 48)]
        assert all(x is not None for x in t)
        assert abs(t[2] - t[1]) < 0.01 * t[2]
        assert abs(t[2] - t[1]) <= abs(t[1] - t[0]) + 1e-12
        assert ons[48][lim]["mode"] == ons[24][lim]["mode"]
    assert ons[48]["undrained"]["onset_h"] >= ons[48]["drained"]["onset_h"]


@pytest.mark.slow
def test_fem_and_fd_give_the_same_windows():
    """The free gel's jump (paper preset): the windows' ends from an FEM and an FD run agree
    to 2 %, the undrained one ends after the surface ratio falls below Biot's."""
    p = gelswell.preset("free").with_values({"numerics.n_profiles": 40})
    a = {s: st.analyse(gelswell.simulate(p, s, hours=1)) for s in ("fem", "fd")}
    for lim in ls.LIMITS:
        ends = [a[s].windows(lim)[0][1] for s in ("fem", "fd")]
        assert ends[0] == pytest.approx(ends[1], rel=0.02)
    r = a["fd"].surface_ratio
    end = a["fd"].windows("undrained")[0][1]
    assert np.all(r[a["fd"].time_h > end] < 3.383)


def test_cli_writes_the_analysis(tmp_path, capsys, ramp_run):
    run = tmp_path / "r"
    ramp_run.save(run)
    rc, out, err = run_cli(["stability", str(run), "--modes", "2,10,100"], capsys)
    assert rc == 0, err
    rows = (run / "stability.csv").read_text().splitlines()
    assert rows[0] == "time_h,l,surface_stretch_ratio,margin_drained,margin_undrained"
    assert len(rows) == 1 + 3 * len(ramp_run.profile_time_s)
    assert "onset" in out and (run / "stability.json").exists()


@pytest.mark.parametrize("argv,words", [
    (["--modes", "1"], "l = 2, 3"),
    (["--modes", "x"], "modes"),
    (["--modes", "2,nan"], "modes"),
    (["--modes", "1e9"], "out of range"),
    (["--elements", "3"], "elements"),
    (["--axial-k", "1"], "cylinder"),
    (["--out", "/proc/no/such"], "cannot create the output folder"),
    (["--out", ""], "--out '' is not allowed"),
])
def test_cli_refuses_bad_input(tmp_path, capsys, ramp_run, argv, words):
    run = tmp_path / "r"
    ramp_run.save(run)
    rc, _, err = run_cli(["stability", str(run), *argv], capsys)
    assert rc == 2
    assert words in one_sentence(err)


def test_mode_checks():
    with pytest.raises(ParameterError):
        ls.check_mode("cylinder", 1)
    with pytest.raises(ParameterError):
        ls.check_mode("slab", -1.0)
    ls.check_mode("cylinder", 0, axial_k=2.0)


@pytest.mark.parametrize("shape,extra,axial_k", [
    ("sphere", {}, 0.0), ("cylinder", {}, 0.0), ("cylinder", {}, 1.5), ("slab", {}, 0.0),
    ("hollow-sphere", {"geometry.inner_radius": 0.5}, 0.0),
    ("hollow-cylinder", {"geometry.inner_radius": 0.5}, 0.0)])
def test_every_shape_goes_through_the_analysis(shape, extra, axial_k):
    """Every 1-D shape (an FD run in the 2.24 MPa membrane, the slab free): margins at every
    stored time and mode, finite; the stress-free start stable in both limits (every margin
    positive); the surface ratio the run's own at the stored times."""
    preset_name = "free" if shape == "slab" else "membrane-2.24MPa"
    p = gelswell.preset(preset_name).with_values({"geometry.shape": shape,
                                                  "numerics.n_profiles": 5,
                                                  "numerics.fd_points": 60, **extra})
    res = gelswell.simulate(p, "fd", hours=2)
    modes = [2.0, 7.0, 40.0] if shape != "slab" else [0.5, 5.0, 50.0]
    a = st.analyse(res, modes, axial_k=axial_k, elements=12)
    for lim in ls.LIMITS:
        m = a.margin[lim]
        assert m.shape == (len(res.profile_time_s), 3) and np.all(np.isfinite(m))
        assert np.all(m[0] > 0)
    r = np.interp(a.time_h, res.time_h, res.series["surface_stretch_ratio"])
    np.testing.assert_allclose(a.surface_ratio, r, rtol=1e-6)


def test_cli_refuses_what_it_cannot_analyse(tmp_path, capsys, ramp_run):
    """Not a run, a mesh run, a run without profiles: one sentence, exit 2, before any
    computation."""
    import json
    rc, _, err = run_cli(["stability", str(tmp_path)], capsys)
    assert rc == 2 and "is not the folder of a run" in one_sentence(err)
    run = tmp_path / "r"
    ramp_run.save(run)
    s = json.loads((run / "summary.json").read_text())
    s["parameters"]["geometry.shape"] = "axisymmetric"
    (run / "summary.json").write_text(json.dumps(s))
    rc, _, err = run_cli(["stability", str(run)], capsys)
    assert rc == 2 and "'axisymmetric'" in one_sentence(err)
    s["parameters"]["geometry.shape"] = "sphere"
    (run / "summary.json").write_text(json.dumps(s))
    (run / "profiles.npz").unlink()
    rc, _, err = run_cli(["stability", str(run)], capsys)
    assert rc == 2 and "has no profiles.npz" in one_sentence(err)


# ------------------------------------------- the local rule of a membrane-covered bath ----
RULE_CASES = [   # (shape, membrane G_m in Pa or None: bare), the analysis' verdict checked below
    ("sphere", None), ("sphere", 1.0), ("sphere", 1e4), ("sphere", 1e5),
    ("sphere", 1.14e6), ("sphere", 2.24e6),
    ("cylinder", None), ("cylinder", 1.0), ("cylinder", 1e4), ("cylinder", 1e5),
    ("cylinder", 2.24e6),
    ("slab", None),
]


@pytest.mark.slow
@pytest.mark.parametrize("shape,G_m", RULE_CASES)
def test_the_local_rule_agrees_with_the_analysis(shape, G_m):
    """The rule a mesh run applies at a membrane-covered bath (the face's half-space with the
    membrane, over the band of wavenumbers from the swollen layer's depth to the shortest
    mode), applied to a 1-D run's bath face, gives the 1-D analysis' verdict: unstable for
    the bare gel, a weak membrane (G_m = 1 Pa, the bare rule back) and G_m = 1e4 Pa, which
    the analysis calls unstable; stable for G_m = 1e5 Pa and the paper's membranes.  A
    cylinder's rule counts the hoop waves, as the analysis' modes n do."""
    values = {"geometry.shape": shape, "numerics.n_profiles": 20}
    if G_m is not None:
        values.update({"membrane.law": "paper", "membrane.G_m": G_m})
    res = gelswell.simulate(gelswell.preset("free").with_values(values), hours=20)
    an = st.analyse(res, ls.default_modes(shape, 12))
    rule = st.local_rule(res, along="a" if shape == "cylinder" else "both")
    expected_unstable = G_m is None or G_m < 1e5
    for limit in ls.LIMITS:
        assert bool(an.windows(limit)) == expected_unstable, (limit, an.onset(limit))
        assert bool(rule.windows(limit)) == expected_unstable, (limit, rule.windows(limit))
        if expected_unstable:          # both from the first instants
            assert an.windows(limit)[0][0] < 1e-3 and rule.windows(limit)[0][0] < 3e-3
        else:                          # the rule is the more cautious of the two
            assert np.min(rule.margin[limit]) > 0
    if G_m is None and shape != "slab":
        # the bare gel's drained window ends within 2 % of the analysis' (the short waves)
        end_an, end_rule = an.windows("drained")[-1][1], rule.windows("drained")[-1][1]
        assert end_rule == pytest.approx(end_an, rel=2e-2)


def test_the_weak_membrane_limit_is_the_bare_rule():
    """G_m -> 0: the covered face's margins tend to the bare face's (the membrane's share
    goes as G_m), at every wavenumber of the band."""
    c = coefficients("free")
    face, sigma = (5.8, 1.0066, 1.0066), 0.0
    bare = ls.local_margins(face, sigma, 0.01, c)
    for G_m, tol in ((1e2, 0.2), (1.0, 3e-3), (1e-2, 3e-5)):
        cm = coefficients("free", **{"membrane.law": "paper", "membrane.G_m": G_m})
        covered = ls.local_margins(face, sigma, 0.01, cm)
        for limit in ls.LIMITS:
            assert covered[limit] >= bare[limit] - 1e-9
            assert covered[limit] == pytest.approx(bare[limit], abs=tol)


def test_the_band_and_the_layer_depth():
    """The band runs from 1/depth (at least the lowest surface mode) to the shortest mode;
    the depth of a step profile is its step's, on every shape's measure."""
    assert ls.local_band(0.0) == (ls.SHORTEST_MODE, ls.SHORTEST_MODE)
    assert ls.local_band(math.inf) == (ls.LONGEST_WAVENUMBER, ls.SHORTEST_MODE)
    assert ls.local_band(0.01) == (100.0, ls.SHORTEST_MODE)
    rho = np.linspace(0.0, 1.0, 20001)
    J = np.where(rho > 0.9, 5.0, 1.5)
    assert ls.layer_depth(rho, J, 1) == pytest.approx(0.1, rel=1e-3)
    assert ls.layer_depth(rho, J, 3) == pytest.approx((1 - 0.9**3) / 3, rel=1e-3)
    assert ls.layer_depth(rho, np.full_like(rho, 2.0), 3) == math.inf
