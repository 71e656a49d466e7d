"""The paper's Figs. 3-8 and its table of reported numbers: ``gelswell paper``.

    gelswell paper [--out DIR] [--quick]

runs the paper's three cases (:data:`gelswell.model.parameters.PAPER_CASES`) and their constant-chi
variants (:data:`CONSTANT_CHI_CASES`: chi1 = 0, alpha = 220, paper section 7.1) with the FEM
solver to 20 h under the paper's time scale (MODEL.md section 7), saves each case's outputs
(``DIR/CASE/history.csv``, ``profiles.npz``, ``summary.json``), fits the Tanaka-Fillmore
linear model to the three full-model histories (:func:`tf_fits`, paper section 7.2), runs the
parametric study of Fig. 7 (:func:`gelswell.studies.sweep.paper_fig7`), draws ``fig3`` ... ``fig8``
(PNG and PDF) and writes ``paper_table.md`` / ``paper_table.csv``: every number the paper
reports (MODEL.md section 9) next to the computed one.

The figures can be rebuilt from saved outputs without re-running the solver::

    from gelswell import figures
    results = figures.load_cases("results/paper")
    figures.make_figures(results, "results/paper")          # Figs. 3-6
    cchi = figures.load_cases("results/paper", figures.CONSTANT_CHI_CASES)
    figures.fig8(results, cchi, figures.tf_fits(results), Path("results/paper"))

Sign convention: the pore pressure here is ``p = mu - mu_mix``, positive in compression; the
paper plots the same quantity with the opposite sign (about -1.25 MPa in the constrained gel).
Total true stresses are negative in compression, as in the paper.
"""
from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path
from typing import Mapping

import numpy as np

from gelswell.errors import ParameterError
from gelswell.model.presets import PAPER_CASES, preset
from gelswell.results import SwellingResult
from gelswell.studies.plotting import pyplot, save
from gelswell.studies.tables import table_row

#: Reduced resolution of ``--quick`` (coarser meshes struggle with the initial jump).
QUICK_VALUES = {"numerics.n_elements": 120, "numerics.n_steps": 120}
#: Labels and line styles of the three cases.
CASE_LABELS = {"free": "free", "membrane-1.14MPa": r"$G_m$ = 1.14 MPa",
               "membrane-2.24MPa": r"$G_m$ = 2.24 MPa"}
CASE_COLORS = {"free": "tab:blue", "membrane-1.14MPa": "tab:orange",
               "membrane-2.24MPa": "tab:green"}
#: The two cases of the profile figures (Figs. 3-5), as in the paper.
PROFILE_CASES = ("free", "membrane-2.24MPa")
#: Comparison times of the free/constrained radius ratio (h).
RATIO_TIMES_H = (1.0, 5.0, 20.0)
#: Fraction of the stretch change defining "time to equilibrium".
EQ_FRACTION = 0.95
#: Early-time power-law window (past the start-up shift, whose lambda(0) - 1 = 0.0066 bends the
#: curve at the earliest times): from the first time at which lambda - 1 exceeds
#: FIT_START_FACTOR times its initial value (the start-up shift) to the first time at which
#: lambda - 1 reaches FIT_END_FRACTION of the equilibrium strain lambda_eq - 1.
FIT_START_FACTOR = 10.0
FIT_END_FRACTION = 0.3
FIT_WINDOW_TEXT = (f"early-time window: from the first time at which lambda-1 exceeds "
                   f"{FIT_START_FACTOR:g}x its initial value to the first time at which it "
                   f"reaches {FIT_END_FRACTION:.0%} of lambda_eq-1; least squares of "
                   f"log(lambda-1) against log(t)")
#: Constrained-case pressure/stress profiles: y-range fitted to the outputs from this time (h).
CLIP_BEFORE_H = 1e-2
#: Fig. 6c: the fitted power laws are drawn this factor above the curves.
FIT_SHIFT = 1.6
#: Fig. 8: the constant-chi variants of the paper's cases (paper section 7.1).
CONSTANT_CHI_CASES = tuple(f"{c}-constant-chi" for c in PAPER_CASES)
#: Fig. 8: the TF model is fitted at this many equally spaced times over the run (including
#: t = 0), like a measured curve, with relative (log) residuals.
TF_FIT_POINTS = 81
#: Fig. 8: the "known final radius" given to the TF fit: ``"root"`` (default; the exact
#: equilibrium of the full model) or ``"last"`` (the last computed radius, as an
#: experimentalist would take the last measurement).
TF_FINAL_RADIUS = "root"
FIGURES = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8")
#: Figures drawn by :func:`make_figures` from the three paper cases alone.
CASE_FIGURES = ("fig3", "fig4", "fig5", "fig6")


# ------------------------------------------------------------------- running ----
def case_parameters(name: str, quick: bool = False):
    params = preset(name)
    return params.with_values(QUICK_VALUES) if quick else params


