"""An oblate bead in the paper's 2.24 MPa membrane beside the sphere of the same dry volume.

Run as::

    .venv/bin/python demos/spheroid_bead.py [--out DIR] [--figures DIR] [--hours H]

(default ``--out results/demos/spheroid``, ``--figures docs/figures``, ``--hours 15``; a
shorter run, as the test suite's, draws the outlines and stresses at the times it reaches).
Both gels are axisymmetric meshes (docs/meshes.md): ``spheroid-2-axisymmetric`` is the
oblate spheroid of aspect ratio 2 (semi-axes b = 2^(1/3) at the equator, c = 2^(-2/3) at the
pole, in units of the dry radius a) and ``sphere-axisymmetric`` the unit sphere, of the same
dry volume.  Each is run with the FEM solver to 15 h, one after the other; a case whose
``DIR/<case>/summary.json`` exists is read back instead of run again.

The gels start preswollen, ``material.J0 = 2``, not at the paper's near-dry J0 = 1.02: from
the near-dry start the swelling surface layer creases on a 2-D/3-D mesh and the run stops.
J0 = 2 is the preswollen state that tests/test_meshes.py and benchmarks/meshes_vs_1d.py use
for this membrane (J_inf / J0 = 3.82 / 2 = 1.91, below the creasing threshold of about 2.5);
the free gel's J0 = 15 is not possible here, since the membrane holds the final swelling
ratio at J_inf = 3.82 and gelswell refuses a J0 at or above it (the gel would have to shrink).

It draws, as PNG files in the figures folder:

* ``spheroid-stretch.png``: the spheroid's stretch at the pole (z/Z) and at the equator
  (r/R), its bath-area stretch, and the sphere's stretch, against time;
* ``spheroid-outline.png``: the dry and the deformed meridian outlines of both shapes at
  t = 0 (preswollen), just after the start (the gel's immediate, nearly isochoric response
  to the membrane, which already rounds the spheroid) and at about 1, 5 and 15 h (the
  displacement on the bath vertices, read from ``fields.xdmf`` and ``fields.h5``);
* ``spheroid-stress.png``: the normal true stress on the bath along the outline at 15 h
  (and just after the start and at about 1 h), and the mean and the largest-magnitude bath
  stress against time;

and prints the deformed aspect ratios and a table of the final states.
"""
import argparse
import time
from pathlib import Path

import numpy as np

import gelswell
from gelswell.api import end_tau
from gelswell.model.presets import preset
from gelswell.results import SwellingResult
from gelswell.stepping import output_times, time_grid
from gelswell.studies.plotting import pyplot

HOURS = 15.0
#: times (h) of the outline figure; the XDMF output nearest to each is drawn (1e-5 h: the
#: first output after the start, past the gel's immediate response to the membrane)
OUTLINE_HOURS = (0.0, 1e-5, 1.0, 5.0, 15.0)
#: extra profile output times (h), besides the solver's log-spaced ones
EXTRA_OUTPUT_HOURS = (0.25, 1.0, 2.5, 5.0, 10.0)
#: the preswollen start (see the module docstring)
J0 = 2.0
#: case -> (mesh, equatorial semi-axis b, polar semi-axis c), dry, in units of geometry.a
CASES = {
    "spheroid": ("spheroid-2-axisymmetric", 2.0 ** (1.0 / 3.0), 2.0 ** (-2.0 / 3.0)),
    "sphere": ("sphere-axisymmetric", 1.0, 1.0),
}
ON_BATH = 1e-6


def set_hours(hours: float) -> None:
    """End the runs at ``hours``; the outline times beyond it are dropped."""
    global HOURS, OUTLINE_HOURS
    if not hours > 0:
        raise SystemExit(f"spheroid_bead.py: --hours {hours!r} is not allowed: it must be "
                         "positive.")
    HOURS = hours
    OUTLINE_HOURS = tuple(h for h in OUTLINE_HOURS if h < hours) + (hours,)


