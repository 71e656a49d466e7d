"""SwellingResult: what every solver returns, and how it is written and read.

A result holds

* the surface history: ``tau`` (= D0 t / a^2), ``time_s`` (under the result's time scale),
  surface stretch, surface total radial stress (Pa), water uptake (absorbed water volume per
  dry volume, from the volume change) and the time integral of the surface flux (same unit);
  the surface decomposition of mu (Fig. 5d) when the solver provides it;
* radial profiles at log-spaced output times: ``profiles[name]`` of shape (n_times, n_points)
  on the dry radius ``rho`` (0 centre, 1 surface), names in :data:`PROFILE_FIELDS`;
* metadata: solver, time scale, seconds per tau unit, the parameters, the equilibrium stretch.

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

from gelswell.results.io import jsonable, read_history_csv

#: Radial profile names and their meaning (units).
PROFILE_FIELDS = {
    "stretch_t": "hoop stretch lambda_t = r/R (-)",
    "stretch_r": "radial stretch lambda_r (-)",
    "J": "swelling ratio J (-)",
    "fluid_fraction": "fluid volume fraction 1 - 1/J (-)",
    "mu_normalised": "chemical potential mu / (Omega N k T) (-)",
    "sigma_eff_r_Pa": "elastic radial true stress sigma'_r (Pa)",
    "sigma_eff_t_Pa": "elastic hoop true stress sigma'_t (Pa)",
    "pore_pressure_Pa": "pore pressure p (Pa)",
    "osmotic_normalised": "osmotic pressure Pi / (N k T) (-)",
    "sigma_r_Pa": "total radial true stress sigma_r (Pa)",
    "sigma_t_Pa": "total hoop true stress sigma_t (Pa)",
}

HISTORY_COLUMNS = ("time_s", "time_h", "tau", "stretch", "surface_stress_Pa", "water_uptake",
                   "flux_integral", "surface_osmotic_normalised", "surface_pore_normalised")


@dataclass
class SwellingResult:
    tau: np.ndarray
    time_s: np.ndarray
    stretch: np.ndarray
    surface_stress_Pa: np.ndarray
    water_uptake: np.ndarray
    flux_integral: np.ndarray
    surface_osmotic_normalised: np.ndarray | None = None   # Pi/(N k T) at the surface
    surface_pore_normalised: np.ndarray | None = None      # p/(N k T) at the surface
    rho: np.ndarray | None = None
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

    # ------------------------------------------------------------ derived ----
    @property
    def time_h(self) -> np.ndarray:
        return np.asarray(self.time_s) / 3600.0

    @property
    def final_stretch(self) -> float:
        return float(self.stretch[-1])

    def stretch_at(self, time_s) -> np.ndarray:
        """Surface stretch interpolated (linearly) at physical times."""
        return np.interp(time_s, self.time_s, self.stretch)

    def time_to_fraction(self, fraction: float, final: float | None = None) -> float:
        """First time (s) at which the surface stretch has made ``fraction`` of its change from
        the initial value to ``final`` (default: the equilibrium stretch, or the last computed
        stretch when no equilibrium is known); linear interpolation between stored times;
        NaN if the run ended before."""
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
        return float(t0 + (fraction - p0) * (t1 - t0) / (p1 - p0))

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
        }
        for pct in (90, 95, 99):
            t = self.time_to_fraction(pct / 100.0)
            out[f"time_to_{pct}pct_h"] = t / 3600.0 if math.isfinite(t) else None
        out["time_to_fraction_definition"] = (
            "first time at which (lambda - lambda(0)) / (lambda_eq - lambda(0)) reaches the "
            "fraction, lambda the surface stretch, lambda_eq the equilibrium stretch (the exact "
            "final state); null if the run ended before")
        out["stats"] = self.stats
        out["parameters"] = self.parameters
        return out

    # ---------------------------------------------------------------- I/O ----
    def history_rows(self):
        cols = {
            "time_s": self.time_s, "time_h": self.time_h, "tau": self.tau,
            "stretch": self.stretch, "surface_stress_Pa": self.surface_stress_Pa,
            "water_uptake": self.water_uptake, "flux_integral": self.flux_integral,
            "surface_osmotic_normalised": self.surface_osmotic_normalised,
            "surface_pore_normalised": self.surface_pore_normalised,
        }
        names = [k for k in HISTORY_COLUMNS if cols[k] is not None]
        return names, [cols[k] for k in names]

    def save(self, out_dir: str | Path) -> Path:
        """Write ``history.csv``, ``profiles.npz`` and ``summary.json`` into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        names, arrays = self.history_rows()
        tmp = out / "history.csv.tmp"
        with open(tmp, "w", newline="") as fh:
            fh.write(f"# gelswell history: solver={self.solver}, time_scale={self.time_scale}, "
                     f"seconds_per_tau={self.seconds_per_tau!r}\n")
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*arrays):
                w.writerow([repr(float(x)) for x in row])
        tmp.replace(out / "history.csv")
        if self.rho is not None:
            np.savez(out / "profiles.npz", rho=self.rho, tau=self.profile_tau,
                     time_s=self.profile_time_s, time_scale=self.time_scale,
                     **{k: v for k, v in self.profiles.items()})
        with open(out / "summary.json", "w") as fh:
            json.dump(jsonable(self.summary()), fh, indent=2)
        return out

    @classmethod
    def load(cls, out_dir: str | Path) -> "SwellingResult":
        """Read back what :meth:`save` wrote."""
        out = Path(out_dir)
        hist = read_history_csv(out / "history.csv")
        summ = json.loads((out / "summary.json").read_text())
        res = cls(
            tau=hist["tau"], time_s=hist["time_s"], stretch=hist["stretch"],
            surface_stress_Pa=hist["surface_stress_Pa"], water_uptake=hist["water_uptake"],
            flux_integral=hist["flux_integral"],
            surface_osmotic_normalised=hist.get("surface_osmotic_normalised"),
            surface_pore_normalised=hist.get("surface_pore_normalised"),
            solver=summ["solver"], time_scale=summ["time_scale"],
            seconds_per_tau=summ["seconds_per_tau"],
            equilibrium_stretch=summ["equilibrium_stretch"],
            parameters=summ["parameters"], complete=summ["complete"],
            message=summ["message"], stats=summ.get("stats", {}))
        prof = out / "profiles.npz"
        if prof.exists():
            with np.load(prof) as z:
                res.rho = z["rho"]
                res.profile_tau = z["tau"]
                res.profile_time_s = z["time_s"]
                res.profiles = {k: z[k] for k in z.files if k in PROFILE_FIELDS}
        return res
