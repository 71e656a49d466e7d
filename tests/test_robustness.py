"""Classes of hostile input (docs/robustness.md, "Classes of failure"): for each class its
example and at least one other case, answered by one sentence and the documented exit
status, before any computation where the input is bad, and by a give-up (exit 3, outputs
kept) where a run cannot progress."""
from __future__ import annotations

import pytest
from conftest import one_sentence, run_cli

import gelswell
from gelswell.errors import OutputError, ParameterError


# ---- accepted values that crash: refused with the key and the allowed range ----
@pytest.mark.parametrize("argv, words", [
    (["equilibrium", "--set", "material.beta=250"], "material.beta = 250.0 is not allowed: it "
                                                    "must lie in [0, 20]"),
    (["run", "--solver", "fd", "--set", "geometry.a=1e-300"], "the time unit a^2/D = 0.0 s"),
    (["run", "--solver", "fd", "--set", "numerics.max_step_ratio=1e-300"],
     "must lie in [1e-6, 10]"),
    (["run", "--solver", "fd", "--set", "numerics.n_profiles=100000"], "at most 1000"),
])
def test_values_that_crashed_are_refused(argv, words, capsys, tmp_path):
    rc, _, err = run_cli(argv + ["--out", tmp_path / "o"] if argv[0] == "run" else argv, capsys)
    assert rc == 2 and words in one_sentence(err)
    assert not (tmp_path / "o").exists()


# ---- runs that end wrong or never end ----
@pytest.mark.parametrize("key", ["numerics.snes_atol=1e10", "numerics.snes_rtol=0.5"])
def test_tolerances_that_accept_no_solution_are_refused(key, capsys, tmp_path):
    """snes_atol = 1e10 used to end 'complete' at the initial stretch 1.0066 (root 3.1886)."""
    rc, _, err = run_cli(["run", "--hours", "1e9", "--set", key, "--out", tmp_path / "o"],
                         capsys)
    assert rc == 2 and "would end complete and wrong" in one_sentence(err)


@pytest.mark.slow
def test_a_crawling_run_gives_up(capsys, tmp_path):
    """material.J0 = 1.0001 used to run for ever, every step halved once and then accepted
    (tau advancing by 1.5e-13 per step); it now gives up after 100 such steps in a row:
    exit 3, one sentence, the outputs kept (7 s here)."""
    out = tmp_path / "o"
    rc, _, err = run_cli(["run", "--set", "material.J0=1.0001", "--no-fields", "--out", out],
                         capsys)
    assert rc == 3 and "100 steps in a row each needed a halving" in one_sentence(err)
    res = gelswell.SwellingResult.load(out)
    assert not res.complete and res.tau.size > 100


# ---- --resume silently ignored options ----
@pytest.mark.parametrize("extra, name", [(["--preset", "membrane-2.24MPa"], "--preset"),
                                         (["--no-fields"], "--no-fields"),
                                         (["--hours", "3"], "--hours")])
def test_resume_refuses_options_it_would_ignore(extra, name, capsys, tmp_path):
    rc, _, err = run_cli(["run", "--resume", tmp_path, *extra], capsys)
    assert rc == 2
    words = one_sentence(err)
    assert "--resume continues a run with its own parameters" in words and name in words


# ---- the Python API: a wrong argument is a gelswell error with one sentence ----
def test_the_api_refuses_a_wrong_argument():
    with pytest.raises(ParameterError, match=r"gelswell.preset\('free'\)"):
        gelswell.simulate("free", hours=0.5)
    with pytest.raises(ParameterError, match="takes a gelswell.Parameters"):
        gelswell.equilibrium_state(None)
    with pytest.raises(ParameterError, match="has no option 'n_point'"):
        gelswell.simulate(gelswell.preset("free"), solver="fd", n_point=50)
    with pytest.raises(OutputError, match="takes the folder of a run"):
        gelswell.SwellingResult.load(3)


# ---- output paths ----
@pytest.mark.parametrize("argv", [["run", "--out", ""], ["run", "--solver", "fd", "--out", " "],
                                  ["sweep", "--param", "material.chi0", "--values", "0.5",
                                   "--out", ""],
                                  ["paper", "--out", ""]])
def test_an_empty_output_folder_is_refused(argv, capsys):
    """--out '' used to be taken as no --out (and wrote into results/free)."""
    rc, _, err = run_cli(argv, capsys)
    assert rc == 2 and "--out '' is not allowed" in one_sentence(err)
