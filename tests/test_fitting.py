"""gelswell.studies.fit and gelswell.cli.fit: fitting the model to measured swelling curves
(``gelswell fit``).

The truth is known: synthetic curves are made here from the model at the paper's
parameters (chi0 = 0.49, chi1 = 0.04, D0 = 5.76e-11 m^2/s) with 1 % multiplicative noise
and fixed seeds, and the fit starts elsewhere (chi0 = 0.5, chi1 = 0, D0 = 1e-10).
Checked against independent things: the truth, the scatter of the estimates over noise
seeds, the library's own equilibrium and time unit, exact D0 time-scale invariance.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gelswell.api import simulate
from gelswell.cli import main
from gelswell.cli.fit import data_arg
from gelswell.errors import ParameterError
from gelswell.model import equilibrium, timescale
from gelswell.model.presets import PAPER_CASES, PRESETS, load, preset
from gelswell.studies import fit as F

TIMES_H = np.concatenate([[0.0, 1 / 6, 2 / 6, 0.5, 2 / 3, 5 / 6, 1.0, 1.5, 2.0, 2.5, 3.0],
                          np.arange(4.0, 21.0)])
KEYS = ("material.chi0", "material.chi1", "material.D0")
TRUTH = {"material.chi0": 0.49, "material.chi1": 0.04, "material.D0": 5.76e-11}
START = {"material.chi0": 0.5, "material.chi1": 0.0, "material.D0": 1e-10}
#: A coarse FD solver for the fits that are repeated (about 0.25 s a solve); the synthetic data
#: of those fits are made with the same solver, so there is no model error.
FD = {"n_points": 24, "n_steps": 50}


#: FEM on a lighter mesh than the default (120 cells, 240 steps) for the test's speed.
FEM_NUMERICS = {"numerics.n_elements": 80, "numerics.stepping": "geometric",
                "numerics.n_steps": 160}


def paper_curves(noise, seed, cases=PAPER_CASES, solver="fem", options=None):
    """Synthetic curves of the paper's cases at the truth (the presets' values)."""
    out = []
    for i, name in enumerate(cases):
        truth = preset(name).with_values(FEM_NUMERICS if solver == "fem" else {})
        assert {k: truth.to_dict()[k] for k in KEYS} == TRUTH
        out.append(F.synthetic_curve(truth, TIMES_H * 3600, noise=noise, seed=1000 * seed + i,
                                     solver=solver, solver_options=options, name=name,
                                     case=F.membrane_section(name)))
    return out


def start_params():
    return preset("free").with_values(START)


# ------------------------------------------------------------ building blocks ----
def test_fast_equilibrium_and_time_unit_equal_the_library_ones():
    for name in PRESETS:
        for scale in ("paper", "physical"):
            p = preset(name).with_values({"numerics.time_scale": scale})
            assert F.equilibrium_stretch(p) == pytest.approx(equilibrium.solve(p).stretch,
                                                             rel=1e-14)
            assert F.seconds_per_tau(p) == pytest.approx(timescale.time_unit_s(p), rel=1e-12)


def test_D0_is_a_pure_time_scale():
    """The claim the kinetic stage relies on: lambda(tau) does not depend on D0, and the time
    unit is proportional to 1/D0 under both time scales."""
    p = preset("membrane-2.24MPa")
    q = p.with_values({"material.D0": 2.3e-11})
    a = simulate(p, solver="fd", tau_end=8.0, **FD)
    b = simulate(q, solver="fd", tau_end=8.0, **FD)
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_allclose(a.stretch, b.stretch, rtol=0, atol=1e-13)
    for scale in ("paper", "physical"):
        ps, qs = (x.with_values({"numerics.time_scale": scale}) for x in (p, q))
        assert timescale.time_unit_s(qs) * 2.3e-11 == pytest.approx(
            timescale.time_unit_s(ps) * 5.76e-11, rel=1e-13)


# ------------------------------------------------------------------ recovery ----
@pytest.fixture(scope="module")
def paper_fit():  # about 20 s
    """The three paper cases, FEM, 1 % noise, staged fit of chi0, chi1, D0."""
    curves = paper_curves(0.01, seed=7)
    return F.fit(curves, start_params().with_values(FEM_NUMERICS), KEYS, with_start=False)


@pytest.mark.slow
def test_recovery_of_the_three_paper_cases_within_two_stderr(paper_fit):
    res = paper_fit
    assert res.estimator == "staged" and res.solver == "fem"
    assert res.n_points == 3 * (TIMES_H.size - 1) and res.n_params == 3
    for k in KEYS:
        assert abs(res.values[k] - TRUTH[k]) < 2 * res.stderr[k], (k, res.values[k])
        assert res.stderr[k] < 0.25 * abs(TRUTH[k])     # and the errors are informative
    # the residual RMS estimates the 1 % noise
    assert 0.007 < res.residual_rms < 0.013
    # the constrained curves are not at their plateau at 20 h (about 98.5 %), and it is said
    comp = {c.name: c.completion for c in res.curves}
    assert comp["free"] > 0.999 and 0.97 < comp["membrane-2.24MPa"] < 0.995
    assert any("membrane-2.24MPa" in n and "%" in n for n in res.notes)
    assert not res.warnings


def test_fit_json_structure_and_toml_round_trip(paper_fit, tmp_path):
    out = paper_fit.save(tmp_path / "fit", plot=True)
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["fit.json", "fit.png", "fitted.toml", "free.toml",
                            "membrane-1.14MPa.toml", "membrane-2.24MPa.toml"])
    d = json.loads((out / "fit.json").read_text())
    for k in KEYS:
        assert set(d["parameters"][k]) >= {"value", "stderr", "start", "bounds"}
        assert d["parameters"][k]["value"] == paper_fit.values[k]
    corr = np.array(d["correlation"])
    assert corr.shape == (3, 3)
    np.testing.assert_allclose(np.diag(corr), 1.0)
    np.testing.assert_allclose(corr, corr.T)
    assert d["residual_norm"] == pytest.approx(math.sqrt(d["rss"]))
    assert d["n_points"] == 81 and d["degrees_of_freedom"] == 78
    assert [c["name"] for c in d["curves"]] == list(PAPER_CASES)
    # the shared fitted values: load(config=fitted.toml) gives them (on any preset)
    for pname in ("free", "membrane-2.24MPa"):
        p = load(pname, out / "fitted.toml")
        for k in KEYS:
            assert p.to_dict()[k] == paper_fit.values[k]
    # each curve's complete parameters round-trip through `gelswell run --config`
    for c in paper_fit.curves:
        p = load(None, out / f"{c.name}.toml")
        want = c.params.to_dict()
        got = p.to_dict()
        want.pop("name"), got.pop("name")
        assert got == want
        assert p.membrane.law == ("none" if c.name == "free" else "paper")


# ------------------------------------------------------ standard errors (FD) ----
@pytest.mark.slow
def test_reported_stderr_match_the_scatter_over_noise_seeds():
    """Eight seeds, free + 2.24 MPa, staged fit of chi0, chi1, D0 (the coarse FD solver for
    both the data and the fits).

    With K = 8 independent estimates the sample standard deviation s of each parameter obeys
    (K - 1) s^2 / sigma^2 ~ chi^2(7), so s / sigma lies in [0.38, 1.70] with 99 % probability:
    that interval is the tolerance on (empirical std) / (mean reported stderr).  A Jacobian of
    the plateau stage alone, or the kinetics alone, would be off by more than that.  The mean
    of the estimates must be within 3 standard errors of the mean (sigma / sqrt(K)) of the
    truth.
    """
    cases = ("free", "membrane-2.24MPa")
    est, se = [], []
    for seed in range(8):
        res = F.fit(paper_curves(0.01, seed, cases, "fd", FD), start_params(), KEYS,
                    solver="fd", solver_options=FD, with_start=False)
        assert res.estimator == "staged"
        est.append([res.values[k] for k in KEYS])
        se.append([res.stderr[k] for k in KEYS])
    est, se = np.array(est), np.array(se)
    truth = np.array([TRUTH[k] for k in KEYS])
    ratio = est.std(axis=0, ddof=1) / se.mean(axis=0)
    assert np.all((ratio > 0.38) & (ratio < 1.70)), ratio
    assert np.all(np.abs(est.mean(axis=0) - truth) < 3 * se.mean(axis=0) / math.sqrt(8))
    # the reported errors barely depend on the seed (they describe the design, not luck)
    assert np.all(se.std(axis=0) < 0.25 * se.mean(axis=0))


def test_noise_free_curves_are_recovered_exactly_by_the_refinement():
    curves = paper_curves(0.0, 0, ("free", "membrane-2.24MPa"), "fd", FD)
    res = F.fit(curves, start_params(), KEYS, solver="fd", solver_options=FD, refine=True,
                with_start=False)
    assert res.estimator == "refined"
    for k in KEYS:
        assert res.values[k] == pytest.approx(TRUTH[k], rel=1e-6)
    assert res.residual_norm < 1e-7


def test_a_single_free_curve_cannot_separate_chi0_and_chi1():
    curves = paper_curves(0.01, 3, ("free",), "fd", FD)
    res = F.fit(curves, start_params(), ("material.chi0", "material.chi1"), solver="fd",
                solver_options=FD, with_start=False)
    assert res.estimator == "refined"         # one plateau, two final-state keys
    assert abs(res.correlation[0, 1]) > F.CORRELATION_WARNING
    text = " ".join(res.warnings)
    assert "cannot determine the 2 final-state parameters" in text
    assert "not separately determined" in text


@pytest.mark.slow
def test_keys_the_data_cannot_separate_at_all_get_no_stderr():
    """Eq. 21 holds G_m and h only as the product G_m h: the Jacobian is singular."""
    curves = paper_curves(0.01, 4, ("membrane-2.24MPa",), "fd", FD)
    res = F.fit(curves, preset("membrane-2.24MPa"), "membrane.G_m,membrane.h", solver="fd",
                solver_options=FD, with_start=False)
    assert all(math.isnan(res.stderr[k]) for k in res.keys)
    assert any("singular" in w for w in res.warnings)
    assert res.to_dict()["parameters"]["membrane.h"]["stderr"] is None   # null in fit.json
    prod = res.values["membrane.G_m"] * res.values["membrane.h"]
    assert prod == pytest.approx(2.24e6 * 250e-6, rel=0.1)     # what the data do determine
    assert res.bounds["membrane.h"][1] == 1e-3                 # capped at a / 2


def test_a_key_of_one_curve_only_and_shared_keys_that_start_apart(tmp_path):
    curves = paper_curves(0.01, 6, ("membrane-1.14MPa", "membrane-2.24MPa"), "fd", FD)
    with pytest.raises(ParameterError, match="start from different values.*membrane.G_m@"):
        F.fit(curves, preset("free"), "membrane.G_m", solver="fd", solver_options=FD)
    res = F.fit(curves, preset("free").with_values({"material.D0": 1e-10}),
                "membrane.G_m@membrane-1.14MPa,material.D0", solver="fd", solver_options=FD,
                with_start=False)
    k = "membrane.G_m@membrane-1.14MPa"
    assert abs(res.values[k] - 1.14e6) < 3 * res.stderr[k]
    assert res.curve_params["membrane-2.24MPa"].membrane.G_m == 2.24e6     # untouched
    assert res.curve_params["membrane-1.14MPa"].membrane.G_m == res.values[k]
    out = res.save(tmp_path / "fit", plot=False)
    assert load("membrane-2.24MPa", out / "fitted.toml").membrane.G_m == 2.24e6
    assert load(None, out / "membrane-1.14MPa.toml").membrane.G_m == res.values[k]
    assert "fitted per case" in (out / "fitted.toml").read_text()


# --------------------------------------------------------------- reading data ----
def write(path, text):
    path.write_text(text)
    return path


def test_read_curve_units_case_comments_and_references(tmp_path):
    f = write(tmp_path / "coated.csv",
              "# measured on bead 3; free text is ignored\n"
              "# preset = membrane-2.24MPa\n"
              "# membrane.h = 2e-4\n"
              "# name = bead3\n"
              "time_min;diameter_mm;note\n"
              "0;4.04;start\n30;4.5;x\n120;5.0;\n")
    c = F.read_curve(f)
    assert c.name == "bead3" and c.size_column == "diameter_mm" and c.reference == "first"
    np.testing.assert_allclose(c.time_s, [0, 1800, 7200])
    assert c.case == {"membrane.law": "paper", "membrane.G_m": 2.24e6, "membrane.h": 2e-4}
    np.testing.assert_allclose(c.measured_ratio(), [1, 4.5 / 4.04, 5 / 4.04])
    assert list(c.fitted_mask) == [False, True, True]
    # the arguments win: a preset argument replaces the file's membrane settings
    c2 = F.read_curve(f, preset="free", reference="dry", name="x")
    assert c2.case == {"membrane.law": "none"} and c2.name == "x"
    np.testing.assert_allclose(c2.measured_ratio(a=2e-3), np.array([4.04, 4.5, 5.0]) / 4.0)
    assert c2.fitted_mask.all()
    # FILE:SPEC on the command line
    path, spec = data_arg(f"{f}:membrane-1.14MPa,membrane.h=3e-4,name=b")
    assert path == str(f) and spec["preset"] == "membrane-1.14MPa"
    assert spec["keys"] == {"membrane.h": 3e-4} and spec["name"] == "b"


def test_the_three_size_conventions_give_the_same_fit(tmp_path):
    """d/d0 (d0 at t = 0), diameters in mm relative to the first row, and diameters in mm
    relative to the dry diameter 2a are the same data: the same D0 comes out."""
    c = paper_curves(0.01, 5, ("membrane-2.24MPa",), "fd", FD)[0]
    lam0 = 1.02 ** (1 / 3)
    rows = list(zip((c.time_s / 3600).tolist(), c.size.tolist()))  # floats: repr as in numpy 1
    head = "# preset = membrane-2.24MPa\n"
    f_ratio = write(tmp_path / "r.csv", head + "time_h,diameter_ratio\n"
                    + "".join(f"{t!r},{y!r}\n" for t, y in rows))
    f_first = write(tmp_path / "m.csv", head + "time_h,diameter_mm\n"
                    + "".join(f"{t!r},{4.1 * y!r}\n" for t, y in rows))
    f_dry = write(tmp_path / "d.csv", head + "# reference = dry\ntime_h,diameter_mm\n"
                  + "".join(f"{t!r},{4.0 * lam0 * y!r}\n" for t, y in rows))
    fits = [F.fit([F.read_curve(f)], preset("free"), "material.D0", solver="fd",
                  solver_options=FD, with_start=False) for f in (f_ratio, f_first, f_dry)]
    D0 = [r.values["material.D0"] for r in fits]
    assert D0[1] == pytest.approx(D0[0], rel=1e-9) and D0[2] == pytest.approx(D0[0], rel=1e-9)
    assert [r.n_points for r in fits] == [c.time_s.size - 1] * 2 + [c.time_s.size]
    assert abs(D0[0] - TRUTH["material.D0"]) < 3 * fits[0].stderr["material.D0"]


#: bad input -> (file text or None, extra CLI args, words the one-sentence message contains)
GOOD = "time_h,diameter_ratio\n0,1\n1,1.3\n2,1.5\n4,1.55\n"
BAD = {
    "missing time column": ("t,diameter_ratio\n0,1\n1,1.2\n", [], ["no time column",
                                                                   "time_s, time_min, time_h"]),
    "missing size column": ("time_h,d\n0,1\n1,1.2\n", [], ["no size column", "diameter_ratio"]),
    "two time columns": ("time_s,time_h,diameter_ratio\n0,0,1\n", [], ["several time columns"]),
    "text in a number": ("time_h,diameter_ratio\n0,1\n1,abc\n", [],
                         ["line 3", "column diameter_ratio", "'abc' is not a number"]),
    "empty field": ("time_h,diameter_ratio\n0,1\n,1.2\n", [], ["line 3", "column time_h",
                                                                "empty"]),
    "negative time": ("time_h,diameter_ratio\n-1,1\n1,1.2\n", [], ["line 2", "negative"]),
    "unsorted times": ("time_h,diameter_ratio\n0,1\n2,1.3\n1,1.2\n", [],
                       ["line 4", "comes after 2", "must not decrease"]),
    "ratio below 1": ("time_h,diameter_ratio\n0,1\n1,0.97\n", [],
                      ["line 3", "0.97 is below 1"]),
    "wrong field count": ("time_h,diameter_ratio\n0,1\n1,1.2,7\n", [], ["line 3", "3 fields"]),
    "no data rows": ("time_h,diameter_ratio\n", [], ["no data rows"]),
    "only t = 0": ("time_h,diameter_ratio\n0,1\n", [], ["nothing to fit"]),
    "empty file": ("", [], ["no header line"]),
    "unknown preset in the file": ("# preset = membrane-9MPa\n" + GOOD, [],
                                   ["line 1", "unknown preset 'membrane-9MPa'"]),
    "misspelt key in the file": ("# membrane.Gm = 2e6\n" + GOOD, [],
                                 ["line 1", "unknown parameter key 'membrane.Gm'"]),
    "fewer points than parameters": ("time_h,diameter_ratio\n0,1\n1,1.3\n2,1.5\n",
                                     ["--fit", "material.chi0,material.chi1"],
                                     ["2 fitted data points cannot determine 2 parameters"]),
    "unknown parameter": (GOOD, ["--fit", "material.chi2"],
                          ["unknown parameter key 'material.chi2'"]),
    "parameter that cannot be fitted": (GOOD, ["--fit", "numerics.n_steps"],
                                        ["numerics.n_steps cannot be fitted"]),
    "membrane key without a membrane": (GOOD, ["--fit", "membrane.G_m"],
                                        ["applies to no curve"]),
    "missing file": (None, [], ["does not exist"]),
}


def _api(case, tmp_path):
    text, extra, _ = BAD[case]
    f = tmp_path / "data.csv"
    if text is not None:
        write(f, text)
    keys = extra[1] if extra else "material.D0"
    F.fit([F.read_curve(f)], preset("free"), keys, solver="fd", solver_options=FD,
          with_start=False)


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_clear_sentence_from_the_api(case, tmp_path):
    with pytest.raises(ParameterError) as exc:
        _api(case, tmp_path)
    msg = str(exc.value)
    for word in BAD[case][2]:
        assert word in msg, (case, msg)
    assert "\n" not in msg and msg.endswith(".")


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_gives_exit_2_one_line_and_no_files(case, tmp_path, capsys):
    text, extra, words = BAD[case]
    f = tmp_path / "data.csv"
    if text is not None:
        write(f, text)
    out = tmp_path / "out"
    args = ["fit", str(f), "--solver", "fd", "--out", str(out), "--quiet"]
    args += extra if extra else ["--fit", "material.D0"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gelswell fit: error: "), err
    for word in words:
        assert word in err[0]
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".fit-tmp")]


def test_a_model_that_fails_during_the_fit_gives_exit_3_and_no_files(tmp_path, capsys):
    out = tmp_path / "out"
    f = write(tmp_path / "d.csv", GOOD)
    rc = main(["fit", str(f), "--fit", "material.D0", "--solver", "fd", "--solver-option",
               "newton_max_it=1", "--out", str(out), "--quiet"])
    assert rc == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gelswell fit: the fd solver failed")
    assert "material.D0 = 5.76e-11" in err[0] and "is kept" not in err[0]
    assert not out.exists()


def test_cli_fit_of_the_demo_curve_writes_every_output(tmp_path, capsys):
    from pathlib import Path
    demo = Path(__file__).resolve().parents[1] / "demos" / "data" / "free.csv"
    out = tmp_path / "fit"
    rc = main(["fit", f"{demo}:name=bare", "--fit", "material.D0", "--solver", "fd",
               "--solver-option", "n_points=30", "--solver-option", "n_steps=60",
               "--bounds", "material.D0=1e-12:1e-9", "--out", str(out), "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "material.D0" in text and "outputs in" in text
    assert sorted(p.name for p in out.iterdir()) == ["bare.toml", "fit.json", "fit.png",
                                                     "fitted.toml"]
    d = json.loads((out / "fit.json").read_text())
    D0 = d["parameters"]["material.D0"]
    assert abs(D0["value"] - 5.76e-11) < 3 * D0["stderr"]
    assert D0["bounds"] == [1e-12, 1e-9]
    assert d["curves"][0]["case"] == {"membrane.law": "none"}
    assert load(None, out / "fitted.toml").material.D0 == D0["value"]
