"""The paper table: every number the paper reports (docs/model.md section 9) next to the
computed one, with the relative difference and a comment.

:func:`paper_table` makes the rows from the paper's cases (plus the constant-chi variants,
the Tanaka-Fillmore fits and rows made elsewhere, e.g. Fig. 7); :func:`write_table` writes
``paper_table.csv`` (full precision) and ``paper_table.md``; :func:`read_table` reads the csv
back.  :func:`power_law_fit` is the early-time power law of the table and of Fig. 6c.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Mapping

import numpy as np

from gelswell.model import equilibrium
from gelswell.model.presets import preset
from gelswell.results import SwellingResult
from gelswell.results.outdir import write_atomic
from gelswell.studies.paper.cases import equilibria
from gelswell.studies.tables import table_row

#: The paper's final stretches (docs/model.md section 9; 1.14 MPa read off its Fig. 6a).
PAPER_STRETCH = {"free": 3.18, "membrane-1.14MPa": 1.64, "membrane-2.24MPa": 1.56}
#: The paper's final fluid fractions.
PAPER_FLUID_FRACTION = {"free": 0.97, "membrane-2.24MPa": 0.74}
#: The paper's D(J_inf) (m^2/s).
PAPER_D = {"free": 1.02e-8, "membrane-1.14MPa": 4.53e-10, "membrane-2.24MPa": 3.19e-10}
#: The paper's times to equilibrium (h, read off its Fig. 6a).
PAPER_TIME_TO_EQUILIBRIUM_H = {"free": 5.0, "membrane-1.14MPa": 15.0, "membrane-2.24MPa": 15.0}
#: The constrained case of the pressure/stress rows and of the radius ratio.
CONSTRAINED_CASE = "membrane-2.24MPa"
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
#: the early-time fit's log-spaced times in its window
FIT_POINTS = 64
FIT_WINDOW_TEXT = (f"early-time window: from the first time at which lambda-1 exceeds "
                   f"{FIT_START_FACTOR:g}x its initial value to the first time at which it "
                   f"reaches {FIT_END_FRACTION:.0%} of lambda_eq-1; least squares of "
                   f"log(lambda-1) against log(t) at {FIT_POINTS} log-spaced times (the "
                   "history's cubic spline in log t)")
#: How the table reads a history between its stored steps: ``"cubic"`` (a spline in log t,
#: :meth:`gelswell.results.SwellingResult.series_at`), so that its numbers are properties of
#: the solution and not of where the steps fell (adaptive steps are sparser); version 0.2.0
#: interpolated linearly (``"linear"``; docs/paper.md gives the differences).
INTERPOLATION = "cubic"
TABLE_COLUMNS = ("key", "quantity", "case", "unit", "paper", "computed", "rel_diff", "comment")


def power_law_fit(res: SwellingResult, interpolation: str = INTERPOLATION) -> dict:
    """Early-time power law ``lambda - 1 = A t^k`` of the surface strain (window: see
    :data:`FIT_WINDOW_TEXT`).  Returns exponent, prefactor (t in h), window (h), n_points.

    ``"cubic"`` (the table's): the window's ends are the crossing times of the history's
    cubic spline in log t (:meth:`SwellingResult.series_at`) and the fit is over
    :data:`FIT_POINTS` log-spaced times of that spline, so that the exponent is a property of
    the solution, not of where the steps fell; ``"linear"``: 0.2.0's fit over the stored
    steps from the first one past the start to the first one past the end."""
    stretch = res.series["stretch"]
    t = np.asarray(res.time_h, dtype=float)
    eps = np.asarray(stretch, dtype=float) - 1.0
    lam_eq = res.equilibrium_stretch if math.isfinite(res.equilibrium_stretch) else stretch[-1]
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
    if interpolation == "cubic":
        change = lam_eq - 1.0 - eps0
        ta, tb = (res.time_to_fraction(((FIT_START_FACTOR - 1.0) * eps0) / change, lam_eq,
                                       "cubic"),
                  res.time_to_fraction((FIT_END_FRACTION * (lam_eq - 1.0) - eps0) / change,
                                       lam_eq, "cubic"))
        th = np.geomspace(ta, tb, FIT_POINTS) / 3600.0
        ef = res.stretch_at(th * 3600.0, "cubic") - 1.0
        k, logA = np.polyfit(np.log(th), np.log(ef), 1)
        return dict(exponent=float(k), prefactor=float(np.exp(logA)), t_start_h=ta / 3600.0,
                    t_end_h=tb / 3600.0, n_points=FIT_POINTS)
    k, logA = np.polyfit(np.log(t[sel]), np.log(eps[sel]), 1)
    return dict(exponent=float(k), prefactor=float(np.exp(logA)), t_start_h=float(t[i0]),
                t_end_h=float(t[i1]), n_points=i1 - i0 + 1)


# ------------------------------------------------------------------------ rows ----
def paper_table(results: Mapping[str, SwellingResult],
                constant_chi: Mapping[str, SwellingResult] | None = None,
                tf: Mapping | None = None, extra_rows=(),
                interpolation: str = INTERPOLATION) -> list[dict]:
    """Rows ``key, quantity, case, unit, paper, computed, rel_diff, comment``.

    ``results``: the paper's cases; ``constant_chi``: their constant-chi variants (keys of
    :data:`gelswell.studies.paper.cases.CONSTANT_CHI_CASES`); ``tf``: the
    :func:`gelswell.studies.paper.tf.tf_fits` of ``results``; ``extra_rows``: rows made
    elsewhere (Fig. 7), appended as they are.  ``interpolation``: how the rows read off a
    history between its stored steps (times to 95 %, early exponents, radius ratios;
    :data:`INTERPOLATION`)."""
    eq = equilibria(results)
    rows = (stretch_rows(results, eq) + fluid_fraction_rows(results, eq)
            + diffusivity_rows(results, eq) + constrained_rows(results, eq)
            + time_to_equilibrium_rows(results, interpolation)
            + exponent_rows(results, interpolation) + radius_ratio_rows(results, interpolation))
    if constant_chi:
        rows += constant_chi_rows(results, constant_chi)
    if tf:
        rows += tf_rows(results, tf)
    rows += list(extra_rows)
    return rows


def stretch_rows(results: Mapping[str, SwellingResult], eq: Mapping) -> list[dict]:
    """Final stretch of each case: at the end of the run and the exact root."""
    rows = []
    for name, res in results.items():
        lam20, lam_eq = res.final_stretch, eq[name].stretch
        t_end = res.time_h[-1]
        below = (lam_eq - lam20) / lam_eq
        cmt = (f"not fully equilibrated at 20 h: below the root by {below:.2%}" if below > 1e-3
               else f"within {abs(lam_eq - lam20) / lam_eq:.1e} of the root")
        rows.append(table_row(f"final_stretch_transient:{name}",
                              f"surface stretch at {t_end:.3g} h (transient FEM)", name, "-",
                              PAPER_STRETCH.get(name), lam20, cmt))
        cmt = ""
        if name == "membrane-1.14MPa":
            cmt = "paper reads 'about 1.64' off its Fig. 6a; the membrane law eq. 21 gives 1.667"
        rows.append(table_row(f"final_stretch_root:{name}", "equilibrium stretch (exact root)",
                              name, "-", PAPER_STRETCH.get(name), lam_eq, cmt))
    return rows


def fluid_fraction_rows(results: Mapping[str, SwellingResult], eq: Mapping) -> list[dict]:
    """Final fluid fraction: the root's and the transient surface value."""
    rows = []
    for name, res in results.items():
        paper = PAPER_FLUID_FRACTION.get(name)
        cmt = "" if name in PAPER_FLUID_FRACTION else "not reported by the paper"
        rows.append(table_row(f"fluid_fraction_root:{name}", "final fluid fraction 1 - 1/J (root)",
                              name, "-", paper, eq[name].fluid_fraction, cmt))
        if "fluid_fraction" in res.profiles:
            phi_s = float(res.profiles["fluid_fraction"][-1, -1])
            rows.append(table_row(f"fluid_fraction_transient:{name}",
                                  f"surface fluid fraction at {res.time_h[-1]:.3g} h (transient)",
                                  name, "-", paper, phi_s, cmt))
    return rows