def run_cases(out: str | Path | None = None, *, quick: bool = False, hours: float = 20.0,
              progress: bool = True, cases=PAPER_CASES) -> dict[str, SwellingResult]:
    """Run the paper's cases with the FEM solver; save each into ``out/CASE`` if given."""
    from gelswell.api import simulate
    results = {}
    for i, name in enumerate(cases, 1):
        t0 = time.perf_counter()
        res = simulate(case_parameters(name, quick), solver="fem", hours=hours,
                       out_dir=None if out is None else Path(out) / name, progress=progress)
        if out is not None and _is_root():
            res.save(Path(out) / name)
        results[name] = res
        if progress and _is_root():
            print(f"[{i}/{len(cases)}] {name}: final stretch {res.final_stretch:.5f} at "
                  f"{res.time_h[-1]:.3g} h (equilibrium {res.equilibrium_stretch:.5f}), "
                  f"{time.perf_counter() - t0:.1f} s", flush=True)
    return results


def load_cases(out: str | Path, cases=PAPER_CASES) -> dict[str, SwellingResult]:
    """Read back the outputs :func:`run_cases` saved."""
    return {name: SwellingResult.load(Path(out) / name) for name in cases}


def _is_root() -> bool:
    try:
        from gelswell.mpi import is_root
        return is_root()
    except Exception:  # pragma: no cover
        return True


# ------------------------------------------------------------------ analysis ----
def power_law_fit(res: SwellingResult) -> dict:
    """Early-time power law ``lambda - 1 = A t^k`` of the surface strain (window: see
    :data:`FIT_WINDOW_TEXT`).  Returns exponent, prefactor (t in h), window (h), n_points."""
    t = np.asarray(res.time_h, dtype=float)
    eps = np.asarray(res.stretch, dtype=float) - 1.0
    lam_eq = res.equilibrium_stretch if math.isfinite(res.equilibrium_stretch) else res.stretch[-1]
    eps0 = eps[0]
    start = np.nonzero(eps >= FIT_START_FACTOR * eps0)[0]
    end = np.nonzero(eps >= FIT_END_FRACTION * (lam_eq - 1.0))[0]
    nan = dict(exponent=math.nan, prefactor=math.nan, t_start_h=math.nan, t_end_h=math.nan,
               n_points=0)
    if start.size == 0 or end.size == 0:
        return nan
    i0, i1 = int(start[0]), int(end[0])
    sel = slice(i0, i1 + 1)
    if i1 - i0 < 2 or np.any(t[sel] <= 0):
        return nan
    k, logA = np.polyfit(np.log(t[sel]), np.log(eps[sel]), 1)
    return dict(exponent=float(k), prefactor=float(np.exp(logA)), t_start_h=float(t[i0]),
                t_end_h=float(t[i1]), n_points=i1 - i0 + 1)


def _equilibria(results: Mapping[str, SwellingResult]):
    """Exact final states of the cases (the root does not depend on the numerics)."""
    from gelswell.model import equilibrium
    for name in results:
        if name not in PAPER_CASES + CONSTANT_CHI_CASES:
            raise ParameterError(f"unknown case {name!r}: the paper table needs one of "
                                 + ", ".join(PAPER_CASES + CONSTANT_CHI_CASES) + ".")
    return {name: equilibrium.solve(preset(name)) for name in results}


def _dry_radius(res: SwellingResult) -> float:
    a = res.parameters.get("geometry.a") if res.parameters else None
    return float(a) if a is not None else preset("free").geometry.a


def tf_fit(res: SwellingResult, *, final_radius: str = TF_FINAL_RADIUS,
           n_points: int = TF_FIT_POINTS):
    """Fit the Tanaka-Fillmore model (:func:`gelswell.reduced.tanaka_fillmore.fit_tf`) to a surface history.

    As in the paper (section 7.2) the initial and final radii are given: the initial radius is
    the computed one at t = 0 (``a_dry lambda(0)``, lambda(0) = J0^(1/3)), the final one the
    equilibrium root (``final_radius="root"``) or the last computed radius (``"last"``).
    The history is sampled at ``n_points`` equally spaced times (t = 0 included), like a
    measured curve; residuals are relative (log).  A membrane case fits ``D`` and the
    membrane number ``E_m/K``; a free case ``D`` alone.  Lengths in m, ``D`` in m^2/s (the
    TF ``D`` lives on the final-size sphere: it is not the nonlinear ``D(J)``).
    """
    from gelswell.reduced import tanaka_fillmore as linear
    if final_radius not in ("root", "last"):
        raise ParameterError(f"unknown final radius {final_radius!r}: choose 'root' or 'last'.")
    a_dry = _dry_radius(res)
    lam0 = float(res.stretch[0])
    lam_f = (res.equilibrium_stretch if final_radius == "root"
             and math.isfinite(res.equilibrium_stretch) else float(res.stretch[-1]))
    t = np.linspace(0.0, float(res.time_s[-1]), n_points)
    lam = res.stretch_at(t)
    constrained = res.parameters.get("membrane.law", "none") != "none"
    return linear.fit_tf(t, lam / lam0, initial_radius=a_dry * lam0,
                         final_radius=a_dry * lam_f, constrained=constrained)


