"""The surface stretch ratio r = lambda_n / min(in-plane stretches) of 1-D runs and its
windows above the creasing and Biot thresholds (gelswell.model.stability,
docs/stability.md), against independent references:

* the windows of a series whose crossings are known exactly;
* r = 1 in the stress-free initial state, and r -> 1 in the final state of a free sphere
  (homogeneous), r -> lambda/l0 of the slab's root for a bonded layer;
* just after immersion the bath face is held laterally by the dry core: its r is the
  laterally constrained (slab) state's, lambda_slab / l0 (the exact root of the slab);
* the column against the profiles' stretches at the bath;
* FEM against FD: the ends of the windows.
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import one_sentence, run_cli

import gelswell
from gelswell.model import equilibrium, stability
from gelswell.model.presets import preset
from gelswell.results import SwellingResult


def test_windows_of_a_known_series():
    t = np.linspace(0.0, 10.0, 101)
    r = 3.0 - np.abs(t - 5.0) * 0.4          # above 2.4 for |t - 5| < 1.5: [3.5, 6.5]
    (w,) = stability.windows(t, r, 2.4)
    assert w == pytest.approx([3.5, 6.5], abs=1e-12)
    r2 = np.where(t < 2.0, 5.0, 1.0)          # above from the start, a step down at t = 2
    (w2,) = stability.windows(t, r2, 2.4)
    assert w2[0] == 0.0 and 1.9 < w2[1] < 2.0
    assert stability.windows(t, 2.0 + t, 2.4)[0][1] is None   # still above at the end
    assert stability.windows(t, np.ones_like(t), 2.4) == []


@pytest.fixture(scope="module")
def free_fd():
    return gelswell.simulate(preset("free"), solver="fd", hours=20)


def test_ratio_starts_at_one_and_ends_at_one_for_the_free_sphere(free_fd):
    r = free_fd.series["surface_stretch_ratio"]
    assert r[0] == pytest.approx(1.0, abs=1e-14)
    assert abs(r[-1] - 1.0) < 2e-3


def test_early_ratio_is_the_laterally_held_surface(free_fd):
    """At t = 0+ the bath face swells at the hoop stretch l0 of the dry core: free, its ratio
    is the bonded layer's final one, lambda_slab / l0 (the slab's exact root)."""
    p = preset("free")
    l0 = p.material.J0 ** (1.0 / 3.0)
    slab = equilibrium.solve(p.with_values({"geometry.shape": "slab"})).stretch
    r = free_fd.series["surface_stretch_ratio"]
    assert np.max(r) == pytest.approx(slab / l0, rel=2e-3)
    assert equilibrium.jump_surface_ratio(p) == pytest.approx(slab / l0, rel=1e-12)


@pytest.mark.parametrize("case,J0", [("membrane-2.24MPa", 1.02), ("membrane-1.14MPa", 1.02),
                                     ("membrane-2.24MPa", 2.0), ("free", 7.0)])
def test_jump_ratio_is_the_runs_largest(case, J0):
    """equilibrium.jump_surface_ratio (the surface layer held at l0 under the membrane's
    pressure at l0, an algebraic root) against the largest ratio of the FD run: 2e-3."""
    p = preset(case).with_values({"material.J0": J0})
    r = gelswell.simulate(p, solver="fd", hours=2, n_points=100).series["surface_stretch_ratio"]
    assert np.max(r) == pytest.approx(equilibrium.jump_surface_ratio(p), rel=2e-3)


def test_column_is_the_profiles_ratio_at_the_bath(free_fd):
    res = free_fd
    idx = [int(np.argmin(np.abs(res.tau - t))) for t in res.profile_tau]
    r = res.series["surface_stretch_ratio"][idx]
    pr = res.profiles["stretch_r"][:, -1] / res.profiles["stretch_t"][:, -1]
    np.testing.assert_allclose(r, pr, rtol=1e-12)


def test_summary_windows(free_fd):
    s = free_fd.summary()["surface_stability"]
    assert s["crease_threshold"] == 2.4 and s["biot_threshold"] == 3.383
    (crease,), (biot,) = s["crease_windows_h"], s["biot_windows_h"]
    assert crease[0] < biot[0] < biot[1] < crease[1] < 1.0
    assert s["max_surface_stretch_ratio"] > 5


def test_the_bonded_layer_stays_above():
    """The slab's surface never relaxes: r ends at lambda/l0 of its root, above 2.4."""
    p = preset("free").with_values({"geometry.shape": "slab"})
    res = gelswell.simulate(p, solver="fd", hours=2000, n_points=60)
    l0 = p.material.J0 ** (1.0 / 3.0)
    lam = equilibrium.solve(p).stretch
    r = res.series["surface_stretch_ratio"]
    assert r[-1] == pytest.approx(lam / l0, rel=1e-4)
    assert res.summary()["surface_stability"]["crease_windows_h"][0][1] is None


