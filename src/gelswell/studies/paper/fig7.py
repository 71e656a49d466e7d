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
from gelswell.studies.plotting import pyplot, save
from gelswell.studies.sweep.cases import plan_cases
from gelswell.studies.sweep.plots import value_colors
from gelswell.studies.sweep.pool import execute
from gelswell.studies.sweep.result import SweepResult, sweep_rows, write_csv
from gelswell.studies.sweep.run import run_sweep
from gelswell.studies.tables import table_row

#: Membrane moduli of the fitted power laws (Pa) and the number of roots in the fit.
FIT_RANGE_GM = (1e6, 1e7)
FIT_POINTS = 11
#: A wider fit range (three decades), reported beside: it happens to give the paper's -0.102.
FIT_RANGE_GM_WIDE = (1e4, 1e7)
#: Exponent of lambda in eq. (23) of the paper (lambda^8 ~ T/G_m).
EQ23_EXPONENT = -1.0 / 8.0
PAPER_EXPONENT_STRETCH = -0.102
PAPER_EXPONENT_STRESS = 0.796
#: End time (tau = D0 t / a^2) of the Fig. 7 kinetics: every case reaches its equilibrium.
FIG7_TAU_END = 2000.0
#: Reduced numerics of ``quick``.
FIG7_QUICK_VALUES = {"numerics.n_steps": 120}
FIG7_CASES = ("free", "membrane-2.24MPa")
#: Left end of the kinetics axes (tau): nothing visible happens before.
FIG7_TAU_MIN = 1e-4
FIG7_COLORS = {"free": "tab:blue", "membrane-2.24MPa": "tab:red"}
FIG7_CMAPS = {"free": "Blues", "membrane-2.24MPa": "Reds"}
#: The parameters varied for both gels: key, panel letter of its kinetics, symbol.
FIG7_PANELS = (("material.N", "(b)", r"$N$"), ("material.alpha", "(c)", r"$\alpha$"),
               ("material.chi0", "(d)", r"$\chi_0$"))
#: The paper's statement on each of them (the table's comments).
FIG7_STATEMENTS = {
    "material.N": "N matters for free swelling, hardly for constrained (Fig. 7f)",
    "material.alpha": "alpha matters for free swelling, hardly for constrained (Fig. 7g)",
    "material.chi0": "chi0 non-negligible in both cases, less relevant than N and alpha in the "
                     "free case (Fig. 7h)",
}


def fig7_ranges(quick: bool = False) -> dict:
    """Kinetics values and dense equilibrium values of the four parameters of Fig. 7.

    G_m from 1 kPa to 10 MPa (the paper's range); N and alpha a decade either side of the
    preset (the paper: 'centered on the previously fixed value'); chi0 from 0.49 to 0.51.
    The preset value is always one of the kinetics values (exactly)."""
    base = preset("free").material
    nk, nd, ngk, ng = (3, 11, 5, 17) if quick else (5, 21, 9, 41)
    dec = 10.0 ** np.linspace(-1.0, 1.0, nk)
    dense = 10.0 ** np.linspace(-1.0, 1.0, nd)
    return {
        "membrane.G_m": dict(kinetics=[float(x) for x in 10.0 ** np.linspace(3, 7, ngk)],
                             dense=[float(x) for x in 10.0 ** np.linspace(3, 7, ng)],
                             preset=(1.14e6, 2.24e6), label=r"$G_m$ (Pa)"),
        "material.N": dict(kinetics=[float(base.N * x) for x in dec],
                           dense=[float(base.N * x) for x in dense], preset=(base.N,),
                           label=r"$N$ (m$^{-3}$)"),
        "material.alpha": dict(kinetics=[float(base.alpha * x) for x in dec],
                               dense=[float(base.alpha * x) for x in dense],
                               preset=(base.alpha,), label=r"$\alpha$"),
        "material.chi0": dict(kinetics=[float(x) for x in np.linspace(0.49, 0.51, nk)],
                              dense=[float(x) for x in np.linspace(0.49, 0.51, nd)],
                              preset=(base.chi0,), label=r"$\chi_0$"),
    }


# -------------------------------------------------------------- power laws ----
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


def equilibrium_stress(params: Parameters) -> float:
    """The surface stress of the exact equilibrium (Pa)."""
    return equilibrium.solve(params).surface_stress_Pa


def _ok(s: SweepResult) -> list[int]:
    return [i for i, r in enumerate(s.rows) if r["status"] == "ok"]


def _log_slope(s: SweepResult) -> float:
    ok = _ok(s)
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


def _fig7_bases(quick: bool) -> dict[str, Parameters]:
    bases = {c: preset(c) for c in FIG7_CASES}
    if quick:
        bases = {c: p.with_values(FIG7_QUICK_VALUES) for c, p in bases.items()}
    return bases


