"""The paper's profile figures: Figs. 3-5, the state, the stresses and the pressures against the
dry radius at the stored log-spaced times (colour: time, dark = early), free gel against the
2.24 MPa gel.

Sign convention: the pore pressure here is ``p = mu - mu_mix``, positive in compression; the
paper plots the same quantity with the opposite sign (about -1.25 MPa in the constrained gel).
Total true stresses are negative in compression, as in the paper.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gelswell.results import SwellingResult
from gelswell.studies.paper.cases import CASE_COLORS, CASE_LABELS
from gelswell.studies.paper.kinetics import surface_stress_panel
from gelswell.studies.plotting import pyplot, save

#: The two cases of the profile figures (Figs. 3-5), as in the paper.
PROFILE_CASES = ("free", "membrane-2.24MPa")
#: Constrained-case pressure/stress profiles: y-range fitted to the outputs from this time (h).
#: stress and pressure profiles before this time are not drawn: at the default mesh they are not
#: resolved (FEM and FD-800 agree within 2e-2 of each field's largest value from 1e-3 h on,
#: not before; docs/verification.md, "Profiles")
RESOLVED_FROM_H = 1e-3


# ---------------------------------------------------------------- shared axes ----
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
                  resolved_from_h: float | None = None):
    """Profiles of ``field`` at the stored times.  ``resolved_from_h``: draw only the
    profiles from that time on and say on the panel that the earlier ones are not resolved."""
    y = res.profiles[field] * scale
    times_h = np.asarray(res.profile_time_s) / 3600.0
    colors = _time_colors(len(times_h))
    hidden = 0
    for j in range(len(times_h)):
        if resolved_from_h is not None and 0 < times_h[j] < resolved_from_h:
            hidden += 1
            continue
        ax.plot(res.coord, y[j], color=colors[j], lw=1.2, label=_hours_label(times_h[j]))
    if hidden:
        ax.text(0.98, 0.04, f"{hidden} profiles of t < {resolved_from_h:g} h not drawn:\n"
                "not resolved by the mesh", transform=ax.transAxes, ha="right", va="bottom",
                fontsize=6, color="0.3")
    ax.set_xlim(1.0, 0.0)    # surface (left) to centre (right), as in the paper
    ax.set_xlabel(r"dry radius $\rho = R/a$ (surface $\to$ centre)")
    if legend:
        ax.legend(ncol=2, loc="best", title="time", title_fontsize=7, handlelength=1.5)


def _profile_grid(plt, results, rows, title, resolved=()):
    """rows: list of (field, scale, ylabel); one column per profile case."""
    cases = [c for c in PROFILE_CASES if c in results]
    fig, axes = plt.subplots(len(rows), len(cases), figsize=(3.6 * len(cases), 2.5 * len(rows)),
                             squeeze=False, constrained_layout=True)
    letters = "abcdefgh"
    for i, (field, scale, ylabel) in enumerate(rows):
        for j, c in enumerate(cases):
            ax = axes[i, j]
            _profile_axes(ax, results[c], field, scale,
                          resolved_from_h=RESOLVED_FROM_H if field in resolved else None)
            ax.set_ylabel(ylabel)
            ax.set_title(f"({letters[i]}) {CASE_LABELS[c]}")
            if i < len(rows) - 1:
                ax.set_xlabel("")
    fig.suptitle(title)
    return fig, axes


# ---------------------------------------------------------------------- figures ----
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
    """Fig. 3: hoop stretch, fluid fraction and chemical potential profiles; (d) the output
    times."""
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
    """Fig. 4: elastic stresses, pore pressure and osmotic pressure profiles."""
    plt = pyplot()
    rows = [("sigma_eff_r_Pa", 1e-3, r"elastic radial stress $\sigma'_r$ (kPa)"),
            ("sigma_eff_t_Pa", 1e-3, r"elastic hoop stress $\sigma'_\theta$ (kPa)"),
            ("pore_pressure_Pa", 1e-6, "pore pressure p (MPa)\n(> 0 in compression)"),
            ("osmotic_normalised", 1.0, r"$\tilde\Pi = \Pi/(N k_B T)$")]
    fig, axes = _profile_grid(plt, results, rows,
                              "Fig. 4: elastic stresses, pore pressure and osmotic pressure "
                              "(colours as in Fig. 3)", resolved={"pore_pressure_Pa"})
    for ax in axes[3]:
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylim(top=0.5)
        ax.set_ylabel(rows[3][2] + " (symlog)")
    axes[0, 0].legend(ncol=2, title="time", title_fontsize=7, fontsize=6, handlelength=1.5)
    return save(fig, out, "fig4")


def _surface_decomposition_panel(ax, results):
    """Fig. 5d: the surface chemical potential split into osmotic and pore pressure."""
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


def fig5(results, out: Path) -> list[Path]:
    """Fig. 5: total stress profiles; (c), (d) surface histories."""
    plt = pyplot()
    cases = [c for c in PROFILE_CASES if c in results]
    fig = plt.figure(figsize=(7.6, 8.2), constrained_layout=True)
    gs = fig.add_gridspec(3, 2)
    rows = (("sigma_r_Pa", r"total radial stress $\sigma_r$ (MPa)"),
            ("sigma_t_Pa", r"total hoop stress $\sigma_\theta$ (MPa)"))
    for i, (field, label) in enumerate(rows):
        for j, c in enumerate(cases[:2]):
            ax = fig.add_subplot(gs[i, j])
            _profile_axes(ax, results[c], field, 1e-6, legend=(i == 0 and j == 0),
                          resolved_from_h=RESOLVED_FROM_H)
            ax.set_ylabel(label)
            ax.set_title(f"({'ab'[i]}) {CASE_LABELS[c]}")
            if i == 0:
                ax.set_xlabel("")
    surface_stress_panel(fig.add_subplot(gs[2, 0]), results,
                         "(c) surface radial stress (< 0: compressive)", log_time=True)
    _surface_decomposition_panel(fig.add_subplot(gs[2, 1]), results)
    fig.suptitle("Fig. 5: total stresses (profiles: colours as in Fig. 3) and surface histories")
    return save(fig, out, "fig5")

