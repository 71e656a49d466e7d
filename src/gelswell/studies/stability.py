"""The linear stability analysis of a 1-D run's stored states (``gelswell stability``;
docs/stability.md): at every stored profile, the margins of surface modes in the drained and
the undrained limit, from the discretisation of :mod:`gelswell.model.linear_stability`; the
windows where the least stable mode grows, the onset, the critical mode and its wavelength;
``stability.csv``, ``stability.json`` and the figure.

    from gelswell.studies.stability import analyse
    an = analyse("results/free")                 # a run's folder or a SwellingResult
    an.onset("drained"), an.save("results/free"), an.figure("results/free")
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from gelswell.errors import ParameterError
from gelswell.model import constitutive as cl
from gelswell.model.linear_stability import (
    LIMITS,
    MODE_NAMES,
    Discretisation,
    check_mode,
    default_modes,
    graded_grid,
    half_space_margins,
    mode,
    penalised,
    smallest,
    tangent,
    undrained_penalty,
    wavenumber,
)


@dataclass
class StabilityAnalysis:
    """The margins of a run's stored states: ``margin[limit]`` is (times, modes)."""

    shape: str
    mode_name: str
    time_h: np.ndarray
    modes: np.ndarray
    margin: dict
    surface_ratio: np.ndarray
    in_plane: np.ndarray        # the bath face's two in-plane stretches at each time (n, 2)
    a_m: float                  # the dry radius or thickness, m
    elements: int
    axial_k: float = 0.0
    #: the bath face's short-wave criterion at each stored time, per limit (the half-space in
    #: the face's state, linear_stability.half_space_margins)
    face_margin: dict | None = None

    def worst(self, limit: str) -> np.ndarray:
        """The least margin at each stored time: over the modes and the bath face's own
        short-wave limit (:attr:`face_margin`, the mode k -> infinity; a bare face's margin
        there is that of the half-space in its state, which has no length)."""
        worst = np.min(self.margin[limit], axis=1)
        if self.face_margin is not None:
            worst = np.minimum(worst, self.face_margin[limit])
        return worst

    def windows(self, limit: str) -> list:
        """The time windows where the least margin (:meth:`worst`) is negative."""
        from gelswell.model.stability import windows
        return windows(self.time_h, -self.worst(limit), 0.0)

    def onset(self, limit: str) -> dict:
        """The first instability: its time (h; None if the run stays stable; "0+" if the
        first stored time after t = 0 is unstable already, ``from_start``, and then also the
        first window's start), the critical mode (the least stable at the first unstable
        stored time) and its wavelength along the bath face, dry and current (m)."""
        m = self.margin[limit]
        worst = self.worst(limit)
        win = self.windows(limit)
        out: dict = {"limit": limit, "windows_h": win, "onset_h": None, "mode": None,
                     "wavelength_dry_m": None, "wavelength_current_m": None,
                     "least_margin": float(np.min(worst)),
                     "least_margin_h": float(self.time_h[int(np.argmin(worst))])}
        if not win:
            return out
        from gelswell.model.stability import window_brackets
        # how well the stored times bracket each window end: the interpolated end lies
        # somewhere in [before, after]; its relative width is what the end may be off by
        brackets = window_brackets(self.time_h, -worst, 0.0)
        ends = [b[1] for b in brackets if b[1] is not None]
        out["window_end_brackets_h"] = ends
        out["window_end_resolution"] = max(
            ((after - before) / after for before, after in ends), default=0.0)
        i = int(np.argmax(worst < 0))
        j = int(np.argmin(m[i]))
        positive = self.time_h[self.time_h > 0]
        # unstable already at the first stored time after t = 0: from the start (the window's
        # interpolated start says only that it lies before that time)
        out["from_start"] = bool(positive.size and self.time_h[i] <= positive[0])
        k = wavenumber(self.shape, self.modes[j], self.axial_k)
        k_now = wavenumber(self.shape, self.modes[j], self.axial_k,
                           stretches=tuple(self.in_plane[i]))
        if out["from_start"]:
            # the interpolated start between the stress-free t = 0 and the first stored time
            # is set by the output spacing, not by the physics: the onset is "0+"
            win = [["0+", win[0][1]], *win[1:]]
            out["windows_h"] = win
        out.update(onset_h=win[0][0], mode=float(self.modes[j]),
                   mode_is_largest=bool(self.modes[j] == np.max(self.modes)),
                   wavelength_dry_m=2 * math.pi / k * self.a_m,
                   wavelength_current_m=2 * math.pi / k_now * self.a_m)
        if self.face_margin is not None and (
                out["mode_is_largest"] or self.face_margin[limit][i] < float(np.min(m[i]))):
            # the least stable is the shortest mode computed, or the face's limit itself: the
            # instability is the bath face's own short-wave one, which has no wavelength; its
            # criterion is the half-space in the face's state
            fm = self.face_margin[limit]
            from gelswell.model.stability import windows
            fw = windows(self.time_h, -fm, 0.0)
            first = int(np.argmax(self.time_h > 0)) if positive.size else 0
            if fw and positive.size and fm[first] < 0:       # unstable from the start
                fw = [["0+", fw[0][1]], *fw[1:]]
            out.update(critical="short-wave", short_wave_margin_at_onset=float(fm[i]),
                       short_wave_windows_h=fw)
        return out

    def summary(self) -> dict:
        return {"shape": self.shape, "mode_name": self.mode_name,
                "modes": [float(x) for x in self.modes], "axial_k": self.axial_k,
                "elements": self.elements, "times": len(self.time_h),
                "limits": {lim: self.onset(lim) for lim in self.margin}}

    def rows(self):
        """The long table of stability.csv: one row per time and mode."""
        lims = list(self.margin)
        for i, t in enumerate(self.time_h):
            for j, k in enumerate(self.modes):
                yield [t, k, self.surface_ratio[i]] + [self.margin[x][i, j] for x in lims]

    def save(self, out) -> list:
        """stability.csv and stability.json in the folder ``out``; returns their paths."""
        import json
        from pathlib import Path

        from gelswell.errors import OutputError
        from gelswell.results import outdir
        from gelswell.results.io import jsonable
        from gelswell.results.outdir import write_atomic
        out = Path(out)
        message = outdir.check(out)
        if message:
            raise OutputError(message)
        head = ["time_h", self.mode_name, "surface_stretch_ratio"] + [
            f"margin_{x}" for x in self.margin]
        lines = [",".join(head)] + [",".join(f"{v:.10g}" for v in r) for r in self.rows()]
        write_atomic(out / "stability.csv", lambda fh: fh.write("\n".join(lines) + "\n"))
        write_atomic(out / "stability.json", lambda fh: fh.write(
            json.dumps(jsonable(self.summary()), indent=2) + "\n"))
        return [out / "stability.csv", out / "stability.json"]

    def figure(self, out, name: str = "stability") -> list:
        """The margin over time and mode, one panel per limit, its zero contour and the
        onset marked; ``out/name.png`` and ``.pdf``."""
        from pathlib import Path

        from gelswell.studies.plotting import pyplot, save
        plt = pyplot()
        lims = list(self.margin)
        fig, axes = plt.subplots(1, len(lims), figsize=(4.2 * len(lims), 3.4), squeeze=False,
                                 constrained_layout=True)
        keep = self.time_h > 0
        t = self.time_h[keep]
        im = None
        for ax, lim in zip(axes[0], lims):
            m = self.margin[lim][keep].T
            ax.grid(False)
            if t.size > 1:
                im = ax.pcolormesh(t, self.modes, np.clip(m, -1, 1), cmap="RdBu", vmin=-1,
                                   vmax=1, shading="nearest")
                if np.min(m) < 0 < np.max(m):
                    ax.contour(t, self.modes, m, levels=[0.0], colors="k", linewidths=0.8)
            on = self.onset(lim)
            if on["onset_h"] is not None and t.size:
                start = on.get("from_start")
                when = t[0] if start else on["onset_h"]
                ax.plot([when], [on["mode"]], "k*", ms=9,
                        label=("unstable from the start" if start else
                               f"onset {on['onset_h']:.3g} h") + f", {self.mode_name} = "
                        f"{on['mode']:g}")
                ax.legend(loc="lower left")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("time (h)")
            ax.set_ylabel(f"mode {self.mode_name}")
            ax.set_title(f"{lim}: margin (negative: the mode grows)")
        if im is not None:
            fig.colorbar(im, ax=axes[0].tolist(), label="margin")
        return save(fig, Path(out), name, tight=False)


