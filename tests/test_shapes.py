"""The 1-D shapes (sphere, long cylinder, bonded layer) and the membrane as a surface energy
(docs/model.md sections 5 and 11; docs/geometries.md).

References independent of the code under test: finite differences of the surface energies,
the equilibrium equations typed here from docs/model.md section 11, the exact roots (for
the late-time FEM state) and water conservation.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import central_diff, ref_mu_mix

import gelswell
from gelswell.cli import main
from gelswell.geometry.radial import shape_of
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, membrane
from gelswell.model.presets import preset

LAWS = ("paper", "thin-shell")
L0 = 1.02 ** (1 / 3)


def _coeffs(law, g_m=0.02, h_over_a=0.1):
    p = preset("free")
    c = cl.Coefficients.from_parameters(p)
    return cl.Coefficients(n=c.n, alpha=c.alpha, chi0=c.chi0, chi1=c.chi1, beta=c.beta,
                           delta=c.delta, g_m=g_m, h_over_a=h_over_a, law=law)


def shaped(name: str, shape: str, **values):
    return preset(name).with_values({"geometry.shape": shape, **values})


# ------------------------------------------------------------ surface energies ----
@pytest.mark.parametrize("law", LAWS)
def test_energy_is_symmetric_and_its_derivative_is_exact(law):
    c = _coeffs(law)
    for l1, l2 in [(1.1, 1.3), (1.6, 1.006), (2.5, 2.0)]:
        assert membrane.energy(l1, l2, c) == pytest.approx(membrane.energy(l2, l1, c), rel=1e-14)
        fd = central_diff(lambda x: membrane.energy(x, l2, c), l1, 1e-4)
        assert membrane.energy_dl1(l1, l2, c) == pytest.approx(fd, rel=1e-9)


@pytest.mark.parametrize("law", LAWS)
def test_first_variation_on_the_sphere_is_the_pressure_law(law):
    """d/dlambda of the energy at l1 = l2 = lambda is lambda^2 P_m (docs/model.md 5.2)."""
    c = _coeffs(law)
    for lam in (1.0066, 1.3, 1.56, 2.4):
        variation = central_diff(lambda x: membrane.energy(x, x, c), lam, 1e-4)
        assert variation == pytest.approx(lam**2 * membrane.pressure(lam, c), rel=1e-9)


def test_membrane_laws_typed_from_the_model():
    g, k = 0.02, 0.1
    c = _coeffs("paper", g, k)
    L = np.sqrt(1.3 * 1.1)
    assert membrane.energy(1.3, 1.1, c) == pytest.approx(2 * g * k * (L**5 / 5 + 1 / L))
    c = _coeffs("thin-shell", g, k)
    assert membrane.energy(1.3, 1.1, c) == pytest.approx(
        g * k / 2 * (1.3**2 + 1.1**2 + (1.3 * 1.1) ** -2 - 3))


# ----------------------------------------------------------------- equilibrium ----
def _residual_typed(shape, lam, p):
    """docs/model.md section 11, typed here."""
    m = p.material
    n = p.n
    J = {"sphere": lam**3, "cylinder": L0 * lam**2, "slab": L0**2 * lam}[shape]
    r = ref_mu_mix(J, m.alpha, m.chi0, m.chi1) + n * (lam**2 - 1) / J
    if p.membrane.present:
        c = cl.Coefficients.from_parameters(p)
        r += {"sphere": membrane.pressure(lam, c),
              "cylinder": membrane.energy_dl1(lam, L0, c) / (lam * L0)}[shape]
    return r


CASES = [("sphere", "free", {}), ("cylinder", "free", {}), ("slab", "free", {}),
         ("sphere", "membrane-2.24MPa", {"membrane.law": "thin-shell"}),
         ("cylinder", "membrane-2.24MPa", {}),
         ("cylinder", "membrane-2.24MPa", {"membrane.law": "thin-shell"})]


@pytest.mark.parametrize("shape,name,extra", CASES)
def test_root_solves_its_equation(shape, name, extra):
    p = shaped(name, shape, **extra)
    st = equilibrium.solve(p)
    assert st.shape == shape
    assert abs(_residual_typed(shape, st.stretch, p)) < 1e-12
    assert abs(st.residual) < 1e-12
    assert st.stretch > 1.0


def test_slab_substrate_stress_and_cylinder_axial_stress():
    p = shaped("free", "slab")
    st = equilibrium.solve(p)
    J, lam = st.J, st.stretch
    assert J == pytest.approx(L0**2 * lam, rel=1e-14)
    unit = p.material.stress_unit
    assert st.held_stress_Pa == pytest.approx(p.n * (L0**2 - lam**2) / J * unit, rel=1e-9)
    assert st.held_stress_Pa < 0            # the substrate holds the layer in compression
    assert st.surface_stress_Pa == 0.0      # sigma_zz = 0 on the free face
    cyl = equilibrium.solve(shaped("free", "cylinder"))
    assert cyl.J == pytest.approx(L0 * cyl.stretch**2, rel=1e-14)
    # held at the prepared axial stretch, the free cylinder swells more laterally than a
    # sphere, and pulls on its ends less than zero: compressive axial stress
    assert cyl.stretch > equilibrium.solve(preset("free")).stretch
    assert cyl.held_stress_Pa < 0


def test_coated_fibre_swells_less_than_the_bare_one():
    bare = equilibrium.solve(shaped("free", "cylinder")).stretch
    coated = {law: equilibrium.solve(shaped("membrane-2.24MPa", "cylinder", **{
        "membrane.law": law})) for law in LAWS}
    for st in coated.values():
        assert 1 < st.stretch < bare and st.surface_stress_Pa < 0
    # the thin-shell law thins as it stretches: it holds the fibre less
    assert coated["thin-shell"].stretch > coated["paper"].stretch


# -------------------------------------------------------------------- FEM runs ----
FEM_CASES = [("cylinder", "free", {}), ("slab", "free", {}),
             ("cylinder", "membrane-2.24MPa", {}),
             ("cylinder", "membrane-2.24MPa", {"membrane.law": "thin-shell"})]
COARSE = {"numerics.n_elements": 40, "numerics.stepping": "geometric", "numerics.n_steps": 120}


@pytest.fixture(scope="module", params=FEM_CASES, ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}")
def late_run(request):
    shape, name, extra = request.param
    p = shaped(name, shape, **extra, **COARSE)
    return p, gelswell.simulate(p, tau_end=3000.0)


@pytest.mark.slow
def test_late_time_fem_stretch_is_the_root(late_run):
    p, res = late_run
    root = gelswell.equilibrium_state(p).stretch
    assert res.final_stretch == pytest.approx(root, rel=1e-4)
    assert res.series["surface_stress_Pa"][-1] == pytest.approx(
        gelswell.equilibrium_state(p).surface_stress_Pa, rel=1e-3, abs=1.0)


def test_water_conservation_with_the_consistent_flux(late_run):
    p, res = late_run
    uptake, flux = res.series["water_uptake"], res.series["flux_integral"]
    assert np.max(np.abs(uptake - flux)) < 1e-10 * np.max(np.abs(uptake))
    shape = shape_of(p)
    np.testing.assert_allclose(res.series["mean_swelling_ratio"],
                               shape.volume_ratio(res.stretch), rtol=1e-12)


def test_profiles_are_named_by_the_shape(late_run):
    p, res = late_run
    shape = shape_of(p)
    for d in shape.directions:
        for f in (f"stretch_{d}", f"sigma_{d}_Pa", f"sigma_eff_{d}_Pa"):
            assert f in res.profiles
    assert res.coord_name == shape.coord_name
    held = {"cylinder": "stretch_z", "slab": "stretch_x"}[shape.name]
    np.testing.assert_allclose(res.profiles[held], L0, rtol=1e-14)
    # at the end the gel is homogeneous: the normal stress equals the face's everywhere
    s1 = res.profiles[f"sigma_{shape.directions[0]}_Pa"][-1]
    assert np.ptp(s1) < 1e-3 * p.material.stress_unit * p.n


def test_slab_run_warns_about_creasing(tmp_path, capsys):
    rc = main(["run", "--preset", "free", "--set", "geometry.shape=slab", "--hours", "0.2",
               "--quiet", "--out", str(tmp_path)])
    assert rc == 0
    err = capsys.readouterr().err
    assert "unstable by the linear analysis" in err and err.count("\n") == 1
    import json
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["shape"] == "slab" and len(summary["warnings"]) == 1


# ---------------------------------------------------------------- bad input ----
@pytest.mark.parametrize("args,words", [
    (["--set", "geometry.shape=cube"], "geometry.shape"),
    (["--preset", "membrane-2.24MPa", "--set", "geometry.shape=slab"], "flat membrane"),
    (["--set", "geometry.axial=held"], "geometry.axial"),
    (["--set", "geometry.shape=cylinder", "--set", "geometry.axial=free"], "geometry.axial"),
])
def test_bad_shape_input_is_one_sentence_exit_2(args, words, capsys, tmp_path):
    rc = main(["run", *args, "--quiet", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x").exists()
