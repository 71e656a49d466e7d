"""The command line: equilibrium/presets output, --help, and bad input (one sentence, status 2)."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import run_cli

from gelswell.model import equilibrium
from gelswell.model.presets import PRESETS, preset

JSON_KEYS = ("stretch", "J", "fluid_fraction", "surface_stress_Pa", "D_inf_m2_s")


def assert_one_sentence_error(rc, out, err, *must_name):
    assert rc == 2, (rc, err)
    assert "Traceback" not in err and "Traceback" not in out
    assert err.endswith("\n") and err.count("\n") == 1, repr(err)
    line = err.strip()
    assert line.endswith("."), line
    # one sentence: no sentence break (". Capital") inside the line
    assert not re.search(r"[.!?]\s+[A-Z]", line), line
    for word in must_name:
        assert word in line, (word, line)


# ----------------------------------------------------------- equilibrium ----
@pytest.mark.parametrize("name", PRESETS)
def test_equilibrium_json_matches_solve(name, capsys):
    rc, out, err = run_cli(["equilibrium", "--preset", name, "--json"], capsys)
    assert rc == 0 and err == ""
    d = json.loads(out)
    st = equilibrium.solve(preset(name))
    for key in JSON_KEYS:
        assert key in d
        assert d[key] == getattr(st, key), key  # JSON floats round-trip exactly


def test_equilibrium_json_with_set_and_config(capsys, tmp_path):
    cfg = tmp_path / "soft.toml"
    cfg.write_text("[membrane]\nlaw = \"thin-shell\"\nG_m = 5.0e5\n")
    rc, out, _ = run_cli(["equilibrium", "--preset", "membrane-2.24MPa", "--config", str(cfg),
                          "--set", "material.chi0=0.5", "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    p = preset("membrane-2.24MPa").with_values(
        {"membrane.law": "thin-shell", "membrane.G_m": 5e5, "material.chi0": 0.5})
    assert d["stretch"] == equilibrium.solve(p).stretch


@pytest.mark.parametrize("name", ["free", "membrane-2.24MPa"])
def test_equilibrium_table_contains_stretch(name, capsys):
    rc, out, err = run_cli(["equilibrium", "--preset", name], capsys)
    assert rc == 0 and err == ""
    st = equilibrium.solve(preset(name))
    assert f"{st.stretch:.6f}" in out
    assert name in out
    assert "stretch" in out


def test_default_preset_is_free(capsys):
    rc, out, _ = run_cli(["equilibrium", "--json"], capsys)
    assert rc == 0
    assert json.loads(out)["stretch"] == equilibrium.solve(preset("free")).stretch


def test_presets_prints_all_six(capsys):
    rc, out, err = run_cli(["presets"], capsys)
    assert rc == 0 and err == ""
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:] if line.strip()}
    assert set(rows) == set(PRESETS) and len(PRESETS) == 6
    for name in PRESETS:
        st = equilibrium.solve(preset(name))
        assert float(rows[name][1]) == pytest.approx(st.stretch, abs=6e-6)
        assert float(rows[name][2]) == pytest.approx(st.J, abs=6e-5)


# ----------------------------------------------------------------- --help ----
@pytest.mark.parametrize("command,expect", [
    ([], ["equilibrium", "presets", "run"]),
    (["equilibrium"], ["--preset", "--config", "--set", "--json"]),
    (["presets"], ["presets"]),
    (["run"], ["--preset", "--solver", "--hours", "--time-scale", "--out"]),
])
def test_help(command, expect, capsys):
    rc, out, err = run_cli(command + ["--help"], capsys)
    assert rc == 0
    assert out.startswith("usage:")
    for word in expect:
        assert word in out


# ------------------------------------------------------------- bad input ----
#: (preset, KEY=VALUE, words the error line must contain)
BAD_SETS = [
    ("free", "geometry.a=0", ["geometry.a", "0.0"]),
    ("free", "geometry.a=-1e-3", ["geometry.a", "-0.001"]),
    ("membrane-2.24MPa", "membrane.h=0", ["membrane.h", "0.0"]),
    ("membrane-2.24MPa", "membrane.h=-1e-6", ["membrane.h", "-1e-06"]),
    ("membrane-2.24MPa", "membrane.G_m=0", ["membrane.G_m", "0.0"]),
    ("membrane-2.24MPa", "membrane.G_m=-2e6", ["membrane.G_m", "-2000000.0"]),
    ("free", "material.N=0", ["material.N", "0.0"]),
    ("free", "material.N=-1e25", ["material.N", "-1e+25"]),
    ("free", "material.T=0", ["material.T", "0.0"]),
    ("free", "material.T=-298", ["material.T", "-298.0"]),
    ("free", "material.alpha=0", ["material.alpha", "0.0"]),
    ("free", "material.alpha=-300", ["material.alpha", "-300.0"]),
    ("free", "material.D0=0", ["material.D0", "0.0"]),
    ("free", "material.D0=-5e-11", ["material.D0", "-5e-11"]),
    ("membrane-2.24MPa", "membrane.h=2e-3", ["membrane.h", "0.002"]),
    ("membrane-2.24MPa", "membrane.h=5e-3", ["membrane.h", "0.005"]),
    ("free", "material.J0=1.0", ["material.J0", "1.0"]),
    ("free", "material.J0=0.9", ["material.J0", "0.9"]),
    ("free", "material.beta=-1", ["material.beta", "-1.0"]),
    ("free", "material.delta=-0.1", ["material.delta", "-0.1"]),
    ("free", "material.chii=0.5", ["material.chii"]),
    ("free", "foo.bar=1", ["foo.bar"]),
    ("free", "material.chi0=abc", ["material.chi0", "abc"]),
    ("membrane-2.24MPa", "membrane.law=rubber", ["membrane.law", "rubber"]),
    ("free", "membrane.G_m=1e6", ["membrane.G_m"]),  # would be ignored without a membrane
    ("free", "material.chi0", ["material.chi0", "KEY=VALUE"]),
]


@pytest.mark.parametrize("pre,item,words", BAD_SETS, ids=[b[1] for b in BAD_SETS])
def test_bad_set(pre, item, words, capsys):
    rc, out, err = run_cli(["equilibrium", "--preset", pre, "--set", item], capsys)
    assert_one_sentence_error(rc, out, err, *words)
    assert out == ""


#: (preset, TOML text, words the error line must contain)
BAD_FILES = [
    ("free", "[geometry]\na = 0.0\n", ["geometry.a", "0.0"]),
    ("membrane-2.24MPa", "[membrane]\nh = -1e-6\n", ["membrane.h", "-1e-06"]),
    ("membrane-2.24MPa", "[membrane]\nG_m = 0\n", ["membrane.G_m", "0"]),
    ("free", "[material]\nN = -1.0\n", ["material.N", "-1.0"]),
    ("free", "[material]\nT = 0\n", ["material.T", "0"]),
    ("free", "[material]\nalpha = -300\n", ["material.alpha", "-300"]),
    ("free", "[material]\nD0 = 0.0\n", ["material.D0", "0.0"]),
    ("membrane-2.24MPa", "[membrane]\nh = 2.0e-3\n", ["membrane.h", "0.002"]),
    ("free", "[material]\nJ0 = 1.0\n", ["material.J0", "1.0"]),
    ("free", "[material]\nJ0 = 0.9\n", ["material.J0", "0.9"]),
    ("free", "[material]\nbeta = -1.5\n", ["material.beta", "-1.5"]),
    ("free", "[material]\ndelta = -0.1\n", ["material.delta", "-0.1"]),
    ("free", "[material]\nchii = 0.5\n", ["material.chii"]),
    ("free", "[foo]\nbar = 1\n", ["foo"]),
    ("free", "[material]\nchi0 = \"abc\"\n", ["material.chi0", "abc"]),
    ("free", "[membrane]\nlaw = \"rubber\"\n", ["membrane.law", "rubber"]),
    ("free", "[material\nchi0 = 0.5\n", ["not valid TOML"]),
]


@pytest.mark.parametrize("pre,text,words", BAD_FILES, ids=[str(i) for i in range(len(BAD_FILES))])
def test_bad_config_file(pre, text, words, capsys, tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    rc, out, err = run_cli(["equilibrium", "--preset", pre, "--config", str(cfg)], capsys)
    assert_one_sentence_error(rc, out, err, *words)


def test_missing_config_file(capsys, tmp_path):
    missing = tmp_path / "nope.toml"
    rc, out, err = run_cli(["equilibrium", "--config", str(missing)], capsys)
    assert_one_sentence_error(rc, out, err, str(missing), "does not exist")


def test_bad_preset(capsys):
    rc, out, err = run_cli(["equilibrium", "--preset", "bad"], capsys)
    assert_one_sentence_error(rc, out, err, "preset", "'bad'", "membrane-2.24MPa")


def test_bad_input_to_run_is_reported_before_any_work(capsys, tmp_path):
    rc, out, err = run_cli(["run", "--preset", "free", "--set", "material.N=0", "--quiet",
                            "--out", str(tmp_path / "out")], capsys)
    assert_one_sentence_error(rc, out, err, "material.N", "0.0")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv", [["equilibrium", "--bogus"], [], ["nosuchcommand"],
                                  ["run", "--solver", "xyz"], ["run", "--hours", "abc"]])
def test_usage_errors(argv, capsys):
    rc, out, err = run_cli(argv, capsys)
    assert_one_sentence_error(rc, out, err, "--help")


# ------------------------------------------------------------- console script ----
@pytest.mark.slow
def test_console_script_subprocess():
    script = Path(sys.executable).with_name("gelswell")
    if not script.exists():
        pytest.skip(f"no console script next to {sys.executable} (run `make setup`)")
    ok = subprocess.run([str(script), "equilibrium", "--preset", "membrane-2.24MPa", "--json"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    d = json.loads(ok.stdout)
    st = equilibrium.solve(preset("membrane-2.24MPa"))
    for key in JSON_KEYS:
        assert d[key] == getattr(st, key)
    bad = subprocess.run([str(script), "equilibrium", "--set", "material.J0=0.9"],
                         capture_output=True, text=True, timeout=120)
    assert_one_sentence_error(bad.returncode, bad.stdout, bad.stderr, "material.J0", "0.9")