def _params_of(result):
    from gelswell.model import parameters as P
    params = result.parameters
    return params if isinstance(params, P.Parameters) else P.from_dict(params)


def _checked(shape, modes, limits, elements, axial_k) -> np.ndarray:
    """The analysis' options, each refused in one sentence if it is wrong; the modes."""
    if shape not in MODE_NAMES:
        raise ParameterError(f"gelswell stability analyses a 1-D run (sphere, cylinder, slab "
                             f"and their hollow forms); this run's shape is {shape!r}.")
    for lim in limits:
        if lim not in LIMITS:
            raise ParameterError(f"the limit {lim!r} is not one of {', '.join(LIMITS)}.")
    if not (isinstance(elements, int) and 8 <= elements <= 2000):
        raise ParameterError(f"elements = {elements!r} is not allowed: a whole number from 8 "
                             "to 2000.")
    if not (isinstance(axial_k, (int, float)) and math.isfinite(axial_k) and axial_k >= 0):
        raise ParameterError(f"the axial wavenumber k = {axial_k!r} must be a number >= 0.")
    if axial_k and shape.replace("hollow-", "") != "cylinder":
        raise ParameterError("an axial wavenumber k applies to the cylinder's modes only.")
    modes = default_modes(shape) if modes is None else np.asarray(modes, dtype=float)
    if modes.ndim != 1 or modes.size == 0:
        raise ParameterError("the modes must be a non-empty list of numbers.")
    for k in modes:
        check_mode(shape, float(k), axial_k)
    return modes


