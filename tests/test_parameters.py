"""Parameters: validation messages, TOML round trip, override order, presets."""
from __future__ import annotations

import dataclasses

import pytest

from gelswell.errors import ParameterError
from gelswell.model import parameters as P
from gelswell.model import presets
from gelswell.model.parameters import parse_set
from gelswell.model.presets import load, preset

#: (preset, key, value) triples that must be rejected, the value as a --set string.
#: The membrane values need a preset with a membrane (on "free" they are refused as ignored).
NON_POSITIVE = [
    ("free", "geometry.a"),
    ("membrane-2.24MPa", "membrane.h"),
    ("membrane-2.24MPa", "membrane.G_m"),
    ("free", "material.N"),
    ("free", "material.T"),
    ("free", "material.alpha"),
    ("free", "material.D0"),
]
BAD_VALUES = (
    [(pre, key, v) for pre, key in NON_POSITIVE for v in ("0", "-1", "-2.5e-3")]
    + [("membrane-2.24MPa", "membrane.h", "2e-3"),      # h = a
       ("membrane-2.24MPa", "membrane.h", "3e-3"),      # h > a
       ("free", "material.J0", "1.0"),
       ("free", "material.J0", "0.9"),
       ("free", "material.beta", "-0.5"),
       ("free", "material.delta", "-0.1"),
       ("free", "material.chi0", "abc"),
       ("free", "material.N", "nan"),
       ("free", "material.T", "inf"),
       ("free", "membrane.law", "rubber"),
       # accepted once, then a ZeroDivisionError: below the Newton tolerances (1e-10)
       ("free", "numerics.time_tol", "1e-300"),
       ("free", "numerics.time_tol", "5e-11"),
       ("free", "numerics.pressure", "weak")]
)


def _value_in(value: str, message: str) -> bool:
    """The message quotes the value as given or as the number it was read as."""
    try:
        as_number = repr(float(value))
    except ValueError:
        as_number = value
    return value in message or as_number in message


def _ids(cases):
    return [f"{pre}:{key}={v}" for pre, key, v in cases]


@pytest.mark.parametrize("pre,key,value", BAD_VALUES, ids=_ids(BAD_VALUES))
def test_bad_value_via_overrides(pre, key, value):
    with pytest.raises(ParameterError) as exc:
        load(pre, None, parse_set([f"{key}={value}"]))
    msg = str(exc.value)
    assert key in msg
    assert _value_in(value, msg), msg
    assert "\n" not in msg and msg.endswith(".")


@pytest.mark.parametrize("pre,key,value", BAD_VALUES, ids=_ids(BAD_VALUES))
def test_bad_value_via_toml_file(pre, key, value, tmp_path):
    sec, name = key.split(".")
    # numbers as TOML numbers (nan/inf are TOML floats too), the rest as TOML strings
    try:
        float(value)
        text = value
    except ValueError:
        text = f'"{value}"'
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[{sec}]\n{name} = {text}\n")
    with pytest.raises(ParameterError) as exc:
        load(pre, cfg)
    msg = str(exc.value)
    assert key in msg
    assert _value_in(value, msg), msg


@pytest.mark.parametrize("key,value", [("geometry.a", 0.0), ("geometry.a", -2e-3),
                                       ("material.N", 0.0), ("material.T", -298.0),
                                       ("material.alpha", 0.0), ("material.D0", -1e-11),
                                       ("material.J0", 1.0), ("material.J0", 0.9),
                                       ("material.beta", -1.0), ("material.delta", -0.1),
                                       ("membrane.G_m", 0.0), ("membrane.h", -1e-6)])
def test_bad_value_in_dataclasses(key, value):
    sec, name = key.split(".")
    cls = P.SECTIONS[sec]
    kwargs = {name: value}
    if sec == "membrane":
        kwargs["law"] = "paper"
    with pytest.raises(ParameterError) as exc:
        cls(**kwargs)
    assert key in str(exc.value) and repr(value) in str(exc.value)


def test_membrane_thicker_than_radius_in_dataclass():
    with pytest.raises(ParameterError, match=r"membrane\.h = 0\.003"):
        P.Parameters(membrane=P.Membrane(law="paper", h=3e-3))
    # without a membrane the thickness does not matter
    assert P.Parameters(geometry=P.Geometry(a=1e-4)).membrane.h == 250e-6


def test_parameter_error_is_value_error():
    assert issubclass(ParameterError, ValueError)


@pytest.mark.parametrize("key", ["material.chii", "foo.bar", "material", "numerics.steps"])
def test_unknown_key_via_set(key):
    with pytest.raises(ParameterError) as exc:
        parse_set([f"{key}=1"])
    assert repr(key) in str(exc.value)
    with pytest.raises(ParameterError) as exc:
        load("free", None, {key: 1})
    assert repr(key) in str(exc.value)