def diffusivity_rows(results: Mapping[str, SwellingResult], eq: Mapping) -> list[dict]:
    """D(J_inf) of each case."""
    return [table_row(f"D_inf:{name}", "D(J_inf) = D0 (J-1)/J J^beta", name, "m^2/s",
                      PAPER_D.get(name), eq[name].D_inf_m2_s,
                      "the paper rounds J_inf; D depends on J^(beta+1)")
            for name in results]


def constrained_rows(results: Mapping[str, SwellingResult], eq: Mapping) -> list[dict]:
    """Pore pressure and surface stress of the 2.24 MPa gel (magnitudes: signs differ)."""
    c = CONSTRAINED_CASE
    if c not in results:
        return []
    res = results[c]
    t_end = res.time_h[-1]
    rows = [table_row(
        f"pore_pressure_root_abs:{c}", "|pore pressure| at equilibrium (root)", c, "MPa", 1.25,
        abs(eq[c].pore_pressure_Pa) / 1e6,
        "magnitudes compared: our p = mu - mu_mix is > 0 in compression, the paper plots it "
        "negative; the paper reads ~1.25 MPa off Fig. 5 before full equilibrium")]
    if "pore_pressure_Pa" in res.profiles:
        p20 = float(res.profiles["pore_pressure_Pa"][-1, -1])
        rows.append(table_row(f"pore_pressure_transient_abs:{c}",
                              f"|surface pore pressure| at {t_end:.3g} h (transient)", c, "MPa",
                              1.25, abs(p20) / 1e6,
                              "magnitudes compared (sign convention as above)"))
    rows.append(table_row(
        f"surface_stress_root_abs:{c}", "|surface radial stress| at equilibrium (root)", c,
        "MPa", 1.44, abs(eq[c].surface_stress_Pa) / 1e6,
        "paper value is the measured blocking stress (at stretch 1.53), not a simulation"))
    rows.append(table_row(
        f"surface_stress_transient_abs:{c}",
        f"|surface radial stress| at {t_end:.3g} h (transient)", c, "MPa", 1.44,
        abs(float(res.series["surface_stress_Pa"][-1])) / 1e6,
        "measured blocking stress vs simulated total radial stress"))
    return rows