def paper_fig7(out: str | Path, *, quick: bool = False, progress: bool = True,
               jobs: int = 1, comm=None) -> dict:
    """The paper's Fig. 7: run the kinetics sweeps (FEM, tau up to :data:`FIG7_TAU_END`),
    the dense equilibrium sweeps and the power-law fits; draw ``out/fig7.png`` and
    ``out/fig7.pdf``; the sweeps' csv files go to ``out/fig7/``.

    Returns ``dict(paths=[fig7.png, fig7.pdf], csv_paths=[...], rows=[...], exponents=...,
    max_transient_rel_diff=...)``; ``rows`` have the format of
    :func:`gelswell.studies.paper.paper_table` (no "|" in their texts: they go into a Markdown
    table).  ``quick``: fewer
    kinetics cases and 120 time steps.  Under mpirun the cases are split across the ranks
    (``jobs`` is then ignored); only rank 0 draws and gets paths and rows."""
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
    bases = _fig7_bases(quick)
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
    figs = _fig7_plot(out, kin, eq, fits, ranges, quick)
    if progress:
        print(f"fig7: {check['n_ok']} kinetics curves ({check['n_runs']} distinct runs, "
              f"{check['n_failed']} failed), exponents lambda ~ G_m^{fits['k_stretch']:.4f}, "
              f"|sigma_r| ~ G_m^{fits['k_stress']:.4f}; {time.perf_counter() - t0:.1f} s",
              flush=True)
    return dict(paths=figs, csv_paths=paths, rows=rows, exponents=fits,
                max_transient_rel_diff=check["worst"])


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
def _plain_log(ax) -> None:
    """Plain numbers (not 2x10^0) on a log y axis that spans less than two decades."""
    from matplotlib import ticker
    lo, hi = ax.get_ylim()
    if lo > 0 and hi / lo < 100:
        ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(ticker.FormatStrFormatter("%g"))


def _gm_kinetics_panel(ax, s: SweepResult, cols: list) -> None:
    """(a) G_m kinetics, colour ramp blue -> red with G_m."""
    for i, (r, res) in enumerate(zip(s.rows, s.results)):
        if r["status"] == "ok":
            pos = res.tau > 0
            ax.semilogx(res.tau[pos], res.stretch[pos], color=cols[i],
                        label=f"{s.values[i]:.3g} Pa")
    ax.set_title(r"(a) kinetics, $G_m$ from 1 kPa to 10 MPa")
    ax.legend(fontsize=5.5, ncol=2, title=r"$G_m$", title_fontsize=6)


def _parameter_kinetics_panel(ax, kin: dict, ranges: dict, key: str, letter: str,
                              sym: str) -> None:
    """(b)-(d) kinetics of both gels for the values of ``key`` (thick: the preset value)."""
    import matplotlib
    name = key.split(".")[1]
    for c in FIG7_CASES:
        s = kin[f"{name}-{c}"]
        cmap = matplotlib.colormaps[FIG7_CMAPS[c]]
        shades = [cmap(x) for x in np.linspace(0.35, 1.0, len(s.values))]
        for i in _ok(s):
            res = s.results[i]
            pos = res.tau > 0
            is_preset = any(np.isclose(s.values[i], ranges[key]["preset"]))
            ax.semilogx(res.tau[pos], res.stretch[pos], color=shades[i],
                        lw=1.8 if is_preset else 1.0,
                        label=f"{'free' if c == 'free' else '2.24 MPa'}: {s.values[i]:.3g}")
    ax.set_title(f"{letter} kinetics, {sym} varied (blue free, red 2.24 MPa)")
    ax.legend(fontsize=5, ncol=2)


def _kinetics_row(axes, kin: dict, ranges: dict, cols: list) -> None:
    """The first row: (a)-(d)."""
    _gm_kinetics_panel(axes[0], kin["G_m"], cols)
    for ax, (key, letter, sym) in zip(axes[1:], FIG7_PANELS):
        _parameter_kinetics_panel(ax, kin, ranges, key, letter, sym)
    for ax in axes:
        ax.set_xlim(FIG7_TAU_MIN, FIG7_TAU_END)
        ax.set_xlabel(r"dimensionless time $\tau = D_0 t / a^2$")
        ax.set_ylabel(r"surface stretch $\lambda$")


#: (e) and (i): y label and title of the final stretch and the final stress against G_m.
_GM_FINAL_TEXT = {
    True: (r"final stretch $\lambda$", r"(e) final stretch against $G_m$"),
    False: (r"final |surface radial stress| $|\sigma_r|$ (MPa)",
            r"(i) final stress against $G_m$"),
}