def test_unknown_key_in_file(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[material]\nchii = 0.5\n")
    with pytest.raises(ParameterError, match=r"'material\.chii'"):
        load("free", cfg)


def test_unknown_section_in_file(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[foo]\nbar = 1\n")
    with pytest.raises(ParameterError) as exc:
        load("free", cfg)
    assert "foo" in str(exc.value) and str(cfg) in str(exc.value)


def test_missing_and_invalid_toml_file(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load("free", tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[material\nchi0 = \n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load("free", bad)


def test_non_number_in_file(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[material]\nchi0 = "abc"\n')
    with pytest.raises(ParameterError, match=r"material\.chi0 = 'abc'"):
        load("free", cfg)


def test_non_number_via_set():
    with pytest.raises(ParameterError, match=r"material\.chi0 = 'abc'"):
        load("free", None, parse_set(["material.chi0=abc"]))


def test_set_without_equals_sign():
    with pytest.raises(ParameterError, match="KEY=VALUE"):
        parse_set(["material.chi0"])


def test_non_integer_for_integer_field():
    with pytest.raises(ParameterError, match=r"numerics\.n_elements = '12\.5'"):
        load("free", None, {"numerics.n_elements": "12.5"})
    assert load("free", None, {"numerics.n_elements": "64"}).numerics.n_elements == 64


def test_unknown_preset():
    with pytest.raises(ParameterError, match="'bad'") as exc:
        preset("bad")
    for name in presets.PRESETS:
        assert name in str(exc.value)


def test_unknown_membrane_law():
    with pytest.raises(ParameterError, match=r"membrane\.law = 'rubber'"):
        load("membrane-2.24MPa", None, {"membrane.law": "rubber"})


def test_membrane_value_on_free_preset_is_refused():
    """Setting G_m without a membrane would be silently ignored: refused instead."""
    with pytest.raises(ParameterError, match=r"membrane\.G_m"):
        load("free", None, {"membrane.G_m": "1e6"})
    p = load("free", None, {"membrane.G_m": "1e6", "membrane.law": "thin-shell"})
    assert p.membrane.G_m == 1e6 and p.membrane.law == "thin-shell"


# -------------------------------------------------------------- round trip ----
@pytest.mark.parametrize("name", presets.PRESETS)
def test_toml_round_trip(name, tmp_path):
    p = preset(name)
    f = tmp_path / "params.toml"
    f.write_text(p.to_toml())
    q = load(None, f)
    assert dataclasses.replace(q, name=p.name) == p
    assert q.to_dict() | {"name": p.name} == p.to_dict()
    assert q.key() == p.key()


def test_toml_round_trip_of_non_default_values(tmp_path):
    p = preset("membrane-1.14MPa").with_values(
        {"material.chi0": 0.5013, "numerics.n_elements": 37, "numerics.time_scale": "physical",
         "membrane.law": "thin-shell", "material.D0": 1.234567890123e-11})
    f = tmp_path / "p.toml"
    f.write_text(p.to_toml())
    q = load(None, f)
    assert q.key() == p.key()
    assert q.material.D0 == 1.234567890123e-11
    assert isinstance(q.numerics.n_elements, int)


def test_override_order_preset_then_config_then_set(tmp_path):
    cfg = tmp_path / "over.toml"
    cfg.write_text("[membrane]\nG_m = 1.0e6\n\n[material]\nchi0 = 0.5\nalpha = 250\n")
    p = load("membrane-2.24MPa", cfg, parse_set(["membrane.G_m=3e6", "material.alpha=260"]))
    assert p.membrane.law == "paper"            # from the preset
    assert p.membrane.G_m == 3e6                # --set beats the config
    assert p.material.alpha == 260.0            # --set beats the config
    assert p.material.chi0 == 0.5               # config beats the preset
    assert p.material.chi1 == 0.04              # untouched default
    q = load("membrane-2.24MPa", cfg)
    assert q.membrane.G_m == 1e6                # config beats the preset
    assert preset("membrane-2.24MPa").membrane.G_m == 2.24e6
    assert p.name == "membrane-2.24MPa+over"


# ----------------------------------------------------------------- presets ----
def test_preset_names():
    assert set(presets.PRESETS) == {
        "free", "membrane-1.14MPa", "membrane-2.24MPa", "free-constant-chi",
        "membrane-1.14MPa-constant-chi", "membrane-2.24MPa-constant-chi"}
    assert len(presets.PRESETS) == 6
    assert presets.PAPER_CASES == ("free", "membrane-1.14MPa", "membrane-2.24MPa")


def test_paper_values_in_presets():
    """docs/model.md section 2."""
    p = preset("free")
    m = p.material
    assert (m.T, m.Omega, m.alpha, m.chi0, m.chi1, m.beta, m.D0, m.J0, m.delta) == (
        298.0, 2.99e-29, 300.0, 0.49, 0.04, 1.5, 5.76e-11, 1.02, 0.1)
    assert p.geometry.a == 2e-3
    assert p.membrane.law == "none" and p.g_m == 0.0
    # N from G = N k T / J^(1/3), G = 23.89 kPa at J = 32
    assert m.N == pytest.approx(23.89e3 * 32 ** (1 / 3) / (P.K_B * 298.0), rel=1e-3)
    assert p.n == pytest.approx(5.5e-4, rel=0.01)
    for name, G in (("membrane-1.14MPa", 1.14e6), ("membrane-2.24MPa", 2.24e6)):
        q = preset(name)
        assert q.membrane.law == "paper" and q.membrane.G_m == G and q.membrane.h == 250e-6
        assert q.g_m == pytest.approx(G * 2.99e-29 / (P.K_B * 298.0), rel=1e-14)
        assert q.h_over_a == pytest.approx(0.125, rel=1e-14)


@pytest.mark.parametrize("base", ["free", "membrane-1.14MPa", "membrane-2.24MPa"])
def test_constant_chi_variants(base):
    p = preset(base)
    q = preset(f"{base}-constant-chi")
    assert q.material.chi1 == 0.0 and q.material.alpha == 220.0
    # everything else unchanged
    changed = {k for k, v in q.to_dict().items() if p.to_dict()[k] != v}
    assert changed == {"name", "material.chi1", "material.alpha"}