def tf_fits(results: Mapping[str, SwellingResult], **kwargs) -> dict:
    """:func:`tf_fit` of every case."""
    return {name: tf_fit(res, **kwargs) for name, res in results.items()}


def tf_stretch(fit, time_s, dry_radius: float) -> np.ndarray:
    """The fitted TF surface radius over ``dry_radius`` at ``time_s`` (exact modes)."""
    from gelswell.reduced import tanaka_fillmore as linear
    a0, a = fit.initial_radius, fit.final_radius
    modes = linear.surface_modes(fit.beta, linear.fit_n_modes(fit.beta))
    v = modes(fit.D * np.asarray(time_s, dtype=float) / a**2)
    return (a + (a - a0) * v) / dry_radius


#: The paper's final stretches (MODEL.md section 9; 1.14 MPa read off its Fig. 6a).
PAPER_STRETCH = {"free": 3.18, "membrane-1.14MPa": 1.64, "membrane-2.24MPa": 1.56}


def paper_table(results: Mapping[str, SwellingResult],
                constant_chi: Mapping[str, SwellingResult] | None = None,
                tf: Mapping | None = None, extra_rows=()) -> list[dict]:
    """Rows ``key, quantity, case, unit, paper, computed, rel_diff, comment``.

    ``results``: the paper's cases; ``constant_chi``: their constant-chi variants (keys of
    :data:`CONSTANT_CHI_CASES`); ``tf``: :func:`tf_fits` of ``results``; ``extra_rows``:
    rows made elsewhere (Fig. 7), appended as they are."""
    eq = _equilibria(results)
    rows: list[dict] = []

    def add(key, quantity, case, unit, paper, computed, comment=""):
        rows.append(table_row(key, quantity, case, unit, paper, computed, comment))

    paper_stretch = PAPER_STRETCH
    for name, res in results.items():
        lam20, lam_eq = res.final_stretch, eq[name].stretch
        t_end = res.time_h[-1]
        add(f"final_stretch_transient:{name}", f"surface stretch at {t_end:.3g} h (transient FEM)",
            name, "-", paper_stretch.get(name), lam20,
            "not fully equilibrated at 20 h: below the root by "
            f"{(lam_eq - lam20) / lam_eq:.2%}" if (lam_eq - lam20) / lam_eq > 1e-3 else
            f"within {abs(lam_eq - lam20) / lam_eq:.1e} of the root")
        cmt = ""
        if name == "membrane-1.14MPa":
            cmt = "paper reads 'about 1.64' off its Fig. 6a; the membrane law eq. 21 gives 1.667"
        add(f"final_stretch_root:{name}", "equilibrium stretch (exact root)", name, "-",
            paper_stretch.get(name), lam_eq, cmt)
    paper_phi = {"free": 0.97, "membrane-2.24MPa": 0.74}
    for name in results:
        st = eq[name]
        add(f"fluid_fraction_root:{name}", "final fluid fraction 1 - 1/J (root)", name, "-",
            paper_phi.get(name), st.fluid_fraction,
            "" if name in paper_phi else "not reported by the paper")
        res = results[name]
        if "fluid_fraction" in res.profiles:
            phi_s = float(res.profiles["fluid_fraction"][-1, -1])
            add(f"fluid_fraction_transient:{name}",
                f"surface fluid fraction at {res.time_h[-1]:.3g} h (transient)", name, "-",
                paper_phi.get(name), phi_s,
                "" if name in paper_phi else "not reported by the paper")
    paper_D = {"free": 1.02e-8, "membrane-1.14MPa": 4.53e-10, "membrane-2.24MPa": 3.19e-10}
    for name in results:
        add(f"D_inf:{name}", "D(J_inf) = D0 (J-1)/J J^beta", name, "m^2/s", paper_D.get(name),
            eq[name].D_inf_m2_s, "the paper rounds J_inf; D depends on J^(beta+1)")
    c = "membrane-2.24MPa"
    if c in results:
        res = results[c]
        add(f"pore_pressure_root_abs:{c}", "|pore pressure| at equilibrium (root)", c, "MPa",
            1.25, abs(eq[c].pore_pressure_Pa) / 1e6,
            "magnitudes compared: our p = mu - mu_mix is > 0 in compression, the paper plots it "
            "negative; the paper reads ~1.25 MPa off Fig. 5 before full equilibrium")
        if "pore_pressure_Pa" in res.profiles:
            p20 = float(res.profiles["pore_pressure_Pa"][-1, -1])
            add(f"pore_pressure_transient_abs:{c}",
                f"|surface pore pressure| at {res.time_h[-1]:.3g} h (transient)", c, "MPa", 1.25,
                abs(p20) / 1e6, "magnitudes compared (sign convention as above)")
        add(f"surface_stress_root_abs:{c}", "|surface radial stress| at equilibrium (root)", c,
            "MPa", 1.44, abs(eq[c].surface_stress_Pa) / 1e6,
            "paper value is the measured blocking stress (at stretch 1.53), not a simulation")
        add(f"surface_stress_transient_abs:{c}",
            f"|surface radial stress| at {res.time_h[-1]:.3g} h (transient)", c, "MPa", 1.44,
            abs(float(res.surface_stress_Pa[-1])) / 1e6,
            "measured blocking stress vs simulated total radial stress")
    paper_teq = {"free": 5.0, "membrane-1.14MPa": 15.0, "membrane-2.24MPa": 15.0}
    for name, res in results.items():
        t95 = res.time_to_fraction(EQ_FRACTION)
        add(f"time_to_equilibrium:{name}",
            f"time to {EQ_FRACTION:.0%} of the equilibrium stretch change", name, "h",
            paper_teq.get(name), t95 / 3600.0 if math.isfinite(t95) else math.nan,
            "paper: 'about' (read off Fig. 6a by eye, no definition given); ours: first t "
            f"with (lambda-lambda0)/(lambda_eq-lambda0) >= {EQ_FRACTION}")
    for name, res in results.items():
        fit = power_law_fit(res)
        add(f"early_exponent:{name}", "early-time exponent of lambda - 1 ~ t^k", name, "-",
            0.5, fit["exponent"],
            f"fit over {fit['t_start_h']:.2g}-{fit['t_end_h']:.2g} h ({fit['n_points']} points); "
            "paper fits experiments over the first hours")
    if "free" in results and c in results:
        free, con = results["free"], results[c]
        for th in RATIO_TIMES_H:
            ratio = float(free.stretch_at(th * 3600.0) / con.stretch_at(th * 3600.0))
            add(f"radius_ratio:{th:g}h", f"radius ratio free / 2.24 MPa at {th:g} h",
                "free/membrane-2.24MPa", "-", 2.0, ratio,
                "paper: 'about twice' (3.18/1.56 = 2.04 at the end); each case has its own "
                "time unit a^2/D(J_inf)")
    if constant_chi:
        rows += constant_chi_rows(results, constant_chi)
    if tf:
        rows += tf_rows(results, tf)
    rows += list(extra_rows)
    return rows