@pytest.mark.parametrize("N_Omega,chi0", [(1e-3, 0.64), (1e-3, 0.2), (1e-2, 0.3),
                                           (1e-2, 0.6), (None, None)])
def test_the_bonded_layers_warning_is_the_analysis_verdict(N_Omega, chi0):
    """The slab's warning that its swollen state creases comes from the drained short-wave
    criterion of that state, so it agrees with the linear analysis of the run's last
    stored profile (studies.stability.analyse, an independent discretisation of the layer,
    its least margin over 30 modes): stable at N Omega = 1e-3, chi0 = 0.64 (J = 2.95, where a
    fixed J = 2.5 warned), unstable at chi0 = 0.2 (J = 7.3), and at the paper's gel."""
    from gelswell.studies.stability import analyse
    values = {"geometry.shape": "slab", "numerics.n_profiles": 2}
    if N_Omega is not None:
        values.update({"material.N": N_Omega / 2.99e-29, "material.chi0": chi0,
                       "material.chi1": 0.0})
    res = gelswell.simulate(preset("free").with_values(values), hours=2000)
    last = float(np.min(analyse(res).margin["drained"][-1]))
    warned = any("unstable by the linear analysis" in w for w in res.warnings)
    assert abs(last) > 0.05             # the cases are clear of the threshold
    assert warned == (last < 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["free", "membrane-2.24MPa"])
def test_fem_and_fd_windows_agree(case):
    """The window ends (where the surface relaxes below each threshold) of the FEM and the
    FD run agree to 1 % (measured: 0.2 %)."""
    fem = gelswell.simulate(preset(case), solver="fem", hours=20)
    fd = gelswell.simulate(preset(case), solver="fd", hours=20)
    for key in ("crease_windows_h", "biot_windows_h"):
        (a,), (b,) = (r.summary()["surface_stability"][key] for r in (fem, fd))
        assert a[1] == pytest.approx(b[1], rel=1e-2)


def test_on_instability_is_for_mesh_runs(tmp_path, capsys):
    rc, _, err = run_cli(["run", "--solver", "fd", "--hours", "1", "--out", tmp_path / "r",
                          "--set", "numerics.on_instability=warn"], capsys)
    assert rc == 2 and "applies to mesh runs" in one_sentence(err)
    rc, _, err = run_cli(["run", "--set", "numerics.on_instability=maybe"], capsys)
    assert rc == 2 and "choose 'stop'" in one_sentence(err)


AXI = ["--set", "geometry.shape=axisymmetric", "--set",
       "geometry.mesh=sphere-axisymmetric-coarse", "--no-fields"]


