"""The plots of a sweep: ``sweep_kinetics`` (transient solvers) and ``sweep_final``, and the
colour ramp of the values (shared with the paper's Fig. 7)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gelswell.studies.plotting import pyplot, save
from gelswell.studies.sweep.result import SweepResult
from gelswell.studies.sweep.values import value_label

#: The kinetics panels: the series drawn (``SwellingResult.series``) and its unit divisor.
KINETICS_SERIES = (("stretch", 1.0), ("surface_stress_Pa", 1e6))


def is_numeric(values) -> bool:
    """True when every value is a number (not a bool, not text)."""
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def log_axis(values) -> bool:
    """Log scale when the values are positive and span more than a decade."""
    if not is_numeric(values):
        return False
    v = np.asarray(values, dtype=float)
    return bool(np.all(v > 0) and v.max() / v.min() > 10.0)


def value_colors(values, cmap_name: str = "coolwarm") -> list:
    """One colour per value along ``cmap_name``, by the (log, if :func:`log_axis`) value."""
    import matplotlib
    cmap = matplotlib.colormaps[cmap_name]
    n = len(values)
    if not is_numeric(values) or n == 1:
        return [cmap(x) for x in np.linspace(0.0, 1.0, max(n, 2))][:n]
    v = np.asarray(values, dtype=float)
    s = np.log(v) if log_axis(values) else v
    lo, hi = s.min(), s.max()
    t = (s - lo) / (hi - lo) if hi > lo else np.zeros_like(s)
    return [cmap(0.05 + 0.9 * x) for x in t]


def _ok(sweep: SweepResult) -> list[int]:
    return [i for i, r in enumerate(sweep.rows) if r["status"] == "ok"]


# ---------------------------------------------------------------- kinetics ----
def _kinetics_end(results, ok: list[int]) -> float:
    """Right end of the time axis (s): 1.5 times the longest time to 99 %, at most t_end."""
    t99 = [results[i].time_to_fraction(0.99) for i in ok]
    t99 = [t for t in t99 if math.isfinite(t)]
    t_end = max(float(results[i].time_s[-1]) for i in ok)
    return min(t_end, 1.5 * max(t99)) if t99 else t_end


def plot_kinetics(plt, sweep: SweepResult, out: Path) -> list[Path]:
    """``sweep_kinetics``: stretch and surface stress against time, one curve per case
    coloured by the value, dots at 95 % of the change."""
    rows, results, ok = sweep.rows, sweep.results, _ok(sweep)
    colors = value_colors(sweep.values)
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.8), constrained_layout=True)
    xmax = _kinetics_end(results, ok)
    for i in ok:
        res = results[i]
        lab = value_label(sweep.values[i])
        for ax, (name, unit) in zip(axes, KINETICS_SERIES):
            y = res.series[name] if unit == 1.0 else res.series[name] / unit
            ax.plot(res.time_h, y, color=colors[i], label=lab)
        t95 = rows[i]["time_to_95pct_h"]
        if t95 is not None:
            axes[0].plot([t95], [res.stretch_at(t95 * 3600.0)], "o", color=colors[i], ms=3.5)
    for ax in axes:
        ax.set_xlim(0, xmax / 3600.0)
        ax.set_xlabel(f"time t (h, time scale '{results[ok[0]].time_scale}')")
    axes[0].set_ylabel(r"surface stretch $\lambda = a(t)/a_0$")
    axes[0].set_title("(a) kinetics (dots: 95 % of the change)")
    axes[1].set_ylabel(r"surface radial stress $\sigma_r(a)$ (MPa)")
    axes[1].set_title("(b) actuation stress (< 0: compressive)")
    axes[1].legend(title=sweep.key, ncol=1 if len(ok) <= 8 else 2, fontsize=6,
                   title_fontsize=7)
    fig.suptitle(f"sweep of {sweep.key} ({sweep.solver}, base '{sweep.base.name}')")
    return save(fig, out, "sweep_kinetics", tight=False)


# ------------------------------------------------------------ final values ----
def _final_stretch_panel(ax, x, sweep: SweepResult, ok: list[int], transient: bool) -> None:
    ax.plot(x, sweep.column("final_stretch")[ok], "o-", color="tab:blue",
            label="final (at t_end)" if transient else "equilibrium (root)")
    if transient:
        ax.plot(x, sweep.column("equilibrium_stretch")[ok], "k--", lw=0.9,
                label="equilibrium (root)")
    ax.set_ylabel(r"final surface stretch $\lambda$")
    ax.legend()


def _final_stress_panel(ax, x, sweep: SweepResult, ok: list[int]) -> None:
    sig = np.abs(sweep.column("final_surface_stress_Pa")[ok]) / 1e6
    ax.plot(x, sig, "o-", color="tab:red")
    ax.set_ylabel(r"final |surface radial stress| (MPa)")
    if np.all(sig > 0) and sig.max() / sig.min() > 10:
        ax.set_yscale("log")


def _final_times_panel(ax, x, sweep: SweepResult, ok: list[int]) -> None:
    for col, style, lab in (("time_to_90pct_h", "o-", "90 %"),
                            ("time_to_95pct_h", "s--", "95 %")):
        ax.plot(x, sweep.column(col)[ok], style, label=lab)
    ax.set_ylabel("time to a fraction of the change (h)")
    ax.legend()


def plot_final(plt, sweep: SweepResult, out: Path) -> list[Path]:
    """``sweep_final``: final stretch (and the root), final |stress| and (transient solvers)
    the times to 90/95 % against the parameter."""
    ok = _ok(sweep)
    transient = sweep.solver != "equilibrium"
    ncol = 3 if transient else 2
    fig, axes = plt.subplots(1, ncol, figsize=(3.7 * ncol, 3.4), constrained_layout=True)
    numeric = is_numeric(sweep.values)
    x = (np.array([float(sweep.values[i]) for i in ok]) if numeric
         else np.array(ok, dtype=float))
    _final_stretch_panel(axes[0], x, sweep, ok, transient)
    _final_stress_panel(axes[1], x, sweep, ok)
    if transient:
        _final_times_panel(axes[2], x, sweep, ok)
    for ax in axes:
        if log_axis([sweep.values[i] for i in ok]):
            ax.set_xscale("log")
        if not numeric:
            ax.set_xticks(x, [str(sweep.values[i]) for i in ok])
        ax.set_xlabel(sweep.key)
    titles = ("(a) final stretch", "(b) final actuation stress", "(c) time to equilibrium")
    for ax, title in zip(axes, titles):
        ax.set_title(title)
    fig.suptitle(f"final values against {sweep.key} ({sweep.solver}, base "
                 f"'{sweep.base.name}')")
    return save(fig, out, "sweep_final", tight=False)


def plot_sweep(sweep: SweepResult, out: str | Path) -> list[Path]:
    """``sweep_kinetics`` (transient solvers: stretch and surface stress against time, one
    curve per case coloured by the value) and ``sweep_final`` (final stretch, surface stress
    and times to 90/95 % against the parameter), PNG and PDF."""
    out = Path(out)
    plt = pyplot()
    paths: list[Path] = []
    if not _ok(sweep):
        return paths
    if sweep.solver != "equilibrium":
        paths += plot_kinetics(plt, sweep, out)
    paths += plot_final(plt, sweep, out)
    return paths
