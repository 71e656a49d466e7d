"""SwellingResult: what every solver returns, and how it is written and read.

A result speaks in names, the same for every shape and solver:

* time series ``series[name]`` (names and meanings in :data:`SERIES`) at the times ``tau``
  (= D0 t / a^2) and ``time_s`` (under the result's time scale): the outward stretch of the
  bath face, the surface stress, the mean swelling ratio, the water uptake, ...; a solver
  fills the ones it can;
* profiles ``profiles[name]`` of shape (n_times, n_points) at the output times
  ``profile_tau`` along the coordinate ``coord`` named ``coord_name`` (for the sphere the dry
  radius ``rho``: 0 centre, 1 surface), names in :data:`PROFILE_FIELDS`;
* metadata: solver, time scale, seconds per tau unit, the parameters, the equilibrium stretch.

``res.stretch``, ``res.surface_stress_Pa``, ... are the series of those names, ``res.rho``
the coordinate (what 0.2.0 called them).

Files (:meth:`SwellingResult.save`): ``history.csv``, ``profiles.npz``, ``summary.json``.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gelswell.errors import OutputError
from gelswell.model import stability
from gelswell.results.io import jsonable, read_history_csv
from gelswell.results.outdir import write_atomic

#: Radial profile names and their meaning (units).
PROFILE_FIELDS = {
    "stretch_t": "hoop stretch lambda_t = r/R (sphere, cylinder) (-)",
    "stretch_r": "radial stretch lambda_r (sphere, cylinder) (-)",
    "J": "swelling ratio J (-)",
    "fluid_fraction": "fluid volume fraction 1 - 1/J (-)",
    "mu_normalised": "chemical potential mu / (Omega N k T) (-)",
    "sigma_eff_r_Pa": "elastic radial true stress sigma'_r (Pa)",
    "sigma_eff_t_Pa": "elastic hoop true stress sigma'_t (Pa)",
    "pore_pressure_Pa": "pore pressure p (Pa)",
    "osmotic_normalised": "osmotic pressure Pi / (N k T) (-)",
    "sigma_r_Pa": "total radial true stress sigma_r (Pa)",
    "sigma_t_Pa": "total hoop true stress sigma_t (Pa)",
    "stretch_z": "axial stretch (cylinder) or thickness stretch (slab) (-)",
    "sigma_eff_z_Pa": "elastic true stress along z, axial or through the thickness (Pa)",
    "sigma_z_Pa": "total true stress along z, axial or through the thickness (Pa)",
    "stretch_x": "in-plane stretch of the bonded layer, held at J0^(1/3) (-)",
    "sigma_eff_x_Pa": "elastic in-plane true stress of the bonded layer (Pa)",
    "sigma_x_Pa": "total in-plane true stress of the bonded layer, held by the substrate (Pa)",
}

#: Time series: name -> meaning (unit).  The order is that of the ``history.csv`` columns.
SERIES = {
    "stretch": "outward stretch of the bath face, r/R (-)",
    "surface_stress_Pa": "total true normal stress on the bath face, -P_m (Pa)",
    "water_uptake": "absorbed water volume per dry volume, from the volume change (-)",
    "flux_integral": "time integral of the inflow through the bath face, per dry volume (-)",
    "surface_osmotic_normalised": "osmotic pressure Pi / (N k T) at the bath face (-)",
    "surface_pore_normalised": "pore pressure p / (N k T) at the bath face (-)",
    "mean_swelling_ratio": "gel volume over dry volume, J0 + water uptake (-)",
    "surface_stretch_ratio": "1-D shapes: the bath face's normal stretch over its smaller "
                             "in-plane stretch; creases above about 2.4 (docs/stability.md) (-)",
    # gels on a mesh (docs/meshes.md): where the named axes leave the bath surface
    "stretch_axis": "axisymmetric: stretch z/Z of the bath surface on the axis (the pole) (-)",
    "stretch_equator": "axisymmetric: stretch r/R of the bath surface at z = 0 (-)",
    "stretch_x": "solid: stretch x/X of the bath surface on the x axis (-)",
    "stretch_y": "solid: stretch y/Y of the bath surface on the y axis (-)",
    "stretch_z": "solid: stretch z/Z of the bath surface on the z axis (-)",
    "surface_stress_extreme_Pa": "the bath surface's normal true stress of largest magnitude "
                                 "(Pa)",
    # the bath's normal true stress (lumped onto its vertices) where the axes leave it
    "stress_axis_Pa": "axisymmetric: the bath's normal true stress on the axis (the pole) (Pa)",
    "stress_equator_Pa": "axisymmetric: the bath's normal true stress at z = 0 (Pa)",
    "stress_x_Pa": "solid: the bath's normal true stress on the x axis (Pa)",
    "stress_y_Pa": "solid: the bath's normal true stress on the y axis (Pa)",
    "stress_z_Pa": "solid: the bath's normal true stress on the z axis (Pa)",
}
#: How a series is read between its stored times (SwellingResult.series_at).
INTERPOLATIONS = ("linear", "cubic")
#: The series every transient result has (``history.csv`` of 0.2.0).
REQUIRED_SERIES = ("stretch", "surface_stress_Pa", "water_uptake", "flux_integral")
HISTORY_COLUMNS = ("time_s", "time_h", "tau") + tuple(SERIES)


def _interpolation(name: str) -> str:
    if name not in INTERPOLATIONS:
        raise ValueError(f"interpolation {name!r} is not known: choose one of {INTERPOLATIONS}")
    return name


def _series_property(name: str):
    def get(self) -> np.ndarray | None:
        return self.series.get(name)
    get.__doc__ = f"The ``{name}`` series: {SERIES[name]}."
    return property(get)


@dataclass
class SwellingResult:
    tau: np.ndarray
    time_s: np.ndarray
    series: dict[str, np.ndarray]
    coord: np.ndarray | None = None
    coord_name: str = "rho"
    profile_tau: np.ndarray | None = None
    profile_time_s: np.ndarray | None = None
    profiles: dict[str, np.ndarray] = field(default_factory=dict)
    solver: str = ""
    time_scale: str = "paper"
    seconds_per_tau: float = 1.0
    equilibrium_stretch: float = math.nan
    parameters: dict[str, Any] = field(default_factory=dict)
    complete: bool = True
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        unknown = set(self.series) - set(SERIES)
        if unknown:
            raise ValueError(f"unknown series {sorted(unknown)}: the names are {list(SERIES)}")
        missing = [k for k in REQUIRED_SERIES if k not in self.series]
        if missing:
            raise ValueError(f"a SwellingResult needs the series {missing}")
        self.series = {k: np.asarray(self.series[k], dtype=float)
                       for k in SERIES if self.series.get(k) is not None}

    stretch = _series_property("stretch")
    surface_stress_Pa = _series_property("surface_stress_Pa")
    water_uptake = _series_property("water_uptake")
    flux_integral = _series_property("flux_integral")
    surface_osmotic_normalised = _series_property("surface_osmotic_normalised")
    surface_pore_normalised = _series_property("surface_pore_normalised")
    mean_swelling_ratio = _series_property("mean_swelling_ratio")

    @property
    def rho(self) -> np.ndarray | None:
        """The profile coordinate (the dry radius rho for the sphere)."""
        return self.coord

    # ------------------------------------------------------------ derived ----
    @property
    def time_h(self) -> np.ndarray:
        return np.asarray(self.time_s) / 3600.0

    @property
    def final_stretch(self) -> float:
        return float(self.stretch[-1])

    def series_at(self, name: str, time_s, interpolation: str = "linear") -> np.ndarray:
        """The series ``name`` at physical times: ``"linear"`` interpolation between the stored
        times, or ``"cubic"``: a cubic spline in log(t) through the stored values (linear
        between t = 0 and the first stored time after it), which follows the stored steps'
        solution to a few 1e-6 where linear interpolation between steps far apart is off by
        1e-4-1e-3 (adaptive steps are sparse late in a run); times outside the run take the
        end values."""
        t = np.asarray(time_s, dtype=float)
        out = np.interp(t, self.time_s, self.series[name])
        if _interpolation(interpolation) == "linear":
            return out
        spline, t_min = self._spline(name)
        inside = (t > t_min) & (t < self.time_s[-1])
        if spline is not None and np.any(inside):
            out = np.where(inside, spline(np.log(np.where(inside, t, 1.0))), out)
        return out

    def _spline(self, name: str):
        """(spline of ``name`` in log t over the stored t > 0, its first time), cached."""
        cache = self.__dict__.setdefault("_splines", {})
        if name not in cache:
            from scipy.interpolate import CubicSpline
            t = np.asarray(self.time_s, dtype=float)
            v = self.series[name]
            keep = t > 0
            keep[:-1] &= np.diff(t) > 0          # a repeated time: its last value
            if keep.sum() < 4:
                cache[name] = (None, np.inf)
            else:
                cache[name] = (CubicSpline(np.log(t[keep]), v[keep]), float(t[keep][0]))
        return cache[name]

    def stretch_at(self, time_s, interpolation: str = "linear") -> np.ndarray:
        """Surface stretch interpolated at physical times (:meth:`series_at`)."""
        return self.series_at("stretch", time_s, interpolation)

    def time_to_fraction(self, fraction: float, final: float | None = None,
                         interpolation: str = "linear") -> float:
        """First time (s) at which the surface stretch has made ``fraction`` of its change from
        the initial value to ``final`` (default: the equilibrium stretch, or the last computed
        stretch when no equilibrium is known); between the stored times by ``interpolation``
        (:meth:`series_at`: the root of the cubic spline in the interval of the first stored
        crossing); NaN if the run ended before."""
        lam = np.asarray(self.stretch)
        if final is None:
            final = self.equilibrium_stretch if math.isfinite(self.equilibrium_stretch) else lam[-1]
        change = final - lam[0]
        if change == 0:
            return 0.0
        progress = (lam - lam[0]) / change
        idx = np.nonzero(progress >= fraction)[0]
        if idx.size == 0:
            return math.nan
        i = int(idx[0])
        if i == 0:
            return float(self.time_s[0])
        t0, t1 = self.time_s[i - 1], self.time_s[i]
        p0, p1 = progress[i - 1], progress[i]
        linear = float(t0 + (fraction - p0) * (t1 - t0) / (p1 - p0))
        spline, t_min = (self._spline("stretch") if _interpolation(interpolation) == "cubic"
                         else (None, 0))
        if spline is None or t0 < t_min or t1 <= t0:
            return linear
        from scipy.optimize import brentq
        target = lam[0] + fraction * change
        x = brentq(lambda z: float(spline(z)) - target, math.log(t0), math.log(t1),
                   xtol=1e-14, rtol=1e-13)
        return float(math.exp(x))

    def summary(self) -> dict[str, Any]:
        out = {
            "solver": self.solver,
            "complete": self.complete,
            "message": self.message,
            "time_scale": self.time_scale,
            "seconds_per_tau": self.seconds_per_tau,
            "t_end_h": float(self.time_h[-1]),
            "tau_end": float(self.tau[-1]),
            "final_stretch": self.final_stretch,
            "equilibrium_stretch": self.equilibrium_stretch,
            "final_surface_stress_Pa": float(self.surface_stress_Pa[-1]),
            "final_water_uptake": float(self.water_uptake[-1]),
            "final_flux_integral": float(self.flux_integral[-1]),
            "shape": self.parameters.get("geometry.shape", "sphere"),
            "warnings": list(self.warnings),
        }
        for pct in (90, 95, 99):
            t = self.time_to_fraction(pct / 100.0)
            out[f"time_to_{pct}pct_h"] = t / 3600.0 if math.isfinite(t) else None
        out["time_to_fraction_definition"] = (
            "first time at which (lambda - lambda(0)) / (lambda_eq - lambda(0)) reaches the "
            "fraction, lambda the surface stretch, lambda_eq the equilibrium stretch (the exact "
            "final state" + ("" if math.isfinite(self.equilibrium_stretch) else
                             "; none is known for this run: its last stretch instead")
            + "); null if the run ended before")
        ratio = self.series.get("surface_stretch_ratio")
        if ratio is not None:
            out["surface_stability"] = stability.report(self.time_h, ratio)
        out["stats"] = self.stats
        out["parameters"] = self.parameters
        return out

    # ---------------------------------------------------------------- I/O ----
    def history_rows(self):
        """(column names, column arrays) of ``history.csv``."""
        cols = {"time_s": self.time_s, "time_h": self.time_h, "tau": self.tau, **self.series}
        names = [k for k in HISTORY_COLUMNS if cols.get(k) is not None]
        return names, [cols[k] for k in names]

    def save_summary(self, out_dir: str | Path) -> Path:
        """Write ``summary.json`` alone (the last words of a run stopped by a full disk)."""
        return write_atomic(Path(out_dir) / "summary.json",
                            lambda fh: json.dump(jsonable(self.summary()), fh, indent=2))

    def save(self, out_dir: str | Path) -> Path:
        """Write ``history.csv``, ``profiles.npz`` and ``summary.json`` into ``out_dir``."""
        out = Path(out_dir)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the output folder {str(out)!r} "
                              f"({exc.strerror}).") from None
        names, arrays = self.history_rows()

        def history(fh):
            fh.write(f"# gelswell history: solver={self.solver}, time_scale={self.time_scale}, "
                     f"seconds_per_tau={self.seconds_per_tau!r}\n")
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*arrays):
                w.writerow([repr(float(x)) for x in row])

        write_atomic(out / "history.csv", history)
        if self.coord is not None:
            write_atomic(out / "profiles.npz", lambda fh: np.savez(
                fh, **{self.coord_name: self.coord}, coordinate=self.coord_name,
                tau=self.profile_tau, time_s=self.profile_time_s, time_scale=self.time_scale,
                **{k: v for k, v in self.profiles.items()}), mode="wb")
        write_atomic(out / "summary.json",
                     lambda fh: json.dump(jsonable(self.summary()), fh, indent=2))
        return out

    @classmethod
    def load(cls, out_dir: str | Path) -> "SwellingResult":
        """Read back what :meth:`save` wrote."""
        if not isinstance(out_dir, (str, Path)) or not str(out_dir).strip():
            raise OutputError(f"SwellingResult.load takes the folder of a run, not "
                              f"{type(out_dir).__name__} {out_dir!r:.60}.")
        out = Path(out_dir)
        hist = read_history_csv(out / "history.csv")
        summ = json.loads((out / "summary.json").read_text())
        res = cls(
            tau=hist["tau"], time_s=hist["time_s"],
            series={k: v for k, v in hist.items() if k in SERIES}, solver=summ["solver"],
            time_scale=summ["time_scale"],
            seconds_per_tau=summ["seconds_per_tau"],
            equilibrium_stretch=summ["equilibrium_stretch"],
            parameters=summ["parameters"], complete=summ["complete"],
            message=summ["message"], stats=summ.get("stats", {}),
            warnings=summ.get("warnings", []))
        prof = out / "profiles.npz"
        if prof.exists():
            with np.load(prof) as z:
                res.coord_name = str(z["coordinate"]) if "coordinate" in z.files else "rho"
                res.coord = z[res.coord_name]
                res.profile_tau = z["tau"]
                res.profile_time_s = z["time_s"]
                res.profiles = {k: z[k] for k in z.files if k in PROFILE_FIELDS}
        return res