def _gm_final_panel(ax, dense: tuple, kinetic: tuple, colors: list, fit: tuple, fits: dict,
                    ranges: dict, stretch: bool) -> None:
    """(e) (``stretch``) or (i): the roots, the FEM ends, the fitted power law, the presets."""
    Gd, yd = dense
    kfit, A = fit
    lo, hi = fits["range"]
    Gf = np.geomspace(lo, hi, 20)
    paper = PAPER_EXPONENT_STRETCH if stretch else PAPER_EXPONENT_STRESS
    ylabel, title = _GM_FINAL_TEXT[stretch]
    ax.loglog(Gd, yd, color="0.4", lw=1.0, label="equilibrium (exact root)")
    ax.scatter(*kinetic, c=colors, s=22, zorder=3, edgecolor="k", linewidth=0.4,
               label="FEM at the end of (a)")
    ax.loglog(Gf, A * Gf**kfit, "k--", lw=2.2, zorder=4,
              label=f"fit {lo / 1e6:g}-{hi / 1e6:g} MPa: exponent {kfit:.3f}")
    for gp in ranges["membrane.G_m"]["preset"]:
        yp = np.interp(np.log(gp), np.log(Gd), np.log(yd))
        ax.plot([gp], [np.exp(yp)], "x", color="k", ms=8, mew=1.5)
    ax.set_xlabel(r"membrane modulus $G_m$ (Pa)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    eq23 = EQ23_EXPONENT if stretch else 1 + 2 * EQ23_EXPONENT
    ax.text(0.03, 0.04 if stretch else 0.96,
            f"$\\sim G_m^{{{kfit:.3f}}}$ (fit)\npaper: {paper:+.3f}, eq. (23): {eq23:+.3f}",
            transform=ax.transAxes, fontsize=7, va="bottom" if stretch else "top")
    ax.legend(fontsize=6, loc="upper right" if stretch else "lower right")


def _gm_dense(eq: dict) -> tuple:
    """G_m, final stretch and final |sigma_r| (MPa) of the dense equilibrium sweep."""
    g = eq[("membrane.G_m", "membrane-2.24MPa")]
    return (np.array(g.values), g.column("final_stretch"),
            np.abs(g.column("final_surface_stress_Pa")) / 1e6)


def _gm_final_panels(ax_stretch, ax_stress, kin: dict, eq: dict, fits: dict, ranges: dict,
                     cols: list) -> None:
    """(e) final stretch and (i) final stress against G_m."""
    Gd, lamd, sigd = _gm_dense(eq)
    sk = kin["G_m"]
    okk = _ok(sk)
    Gk = np.array(sk.values)[okk]
    colors = [cols[i] for i in okk]
    _gm_final_panel(ax_stretch, (Gd, lamd), (Gk, sk.column("final_stretch")[okk]), colors,
                    (fits["k_stretch"], fits["A_stretch"]), fits, ranges, stretch=True)
    _gm_final_panel(ax_stress, (Gd, sigd),
                    (Gk, np.abs(sk.column("final_surface_stress_Pa")[okk]) / 1e6), colors,
                    (fits["k_stress"], fits["A_stress"] / 1e6), fits, ranges, stretch=False)
    _plain_log(ax_stretch)


def _parameter_final_panel(ax, kin: dict, eq: dict, ranges: dict, j: int, key: str,
                           sym: str) -> None:
    """(f)-(h): final stretch of both gels against ``key`` (roots, FEM ends, presets)."""
    name = key.split(".")[1]
    for c in FIG7_CASES:
        s = eq[(key, c)]
        ax.plot(s.values, s.column("final_stretch"), color=FIG7_COLORS[c],
                label=("free" if c == "free" else r"$G_m$ = 2.24 MPa") + " (root)")
        k = kin[f"{name}-{c}"]
        okc = _ok(k)
        ax.plot(np.array(k.values)[okc], k.column("final_stretch")[okc], "o", ms=4,
                mfc="none", color=FIG7_COLORS[c])
        for vp in ranges[key]["preset"]:
            yp = np.interp(vp, s.values, s.column("final_stretch"))
            ax.plot([vp], [yp], "x", color="k", ms=8, mew=1.5)
    ax.plot([], [], "o", mfc="none", color="0.3", label="FEM, end of kinetics")
    ax.plot([], [], "x", color="k", label="preset value")
    ax.set_yscale("log")
    if key != "material.chi0":     # 0.49-0.51: a log axis would look linear anyway
        ax.set_xscale("log")
    _plain_log(ax)
    ax.set_xlabel(ranges[key]["label"] + ("" if key != "material.chi0" else " (linear)"))
    ax.set_ylabel(r"final stretch $\lambda$ (log)")
    ax.set_title(f"({'fgh'[j - 1]}) final stretch against {sym}")
    ax.legend(fontsize=6)


def _local_exponents_panel(ax, eq: dict, fits: dict) -> None:
    """(j) local exponents of the roots against G_m (grey: the fit range)."""
    Gd, lamd, sigd = _gm_dense(eq)
    lo, hi = fits["range"]
    loc = np.gradient(np.log(lamd), np.log(Gd))
    locs = np.gradient(np.log(sigd), np.log(Gd))
    ax.semilogx(Gd, loc, color="tab:blue", label=r"d ln $\lambda$ / d ln $G_m$ (left)")
    ax.axhline(EQ23_EXPONENT, color="k", ls=":", lw=1, label="eq. (23): -1/8")
    ax.axhline(PAPER_EXPONENT_STRETCH, color="tab:blue", ls="--", lw=0.8,
               label="paper: -0.102")
    ax.axvspan(lo, hi, color="0.9", zorder=0)
    ax.set_xlabel(r"membrane modulus $G_m$ (Pa)")
    ax.set_ylabel(r"local exponent of $\lambda$", color="tab:blue")
    ax.set_title("(j) local exponents of the roots (grey: fit range)")
    ax2 = ax.twinx()
    ax2.semilogx(Gd, locs, color="tab:red", label=r"d ln $|\sigma_r|$ / d ln $G_m$ (right)")
    ax2.axhline(PAPER_EXPONENT_STRESS, color="tab:red", ls="--", lw=0.8, label="paper: 0.796")
    ax2.set_ylabel(r"local exponent of $|\sigma_r|$", color="tab:red")
    ax2.grid(False)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="upper right")