@pytest.mark.parametrize("values,words", [
    # bare: the creasing threshold
    (["--preset", "free"], "stretch ratio 5.85, beyond the creasing threshold 2.4"),
    # the rule of a covered bath: a 1 Pa membrane does not hold the surface
    (["--preset", "free", "--set", "membrane.law=paper", "--set", "membrane.G_m=1"],
     "stretch ratio 5.85, unstable under the membrane (local margin -0.97"),
    # surface_rule = crease: the creasing threshold on the covered bath too
    (["--preset", "membrane-2.24MPa", "--set", "numerics.surface_rule=crease"],
     "stretch ratio 5.76, beyond the creasing threshold 2.4"),
])
def test_a_jump_beyond_the_threshold_is_refused_up_front(tmp_path, capsys, values, words):
    """A mesh run whose bath jumps beyond 2.4 (the exact t = 0+ ratio) into an unstable
    surface is refused before any computation, with its reason: a bare surface creases; a
    membrane-covered one is unstable by its local rule.  (One that its rule calls stable
    runs: the next tests.)"""
    rc, _, err = run_cli(["run", *values, "--out", tmp_path / "r", *AXI], capsys)
    assert rc == 2
    assert words in one_sentence(err)
    assert not (tmp_path / "r" / "history.csv").exists()


def test_the_surface_rule_is_a_mesh_option(tmp_path, capsys):
    rc, _, err = run_cli(["run", "--preset", "free", "--set", "numerics.surface_rule=crease",
                          "--out", tmp_path / "r"], capsys)
    assert rc == 2 and "numerics.surface_rule = 'crease' applies to mesh runs" in err
    rc, _, err = run_cli(["run", "--preset", "free", "--set", "numerics.surface_rule=x",
                          "--out", tmp_path / "r"], capsys)
    assert rc == 2 and "choose 'auto'" in one_sentence(err)


@pytest.mark.slow
def test_the_paper_bead_runs_on_a_mesh_by_default(tmp_path, capsys):
    """The paper's 2.24 MPa bead from J0 = 1.02, jump and all, on the coarse axisymmetric
    mesh with the default numerics: its surface ratio passes the bare creasing threshold,
    but the membrane-covered bath's local rule finds it stable, and it runs to 20 h.  It
    follows the 1-D sphere (an independent discretisation) within the coarse mesh's
    error, 1.4e-2 at 0.05 h (docs/meshes.md), and within 1e-4 at 20 h.  With surface_rule =
    crease the same jump is refused up front, and with a ramp that run stops (exit 3) where
    its surface ratio passes 2.4."""
    rc, _, _ = run_cli(["run", "--preset", "membrane-2.24MPa", "--quiet", "--out",
                        tmp_path / "r", *AXI], capsys)
    assert rc == 0
    s = SwellingResult.load(tmp_path / "r")
    assert s.complete and s.stats["surface_stretch_ratio_max"]["value"] > 2.4
    least = s.stats["surface_margin_min"]
    assert least["value"] > 0.5 and least["limit"] in ("drained", "undrained")
    ref = gelswell.simulate(gelswell.preset("membrane-2.24MPa"), hours=20)
    t = s.time_s / 3600.0
    late = t >= 0.05
    gap = np.abs(s.series["stretch"][late]
                 - np.interp(t[late], ref.time_s / 3600.0, ref.series["stretch"]))
    assert gap.max() < 2e-2
    assert abs(s.series["stretch"][-1] - ref.series["stretch"][-1]) < 1e-4
    crease = ["--set", "numerics.surface_rule=crease"]
    rc, _, err = run_cli(["run", "--preset", "membrane-2.24MPa", *crease, "--out",
                          tmp_path / "c", *AXI], capsys)
    assert rc == 2 and "beyond the creasing threshold 2.4" in one_sentence(err)
    rc, _, err = run_cli(["run", "--preset", "membrane-2.24MPa", *crease, "--set",
                          "numerics.bath_ramp=0.01", "--quiet", "--out", tmp_path / "d",
                          *AXI], capsys)
    assert rc == 3 and "beyond the creasing threshold 2.4" in one_sentence(err)


