"""``gelswell paper --quick``: figures, tables and the numbers the paper reports.

The module's run uses ``--stepping geometric``, the time grid of version 0.2.0 (also the
default of the six cases), so that its table can be compared with 0.2.0's to round-off;
adaptive steps are compared with it in :func:`test_adaptive_steps_give_the_same_table`."""
from __future__ import annotations

import json
import math

import pytest

from gelswell import cli
from gelswell.model import equilibrium
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.studies import paper as figures
from gelswell.studies import plotting

#: the whole module is part of the slow lane (make check-fast leaves it out)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    # and MUMPS, 0.2.0's LU (serial 1-D runs use PETSc's own since 0.3.0: round-off apart,
    # the same numbers; tests/test_regression.py)
    from petsc4py import PETSc
    opts = PETSc.Options()
    opts["gelswell_pc_factor_mat_solver_type"] = "mumps"
    try:
        rc = cli.main(["paper", "--quick", "--quiet", "--stepping", "geometric", "--out",
                       str(out)])
    finally:
        opts.delValue("gelswell_pc_factor_mat_solver_type")
    assert rc == 0
    return out


#: table rows that are read off the histories' sampling (least-squares fits over the stored
#: steps, first crossing times): they move with the steps by up to a few 1e-3
SAMPLED = ("early_exponent:", "tf_", "time_to_equilibrium:")


def test_adaptive_steps_give_the_same_table(table, tmp_path):
    """The default (adaptive) steps against the geometric grid of the module's run: the
    stretches and stresses within 1e-3, the rows read off the sampling within 2e-2
    (docs/performance.md: at the default resolution, 2e-4 and 1e-3)."""
    rc = cli.main(["paper", "--quick", "--quiet", "--no-fig7", "--stepping", "adaptive",
                   "--out", str(tmp_path)])
    assert rc == 0
    new = figures.read_table(tmp_path / "paper_table.csv")
    compared = 0
    for key, row in new.items():
        if key not in table:
            continue
        x, ref = row["computed"], table[key]["computed"]
        if not (isinstance(x, float) and isinstance(ref, float)) or ref == 0 or x != x:
            continue
        tol = 2e-2 if key.startswith(SAMPLED) else 1e-3
        assert abs(x / ref - 1) < tol, (key, x, ref)
        compared += 1
    assert compared >= 20


def test_the_default_table_is_that_of_the_geometric_grid(table, paper_dir, tmp_path,
                                                         monkeypatch):
    """Without --stepping the six cases run on version 0.2.0's geometric grid
    (studies/paper/make.py CASES_STEPPING): ``gelswell paper`` asks for the cases with
    ``stepping="geometric"`` (recorded here; the runs themselves are the module's
    ``--stepping geometric`` ones, read back), and its table is the module's."""
    from gelswell.studies.paper import make
    asked = []

    def cases_of_the_module(out, *, quick, progress, stepping, cases=PAPER_CASES):
        asked.append((tuple(cases), quick, stepping))
        return figures.load_cases(paper_dir, cases)

    monkeypatch.setattr(make, "run_cases", cases_of_the_module)
    rc = cli.main(["paper", "--quick", "--quiet", "--no-fig7", "--out", str(tmp_path)])
    assert rc == 0
    assert asked == [(PAPER_CASES, True, "geometric"),
                     (figures.CONSTANT_CHI_CASES, True, "geometric")]
    new = figures.read_table(tmp_path / "paper_table.csv")
    compared = 0
    for key, row in new.items():
        x, ref = row["computed"], table.get(key, {}).get("computed")
        if isinstance(x, float) and isinstance(ref, float) and ref != 0 and x == x:
            assert abs(x / ref - 1) < 1e-12, (key, x, ref)
            compared += 1
    assert compared >= 20


@pytest.fixture(scope="module")
def table(paper_dir):
    return figures.read_table(paper_dir / "paper_table.csv")