def time_to_equilibrium_rows(results: Mapping[str, SwellingResult],
                             interpolation: str = INTERPOLATION) -> list[dict]:
    """Time to :data:`EQ_FRACTION` of the stretch change."""
    rows = []
    for name, res in results.items():
        t95 = res.time_to_fraction(EQ_FRACTION, interpolation=interpolation)
        rows.append(table_row(
            f"time_to_equilibrium:{name}",
            f"time to {EQ_FRACTION:.0%} of the equilibrium stretch change", name, "h",
            PAPER_TIME_TO_EQUILIBRIUM_H.get(name),
            t95 / 3600.0 if math.isfinite(t95) else math.nan,
            "paper: 'about' (read off Fig. 6a by eye, no definition given); ours: first t "
            f"with (lambda-lambda0)/(lambda_eq-lambda0) >= {EQ_FRACTION} ({interpolation} "
            "interpolation between the stored steps)"))
    return rows


def exponent_rows(results: Mapping[str, SwellingResult],
                  interpolation: str = INTERPOLATION) -> list[dict]:
    """The early-time exponents of :func:`power_law_fit`."""
    rows = []
    for name, res in results.items():
        fit = power_law_fit(res, interpolation)
        rows.append(table_row(
            f"early_exponent:{name}", "early-time exponent of lambda - 1 ~ t^k", name, "-",
            0.5, fit["exponent"],
            f"fit over {fit['t_start_h']:.2g}-{fit['t_end_h']:.2g} h ({fit['n_points']} points); "
            "paper fits experiments over the first hours"))
    return rows


