"""The paper's kinetics figures: Fig. 6 (surface stretch, actuation stress, early-time power
laws) and Fig. 8 (constant chi and the Tanaka-Fillmore fits against the full model).

Times use the paper's time scale t = tau a^2 / D(J_inf) (docs/model.md section 7).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from gelswell.results import SwellingResult
from gelswell.studies.paper.cases import CASE_COLORS, CASE_LABELS, dry_radius
from gelswell.studies.paper.table import power_law_fit
from gelswell.studies.paper.tf import tf_stretch
from gelswell.studies.plotting import pyplot, save

#: Fig. 6c: the fitted power laws are drawn this factor above the curves.
FIT_SHIFT = 1.6


def _stretch_panel(ax, results):
    """Fig. 6a: the surface stretch, the equilibrium roots dashed."""
    for c, res in results.items():
        ax.plot(res.time_h, res.stretch, color=CASE_COLORS[c], label=CASE_LABELS[c])
        if math.isfinite(res.equilibrium_stretch):
            ax.axhline(res.equilibrium_stretch, color=CASE_COLORS[c], ls="--", lw=0.9)
    ax.plot([], [], color="k", ls="--", lw=0.9, label="equilibrium (root)")
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"surface stretch $\lambda = a(t)/a_0$")
    ax.set_title("(a) swelling kinetics")
    ax.legend()


def surface_stress_panel(ax, results, title: str, log_time: bool = False):
    """The surface total radial stress against time (Fig. 6b; Fig. 5c with ``log_time``: a
    log time axis, t > 0)."""
    for c, res in results.items():
        t = res.time_h
        keep = t > 0 if log_time else slice(None)
        ax.plot(t[keep], res.surface_stress_Pa[keep] / 1e6, color=CASE_COLORS[c],
                label=CASE_LABELS[c])
    if log_time:
        ax.set_xscale("log")
    ax.set_xlabel("time t (h)")
    ax.set_ylabel(r"surface total radial stress $\sigma_r(a)$ (MPa)")
    ax.set_title(title)
    ax.legend()


def _power_law_panel(ax, results):
    """Fig. 6c: lambda - 1 log-log with the fitted early-time power laws."""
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


def fig6(results, out: Path, *, show_fit_window: bool = True) -> list[Path]:
    """Fig. 6: surface stretch, actuation stress and early-time power laws of the cases."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11.5, 3.6), constrained_layout=True)
    _stretch_panel(axes[0], results)
    surface_stress_panel(axes[1], results, "(b) actuation stress (< 0: compressive)")
    _power_law_panel(axes[2], results)
    fig.suptitle("Fig. 6: surface stretch, actuation stress and early-time power laws "
                 "(time scale t = tau a^2/D(J_inf))")
    return save(fig, out, "fig6")


def _fig8_case(ax, bx, name, res, constant_chi, fit):
    """One case of Fig. 8: (a) the curves, (b) their relative difference to the full model."""
    col = CASE_COLORS.get(name, "k")
    t = np.asarray(res.time_s)
    ax.plot(res.time_h, res.stretch, color=col, lw=1.6, label=f"{CASE_LABELS[name]}: full model")
    cc = constant_chi.get(f"{name}-constant-chi")
    if cc is not None:
        ax.plot(cc.time_h, cc.stretch, color=col, ls=":", lw=1.6, label=r"constant $\chi$")
        bx.plot(res.time_h, cc.stretch_at(t) / res.stretch - 1.0, color=col, ls=":")
    if fit is not None:
        lam_tf = tf_stretch(fit, t, dry_radius(res))
        lab = f"TF fit: D = {fit.D:.3g} $\\pm$ {fit.D_stderr:.1g} m$^2$/s"
        if fit.constrained:
            lab += f", $\\beta$ = {fit.beta:.3g}"
        ax.plot(res.time_h, lam_tf, color=col, ls="--", lw=1.2, label=lab)
        bx.plot(res.time_h, lam_tf / res.stretch - 1.0, color=col, ls="--")


def fig8(results: Mapping[str, SwellingResult], constant_chi: Mapping[str, SwellingResult],
         tf: Mapping, out: Path) -> list[Path]:
    """Fig. 8: full model (reference), constant chi (chi1 = 0, alpha = 220) and the TF fits."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.9), constrained_layout=True)
    ax, bx = axes
    for c, res in results.items():
        _fig8_case(ax, bx, c, res, constant_chi, tf.get(c))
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

