"""The paper's Fig. 7: the parametric study (kinetics for ranges of G_m, N, alpha and chi0,
final values from the exact equilibrium, fitted power laws), for ``gelswell paper``.

:func:`paper_fig7` runs the kinetics as one batch of sweep cases (one pool, one cache
``out/fig7/cases``), the dense equilibrium sweeps and the fits (:func:`gm_exponents`), writes
the sweeps' csv files into ``out/fig7/``, draws ``fig7.png``/``fig7.pdf`` and returns the
rows of the paper table.
"""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, membrane
from gelswell.model.parameters import Parameters
from gelswell.model.presets import preset
from gelswell.studies.drawing import Drawer
from gelswell.studies.paper.cases import resolution
from gelswell.studies.paper.fig7_plot import draw_fig7
from gelswell.studies.paper.fig7_spec import (  # noqa: F401
    EQ23_EXPONENT,
    FIG7_CASES,
    FIG7_QUICK_GEOMETRIC_VALUES,
    FIG7_QUICK_VALUES,
    FIG7_STATEMENTS,
    FIG7_TAU_END,
    FIT_POINTS,
    FIT_RANGE_GM,
    FIT_RANGE_GM_WIDE,
    PAPER_EXPONENT_STRESS,
    PAPER_EXPONENT_STRETCH,
    equilibrium_stress,
    fig7_ranges,
    ok_rows,
)
from gelswell.studies.sweep.cases import plan_cases
from gelswell.studies.sweep.pool import execute
from gelswell.studies.sweep.result import SweepResult, sweep_rows, write_csv
from gelswell.studies.sweep.run import run_sweep
from gelswell.studies.tables import table_row


#: Membrane moduli of the fitted power laws (Pa) and the number of roots in the fit.
def fit_power_law(x, y) -> tuple[float, float]:
    """Least squares of log(y) against log(x): (exponent, prefactor)."""
    k, c = np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)
    return float(k), float(np.exp(c))


def _local_exponents(st, c) -> tuple[float, float]:
    """d ln(lambda) / d ln(G_m) and d ln|sigma_r| / d ln(G_m) at the root ``st``: the exact
    implicit derivative of residual(lam; G_m) = 0 (P_m is proportional to G_m)."""
    dlam_dlnG = -float(membrane.pressure(st.stretch, c)) / float(
        equilibrium.residual_dlam(st.stretch, c))
    k = dlam_dlnG / st.stretch
    dP = float(membrane.pressure_dlam(st.stretch, c)) * st.stretch \
        / float(membrane.pressure(st.stretch, c))
    return k, 1.0 + dP * k


def gm_exponents(base: Parameters | None = None, lo: float = FIT_RANGE_GM[0],
                 hi: float = FIT_RANGE_GM[1], n: int = FIT_POINTS) -> dict:
    """Power laws lambda ~ G_m^k and |sigma_r| ~ G_m^k_s fitted to ``n`` exact equilibrium
    roots, G_m log-spaced in [lo, hi] (base: the 2.24 MPa preset, membrane law eq. 21);
    also the local exponents d ln / d ln G_m at the roots (finite differences of the fit data
    are avoided: the exact implicit derivative of the root is used)."""
    base = base or preset("membrane-2.24MPa")
    G = np.geomspace(lo, hi, n)
    G[0], G[-1] = lo, hi
    lam, sig, k_loc, ks_loc = [], [], [], []
    for g in G:
        p = base.with_values({"membrane.G_m": float(g)})
        st = equilibrium.solve(p)
        c = cl.Coefficients.from_parameters(p)
        lam.append(st.stretch)
        sig.append(abs(st.surface_stress_Pa))
        k, ks = _local_exponents(st, c)
        k_loc.append(k)
        ks_loc.append(ks)
    k, A = fit_power_law(G, lam)
    ks, As = fit_power_law(G, sig)
    return dict(G_m=G, stretch=np.array(lam), stress_abs=np.array(sig), k_stretch=k,
                A_stretch=A, k_stress=ks, A_stress=As, local_stretch=np.array(k_loc),
                local_stress=np.array(ks_loc), range=(lo, hi), n=n)


def res_params(s: SweepResult, row: dict) -> Parameters:
    """The parameters of one row of a sweep."""
    return s.base.with_values({s.key: row[s.key]})


def _log_slope(s: SweepResult) -> float:
    ok = ok_rows(s)
    return fit_power_law(np.array(s.values, float)[ok], s.column("final_stretch")[ok])[0]