# ---------------------------------------------------------------------- the runs ----
def case_params(mesh: str):
    """The preswollen bead in the 2.24 MPa membrane on ``mesh``.  At J0 = 2 the sphere's
    surface stays below the creasing threshold (2.31 at t = 0+), but the spheroid's equator
    passes it early (2.47 at 0.0087 h on the committed mesh; docs/stability.md): the demo
    runs on with ``numerics.on_instability = warn`` and prints its windows, so that its
    early equator is read as the symmetric branch beyond the threshold."""
    base = preset("membrane-2.24MPa").with_values({"material.J0": J0})
    return base.with_values({"geometry.shape": "axisymmetric", "geometry.mesh": mesh,
                             "numerics.on_instability": "warn"})


def output_tau(params) -> np.ndarray:
    """The solver's default profile times plus :data:`EXTRA_OUTPUT_HOURS` (tau units)."""
    tau_end, spt = end_tau(params, hours=HOURS)
    grid = time_grid(tau_end, params.numerics.n_steps, params.numerics.first_step)
    extra = np.asarray([h for h in EXTRA_OUTPUT_HOURS if h < HOURS]) * 3600.0 / spt
    return np.unique(np.concatenate([output_times(grid, params.numerics.n_profiles), extra]))


def run_or_load(case: str, out: Path) -> tuple[SwellingResult, float | None]:
    """(result, wall seconds of this call's run, or None if read back)."""
    folder = out / case
    if (folder / "summary.json").exists():
        return SwellingResult.load(folder), None
    params = case_params(CASES[case][0])
    t0 = time.perf_counter()
    res = gelswell.simulate(params, solver="fem", hours=HOURS, out_dir=folder,
                            profile_tau=output_tau(params))
    return res, time.perf_counter() - t0


# ------------------------------------------------------------- the XDMF fields ----
def read_fields(folder: Path) -> tuple[np.ndarray, list[tuple[float, dict]]]:
    """Mesh points (r, z) and [(t_h, point_data)] of ``fields.xdmf``, by
    :func:`gelswell.read_fields` (every field at every output time)."""
    fields = gelswell.read_fields(folder)
    steps = [(float(t), {name: values[k] for name, values in fields.data.items()})
             for k, t in enumerate(fields.time_h)]
    return fields.points[:, :2], steps


class Bath:
    """The bath vertices of one case, ordered from the pole to the equator, and the fields
    on them at the XDMF output times."""

    def __init__(self, case: str, folder: Path):
        _, self.b, self.c = CASES[case]
        points, self.steps = read_fields(folder)
        r, z = points[:, 0], points[:, 1]
        on = np.nonzero(np.abs((r / self.b) ** 2 + (z / self.c) ** 2 - 1.0) < ON_BATH)[0]
        theta = np.degrees(np.arctan2(r[on], z[on]))      # polar angle, 0 at the pole
        order = np.argsort(theta)
        self.idx, self.theta = on[order], theta[order]
        self.X = points[self.idx]
        self.times = np.array([t for t, _ in self.steps])

    def step(self, hours: float) -> int:
        return int(np.argmin(np.abs(self.times - hours)))

    def deformed(self, k: int) -> np.ndarray:
        u = self.steps[k][1]["displacement"][self.idx, :2]
        return self.X + u

    def field(self, k: int, name: str) -> np.ndarray:
        return self.steps[k][1][name].reshape(len(self.steps[k][1][name]), -1)[self.idx, 0]

    def aspect(self, k: int) -> tuple[float, float, float]:
        """(equatorial radius, polar radius, their ratio) of the deformed outline."""
        x = self.deformed(k)
        r_eq, z_pole = x[-1, 0], x[0, 1]
        return r_eq, z_pole, r_eq / z_pole

    def arc_length(self) -> float:
        """Dry arc length from the pole to the equator (a check of the ordering)."""
        return float(np.sum(np.linalg.norm(np.diff(self.X, axis=0), axis=1)))