def constant_chi_rows(results: Mapping[str, SwellingResult],
                      constant_chi: Mapping[str, SwellingResult]) -> list[dict]:
    """Final stretches of the constant-chi variants (paper section 7.1: chi1 = 0, alpha = 220,
    'closely resembles' the full model; the paper's values are its measured final sizes)."""
    from gelswell.model import equilibrium
    eq = _equilibria(constant_chi)
    rows = []
    for name, res in constant_chi.items():
        base = name[:-len("-constant-chi")]
        ref = results.get(base)
        lam = res.final_stretch
        cmt = ""
        if ref is not None:
            cmt = (f"full model (chi1 = 0.04, alpha = 300) at {ref.time_h[-1]:.3g} h: "
                   f"{ref.final_stretch:.4f} ({(lam - ref.final_stretch) / ref.final_stretch:+.2%})")
        rows.append(table_row(f"final_stretch_transient:{name}",
                         f"surface stretch at {res.time_h[-1]:.3g} h (constant chi, FEM)",
                         name, "-", PAPER_STRETCH.get(base), lam, cmt))
        root_ref = equilibrium.solve(preset(base)).stretch
        rows.append(table_row(f"final_stretch_root:{name}", "equilibrium stretch (constant chi, root)",
                         name, "-", PAPER_STRETCH.get(base), eq[name].stretch,
                         f"full-model root {root_ref:.4f} "
                         f"({(eq[name].stretch - root_ref) / root_ref:+.2%})"))
    return rows


def tf_rows(results: Mapping[str, SwellingResult], tf: Mapping) -> list[dict]:
    """The TF fits of Fig. 8: fitted D (with standard error), the membrane number beta, and the
    fit residuals.  The paper gives no values (its Fig. 8 shows the curves only)."""
    rows = []
    for name, fit in tf.items():
        res = results.get(name)
        rms = math.sqrt(fit.rss / fit.n_points)
        max_rel = float(np.max(np.abs(fit.fitted_stretch / fit.stretch - 1.0)))
        cmt = (f"+- {fit.D_stderr:.2e} (1 s.e.); fitted to the FEM history at {fit.n_points} "
               f"equal times, radii a0 = {fit.initial_radius * 1e3:.4g} mm, "
               f"a = {fit.final_radius * 1e3:.4g} mm given")
        rows.append(table_row(f"tf_D:{name}", "TF fitted diffusivity D (final-size sphere)", name,
                         "m^2/s", None, fit.D, cmt))
        if fit.constrained:
            rows.append(table_row(f"tf_beta:{name}", "TF fitted surface number beta = E_m a/(K a0)",
                             name, "-", None, fit.beta,
                             f"+- {fit.beta_stderr:.2g} (1 s.e.), shear neglected; "
                             f"corr(D, E_m) = {fit.correlation:.3f}"))
        rows.append(table_row(f"tf_rms_residual:{name}", "TF fit: rms relative residual", name, "-",
                         None, rms, f"max of abs(model/FEM - 1) = {max_rel:.2e}"
                         + ("" if res is None else f" over 0-{res.time_h[-1]:.3g} h")))
    return rows


