"""Drawing the paper's Fig. 7: kinetics panels (a)-(d), final values (e)-(h), the stress
panel (i) and the local exponents, from the sweeps and fits of
:func:`gelswell.studies.paper.fig7.paper_fig7`."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gelswell.studies.paper.fig7_spec import (
    EQ23_EXPONENT,
    FIG7_CASES,
    FIG7_CMAPS,
    FIG7_COLORS,
    FIG7_PANELS,
    FIG7_TAU_END,
    FIG7_TAU_MIN,
    PAPER_EXPONENT_STRESS,
    PAPER_EXPONENT_STRETCH,
    equilibrium_stress,
    ok_rows,
)
from gelswell.studies.plotting import pyplot, save
from gelswell.studies.sweep.plots import value_colors
from gelswell.studies.sweep.result import SweepResult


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
        for i in ok_rows(s):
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
    okk = ok_rows(sk)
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
        okc = ok_rows(k)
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


def draw_fig7(out: Path, kin: dict, eq: dict, fits: dict, ranges: dict,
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