# -------------------------------------------------------------------- figures ----
def fig_stretch(results: dict, path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.6), constrained_layout=True, sharey=True)
    sph, ball = results["spheroid"], results["sphere"]
    curves = ((sph, "stretch_axis", "-", "spheroid: pole, z/Z"),
              (sph, "stretch_equator", "-", "spheroid: equator, r/R"),
              (sph, "stretch", ":", "spheroid: bath-area stretch"),
              (ball, "stretch", "k--", "sphere of the same dry volume, r/R"))
    for ax, log in zip(axes, (False, True)):
        for res, name, style, label in curves:
            t, v = (res.time_h[1:], res.series[name][1:]) if log else (res.time_h,
                                                                       res.series[name])
            ax.plot(t, v, style, label=label)
        ax.set_xscale("log" if log else "linear")
        ax.set(xlabel="t (h)" + (", log scale, from the first step" if log else ""))
    axes[0].set(ylabel="stretch against the dry state (-)",
                title=f"(a) 2.24 MPa membrane, preswollen J0 = {J0:g}")
    axes[1].set(title="(b) the same, log time")
    axes[0].legend(loc="center right")
    fig.savefig(path)
    plt.close(fig)


def fig_outline(baths: dict, path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.6), constrained_layout=True,
                             sharex=True, sharey=True)
    for ax, (case, bath) in zip(axes, baths.items()):
        ax.plot(bath.X[:, 0], bath.X[:, 1], "k--", lw=1.0, label="dry (reference)")
        for hours in OUTLINE_HOURS:
            k = bath.step(hours)
            x = bath.deformed(k)
            note = f" (preswollen, J0 = {J0:g})" if bath.times[k] == 0 else ""
            ax.plot(x[:, 0], x[:, 1], "-", label=f"t = {bath.times[k]:.3g} h{note}")
        ax.set_aspect("equal")
        ax.set(xlabel="r (units of the dry radius a)", title=f"{case}: meridian outline")
        ax.legend(loc="lower left")
    axes[0].set_ylabel("z (units of a)")
    fig.savefig(path)
    plt.close(fig)


def fig_stress(results: dict, baths: dict, path: Path) -> None:
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 4.2), constrained_layout=True)
    for (case, bath), color in zip(baths.items(), ("C0", "C3")):
        k = len(bath.steps) - 1
        s = bath.field(k, "surface_normal_stress_Pa") / 1e6
        ax1.plot(bath.theta, s, ".-", color=color, ms=2.5, lw=0.8,
                 label=f"{case}, t = {bath.times[k]:.3g} h")
        for hours, style in ((1e-5, ":"), (1.0, "--")):
            j = bath.step(hours)
            ax1.plot(bath.theta, bath.field(j, "surface_normal_stress_Pa") / 1e6, style,
                     color=color, lw=0.8, label=f"{case}, t = {bath.times[j]:.3g} h")
        res = results[case]
        ax2.plot(res.time_h, res.series["surface_stress_Pa"] / 1e6, "-", color=color,
                 label=f"{case}: mean over the bath")
        ax2.plot(res.time_h, res.series["surface_stress_extreme_Pa"] / 1e6, ":", color=color,
                 label=f"{case}: largest magnitude")
    ax1.set(xlabel="polar angle of the dry point, atan2(R, Z) (deg): 0 pole, 90 equator",
            ylabel="normal true stress on the bath (MPa)",
            title="(a) along the outline")
    ax2.set(xlabel="t (h)", ylabel="normal true stress on the bath (MPa)",
            title="(b) against time (negative: compressive)")
    ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    ax2.legend(loc="best")
    fig.savefig(path)
    plt.close(fig)


# ---------------------------------------------------------------------- output ----
def print_aspects(baths: dict, results: dict) -> None:
    print("\ndeformed aspect ratio (equatorial radius / polar radius), from fields.xdmf;")
    print("the last column from the recorded stretches, b r/R(equator) / (c z/Z(pole))")
    for case, bath in baths.items():
        res = results[case]
        for hours in OUTLINE_HOURS:
            k = bath.step(hours)
            t = bath.times[k]
            r_eq, z_pole, ratio = bath.aspect(k)
            lam_eq = np.interp(t, res.time_h, res.series["stretch_equator"])
            lam_ax = np.interp(t, res.time_h, res.series["stretch_axis"])
            print(f"  {case:>8} t = {t:8.3g} h: r_eq {r_eq:.4f}, z_pole {z_pole:.4f}, "
                  f"aspect {ratio:.4f} (stretches: {bath.b * lam_eq / (bath.c * lam_ax):.4f})")