def _fmt(x, unit="") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    ax = abs(x)
    if ax != 0 and (ax < 1e-3 or ax >= 1e5):
        return f"{x:.3e}"
    return f"{x:.4g}"


def write_table(rows: list[dict], out: str | Path) -> tuple[Path, Path]:
    """``paper_table.csv`` (full precision) and ``paper_table.md`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "paper_table.csv", out / "paper_table.md"
    cols = ("key", "quantity", "case", "unit", "paper", "computed", "rel_diff", "comment")
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([("" if r[k] is None or (isinstance(r[k], float) and not math.isfinite(r[k]))
                         else repr(r[k]) if isinstance(r[k], float) else r[k]) for k in cols])
    lines = ["| quantity | case | unit | paper | computed | rel. diff. | comment |",
             "|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        rd = r["rel_diff"]
        rd_s = "-" if not math.isfinite(rd) else f"{rd:+.1%}"
        lines.append(f"| {r['quantity']} | {r['case']} | {r['unit']} | {_fmt(r['paper'])} | "
                     f"{_fmt(r['computed'])} | {rd_s} | {r['comment']} |")
    lines += ["", f"Time to equilibrium: first time at which (lambda - lambda(0)) / "
              f"(lambda_eq - lambda(0)) reaches {EQ_FRACTION}, lambda the surface stretch, "
              "lambda_eq the exact equilibrium root.",
              f"Early-time exponents: {FIT_WINDOW_TEXT}.",
              "Times use the paper's time scale t = tau a^2 / D(J_inf) (MODEL.md section 7).",
              "Relative difference = (computed - paper) / |paper|."]
    md_path.write_text("\n".join(lines) + "\n")
    return md_path, csv_path


def read_table(path: str | Path) -> dict[str, dict]:
    """``paper_table.csv`` as {key: row} with floats for paper, computed, rel_diff."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for r in rows:
        for k in ("paper", "computed", "rel_diff"):
            r[k] = float(r[k]) if r[k] != "" else math.nan
        out[r["key"]] = r
    return out


# ------------------------------------------------------------------- figures ----
def _hours_label(h: float) -> str:
    if h == 0:
        return "0 h"
    if h < 0.01:
        return f"{h:.1e} h"
    return f"{h:.3g} h"


def _time_colors(n: int):
    import matplotlib
    cmap = matplotlib.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.92, n)]


def _profile_axes(ax, res: SwellingResult, field: str, scale: float = 1.0, legend=False,
                  clip_before_h: float | None = None):
    """Profiles of ``field`` at the stored times.  ``clip_before_h``: fit the y-range to the
    profiles from that time on (the sharp front peaks of the first outputs would flatten the
    rest) and say on the panel how far the clipped peaks go."""
    y = res.profiles[field] * scale
    times_h = np.asarray(res.profile_time_s) / 3600.0
    colors = _time_colors(len(times_h))
    for j in range(len(times_h)):
        ax.plot(res.rho, y[j], color=colors[j], lw=1.2, label=_hours_label(times_h[j]))
    if clip_before_h is not None:
        late = y[times_h >= clip_before_h]
        lo, hi = np.nanmin(late), np.nanmax(late)
        pad = 0.08 * (hi - lo if hi > lo else 1.0)
        ylo, yhi = lo - pad, hi + pad
        ext_lo, ext_hi = np.nanmin(y), np.nanmax(y)
        if ext_lo < ylo or ext_hi > yhi:
            ax.set_ylim(ylo, yhi)
            ext = ext_lo if ylo - ext_lo > ext_hi - yhi else ext_hi
            ax.text(0.98, 0.04 if ext == ext_lo else 0.96,
                    f"front peaks of t < {clip_before_h:g} h clipped\n(extreme {ext:.3g})",
                    transform=ax.transAxes, ha="right", va="bottom" if ext == ext_lo else "top",
                    fontsize=6, color="0.3")
    ax.set_xlim(1.0, 0.0)    # surface (left) to centre (right), as in the paper
    ax.set_xlabel(r"dry radius $\rho = R/a$ (surface $\to$ centre)")
    if legend:
        ax.legend(ncol=2, loc="best", title="time", title_fontsize=7, handlelength=1.5)


def _profile_grid(plt, results, rows, title, clip=()):
    """rows: list of (field, scale, ylabel); one column per profile case."""
    cases = [c for c in PROFILE_CASES if c in results]
    fig, axes = plt.subplots(len(rows), len(cases), figsize=(3.6 * len(cases), 2.5 * len(rows)),
                             squeeze=False, constrained_layout=True)
    letters = "abcdefgh"
    for i, (field, scale, ylabel) in enumerate(rows):
        for j, c in enumerate(cases):
            ax = axes[i, j]
            _profile_axes(ax, results[c], field, scale,
                          clip_before_h=CLIP_BEFORE_H if (field in clip and c != "free")
                          else None)
            ax.set_ylabel(ylabel)
            ax.set_title(f"({letters[i]}) {CASE_LABELS[c]}")
            if i < len(rows) - 1:
                ax.set_xlabel("")
    fig.suptitle(title)
    return fig, axes