# ----------------------------------------------------------------- the runs ----
def _kinetics_plan(bases: dict, ranges: dict, sub: Path) -> tuple[dict, list]:
    """The kinetics cases, all in one batch: ``plans[name] = (case, key, tasks)`` and the
    list of every task (indexed in it)."""
    specs = [("G_m", "membrane-2.24MPa", "membrane.G_m")]
    for key in ("material.N", "material.alpha", "material.chi0"):
        for c in FIG7_CASES:
            specs.append((f"{key.split('.')[1]}-{c}", c, key))
    plans, tasks = {}, []
    for name, c, key in specs:
        ts = plan_cases(bases[c], key, ranges[key]["kinetics"], "fem", None, FIG7_TAU_END,
                        sub / "cases", label_prefix=f"{c}: ")
        for t in ts:
            t.index = len(tasks)
            tasks.append(t)
        plans[name] = (c, key, ts)
    return plans, tasks


def _equilibrium_sweeps(bases: dict, ranges: dict) -> dict[tuple[str, str], SweepResult]:
    """The final values on the dense grids: exact roots, every case on COMM_SELF."""
    from mpi4py import MPI
    eq = {}
    for key, r in ranges.items():
        for c in (("membrane-2.24MPa",) if key == "membrane.G_m" else FIG7_CASES):
            eq[(key, c)] = run_sweep(bases[c], key, r["dense"], solver="equilibrium",
                                     comm=MPI.COMM_SELF, plots=False)
    return eq


def _kinetics_sweeps(plans: dict, outcomes: list, bases: dict,
                     sub: Path) -> tuple[dict[str, SweepResult], list[Path]]:
    """One SweepResult (and ``sub/<name>/sweep.csv``) per kinetics sweep of the batch."""
    kin, paths = {}, []
    for name, (c, key, ts) in plans.items():
        oc = [outcomes[t.index] for t in ts]
        d = sub / name
        d.mkdir(parents=True, exist_ok=True)
        own = [dataclasses.replace(t, index=i) for i, t in enumerate(ts)]  # case 0, 1, ...
        rows = sweep_rows(own, oc, key, d)
        kin[name] = SweepResult(key=key, values=[t.value for t in ts], solver="fem", rows=rows,
                                results=[o.result for o in oc], out=d, base=bases[c])
        paths.append(write_csv(rows, key, d / "sweep.csv"))
    return kin, paths


def _transient_vs_roots(kin: dict[str, SweepResult]) -> dict:
    """The largest relative differences of the FEM final values from the exact roots."""
    worst, worst_sig, n_ok, n_failed = 0.0, 0.0, 0, 0
    for s in kin.values():
        for r, res in zip(s.rows, s.results):
            if r["status"] != "ok":
                n_failed += 1
                continue
            n_ok += 1
            st = equilibrium.solve(res_params(s, r))
            worst = max(worst, abs(r["final_stretch"] / st.stretch - 1.0))
            if st.surface_stress_Pa != 0.0:
                worst_sig = max(worst_sig, abs(r["final_surface_stress_Pa"]
                                               / st.surface_stress_Pa - 1.0))
    return dict(worst=worst, worst_sig=worst_sig, n_ok=n_ok, n_failed=n_failed)


def _fig7_bases(quick: bool, stepping: str | None = None) -> dict[str, Parameters]:
    bases = {c: preset(c) for c in FIG7_CASES}
    values = resolution(quick, stepping, FIG7_QUICK_VALUES, FIG7_QUICK_GEOMETRIC_VALUES)
    if values:
        bases = {c: p.with_values(values) for c, p in bases.items()}
    return bases