@pytest.mark.slow
def test_a_ramped_mesh_run_below_the_threshold_runs(tmp_path, capsys):
    """The same gel with its bath ramped over tau_r = 0.01 stays below 2.4 on the coarse
    axisymmetric mesh (largest 2.22) and runs to the end."""
    rc, _, _ = run_cli(["run", "--preset", "membrane-2.24MPa", "--set", "material.J0=1.6",
                        "--set", "numerics.bath_ramp=0.01", "--hours", "1", "--quiet",
                        "--out", tmp_path / "r", *AXI], capsys)
    assert rc == 0
    s = SwellingResult.load(tmp_path / "r")
    r = s.series["surface_stretch_ratio"]
    assert r[0] == pytest.approx(1.0, abs=1e-6) and 1.5 < np.max(r) < 2.4


@pytest.mark.slow
def test_a_mesh_run_that_crosses_stops_there(tmp_path, capsys):
    """The near-dry free gel with a fast ramp (tau_r = 0.01) on the coarse axisymmetric mesh
    (unstable from the first instants by the analysis): its bath cells average the thin
    swollen layer's ratio down (below 2.4), and before this rule the run ended in a Newton
    failure at 1.3e-3 h.  Its face in equilibrium with the bath crosses 2.4 at the ramp's end;
    the run stops at that step with exit 3 and one sentence naming the time, the place and
    the ratio (the jump's 5.85, the face held near l0, to 3 %), and its outputs are kept."""
    out = tmp_path / "r"
    rc, _, err = run_cli(["run", "--preset", "free", "--set", "numerics.bath_ramp=0.01",
                          "--hours", "15", "--out", out, "--quiet", *AXI], capsys)
    assert rc == 3
    words = one_sentence(err)
    assert "surface stretch ratio reached" in words and "beyond the creasing threshold 2.4" \
        in words and " h at (" in words and "its face in equilibrium with the bath" in words
    ratio = float(re.search(r"ratio reached ([0-9.]+)", words).group(1))
    jump = equilibrium.jump_surface_ratio(preset("free"))
    assert ratio == pytest.approx(jump, rel=3e-2)
    res = SwellingResult.load(out)
    assert not res.complete
    assert np.all(res.series["surface_stretch_ratio"] <= 2.4)     # the mesh's averaged one
    printed = re.search(r"at t = ([0-9.eE+-]+) h", words)
    assert printed and float(printed.group(1)) == pytest.approx(res.time_h[-1], rel=1e-5)
    assert res.time_h[-1] < 2e-3


def test_cli_reports_the_windows(tmp_path, capsys):
    rc, out, _ = run_cli(["run", "--solver", "fd", "--hours", "2", "--out", tmp_path / "r",
                          "--set", "numerics.fd_points=60"], capsys)
    assert rc == 0
    assert "exceeds the creasing threshold 2.4" in out


@pytest.mark.slow
def test_a_window_end_between_sparse_stored_times_is_flagged(tmp_path, capsys):
    """At the default 12 profiles the free bead's drained window ends at 0.21 h by the
    interpolation between stored times 0.13 and 0.46 h; with 200 profiles at 0.176 h.
    The analysis reports the bracket (window_end_brackets_h, window_end_resolution) and the
    CLI says by how much the end may be off; the 200-profile end lies inside the sparse
    bracket, whose own (log-spaced profiles, 11 % apart) is 6.7 % wide.  Four modes up to
    the shortest (the drained end is the face's short-wave one) keep it quick."""
    from gelswell.studies.stability import analyse
    modes = [10.0, 100.0, 1000.0, 2000.0]
    sparse = gelswell.simulate(preset("free"), hours=20)
    dense = gelswell.simulate(preset("free").with_values({"numerics.n_profiles": 200}),
                              hours=20)
    a = analyse(sparse, modes).onset("drained")
    b = analyse(dense, modes).onset("drained")
    (lo, hi), = a["window_end_brackets_h"]
    assert a["window_end_resolution"] > 0.5
    assert lo < b["windows_h"][0][1] < hi
    assert b["window_end_resolution"] < 0.1
    sparse.save(tmp_path / "r")
    rc, out, _ = run_cli(["stability", str(tmp_path / "r"), "--no-figure"], capsys)
    assert rc == 0 and "drained: the stored times bracket the window's end only between" in out