def _times_panel(ax, results):
    """Fig. 3d: the stored log-spaced output times of each case (colours as in the profiles)."""
    cases = [c for c in PROFILE_CASES if c in results]
    for k, c in enumerate(cases):
        th = np.asarray(results[c].profile_time_s) / 3600.0
        colors = _time_colors(len(th))
        idx = np.arange(len(th))
        pos = th > 0
        ax.scatter(idx[pos], th[pos], color=np.array(colors)[pos], s=28,
                   marker="o" if k == 0 else "s", edgecolor="k", linewidth=0.4,
                   label=CASE_LABELS[c] + (" (first output at t = 0)" if th[0] == 0 else ""))
        ax.plot(idx[pos], th[pos], color="0.6", lw=0.6, ls="-" if k == 0 else "--", zorder=0)
    ax.set_yscale("log")
    ax.set_xlabel("output index")
    ax.set_ylabel("output time t (h)")
    ax.legend(loc="lower right")
    ax.set_title("(d) log-spaced output times")


def _times_text(ax, results):
    cases = [c for c in PROFILE_CASES if c in results]
    ax.axis("off")
    lines = ["output times (h)", ""]
    th = [np.asarray(results[c].profile_time_s) / 3600.0 for c in cases]
    lines.append("  #   " + "   ".join(f"{CASE_LABELS[c].replace('$', '').replace('_', ''):>14}"
                                       for c in cases))
    for i in range(max(len(t) for t in th)):
        vals = [f"{t[i]:14.3e}" if i < len(t) else " " * 14 for t in th]
        lines.append(f" {i:2d}   " + "   ".join(vals))
    ax.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=7, va="top",
            transform=ax.transAxes)


def fig3(results, out: Path) -> list[Path]:
    plt = pyplot()
    rows = [("stretch_t", 1.0, r"hoop stretch $\lambda_\theta = r/R$"),
            ("fluid_fraction", 1.0, r"fluid fraction $\varphi_f$"),
            ("mu_normalised", 1.0, r"$\tilde\mu = \mu/(\Omega N k_B T)$")]
    cases = [c for c in PROFILE_CASES if c in results]
    fig = plt.figure(figsize=(3.6 * len(cases), 2.5 * 4), constrained_layout=True)
    gs = fig.add_gridspec(4, len(cases))
    letters = "abc"
    for i, (field, scale, ylabel) in enumerate(rows):
        for j, c in enumerate(cases):
            ax = fig.add_subplot(gs[i, j])
            _profile_axes(ax, results[c], field, scale, legend=(i == 0 and j == 0))
            ax.set_ylabel(ylabel)
            ax.set_title(f"({letters[i]}) {CASE_LABELS[c]}")
            if field == "mu_normalised":
                ax.set_yscale("symlog", linthresh=1.0)
                ax.set_ylim(top=0.5)
                ax.set_ylabel(ylabel + " (symlog)")
            if i < len(rows) - 1:
                ax.set_xlabel("")
    _times_panel(fig.add_subplot(gs[3, 0]), results)
    if len(cases) > 1:
        _times_text(fig.add_subplot(gs[3, 1]), results)
    fig.suptitle("Fig. 3: state profiles at log-spaced times (colour: time, dark = early)")
    return save(fig, out, "fig3")


def fig4(results, out: Path) -> list[Path]:
    plt = pyplot()
    rows = [("sigma_eff_r_Pa", 1e-3, r"elastic radial stress $\sigma'_r$ (kPa)"),
            ("sigma_eff_t_Pa", 1e-3, r"elastic hoop stress $\sigma'_\theta$ (kPa)"),
            ("pore_pressure_Pa", 1e-6, "pore pressure p (MPa)\n(> 0 in compression)"),
            ("osmotic_normalised", 1.0, r"$\tilde\Pi = \Pi/(N k_B T)$")]
    fig, axes = _profile_grid(plt, results, rows,
                              "Fig. 4: elastic stresses, pore pressure and osmotic pressure "
                              "(colours as in Fig. 3)", clip={"pore_pressure_Pa"})
    for ax in axes[3]:
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylim(top=0.5)
        ax.set_ylabel(rows[3][2] + " (symlog)")
    axes[0, 0].legend(ncol=2, title="time", title_fontsize=7, fontsize=6, handlelength=1.5)
    return save(fig, out, "fig4")