def analyse(result, modes=None, *, limits=LIMITS, elements: int = 24, axial_k: float = 0.0,
            h_bath: float | None = None, exact: bool = False) -> StabilityAnalysis:
    """The linear stability of every stored profile of the 1-D run ``result`` (a
    :class:`gelswell.SwellingResult` or its folder) against the surface ``modes`` (default
    :func:`default_modes`), in the drained and the undrained limit.

    ``elements`` quadratic elements on a grid graded towards the bath face, its outer element
    ``h_bath`` (default: a twentieth of the shortest mode's wavelength / (2 pi), and no
    larger than the run's own outermost cell).  The undrained constraint is imposed by a
    penalty on the multiplier's equations (``linear_stability.PENALTY``; its margins are
    within 2e-5 of the exact elimination, ``exact=True``, which takes the constraint's null
    space and is slower; tests/test_linear_stability.py)."""
    from gelswell.model import shapes
    from gelswell.results import SwellingResult
    if not isinstance(result, SwellingResult):
        result = SwellingResult.load(result)
    params = _params_of(result)
    shape = params.geometry.shape
    modes = _checked(shape, modes, limits, elements, axial_k)
    c = cl.Coefficients.from_parameters(params)
    l0 = params.material.J0 ** (1.0 / 3.0)
    desc = shapes.shape(shape, l0, params.geometry.inner_radius)
    rho = np.asarray(result.rho, dtype=float)
    if h_bath is None:
        kmax = max(wavenumber(shape, float(np.max(modes)), axial_k), 1.0)
        h_bath = min(0.05 / kmax, float(rho[-1] - rho[-2]) if len(rho) > 1 else 1.0)
    # the domain is the shape's own, [inner, 1] (an FD run's profiles start at its first
    # cell centre; np.interp holds their first value below it)
    inner = float(params.geometry.inner_radius)
    disc = Discretisation(shape, graded_grid(inner, elements, h_bath), breaks=rho)
    lumped = disc.lumped()
    prof = result.profiles
    times = np.asarray(result.profile_time_s, dtype=float) / 3600.0
    ms = [mode(shape, float(k), axial_k=axial_k) for k in modes]
    margin = {lim: np.empty((len(times), len(modes))) for lim in limits}
    ratio = np.empty(len(times))
    in_plane = np.empty((len(times), 2))
    # the bath face's own short-wave criterion (the half-space in its state; at the shortest
    # mode's wavenumber, which is k -> infinity for a bare face, whose margin has no length)
    face_margin = {lim: np.empty(len(times)) for lim in limits}
    k_short = wavenumber(shape, float(np.max(modes)), axial_k)
    # the waves of the modes' family: a cylinder's hoop modes without an axial k run along
    # its first in-plane direction only (local_rule's ``along = "a"``)
    along = "a" if shape == "cylinder" and not axial_k else "both"
    unit = params.material.stress_unit
    dirs = desc.directions
    for i in range(len(times)):
        at = {d: prof[f"stretch_{d}"][i] for d in set(dirs)}
        lam = np.array([np.interp(disc.R, rho, at[d]) for d in dirs])
        # the normal stress, continuous through a swelling front, gives the prestress:
        # sigma_1 = G l1^2 / J + s (the potential and J interpolated apart would not)
        sigma = np.interp(disc.R, rho, prof[f"sigma_{dirs[0]}_Pa"][i]) / unit
        if times[i] == 0.0:
            sigma[:] = 0.0      # the stress-free start (a t = 0 profile may hold the bath's
            #                     new potential at the face already)
        t = tangent(lam, c, sigma=sigma)
        penalty = undrained_penalty(t, c)
        face = np.array([at[d][-1] for d in dirs], dtype=float)
        ratio[i] = face[0] / min(face[1], face[2])
        in_plane[i] = face[1], face[2]
        local = half_space_margins(face, float(sigma[-1]), c, k_short, along)
        for lim in limits:
            face_margin[lim][i] = local[lim]
        for j, m in enumerate(ms):
            K, M = disc.matrices(m, t, face, c)
            K = K / c.n
            for lim in limits:
                if lim == "drained":
                    margin[lim][i, j] = smallest(K, M)
                elif exact:
                    margin[lim][i, j] = smallest(K, M, sla.null_space(disc.constraint(m, lam)))
                else:
                    margin[lim][i, j] = smallest(
                        penalised(K, disc.constraint(m, lam), lumped, penalty), M)
    return StabilityAnalysis(shape=shape, mode_name=MODE_NAMES[shape], time_h=times,
                             modes=modes, margin=margin, surface_ratio=ratio,
                             in_plane=in_plane, a_m=params.geometry.a, elements=elements,
                             axial_k=float(axial_k), face_margin=face_margin)