@pytest.mark.parametrize("name", figures.FIGURES)
@pytest.mark.parametrize("ext", plotting.FORMATS)
def test_figure_files(paper_dir, name, ext):
    p = paper_dir / f"{name}.{ext}"
    assert p.is_file() and p.stat().st_size > 5000


def test_tables_and_case_outputs(paper_dir):
    assert (paper_dir / "paper_table.md").read_text().startswith("| quantity |")
    assert (paper_dir / "paper_table.csv").is_file()
    for case in PAPER_CASES + figures.CONSTANT_CHI_CASES:
        for f in ("history.csv", "profiles.npz", "summary.json"):
            assert (paper_dir / case / f).is_file()


def test_figures_rebuild_from_saved_outputs(paper_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(plotting, "FORMATS", ("png",))    # the PDFs: test_figure_files
    results = figures.load_cases(paper_dir)
    paths = figures.make_figures(results, tmp_path)
    assert len(paths) == len(figures.CASE_FIGURES) * len(plotting.FORMATS)
    cchi = figures.load_cases(paper_dir, figures.CONSTANT_CHI_CASES)
    assert len(figures.fig8(results, cchi, figures.tf_fits(results), tmp_path)) == len(
        plotting.FORMATS)


@pytest.mark.parametrize("case", PAPER_CASES)
def test_final_stretch_matches_root(paper_dir, case):
    s = json.loads((paper_dir / case / "summary.json").read_text())
    root = equilibrium.solve(preset(case)).stretch
    assert s["equilibrium_stretch"] == pytest.approx(root, rel=1e-12)
    lam20 = s["final_stretch"]
    assert s["t_end_h"] == pytest.approx(20.0)
    if case == "free":
        # the free gel is equilibrated at 20 h (about 2.4e-4 relative below the root)
        assert abs(lam20 - root) / root < 5e-4
    else:
        # the constrained gels still swell at 20 h: just below the root (about 0.5-0.6 %)
        assert lam20 < root
        assert (root - lam20) / root < 0.01


def test_table_against_the_paper(table):
    assert table["final_stretch_transient:free"]["computed"] == pytest.approx(3.18, rel=0.01)
    assert table["final_stretch_root:free"]["computed"] == pytest.approx(3.18, rel=0.01)
    assert table["final_stretch_transient:membrane-2.24MPa"]["computed"] == pytest.approx(
        1.56, rel=0.01)
    assert table["final_stretch_root:membrane-2.24MPa"]["computed"] == pytest.approx(
        1.56, rel=0.01)
    # the paper's "about 1.64" is read off a figure; the root is 1.667
    assert table["final_stretch_root:membrane-1.14MPa"]["computed"] == pytest.approx(
        1.64, rel=0.025)
    assert table["fluid_fraction_root:free"]["computed"] == pytest.approx(0.97, abs=0.005)
    assert table["fluid_fraction_root:membrane-2.24MPa"]["computed"] == pytest.approx(
        0.74, abs=0.005)
    for case, D in (("free", 1.02e-8), ("membrane-1.14MPa", 4.53e-10),
                    ("membrane-2.24MPa", 3.19e-10)):
        row = table[f"D_inf:{case}"]
        assert row["paper"] == pytest.approx(D)
        assert row["computed"] == pytest.approx(D, rel=0.02)
        assert row["rel_diff"] == pytest.approx((row["computed"] - D) / D)


def test_times_to_equilibrium(table):
    assert 2.0 < table["time_to_equilibrium:free"]["computed"] < 12.0
    for case in ("membrane-1.14MPa", "membrane-2.24MPa"):
        assert 5.0 < table[f"time_to_equilibrium:{case}"]["computed"] < 30.0
    # the constrained gels take longer than the free one (paper: ~5 h vs ~15 h)
    assert (table["time_to_equilibrium:membrane-2.24MPa"]["computed"]
            > table["time_to_equilibrium:free"]["computed"])


def test_pressures_exponents_and_ratios(table):
    p = table["pore_pressure_root_abs:membrane-2.24MPa"]["computed"]
    assert 1.0 < p < 1.5                      # paper: ~ -1.25 MPa (opposite sign convention)
    s = table["surface_stress_root_abs:membrane-2.24MPa"]["computed"]
    assert 1.0 < s < 1.44                     # measured blocking stress 1.44 MPa
    for case in PAPER_CASES:
        assert 0.35 < table[f"early_exponent:{case}"]["computed"] < 0.55   # paper: ~0.5
    for th in figures.RATIO_TIMES_H:
        assert 1.7 < table[f"radius_ratio:{th:g}h"]["computed"] < 2.3     # paper: ~2


def test_power_law_fit_recovers_a_known_exponent():
    import numpy as np

    from gelswell.results import SwellingResult
    t = np.geomspace(1e-6, 20, 200) * 3600.0
    lam = 1.0 + np.minimum(0.01 + 0.5 * (t / 3600.0) ** 0.5, 2.0)
    n = t.size
    res = SwellingResult(tau=t, time_s=t, series={
        "stretch": lam, "surface_stress_Pa": np.zeros(n), "water_uptake": np.zeros(n),
        "flux_integral": np.zeros(n)}, equilibrium_stretch=3.0)
    fit = figures.power_law_fit(res)
    assert fit["n_points"] > 5
    assert fit["exponent"] == pytest.approx(0.5, abs=0.03)


@pytest.mark.parametrize("case", PAPER_CASES)
def test_constant_chi_resembles_the_full_model(table, case):
    """Paper section 7.1: chi1 = 0, alpha = 220 'closely resembles' the full model."""
    cc = f"{case}-constant-chi"
    root = table[f"final_stretch_root:{cc}"]["computed"]
    assert root == pytest.approx(equilibrium.solve(preset(cc)).stretch, rel=1e-12)
    assert root == pytest.approx(table[f"final_stretch_root:{case}"]["computed"], rel=0.01)
    lam = table[f"final_stretch_transient:{cc}"]["computed"]
    assert lam == pytest.approx(table[f"final_stretch_transient:{case}"]["computed"], rel=0.01)
    assert lam < root


def test_tf_fits_follow_the_full_model(table, paper_dir):
    """Paper section 7.2: with the radii given, the TF model fits the kinetics.  The fitted D
    of the free case is near the half-time estimate of the series (D t_half / a^2 = 0.0305,
    the root of (6/pi^2) sum n^-2 exp(-n^2 pi^2 x) = 1/2; the nonlinear curve has another
    shape, so only to 25 %: a check of the units and of the final-size sphere), and the curve
    drawn in Fig. 8 (exact modes) is the fitted one and matches the numerical TF solver."""
    import math

    from scipy.optimize import brentq
    assert table["tf_rms_residual:free"]["computed"] < 0.03
    for case in ("membrane-1.14MPa", "membrane-2.24MPa"):
        assert table[f"tf_rms_residual:{case}"]["computed"] < 0.005
        assert table[f"tf_beta:{case}"]["computed"] > 0          # a membrane stiffens
    series = lambda x: 6 / math.pi**2 * sum(math.exp(-n * n * math.pi**2 * x) / n**2  # noqa
                                            for n in range(1, 200)) - 0.5
    x_half = brentq(series, 1e-4, 1.0)
    assert x_half == pytest.approx(0.0305, abs=5e-4)
    res = figures.load_cases(paper_dir, ("free",))["free"]
    fit = figures.tf_fit(res)
    assert table["tf_D:free"]["computed"] == pytest.approx(fit.D, rel=1e-9)
    lam_eq = res.equilibrium_stretch
    t_half = res.time_to_fraction(0.5, final=lam_eq)
    D_half = x_half * fit.final_radius**2 / t_half
    assert fit.D == pytest.approx(D_half, rel=0.25)
    drawn = figures.tf_stretch(fit, fit.time_s, figures.dry_radius(res))
    lam0 = res.stretch[0]
    assert drawn / lam0 == pytest.approx(fit.fitted_stretch, rel=1e-12)
    numerical = fit.history().stretch_at(fit.time_s)
    assert numerical == pytest.approx(fit.fitted_stretch, rel=2e-5)


#: rows read off the histories between their stored steps: since 0.3.0 by a cubic spline in
#: log t (table.INTERPOLATION), 0.2.0 linearly
INTERPOLATED = ("early_exponent:", "time_to_equilibrium:", "tf_", "radius_ratio:")


def _cell(x) -> str:
    """A table value as paper_table.csv writes it."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return repr(x) if isinstance(x, float) else str(x)


def _table_0_2_0_way(paper_dir) -> dict:
    """The table of the module's run with 0.2.0's linear interpolation between the steps."""
    results = figures.load_cases(paper_dir)
    cchi = figures.load_cases(paper_dir, figures.CONSTANT_CHI_CASES)
    tf = figures.tf_fits(results, interpolation="linear")
    rows = figures.paper_table(results, cchi, tf, interpolation="linear")
    return {r["key"]: r for r in rows}


def test_table_numbers_match_0_2_0(paper_dir):
    """Every number of paper_table.csv equals that of version 0.2.0 (reference file written
    by ``gelswell paper --quick`` before the code was restructured); the rows read off the
    histories between the steps are compared as 0.2.0 computed them (linear interpolation,
    from the saved histories) and, as the table gives them (cubic), within 1e-2."""
    import csv
    from pathlib import Path

    from conftest import reference_rtol
    ref_path = Path(__file__).parent / "data" / "reference-0.2.0" / "paper_table.csv"

    def rows(path):
        with open(path, newline="") as fh:
            return {r["key"]: r for r in csv.DictReader(fh)}

    old, new = rows(ref_path), rows(paper_dir / "paper_table.csv")
    linear = _table_0_2_0_way(paper_dir)
    # Rows read off the pressure profiles: since 0.3.0 the FEM's pore pressure is recovered from
    # equilibrium (fem/post.py) instead of the pointwise mu - mu_mix(J); at 20 h the two
    # differ by 6e-11 relative.
    from_profiles = {"pore_pressure_transient_abs:membrane-2.24MPa": 1e-8}
    assert set(old) <= set(new), sorted(set(old) - set(new))
    n_interpolated = 0
    for key, r in old.items():
        cubic = new[key]
        if key.startswith(INTERPOLATED) and r["computed"] not in ("", "nan"):
            # --quick's 120 geometric steps are long late in the run: the two interpolations
            # differ there by up to 5.6e-3 (times to 95 %) and 1.8 % (the Tanaka-Fillmore
            # fits); docs/paper.md has the default resolution's differences
            tol = 3e-2 if key.startswith("tf_") else 1e-2
            assert float(cubic["computed"]) == pytest.approx(float(r["computed"]), rel=tol), key
            # the history files keep 17 digits: 0.2.0's numbers from them as it computed them
            cubic = {c: _cell(linear[key][c]) for c in ("paper", "computed", "rel_diff")}
            n_interpolated += 1
        for col in ("paper", "computed", "rel_diff"):
            if r[col] in ("", "nan"):
                assert cubic[col] in ("", "nan"), (key, col)
                continue
            rel = 1e-12 if col == "paper" else from_profiles.get(key, reference_rtol())
            if key.startswith("tf_") and reference_rtol() > 1e-12:
                # least-squares fits of the Tanaka-Fillmore model amplify round-off (serial
                # against mpirun -n 2 they differ by 2.3e-8 too): another dolfinx, 1e-7
                rel = 1e-7
            x, x_ref = float(cubic[col]), float(r[col])
            if col == "rel_diff":
                # (computed - paper) / |paper|: a relative change rel of the computed value
                # moves it by rel (1 + rel_diff) in absolute terms
                assert abs(x - x_ref) <= 2 * rel * (1 + abs(x_ref)), (key, col)
            else:
                # quantities that are themselves round-off-sized differences (a transient's
                # distance to its root, ~1e-9): another dolfinx moves them by ~1e-13 absolute
                tiny = 1e-10 if reference_rtol() > 1e-12 else 1e-300
                assert x == pytest.approx(x_ref, rel=rel, abs=tiny), (key, col)
    assert n_interpolated >= 12


# ------------------------------------------------- reading between the stored steps ----
def _cubic_in_log_time():
    """A SwellingResult whose stretch is a cubic polynomial of log t at irregular times
    (t = 0 included), and the polynomial."""
    import numpy as np

    from gelswell.results import SwellingResult
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.0], np.sort(np.exp(rng.uniform(np.log(1e-3), np.log(1e3), 40)))])

    def lam(time):
        x = np.log(time)
        return 2.0 + 0.1 * x + 1e-3 * x**3
    stretch = np.concatenate([[lam(1e-3) - 0.05], lam(t[1:])])
    z = np.zeros_like(t)
    res = SwellingResult(tau=t, time_s=t, series=dict(stretch=stretch, surface_stress_Pa=z,
                                                      water_uptake=z, flux_integral=z))
    return res, lam, t


def test_cubic_interpolation_is_exact_for_a_cubic_in_log_time():
    """The table's interpolation (a not-a-knot spline in log t) reproduces a cubic of log t
    between irregular steps to round-off, where linear interpolation is off; the time to a
    fraction is the polynomial's own crossing."""
    import numpy as np
    from scipy.optimize import brentq
    res, lam, t = _cubic_in_log_time()
    q = np.exp(np.linspace(np.log(t[1]) + 1e-3, np.log(t[-1]) - 1e-3, 200))
    assert np.max(np.abs(res.stretch_at(q, "cubic") - lam(q))) < 1e-12
    assert np.max(np.abs(res.stretch_at(q) - lam(q))) > 1e-4          # linear
    final = float(lam(t[-1])) + 0.1
    lam0 = res.stretch[0]
    for frac in (0.3, 0.6, 0.95):
        target = lam0 + frac * (final - lam0)
        exact = brentq(lambda s: lam(s) - target, t[1], t[-1], xtol=1e-14, rtol=1e-14)
        assert res.time_to_fraction(frac, final, "cubic") == pytest.approx(exact, rel=1e-10)


def test_figures_drawn_in_the_background_equal_those_drawn_here(paper_dir, tmp_path):
    """A figure the background process draws is the one this process draws, pixel for
    pixel; an error in the drawing reaches the caller."""
    import matplotlib.image as mpimg
    import numpy as np

    from gelswell.studies.drawing import Drawer
    results = figures.load_cases(paper_dir)
    (tmp_path / "bg").mkdir()
    (tmp_path / "here").mkdir()
    with Drawer(background=True) as bg, Drawer(background=False) as here:
        a = bg.submit(figures.fig6, results, tmp_path / "bg")
        b = here.submit(figures.fig6, results, tmp_path / "here")
        failed = bg.submit(math.sqrt, -1.0)
        with pytest.raises(ValueError):
            failed.result()
        pa, pb = a.result(), b.result()
    assert [p.name for p in pa] == [p.name for p in pb]
    png = [p for p in pa if p.suffix == ".png"][0]
    assert np.array_equal(mpimg.imread(png), mpimg.imread(tmp_path / "here" / png.name))


def _dies_unless_in(parent_pid, path):
    """A figure whose drawing process dies (killed, out of memory) unless it is drawn in the
    process ``parent_pid``, where it writes ``path``."""
    import os
    import signal
    if os.getpid() != parent_pid:
        os.kill(os.getpid(), signal.SIGKILL)
    path.write_text("drawn")
    return [path]


def test_a_drawing_process_that_dies_leaves_the_figure_to_this_one(tmp_path):
    import os

    from gelswell.studies.drawing import Drawer
    with Drawer(background=True) as d:
        h = d.submit(_dies_unless_in, os.getpid(), tmp_path / "fig.png")
        assert h.result() == [tmp_path / "fig.png"]
        # and the next figure too, the process being gone
        assert d.submit(_dies_unless_in, os.getpid(), tmp_path / "b.png").result() == [
            tmp_path / "b.png"]
    assert (tmp_path / "fig.png").read_text() == "drawn"