def fig5(results, out: Path) -> list[Path]:
    plt = pyplot()
    cases = [c for c in PROFILE_CASES if c in results]
    fig = plt.figure(figsize=(7.6, 8.2), constrained_layout=True)
    gs = fig.add_gridspec(3, 2)
    for i, (field, label) in enumerate((("sigma_r_Pa", r"total radial stress $\sigma_r$ (MPa)"),
                                        ("sigma_t_Pa", r"total hoop stress $\sigma_\theta$ (MPa)"))):
        for j, c in enumerate(cases[:2]):
            ax = fig.add_subplot(gs[i, j])
            _profile_axes(ax, results[c], field, 1e-6, legend=(i == 0 and j == 0),
                          clip_before_h=None if c == "free" else CLIP_BEFORE_H)
            ax.set_ylabel(label)
            ax.set_title(f"({'ab'[i]}) {CASE_LABELS[c]}")
            if i == 0:
                ax.set_xlabel("")
    ax = fig.add_subplot(gs[2, 0])
    for c, res in results.items():
        t = res.time_h
        pos = t > 0
        ax.plot(t[pos], res.surface_stress_Pa[pos] / 1e6, color=CASE_COLORS[c],
                label=CASE_LABELS[c])
    ax.set_xscale("log")
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"surface total radial stress $\sigma_r(a)$ (MPa)")
    ax.set_title("(c) surface radial stress (< 0: compressive)")
    ax.legend()
    ax = fig.add_subplot(gs[2, 1])
    for c, res in results.items():
        if res.surface_osmotic_normalised is None:
            continue
        t = res.time_h
        pos = t > 0
        ax.plot(t[pos], res.surface_osmotic_normalised[pos], color=CASE_COLORS[c], ls="-",
                label=CASE_LABELS[c] + r": $\tilde\Pi$")
        ax.plot(t[pos], res.surface_pore_normalised[pos], color=CASE_COLORS[c], ls="--",
                label=CASE_LABELS[c] + r": $p/(N k_B T)$")
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("time t (h)")
    ax.set_ylabel("normalised surface value")
    ax.set_title(r"(d) surface $\tilde\mu = \tilde\Pi + p/(N k_B T) = 0$")
    ax.legend(ncol=1, fontsize=6)
    fig.suptitle("Fig. 5: total stresses (profiles: colours as in Fig. 3) and surface histories")
    return save(fig, out, "fig5")


def fig6(results, out: Path, *, show_fit_window: bool = True) -> list[Path]:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11.5, 3.6), constrained_layout=True)
    ax = axes[0]
    for c, res in results.items():
        ax.plot(res.time_h, res.stretch, color=CASE_COLORS[c], label=CASE_LABELS[c])
        if math.isfinite(res.equilibrium_stretch):
            ax.axhline(res.equilibrium_stretch, color=CASE_COLORS[c], ls="--", lw=0.9)
    ax.plot([], [], color="k", ls="--", lw=0.9, label="equilibrium (root)")
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"surface stretch $\lambda = a(t)/a_0$")
    ax.set_title("(a) swelling kinetics")
    ax.legend()
    ax = axes[1]
    for c, res in results.items():
        ax.plot(res.time_h, res.surface_stress_Pa / 1e6, color=CASE_COLORS[c],
                label=CASE_LABELS[c])
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"surface total radial stress $\sigma_r(a)$ (MPa)")
    ax.set_title("(b) actuation stress (< 0: compressive)")
    ax.legend()
    ax = axes[2]
    for c, res in results.items():
        t = res.time_h
        pos = t > 0
        ax.loglog(t[pos], res.stretch[pos] - 1.0, color=CASE_COLORS[c], label=CASE_LABELS[c])
        fit = power_law_fit(res)
        if math.isfinite(fit["exponent"]):
            # the fitted line, drawn FIT_SHIFT times above the data so that it stays visible
            tf = np.geomspace(fit["t_start_h"] / 3, fit["t_end_h"] * 3, 20)
            yf = FIT_SHIFT * fit["prefactor"] * tf ** fit["exponent"]
            ax.loglog(tf, yf, color=CASE_COLORS[c], ls="--", lw=1.3,
                      label=f"fit: exponent {fit['exponent']:.2f} "
                      f"({fit['t_start_h']:.1g}-{fit['t_end_h']:.2g} h)")
    ax.set_xlim(1e-5, 30)
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"strain $\lambda - 1$")
    ax.set_title(f"(c) early-time power laws (fits shifted x{FIT_SHIFT:g})")
    ax.legend(fontsize=6, loc="lower right")
    fig.suptitle("Fig. 6: surface stretch, actuation stress and early-time power laws "
                 "(time scale t = tau a^2/D(J_inf))")
    return save(fig, out, "fig6")