@dataclass
class LocalRule:
    """The local rule of a membrane-covered bath (:func:`gelswell.model.linear_stability.
    local_margins`) on a 1-D run's stored states: the least margin at each stored time in
    each limit, and the swollen layer's depth (units of a)."""

    time_h: np.ndarray
    margin: dict
    depth: np.ndarray

    def windows(self, limit: str) -> list:
        from gelswell.model.stability import windows
        return windows(self.time_h, -self.margin[limit], 0.0)


def local_rule(result, along: str = "both") -> LocalRule:
    """The rule a mesh run applies at its bath (docs/stability.md), applied to the bath face
    of each stored profile of the 1-D run ``result``: its face's stretches and normal stress,
    and the depth of its swollen layer (:func:`gelswell.model.linear_stability.layer_depth`).
    ``along = "a"``: waves along the face's first in-plane direction only (a cylinder's
    hoop: the waves of the analysis' modes n with no axial k)."""
    from gelswell.model import shapes
    from gelswell.model.linear_stability import layer_depth, local_margins
    from gelswell.results import SwellingResult
    if not isinstance(result, SwellingResult):
        result = SwellingResult.load(result)
    params = _params_of(result)
    shape = params.geometry.shape
    c = cl.Coefficients.from_parameters(params)
    desc = shapes.shape(shape, params.material.J0 ** (1.0 / 3.0), params.geometry.inner_radius)
    dirs = desc.directions
    rho = np.asarray(result.rho, dtype=float)
    prof = result.profiles
    times = np.asarray(result.profile_time_s, dtype=float) / 3600.0
    unit = params.material.stress_unit
    margin = {lim: np.empty(len(times)) for lim in LIMITS}
    depth = np.empty(len(times))
    for i in range(len(times)):
        lam = np.array([prof[f"stretch_{d}"][i] for d in dirs], dtype=float)
        depth[i] = layer_depth(rho, np.prod(lam, axis=0), desc.dim)
        sigma = 0.0 if times[i] == 0.0 else float(prof[f"sigma_{dirs[0]}_Pa"][i][-1]) / unit
        m = local_margins(lam[:, -1], sigma, depth[i], c, along)
        for lim in LIMITS:
            margin[lim][i] = m[lim]
    return LocalRule(time_h=times, margin=margin, depth=depth)