def radius_ratio_rows(results: Mapping[str, SwellingResult],
                      interpolation: str = INTERPOLATION) -> list[dict]:
    """Free over 2.24 MPa radius at :data:`RATIO_TIMES_H`."""
    c = CONSTRAINED_CASE
    if "free" not in results or c not in results:
        return []
    free, con = results["free"], results[c]
    rows = []
    for th in RATIO_TIMES_H:
        ratio = float(free.stretch_at(th * 3600.0, interpolation)
                      / con.stretch_at(th * 3600.0, interpolation))
        rows.append(table_row(
            f"radius_ratio:{th:g}h", f"radius ratio free / 2.24 MPa at {th:g} h",
            "free/membrane-2.24MPa", "-", 2.0, ratio,
            "paper: 'about twice' (3.18/1.56 = 2.04 at the end); each case has its own "
            "time unit a^2/D(J_inf)"))
    return rows


def constant_chi_rows(results: Mapping[str, SwellingResult],
                      constant_chi: Mapping[str, SwellingResult]) -> list[dict]:
    """Final stretches of the constant-chi variants (paper section 7.1: chi1 = 0, alpha = 220,
    'closely resembles' the full model; the paper's values are its measured final sizes)."""
    eq = equilibria(constant_chi)
    rows = []
    for name, res in constant_chi.items():
        base = name[:-len("-constant-chi")]
        ref = results.get(base)
        lam = res.final_stretch
        cmt = ""
        if ref is not None:
            lam_ref = ref.final_stretch
            cmt = (f"full model (chi1 = 0.04, alpha = 300) at {ref.time_h[-1]:.3g} h: "
                   f"{lam_ref:.4f} ({(lam - lam_ref) / lam_ref:+.2%})")
        rows.append(table_row(f"final_stretch_transient:{name}",
                              f"surface stretch at {res.time_h[-1]:.3g} h (constant chi, FEM)",
                              name, "-", PAPER_STRETCH.get(base), lam, cmt))
        root_ref = equilibrium.solve(preset(base)).stretch
        rows.append(table_row(f"final_stretch_root:{name}",
                              "equilibrium stretch (constant chi, root)",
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
            rows.append(table_row(f"tf_beta:{name}",
                                  "TF fitted surface number beta = E_m a/(K a0)",
                                  name, "-", None, fit.beta,
                                  f"+- {fit.beta_stderr:.2g} (1 s.e.), shear neglected; "
                                  f"corr(D, E_m) = {fit.correlation:.3f}"))
        rows.append(table_row(f"tf_rms_residual:{name}", "TF fit: rms relative residual", name,
                              "-", None, rms, f"max of abs(model/FEM - 1) = {max_rel:.2e}"
                              + ("" if res is None else f" over 0-{res.time_h[-1]:.3g} h")))
    return rows


# ----------------------------------------------------------------------- files ----
def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    ax = abs(x)
    if ax != 0 and (ax < 1e-3 or ax >= 1e5):
        return f"{x:.3e}"
    return f"{x:.4g}"


def _csv_cell(x):
    """Full precision (repr) for a float, empty for None or a non-finite float."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return repr(x) if isinstance(x, float) else x


def _markdown_lines(rows: list[dict]) -> list[str]:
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
              "Times use the paper's time scale t = tau a^2 / D(J_inf) (docs/model.md section 7).",
              "Relative difference = (computed - paper) / |paper|."]
    return lines


def write_table(rows: list[dict], out: str | Path) -> tuple[Path, Path]:
    """``paper_table.csv`` (full precision) and ``paper_table.md`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "paper_table.csv", out / "paper_table.md"
    def table(fh):
        w = csv.writer(fh)
        w.writerow(TABLE_COLUMNS)
        for r in rows:
            w.writerow([_csv_cell(r[k]) for k in TABLE_COLUMNS])
    write_atomic(csv_path, table)
    write_atomic(md_path, lambda fh: fh.write("\n".join(_markdown_lines(rows)) + "\n"))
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
