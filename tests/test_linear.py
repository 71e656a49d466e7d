"""Tanaka-Fillmore linear model (gelswell.reduced.tanaka_fillmore): series, eigen-expansion,
numerical solver; its fit (gelswell.studies.tf_fit) and CLI (gelswell.cli.linear).

References are independent of the code under test where possible: the free series is
summed directly here (many terms), the eigenvalue equation is solved here by a sign scan,
and the convergence orders are measured against the series.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import spherical_jn

from gelswell.cli import build_parser, main
from gelswell.cli import linear as linear_cli
from gelswell.errors import ParameterError
from gelswell.reduced import tanaka_fillmore as L
from gelswell.reduced.tanaka_fillmore import series as S
from gelswell.results import SwellingResult, read_history_csv
from gelswell.studies.tf_fit import fit_tf


def direct_series(tau, n_terms=200_000):
    """(6/pi^2) sum n^-2 exp(-n^2 pi^2 tau), summed term by term (tau not too small)."""
    n = np.arange(1, n_terms + 1, dtype=float)[:, None]
    return 6 / math.pi**2 * np.sum(np.exp(-n**2 * math.pi**2 * np.atleast_1d(tau)[None, :])
                                   / n**2, axis=0)


def fraction_left(res: SwellingResult, p: L.TFParameters) -> np.ndarray:
    """(a(t) - a)/(a0 - a) of a result."""
    radius = res.stretch * p.initial_radius
    return (radius - p.final_radius) / (p.initial_radius - p.final_radius)


# ------------------------------------------------------------------- series ----
def test_series_short_and_long_time_forms_agree_and_match_direct_sum():
    tau = np.linspace(0.002, 0.3, 150)
    x = math.pi**2 * tau
    np.testing.assert_allclose(L.free_series_fraction(x), direct_series(tau), rtol=0, atol=2e-15)
    old = S.SHORT_TIME_TAU
    try:
        S.SHORT_TIME_TAU = 10.0
        short = L.free_series_fraction(x)
        S.SHORT_TIME_TAU = 0.0
        long_ = L.free_series_fraction(x)
    finally:
        S.SHORT_TIME_TAU = old
    assert np.max(np.abs(short - long_)) < 1e-14
    assert L.free_series_fraction(np.array([0.0]))[0] == 1.0
    # short-time limit: 1 - fraction ~ 6 sqrt(tau/pi) - 3 tau (Crank eq. 6.20, ierfc terms nil)
    t = np.array([1e-12, 1e-8, 1e-5])
    np.testing.assert_allclose(1 - L.free_series_fraction(math.pi**2 * t),
                               6 * np.sqrt(t / math.pi) - 3 * t, rtol=1e-12, atol=1e-15)


def test_series_rejects_negative_time():
    with pytest.raises(ParameterError):
        L.free_series_fraction(np.array([-1.0]))


# -------------------------------------------------------------------- modes ----
@pytest.mark.parametrize("beta", [-2.5, -1.0, 0.5, 3.0, 40.0])
def test_mode_roots_match_a_sign_scan(beta):
    def g(x):
        return x * spherical_jn(0, x) + beta * spherical_jn(1, x)
    xs = np.linspace(1e-4, 12 * math.pi, 40_000)
    gv = g(xs)
    idx = np.nonzero(np.sign(gv[:-1]) * np.sign(gv[1:]) < 0)[0]
    scan = np.array([brentq(g, xs[i], xs[i + 1], xtol=1e-14) for i in idx])[:10]
    np.testing.assert_allclose(L.mode_roots(beta, 10), scan, rtol=1e-12)


@pytest.mark.parametrize("beta", [-2.0, 0.0, 1.5, 12.0])
def test_modes_start_at_minus_one_and_reduce_to_the_series(beta):
    m = L.surface_modes(beta)
    assert abs(m(np.array([0.0]))[0] + 1) < 1e-9
    # early times: the surface uptake of a half space, with the surface jump of theta
    # from -3 to beta (so the free rate times (3 + beta)/3)
    tau = np.array([1e-11, 1e-10])
    np.testing.assert_allclose(m(tau) + 1, (3 + beta) / 3 * 6 * np.sqrt(tau / math.pi),
                               rtol=1e-3)
    if beta == 0.0:
        tau = np.geomspace(1e-10, 2.0, 50)
        np.testing.assert_allclose(m(tau), -L.free_series_fraction(math.pi**2 * tau),
                                   rtol=0, atol=2e-13)


# --------------------------------------------------------- numerical solver ----
CHECK_TAU = np.array([1e-3, 1e-2, 0.05, 0.1, 0.3, 1.0])


def test_numerical_matches_series_free_shear_free():
    p = L.TFParameters(2e-3, 3.2e-3, 1e-9)
    t = CHECK_TAU * p.seconds_per_tau
    res = L.solve_tf(p, times_s=t)
    idx = np.searchsorted(res.time_s, t)
    assert np.array_equal(res.time_s[idx], t)
    num = fraction_left(res, p)[idx]
    exact = L.free_series_fraction(t / p.tau_TF)
    assert np.max(np.abs(num - exact)) < 1e-6, np.abs(num - exact)
    # and in the stretch itself, through the public helper
    np.testing.assert_allclose(res.stretch[idx], L.free_series_stretch(t, 2e-3, 3.2e-3, 1e-9),
                               rtol=0, atol=1e-6)
    # output contract
    assert res.solver == "linear" and res.stretch[0] == 1.0
    np.testing.assert_allclose(res.water_uptake, res.stretch**3 - 1)
    np.testing.assert_array_equal(res.flux_integral, res.water_uptake)
    np.testing.assert_allclose(res.tau, 1e-9 * res.time_s / 3.2e-3**2, rtol=1e-12)
    assert abs(res.final_stretch - 1.6) < 2e-6 * 0.6       # default end: ~1e-6 of the change


@pytest.mark.parametrize("kind, levels", [("time", (400, 800, 1600)), ("space", (50, 100, 200))])
def test_observed_order_is_two(kind, levels):
    st = L.convergence_study(kind, levels)
    assert all(e > 0 for e in st["errors"])
    for order in st["orders"]:
        assert abs(order - 2.0) <= 0.3, st


@pytest.mark.parametrize("shear_ratio, membrane_ratio", [(0.5, 0.0), (0.0, 2.0), (0.2, 5.0)])
def test_numerical_matches_eigen_expansion(shear_ratio, membrane_ratio):
    p = L.TFParameters(2e-3, 3e-3, 5e-10, shear_ratio=shear_ratio, membrane_ratio=membrane_ratio)
    num = L.solve_tf(p)
    ref = L.solve_tf(p, method="modes")
    np.testing.assert_array_equal(num.tau, ref.tau)
    late = num.tau >= 1e-3
    dv = np.abs(num.stretch - ref.stretch)[late] * p.initial_radius / p.delta_a0
    assert dv.max() < 1e-6


def test_shear_slows_swelling_and_vanishing_shear_recovers_the_series():
    a0, a, D = 2e-3, 3e-3, 1e-9
    devs = []
    for s in (1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.0):
        p = L.TFParameters(a0, a, D, shear_ratio=s)
        res = L.solve_tf(p, tau_end=1.5)
        left = fraction_left(res, p)
        series = L.free_series_fraction(res.time_s / p.tau_TF)
        if s > 0:   # slower: more of the change is left at every time
            assert np.all(left[1:] > series[1:] - 1e-6)
        late = res.tau >= 1e-3
        devs.append(float(np.max(np.abs(left - series)[late])))
    assert all(d1 > d2 for d1, d2 in zip(devs, devs[1:])), devs
    assert devs[0] > 0.05 and devs[-1] < 1e-6, devs


def test_only_beta_matters():
    """Shear and membrane enter only through beta: equal beta, equal kinetics."""
    X = 1.5
    s = 0.25
    e = L.membrane_ratio_of(0.7, s, X)
    p1 = L.TFParameters(2e-3, 3e-3, 1e-9, shear_ratio=s, membrane_ratio=e)
    p2 = L.TFParameters(2e-3, 3e-3, 1e-9, membrane_ratio=0.7 / X)
    assert abs(p1.beta - 0.7) < 1e-14 and abs(p2.beta - 0.7) < 1e-14
    np.testing.assert_allclose(L.solve_tf(p1).stretch, L.solve_tf(p2).stretch, rtol=0,
                               atol=1e-14)


def test_surface_stress():
    K, Em = 2e5, 6e5
    p = L.TFParameters.from_moduli(2e-3, 3e-3, 1e-9, bulk_modulus=K, membrane_modulus=Em)
    res = L.solve_tf(p)
    assert res.surface_stress_Pa[0] == 0.0                        # membrane unstretched
    assert res.surface_stress_Pa[-1] == pytest.approx(-Em * 1e-3 / 2e-3, rel=1e-5)
    # compression builds up (up to the round-off-level wiggles of Crank-Nicolson)
    assert np.all(np.diff(res.surface_stress_Pa) <= 1e-8 * Em)
    assert np.all(np.isnan(L.solve_tf(L.TFParameters(2e-3, 3e-3, 1e-9, membrane_ratio=3.0))
                           .surface_stress_Pa))                    # no K in Pa: unknown
    assert np.all(L.solve_tf(L.TFParameters(2e-3, 3e-3, 1e-9)).surface_stress_Pa == 0.0)


def test_bad_parameters_raise_parameter_error():
    for args in [(3e-3, 2e-3, 1e-9), (2e-3, 2e-3, 1e-9), (2e-3, 3e-3, 0.0), (-1.0, 3e-3, 1e-9),
                 (2e-3, 3e-3, float("nan"))]:
        with pytest.raises(ParameterError):
            L.TFParameters(*args)
    with pytest.raises(ParameterError):
        L.TFParameters(2e-3, 3e-3, 1e-9, shear_ratio=-0.1)


# -------------------------------------------------------------------- fitting ----
T_DATA = np.concatenate([[0.0], np.geomspace(10.0, 20 * 3600.0, 120)])


def synthetic(p: L.TFParameters) -> np.ndarray:
    """Noise-free stretch at T_DATA from the numerical solver (independent of the fit model)."""
    res = L.solve_tf(p, times_s=T_DATA, t_end=T_DATA[-1])
    return res.stretch[np.searchsorted(res.time_s, T_DATA)]


def _check_seeds(p, constrained, seeds):
    clean = synthetic(p)
    D, se_D, e, se_e = [], [], [], []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        obs = clean * (1 + 0.01 * rng.standard_normal(clean.size))
        f = fit_tf(T_DATA, obs, p.initial_radius, p.final_radius, constrained=constrained)
        assert f.success
        # within 3 reported standard errors, every seed
        assert abs(f.D - p.D) < 3 * f.D_stderr, (seed, f.D, f.D_stderr)
        D.append(f.D)
        se_D.append(f.D_stderr)
        if constrained:
            assert abs(f.membrane_ratio - p.membrane_ratio) < 3 * f.membrane_ratio_stderr, \
                (seed, f.membrane_ratio, f.membrane_ratio_stderr)
            e.append(f.membrane_ratio)
            se_e.append(f.membrane_ratio_stderr)
        # s^2 estimates the noise variance (1 % in ln stretch)
        assert 0.7e-4 < f.s2 < 1.4e-4
    # consistency: the scatter over seeds matches the reported standard errors
    ratio = np.std(D, ddof=1) / np.mean(se_D)
    assert 0.5 < ratio < 2.0, ratio
    if constrained:
        ratio = np.std(e, ddof=1) / np.mean(se_e)
        assert 0.5 < ratio < 2.0, ratio


def test_fit_free_recovers_D_within_its_standard_error():
    _check_seeds(L.TFParameters(2e-3, 3.2e-3, 1e-9), False, range(12))


@pytest.mark.slow
def test_fit_constrained_recovers_D_and_membrane_within_their_standard_errors():
    _check_seeds(L.TFParameters(2e-3, 3.12e-3, 4.5e-10, membrane_ratio=2.0), True, range(12))


def test_fit_of_noise_free_history_is_exact_and_default_radii():
    p = L.TFParameters(2e-3, 3.12e-3, 4.5e-10, membrane_ratio=2.0)
    lam = synthetic(p)
    f = fit_tf(T_DATA, lam, 2e-3, 3.12e-3, constrained=True)
    assert f.D == pytest.approx(p.D, rel=1e-4)
    assert f.membrane_ratio == pytest.approx(2.0, rel=1e-4)
    assert f.residual_norm < 1e-5
    # no radii: initial 1 (stretch units), final the last stretch; D in a0^2/s
    g = fit_tf(T_DATA, lam, constrained=True)
    assert g.initial_radius == 1.0 and g.final_radius == lam[-1]
    assert g.D * 2e-3**2 == pytest.approx(p.D, rel=1e-3)
    # the fitted history is a SwellingResult at the data times
    h = f.history()
    assert h.solver == "linear" and np.all(np.isin(T_DATA, h.time_s))


def test_fit_rejects_bad_series():
    t = np.array([0.0, 10.0, 20.0, 30.0])
    lam = np.array([1.0, 1.1, 1.2, 1.25])
    for tt, ll in [(t[::-1], lam), (t - 15, lam), (t, lam[::-1]), (t[:2], lam[:2]),
                   (t, np.array([1.0, np.nan, 1.2, 1.25]))]:
        with pytest.raises(ParameterError):
            fit_tf(tt, ll)


# ------------------------------------------------------------------------ CLI ----
def test_linear_command_is_registered():

    parser = build_parser()
    args = parser.parse_args(["linear", "--initial-radius", "1e-3", "--final-radius", "2e-3",
                              "--D", "1e-9"])
    assert args.func is linear_cli.cmd_linear


def test_cli_simulate_then_fit_round_trip(tmp_path, capsys):
    out = tmp_path / "sim"
    rc = main(["linear", "--initial-radius", "2e-3", "--final-radius", "3.12e-3", "--D",
               "4.5e-10", "--bulk-modulus", "1e5", "--membrane-modulus", "2e5", "--out", str(out)])
    assert rc == 0
    res = SwellingResult.load(out)
    assert res.solver == "linear"
    assert res.surface_stress_Pa[-1] == pytest.approx(-2e5 * 1.12 / 2.0, rel=1e-5)
    cols = read_history_csv(out / "history.csv")
    assert {"time_s", "stretch"} <= set(cols)
    capsys.readouterr()
    fit_dir = tmp_path / "fit"
    rc = main(["linear", "--fit", str(out / "history.csv"), "--constrained", "--bulk-modulus",
               "1e5", "--out", str(fit_dir)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "m^2/s" in text and "E_m" in text
    d = json.loads((fit_dir / "fit.json").read_text())
    # radii from the stretch and the reference radius in summary.json
    assert d["initial_radius"] == pytest.approx(2e-3)
    assert d["D"] == pytest.approx(4.5e-10, rel=1e-4)
    assert d["membrane_modulus_Pa"] == pytest.approx(2e5, rel=1e-3)


def _bad_csv(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


BAD = {
    "swelling": ["--initial-radius", "3e-3", "--final-radius", "2e-3", "--D", "1e-9"],
    "negative D": ["--initial-radius", "2e-3", "--final-radius", "3e-3", "--D", "-1e-9"],
    "zero D": ["--initial-radius", "2e-3", "--final-radius", "3e-3", "--D", "0"],
    "zero radius": ["--initial-radius", "0", "--final-radius", "3e-3", "--D", "1e-9"],
    "text D": ["--initial-radius", "2e-3", "--final-radius", "3e-3", "--D", "fast"],
    "missing D": ["--initial-radius", "2e-3", "--final-radius", "3e-3"],
    "Pa without K": ["--initial-radius", "2e-3", "--final-radius", "3e-3", "--D", "1e-9",
                     "--membrane-modulus", "1e6"],
    "no file": ["--fit", "no/such/history.csv"],
}
BAD_FILES = {
    "no time_s column": "time,stretch\n0,1\n10,1.1\n20,1.2\n30,1.3\n",
    "no stretch column": "time_s,radius\n0,1\n10,1.1\n20,1.2\n30,1.3\n",
    "text in a number": "time_s,stretch\n0,1\n10,1.1\n20,about 1.2\n30,1.3\n",
    "unsorted times": "time_s,stretch\n0,1\n20,1.1\n10,1.2\n30,1.3\n",
    "negative time": "time_s,stretch\n-5,1\n10,1.1\n20,1.2\n30,1.3\n",
    "shrinking": "time_s,stretch\n0,1\n10,0.95\n20,0.9\n30,0.85\n",
    "ragged row": "time_s,stretch\n0,1\n10\n20,1.2\n30,1.3\n",
    "empty": "# nothing\n",
}


def _assert_one_sentence(rc, capsys):
    err = capsys.readouterr().err
    assert rc == 2
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("gelswell linear: error:") and lines[0].rstrip().endswith(".")


@pytest.mark.parametrize("case", list(BAD))
def test_cli_bad_input_one_sentence_exit_2(case, capsys):
    try:
        rc = main(["linear", *BAD[case]])
    except SystemExit as exc:       # argparse usage errors (text D) exit through _Parser
        rc = exc.code
    _assert_one_sentence(rc, capsys)


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_cli_bad_file_one_sentence_exit_2(case, tmp_path, capsys):
    f = _bad_csv(tmp_path, "data.csv", BAD_FILES[case])
    _assert_one_sentence(main(["linear", "--fit", f]), capsys)


def test_cli_fit_user_file_without_radii(tmp_path, capsys):
    p = L.TFParameters(1.0, 1.4, 1e-4)
    t = np.linspace(0, 3e4, 40)
    lam = L.free_series_stretch(t, 1.0, 1.4, 1e-4)
    rows = "\n".join(f"{a},{b},sample-A" for a, b in zip(t, lam))
    f = _bad_csv(tmp_path, "user.csv", "# my measurement\ntime_s,stretch,label\n" + rows + "\n")
    assert main(["linear", "--fit", f]) == 0
    out = capsys.readouterr().out
    assert "a0^2/s" in out
    d_line = [ln for ln in out.splitlines() if ln.strip().startswith("D ")][0]
    assert float(d_line.split("=")[1].split()[0]) == pytest.approx(p.D, rel=1e-6)