def paper_fig7(out: str | Path, *, quick: bool = False, progress: bool = True,
               jobs: int = 1, comm=None, stepping: str | None = None,
               drawer=None) -> dict:
    """The paper's Fig. 7: run the kinetics sweeps (FEM, tau up to :data:`FIG7_TAU_END`),
    the dense equilibrium sweeps and the power-law fits; draw ``out/fig7.png`` and
    ``out/fig7.pdf``; the sweeps' csv files go to ``out/fig7/``.

    Returns ``dict(paths=[fig7.png, fig7.pdf], csv_paths=[...], rows=[...], exponents=...,
    max_transient_rel_diff=...)``; ``rows`` have the format of
    :func:`gelswell.studies.paper.paper_table` (no "|" in their texts: they go into a Markdown
    table).  ``quick``: fewer
    kinetics cases and a looser numerics.time_tol (120 steps with ``stepping`` geometric).
    Under mpirun the cases are split across the ranks
    (``jobs`` is then ignored); only rank 0 draws and gets paths and rows.  ``figure`` is
    the handle of the drawing (``figure.result()``: the paths); with a
    :class:`gelswell.studies.drawing.Drawer` the figure is handed to it and ``paths`` is
    empty until then."""
    from mpi4py import MPI
    comm = comm or MPI.COMM_WORLD
    root = comm.rank == 0
    t0 = time.perf_counter()
    out = Path(out)
    sub = out / "fig7"
    if comm.size > 1 and jobs > 1:
        if root and progress:
            print(f"fig7: --jobs {jobs} ignored under mpirun ({comm.size} ranks share the "
                  "cases)", flush=True)
        jobs = 1
    ranges = fig7_ranges(quick)
    bases = _fig7_bases(quick, stepping)
    plans, tasks = _kinetics_plan(bases, ranges, sub)
    if root:
        sub.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    outcomes, _ = execute(tasks, jobs=jobs, comm=comm, progress=progress, title="fig7 ")
    # final values: exact roots (cheap, every rank computes them, only rank 0 uses them)
    eq = _equilibrium_sweeps(bases, ranges)
    fits = gm_exponents(bases["membrane-2.24MPa"])
    fits["wide"] = gm_exponents(bases["membrane-2.24MPa"], *FIT_RANGE_GM_WIDE)
    if not root:
        return dict(paths=[], csv_paths=[], rows=[], exponents=fits,
                    max_transient_rel_diff=None)
    kin, paths = _kinetics_sweeps(plans, outcomes, bases, sub)
    for (key, c), s in eq.items():
        paths.append(write_csv(s.rows, key, sub / f"equilibrium-{key.split('.')[1]}-{c}.csv"))
    check = _transient_vs_roots(kin)
    check["n_runs"] = len({t.digest for t in tasks})
    rows = _fig7_table(fits, eq, ranges, check)
    figure = (drawer or Drawer(background=False)).submit(draw_fig7, out, kin, eq, fits,
                                                         ranges, quick)
    figs = [] if drawer else figure.result()
    if progress:
        print(f"fig7: {check['n_ok']} kinetics curves ({check['n_runs']} distinct runs, "
              f"{check['n_failed']} failed), exponents lambda ~ G_m^{fits['k_stretch']:.4f}, "
              f"|sigma_r| ~ G_m^{fits['k_stress']:.4f}; {time.perf_counter() - t0:.1f} s",
              flush=True)
    return dict(paths=figs, csv_paths=paths, rows=rows, exponents=fits,
                max_transient_rel_diff=check["worst"], figure=figure)


# ------------------------------------------------------------------ the table ----
def _gm_rows(fits: dict, eq: dict) -> list[dict]:
    """The rows of the G_m exponents."""
    lo, hi = fits["range"]
    k, ks = fits["k_stretch"], fits["k_stress"]
    kl = fits["local_stretch"]
    gm = eq[("membrane.G_m", "membrane-2.24MPa")]
    Gd, lamd = np.array(gm.values), gm.column("final_stretch")
    loc = np.gradient(np.log(lamd), np.log(Gd))
    j = int(np.argmin(loc))
    case = "membrane (eq. 21), G_m varied"
    wide = fits["wide"]
    return [
        table_row("fig7_exponent_stretch_Gm",
                  f"exponent k of lambda ~ G_m^k, G_m = {lo / 1e6:g}-{hi / 1e6:g} MPa "
                  f"(least squares, {fits['n']} exact roots)", case, "-",
                  PAPER_EXPONENT_STRETCH, k,
                  f"eq. (23) estimate {EQ23_EXPONENT:.3f}; the local exponent d ln(lambda)/"
                  f"d ln(G_m) goes from {kl[0]:.4f} to {kl[-1]:.4f} over the range; the paper "
                  "fits 'for high values of G_m' without giving the range"),
        table_row("fig7_exponent_stretch_Gm_eq23",
                  "eq. (23) estimate of the same exponent (lambda^8 ~ T/G_m)", case, "-",
                  EQ23_EXPONENT, k,
                  "paper column: the paper's own power-law estimate (membrane against the "
                  "first enthalpic mixing term only); the exact local exponent never reaches "
                  f"it: its extreme is {loc[j]:.4f} at G_m = {Gd[j]:.3g} Pa and it tends to 0 "
                  "as G_m grows (lambda -> 1)"),
        table_row("fig7_exponent_stretch_Gm_wide",
                  f"the same exponent fitted over G_m = {wide['range'][0] / 1e3:g} kPa-"
                  f"{wide['range'][1] / 1e6:g} MPa ({wide['n']} roots)", case,
                  "-", PAPER_EXPONENT_STRETCH, wide["k_stretch"],
                  "a wider range than 'high values of G_m'; abs(sigma_r) exponent over it: "
                  f"{wide['k_stress']:.4f}; the local exponent is not constant (Fig. 7j), "
                  "so the fitted value depends on the range"),
        table_row("fig7_exponent_stress_Gm",
                  f"exponent of abs(sigma_r) ~ G_m^k, G_m = {lo / 1e6:g}-{hi / 1e6:g} MPa "
                  "(least squares, same roots)", case, "-", PAPER_EXPONENT_STRESS, ks,
                  "the paper's 0.796 is derived, 1 + 2(-0.102), from sigma ~ G_m lambda^2 "
                  f"(lambda^-4 neglected); eq. (23) gives {1 + 2 * EQ23_EXPONENT:.3f}"),
        table_row("fig7_exponent_stress_Gm_derived",
                  "1 + 2k: the paper's derivation of the stress exponent (sigma ~ G_m lambda^2)",
                  case, "-", PAPER_EXPONENT_STRESS, 1.0 + 2.0 * k,
                  "k fitted above; the exact fit of abs(sigma_r) (row above) also keeps lambda^-4"),
    ]


