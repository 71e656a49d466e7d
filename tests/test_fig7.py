"""The paper's Fig. 7 (gelswell.studies.paper.fig7): the fitted G_m exponents equal an
independent computation, and paper_fig7 runs end to end (rows, files, transient final values
vs roots)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpi4py import MPI
from scipy.optimize import brentq

import gelswell.fem.solver  # noqa: F401  (PETSc initialised on every rank, collectively)
from gelswell.model.parameters import K_B
from gelswell.model.presets import preset
from gelswell.studies import plotting
from gelswell.studies.paper import fig7

KEY = "membrane.G_m"


# ---------------------------------------------------------------- exponents ----
def independent_root(G_m, ref, p):
    """Equilibrium stretch from the docs/model.md formulas typed in conftest (not the library)."""
    m = p.material
    g_m = G_m * m.Omega / (K_B * m.T)
    f = lambda lam: ref.equilibrium_residual(lam, m.N * m.Omega, m.alpha, m.chi0, m.chi1,  # noqa
                                             "paper", g_m, p.membrane.h / p.geometry.a)
    return brentq(f, 1.0 + 1e-9, 20.0, xtol=1e-15, rtol=1e-15, maxiter=500)


def test_gm_exponents_against_independent_roots(ref):
    p = preset("membrane-2.24MPa")
    fits = fig7.gm_exponents()
    G = fits["G_m"]
    assert len(G) >= 8 and G[0] == 1e6 and G[-1] == 1e7
    lam = np.array([independent_root(g, ref, p) for g in G])
    np.testing.assert_allclose(fits["stretch"], lam, rtol=1e-12)
    unit = K_B * p.material.T / p.material.Omega
    sig = np.array([ref.membrane_pressure(x, "paper", g * p.material.Omega / (K_B * p.material.T),
                                          p.membrane.h / p.geometry.a) * unit
                    for x, g in zip(lam, G)])
    k = np.polyfit(np.log(G), np.log(lam), 1)[0]
    ks = np.polyfit(np.log(G), np.log(sig), 1)[0]
    assert abs(fits["k_stretch"] - k) < 1e-9 and abs(fits["k_stress"] - ks) < 1e-9
    # local exponents: the exact implicit derivative against a finite difference of roots
    loc = np.array([ref.central_diff(lambda s: math.log(independent_root(math.exp(s), ref, p)),
                                     math.log(g), 1e-3) for g in G])
    np.testing.assert_allclose(fits["local_stretch"], loc, rtol=1e-6)
    # a least-squares slope is a positive mix of secant slopes: inside the local range
    assert loc.min() <= fits["k_stretch"] <= loc.max()
    # sigma = G_m f(lambda): d ln sigma / d ln G_m = 1 + lambda f'/f * k_local
    assert fits["local_stress"].min() <= fits["k_stress"] <= fits["local_stress"].max()
    # eq. (23) (lambda^8 ~ T/G_m) is an intermediate estimate: the exact local exponent stays
    # above -1/8 and returns toward 0 for very stiff membranes (lambda -> 1)
    far = [ref.central_diff(lambda s: math.log(independent_root(math.exp(s), ref, p)),
                            math.log(g), 1e-3) for g in (1e5, 1e7, 1e9)]
    assert all(-0.125 < x < 0 for x in far) and abs(far[2]) < abs(far[1])


@pytest.mark.slow
def test_fig7_smoke(tmp_path, monkeypatch):
    """paper_fig7 end to end on tiny ranges (rows, files, transient vs roots)."""
    full = fig7.fig7_ranges(quick=True)
    tiny = {k: dict(v, kinetics=v["kinetics"][-1:] if k != KEY
                    else [1e4, 1e7], dense=v["dense"][::2]) for k, v in full.items()}
    monkeypatch.setattr(fig7, "fig7_ranges", lambda quick=False: tiny)
    monkeypatch.setattr(fig7, "FIG7_QUICK_VALUES", {"numerics.time_tol": 3e-3})
    monkeypatch.setattr(plotting, "FORMATS", ("png",))   # the formats save() writes
    made = fig7.paper_fig7(tmp_path, quick=True, progress=False, comm=MPI.COMM_SELF)
    rows = {r["key"]: r for r in made["rows"]}
    fits = fig7.gm_exponents()
    assert rows["fig7_exponent_stretch_Gm"]["computed"] == fits["k_stretch"]
    assert rows["fig7_exponent_stretch_Gm"]["paper"] == -0.102
    assert rows["fig7_exponent_stress_Gm"]["paper"] == 0.796
    r = rows["fig7_exponent_stress_Gm"]
    assert r["rel_diff"] == pytest.approx((r["computed"] - 0.796) / 0.796)
    assert rows["fig7_exponent_stretch_Gm_eq23"]["paper"] == -0.125
    assert rows["fig7_transient_vs_root"]["computed"] < 1e-4
    # N hardly matters for the constrained gel, much for the free one
    assert abs(rows["fig7_log_slope_ratio_N"]["computed"]) < 0.05
    for r in made["rows"]:
        assert set(r) == {"key", "quantity", "case", "unit", "paper", "computed", "rel_diff",
                          "comment"}
        assert "|" not in r["quantity"] + r["comment"]          # Markdown table cells
    assert made["paths"] == [tmp_path / "fig7.png"]
    assert (tmp_path / "fig7.png").stat().st_size > 10000
    assert tmp_path / "fig7" / "G_m" / "sweep.csv" in made["csv_paths"]
    assert (tmp_path / "fig7" / "G_m" / "sweep.csv").exists()
