"""RunRecorder: what a transient solver accumulates during a run, turned into a
:class:`~gelswell.results.result.SwellingResult`."""
from __future__ import annotations

import numpy as np

from gelswell import signals
from gelswell.model import constitutive as cl
from gelswell.results.result import SERIES, SwellingResult


class RunRecorder:
    """What a transient solver accumulates during a run, and the :class:`SwellingResult` built
    from it; shared by every solver so that their outputs are computed the same way.

    ``record`` takes the surface state of one time level (stretch, surface J, water uptake,
    flux integral) and derives the surface stress (from the shape's membrane law), the mean
    swelling ratio J0 + uptake and the surface decomposition of mu
    (mu = 0 at the surface, so the pore pressure is -mu_mix); ``snapshot`` stores profiles.
    """

    def __init__(self, params, solver: str, seconds_per_tau: float, equilibrium_stretch: float,
                 shape):
        self.shape = shape
        self.J0 = params.material.J0
        self.c = cl.Coefficients.from_parameters(params)
        self.params = params
        self.solver = solver
        self.seconds_per_tau = seconds_per_tau
        self.equilibrium_stretch = equilibrium_stretch
        self.unit = params.material.stress_unit
        self.hist = {k: [] for k in ("tau", "stretch", "stress", "uptake", "flux", "osm", "pore")}
        self.prof_tau: list[float] = []
        self.prof_data: list[dict] = []

    def record(self, tau: float, stretch: float, J_surface: float, uptake: float,
               flux_integral: float, stress_Pa: float | None = None,
               extra: dict | None = None) -> None:
        """One time level; ``stress_Pa`` (a gel on a mesh: measured, not from the 1-D
        membrane law) and ``extra`` ({series name: value}) are optional."""
        c, h = self.c, self.hist
        mix = float(cl.mu_mix(J_surface, c))
        if stress_Pa is None:
            stress_Pa = float(self.shape.surface_stress(stretch, c)) * self.unit
        row = {"tau": tau, "stretch": stretch, "stress": stress_Pa + 0.0, "uptake": uptake,
               "flux": flux_integral, "osm": mix / c.n,
               "pore": -mix / c.n,      # mu = 0 at the surface: p = -mu_mix
               **(extra or {})}
        n = len(h["tau"])
        # the whole row or none of it: a signal inside would leave series of unequal lengths
        with signals.deferred():
            for k, v in row.items():
                if k not in h:
                    # a series the earlier rows lack (a checkpoint of an older version)
                    h[k] = [float("nan")] * n
                h[k].append(v)

    def snapshot(self, tau: float, profiles: dict) -> None:
        with signals.deferred():
            self.prof_tau.append(tau)
            self.prof_data.append(profiles)

    def values(self, name: str) -> list:
        """The recorded values of the series ``name`` (``tau``, ``stretch``, ...)."""
        return self.hist[name]

    def last_output_tau(self) -> float:
        """The time of the last stored profiles (0 if none)."""
        return self.prof_tau[-1] if self.prof_tau else 0.0

    def arrays(self) -> dict:
        """The recorded history and profiles as arrays (a checkpoint's part):
        ``hist_NAME``, ``prof_tau`` and ``prof_NAME``."""
        out = {f"hist_{k}": np.array(v, dtype=float) for k, v in self.hist.items()}
        out["prof_tau"] = np.array(self.prof_tau)
        for name in (self.prof_data[0] if self.prof_data else {}):
            out[f"prof_{name}"] = np.array([d[name] for d in self.prof_data])
        return out

    def restore(self, data: dict) -> None:
        """Put the :meth:`arrays` in ``data`` back."""
        for key in data:
            if key.startswith("hist_"):
                self.hist[key[len("hist_"):]] = [float(x) for x in data[key]]
        self.prof_tau = [float(x) for x in data["prof_tau"]]
        names = [k[len("prof_"):] for k in data if k.startswith("prof_") and k != "prof_tau"]
        self.prof_data = [{n: data[f"prof_{n}"][i] for n in names}
                          for i in range(len(self.prof_tau))]

    def result(self, coord, complete: bool, message: str, stats: dict) -> SwellingResult:
        h = self.hist
        tau = np.array(h["tau"])
        pt = np.array(self.prof_tau)
        data = self.prof_data
        profiles = {k: np.array([d[k] for d in data]) for k in (data[0] if data else {})}
        series = {"stretch": h["stretch"], "surface_stress_Pa": h["stress"],
                  "water_uptake": h["uptake"], "flux_integral": h["flux"],
                  "surface_osmotic_normalised": h["osm"], "surface_pore_normalised": h["pore"],
                  "mean_swelling_ratio": self.J0 + np.array(h["uptake"])}
        series.update({k: v for k, v in h.items() if k in SERIES})
        return SwellingResult(
            tau=tau, time_s=tau * self.seconds_per_tau, series=series, coord=coord,
            coord_name=self.shape.coord_name, profile_tau=pt,
            profile_time_s=pt * self.seconds_per_tau,
            profiles=profiles, solver=self.solver, time_scale=self.params.numerics.time_scale,
            seconds_per_tau=self.seconds_per_tau, equilibrium_stretch=self.equilibrium_stretch,
            parameters=self.params.to_dict(), complete=complete, message=message, stats=stats,
            warnings=self.shape.warnings(self.shape.volume_ratio(self.equilibrium_stretch),
                                         cl.Coefficients.from_parameters(self.params)))