def _parameter_rows(key: str, eq: dict, ranges: dict) -> list[dict]:
    """The log-slopes of the final stretch in ``key`` (both gels, their ratio) and the range
    of the constrained gel's final stress."""
    statement = FIG7_STATEMENTS[key]
    name = key.split(".")[1]
    v = ranges[key]["dense"]
    rng = f"{name} = {v[0]:.4g}-{v[-1]:.4g}"
    rows, slopes = [], {}
    for c in FIG7_CASES:
        slopes[c] = _log_slope(eq[(key, c)])
        lam = eq[(key, c)].column("final_stretch")
        rows.append(table_row(
            f"fig7_log_slope_{name}:{c}",
            f"d ln(lambda_eq) / d ln({name}) over {rng} (least squares)", c, "-", None,
            slopes[c], f"paper: {statement}; lambda_eq from {lam.min():.4f} to "
            f"{lam.max():.4f}"))
    rows.append(table_row(
        f"fig7_log_slope_ratio_{name}",
        f"ratio of the log-slopes d ln(lambda)/d ln({name}), constrained / free",
        "membrane-2.24MPa/free", "-", None,
        slopes["membrane-2.24MPa"] / slopes["free"], f"paper: {statement}"))
    s = eq[(key, "membrane-2.24MPa")]
    sig = np.abs(s.column("final_surface_stress_Pa"))
    sig0 = abs(equilibrium_stress(s.base))
    rows.append(table_row(
        f"fig7_stress_range_{name}:membrane-2.24MPa",
        f"(max - min) / abs(sigma_r(preset)) of the final surface stress over {rng}",
        "membrane-2.24MPa", "-", None, (sig.max() - sig.min()) / sig0,
        "paper (Fig. 7 caption): 'for other parameters, the value of the stress remains "
        f"almost constant'; abs(sigma_r) from {sig.min() / 1e6:.3f} to {sig.max() / 1e6:.3f} "
        "MPa"))
    return rows


def _fig7_table(fits: dict, eq: dict, ranges: dict, check: dict) -> list[dict]:
    """The Fig. 7 rows of the paper table (``check``: :func:`_transient_vs_roots` and
    ``n_runs``)."""
    rows = _gm_rows(fits, eq)
    for key in FIG7_STATEMENTS:
        rows += _parameter_rows(key, eq, ranges)
    rows.append(table_row(
        "fig7_transient_vs_root",
        f"max abs(final stretch / root - 1) of the {check['n_ok']} Fig. 7 FEM curves "
        f"({check['n_runs']} distinct runs, tau_end = {FIG7_TAU_END:g})", "all Fig. 7 runs",
        "-", None, check["worst"],
        f"surface stress: max relative difference {check['worst_sig']:.2e}; "
        f"{check['n_failed']} runs failed"))
    return rows


# ----------------------------------------------------------------- the figure ----