def table_row(case: str, res: SwellingResult, bath: Bath) -> str:
    k = len(bath.steps) - 1
    s = bath.field(k, "surface_normal_stress_Pa") / 1e6
    j = int(np.argmax(np.abs(s)))
    ext = res.stats.get("surface_stress_extreme", {})
    at = ext.get("at") or [float("nan")] * 2
    last = {name: v[-1] for name, v in res.series.items()}
    return (f"| {case} | {res.stats.get('dofs', '?')} | {res.stats.get('wall_s', np.nan):.0f} "
            f"| {last['mean_swelling_ratio']:.3f} | {last['stretch']:.4f} "
            f"| {last['stretch_axis']:.4f} | {last['stretch_equator']:.4f} "
            f"| {bath.aspect(k)[2]:.4f} | {last['surface_stress_Pa'] / 1e6:.3f} "
            f"| {s[0]:.3f} | {s[-1]:.3f} "
            f"| {s[j]:.3f} at ({bath.X[j, 0]:.3f}, {bath.X[j, 1]:.3f}) "
            f"| {ext.get('value_Pa', np.nan) / 1e6:.3f} at ({at[0]:.3f}, {at[1]:.3f}), "
            f"{ext.get('time_h', np.nan):.3g} h |")


def print_table(results: dict, baths: dict) -> None:
    print(f"\nat t = {HOURS:g} h (stresses in MPa, negative = compressive; (r, z) dry "
          "coordinates in units of a):\n")
    print("| shape | dofs | solver wall time (s) | V / V_dry | stretch (bath area) "
          "| pole z/Z | equator r/R | aspect | mean stress | stress at the pole "
          "| stress at the equator | largest-magnitude stress, at (r, z) "
          "| largest over the run, at (r, z), t |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- "
          "| --- |")
    for case, res in results.items():
        print(table_row(case, res, baths[case]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(Path("results") / "demos" / "spheroid"),
                        help="folder of the runs, one subfolder per case (reused if there)")
    parser.add_argument("--figures", default=str(Path("docs") / "figures"),
                        help="folder of the PNG figures")
    parser.add_argument("--hours", type=float, default=HOURS,
                        help=f"end time of the runs (default {HOURS:g} h)")
    args = parser.parse_args()
    set_hours(args.hours)
    out, figs = Path(args.out), Path(args.figures)
    figs.mkdir(parents=True, exist_ok=True)
    results, walls = {}, {}
    for case in CASES:                      # one after the other
        results[case], walls[case] = run_or_load(case, out)
        how = f"run in {walls[case]:.1f} s" if walls[case] is not None else "read back"
        print(f"{case}: {how} from {out / case}; complete: {results[case].complete}")
        st = results[case].summary().get("surface_stability", {})
        if st:
            print(f"{case}: largest surface stretch ratio {st['max_surface_stretch_ratio']:.3g} "
                  f"at {st['time_of_max_h']:.3g} h; above the creasing threshold "
                  f"{st['crease_threshold']:g}: {st['crease_windows_h'] or 'never'}")
    baths = {case: Bath(case, out / case) for case in CASES}
    for case, bath in baths.items():
        print(f"{case}: {len(bath.idx)} bath vertices, dry arc {bath.arc_length():.4f}, "
              f"{len(bath.steps)} XDMF outputs from {bath.times[0]:.3g} to "
              f"{bath.times[-1]:.3g} h")
    print_aspects(baths, results)
    print_table(results, baths)
    fig_stretch(results, figs / "spheroid-stretch.png")
    fig_outline(baths, figs / "spheroid-outline.png")
    fig_stress(results, baths, figs / "spheroid-stress.png")
    print("written:", ", ".join(str(figs / f"spheroid-{n}.png")
                                for n in ("stretch", "outline", "stress")))


if __name__ == "__main__":
    main()