def _other_stress_panel(ax, eq: dict, ranges: dict) -> None:
    """(k) the constrained gel's final stress against the other parameters."""
    for key, style in (("material.N", "-"), ("material.alpha", "--"), ("material.chi0", ":")):
        s = eq[(key, "membrane-2.24MPa")]
        p0 = ranges[key]["preset"][0]
        sig = np.abs(s.column("final_surface_stress_Pa"))
        sig0 = abs(equilibrium_stress(s.base))
        ax.semilogx(np.array(s.values) / p0, sig / sig0, style, color="tab:red",
                    label=key.split(".")[1])
    ax.axhline(1.0, color="0.5", lw=0.6)
    ax.set_xlabel("parameter / preset value")
    ax.set_ylabel(r"$|\sigma_r| / |\sigma_r|$(preset)")
    ax.set_title("(k) final stress of the 2.24 MPa gel, other parameters")
    ax.legend(fontsize=6)


def _exponents_text_panel(ax, fits: dict, quick: bool) -> None:
    """(l) the exponents, ours beside eq. (23) and the paper's."""
    lo, hi = fits["range"]
    ax.axis("off")
    lines = [f"power laws for G_m = {lo / 1e6:g}-{hi / 1e6:g} MPa",
             f"({fits['n']} exact roots, least squares)", "",
             f"{'':14}{'ours':>9}{'eq. 23':>9}{'paper':>9}",
             f"{'lambda':14}{fits['k_stretch']:9.4f}{EQ23_EXPONENT:9.4f}"
             f"{PAPER_EXPONENT_STRETCH:9.3f}",
             f"{'|sigma_r|':14}{fits['k_stress']:9.4f}{1 + 2 * EQ23_EXPONENT:9.4f}"
             f"{PAPER_EXPONENT_STRESS:9.3f}",
             f"{'1 + 2 k':14}{1 + 2 * fits['k_stretch']:9.4f}{'':9}{PAPER_EXPONENT_STRESS:9.3f}",
             "", f"kinetics: FEM{' (quick)' if quick else ''}, tau_end = {FIG7_TAU_END:g}",
             "final values: exact equilibrium roots"]
    ax.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=7.5, va="top",
            transform=ax.transAxes)


def _fig7_plot(out: Path, kin: dict, eq: dict, fits: dict, ranges: dict,
               quick: bool) -> list[Path]:
    """``out/fig7``: kinetics (a)-(d), final values (e)-(i), exponents (j), stress (k),
    table (l)."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 4, figsize=(15.5, 10.5), constrained_layout=True)
    cols = value_colors(kin["G_m"].values, "coolwarm")
    _kinetics_row(axes[0], kin, ranges, cols)
    _gm_final_panels(axes[1, 0], axes[2, 0], kin, eq, fits, ranges, cols)
    for j, (key, _, sym) in enumerate(FIG7_PANELS, start=1):
        _parameter_final_panel(axes[1, j], kin, eq, ranges, j, key, sym)
    _local_exponents_panel(axes[2, 1], eq, fits)
    _other_stress_panel(axes[2, 2], eq, ranges)
    _exponents_text_panel(axes[2, 3], fits, quick)
    fig.suptitle("Fig. 7: parametric study (membrane law eq. 21; blue free, red "
                 r"$G_m$ = 2.24 MPa; crosses: preset values)")
    return save(fig, out, "fig7", tight=False)