def fig8(results: Mapping[str, SwellingResult], constant_chi: Mapping[str, SwellingResult],
         tf: Mapping, out: Path) -> list[Path]:
    """Fig. 8: full model (reference), constant chi (chi1 = 0, alpha = 220) and the TF fits."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.9), constrained_layout=True)
    ax, bx = axes
    for c, res in results.items():
        col = CASE_COLORS.get(c, "k")
        t = np.asarray(res.time_s)
        ax.plot(res.time_h, res.stretch, color=col, lw=1.6, label=f"{CASE_LABELS[c]}: full model")
        cc = constant_chi.get(f"{c}-constant-chi")
        if cc is not None:
            ax.plot(cc.time_h, cc.stretch, color=col, ls=":", lw=1.6, label=r"constant $\chi$")
            bx.plot(res.time_h, cc.stretch_at(t) / res.stretch - 1.0, color=col, ls=":")
        fit = tf.get(c)
        if fit is not None:
            lam_tf = tf_stretch(fit, t, _dry_radius(res))
            lab = f"TF fit: D = {fit.D:.3g} $\\pm$ {fit.D_stderr:.1g} m$^2$/s"
            if fit.constrained:
                lab += f", $\\beta$ = {fit.beta:.3g}"
            ax.plot(res.time_h, lam_tf, color=col, ls="--", lw=1.2, label=lab)
            bx.plot(res.time_h, lam_tf / res.stretch - 1.0, color=col, ls="--")
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"surface stretch $\lambda = a(t)/a_{\rm dry}$")
    ax.set_title("(a) full model (solid), constant $\\chi$ (dotted), Tanaka-Fillmore (dashed)")
    ax.legend(fontsize=6, loc="center right", bbox_to_anchor=(1.0, 0.62))
    bx.axhline(0.0, color="0.5", lw=0.8)
    bx.set_xlabel("time t (h)")
    bx.set_ylabel(r"$\lambda / \lambda_{\rm full} - 1$")
    bx.set_title("(b) relative difference to the full model")
    bx.plot([], [], color="k", ls=":", label=r"constant $\chi$ ($\chi_1$ = 0, $\alpha$ = 220)")
    bx.plot([], [], color="k", ls="--", label="TF fit (radii given, D and $\\beta$ fitted)")
    bx.legend(fontsize=7)
    fig.suptitle("Fig. 8: constant-$\\chi$ model and linear Tanaka-Fillmore fits against the "
                 "full model (chi1 = 0.04, alpha = 300)")
    return save(fig, out, "fig8")


def make_figures(results: Mapping[str, SwellingResult], out: str | Path) -> list[Path]:
    """Draw Figs. 3-6 (PNG + PDF) into ``out`` (Fig. 8: :func:`fig8`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for f in (fig3, fig4, fig5, fig6):
        paths += f(results, out)
    return paths


def make_paper(out: str | Path = "results/paper", *, quick: bool = False,
               progress: bool = True, fig7: bool = True, jobs: int = 1) -> dict:
    """Run the three cases and their constant-chi variants, save them, fit the TF model, run
    the parametric study (``fig7``), draw the figures, write the table."""
    out = Path(out)
    results = run_cases(out, quick=quick, progress=progress)
    cchi = run_cases(out, quick=quick, progress=progress, cases=CONSTANT_CHI_CASES)
    paths, extra = [], []
    if fig7:
        from gelswell.studies.fig7 import paper_fig7
        made7 = paper_fig7(out, quick=quick, progress=progress, jobs=jobs)
        paths += list(made7.get("paths", []))
        extra = list(made7.get("rows", []))
    tf = {}
    if _is_root():
        tf = tf_fits(results)
        paths = make_figures(results, out) + paths + fig8(results, cchi, tf, out)
        paths += list(write_table(paper_table(results, cchi, tf, extra), out))
    return dict(results=results, constant_chi=cchi, tf=tf, paths=paths)


# ----------------------------------------------------------------------- CLI ----
def cmd_paper(args) -> int:
    from gelswell.errors import SolverFailure
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {str(out)!r} exists and is not a folder.")
    t0 = time.perf_counter()
    try:
        made = make_paper(out, quick=args.quick, progress=not args.quiet,
                          fig7=not args.no_fig7, jobs=args.jobs)
    except SolverFailure as exc:
        if _is_root():
            sys.stderr.write(f"gelswell paper: {exc}\n")
        return 3
    if _is_root():
        print(f"paper figures and table written to {out}/ ({len(made['paths'])} files, "
              f"{time.perf_counter() - t0:.1f} s): "
              + ", ".join(p.name for p in made["paths"]))
    return 0


def add_cli(subparsers) -> None:
    """Register ``gelswell paper`` (called by :mod:`gelswell.cli`)."""
    q = subparsers.add_parser(
        "paper", help="reproduce the paper's Figs. 3-8 and its numbers",
        description="Run the paper's three cases (free, G_m = 1.14 and 2.24 MPa) and their "
        "constant-chi variants with the FEM solver to 20 h (paper time scale), save each case "
        "into DIR/CASE, fit the Tanaka-Fillmore model, run the parametric study (Fig. 7), "
        "draw fig3-fig8 (PNG and PDF) and write paper_table.md / paper_table.csv.")
    q.add_argument("--out", default=str(Path("results") / "paper"), metavar="DIR",
                   help="output folder (default results/paper)")
    q.add_argument("--quick", action="store_true",
                   help="reduced resolution (n_elements=120, n_steps=120): well under a minute")
    q.add_argument("--quiet", action="store_true", help="no progress output")
    q.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="processes for the Fig. 7 cases (default 1)")
    q.add_argument("--no-fig7", action="store_true",
                   help="skip Fig. 7 (the parametric study) and its table rows")
    q.set_defaults(func=cmd_paper)
