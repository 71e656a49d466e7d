"""When the symmetric swelling is physical: the surface stretch ratio and its thresholds
(docs/stability.md).

Every solver computes the symmetric branch.  A swelling surface layer is compressed along
the surface by the core that holds it; in 2-D and 3-D the smooth surface is unstable once
the ratio of the normal stretch to the in-plane stretch at the bath,

    r = lambda_n / min(lambda_a, lambda_b),

(the smaller in-plane stretch: the larger in-plane ratio where the two differ) exceeds a
threshold.  Two are reported:

* :data:`CREASE_RATIO` = 2.4: the onset of creases, a large-amplitude surface fold that
  forms before the linear threshold (Hong, Zhao and Suo, Appl. Phys. Lett. 95, 111901
  (2009): a neo-Hookean gel creases at lambda_n/lambda_t = 2.4, whatever its
  material; measured swelling gels crease at 2.0-3.4, Trujillo, Kim and Hayward, Soft Matter
  4, 564 (2008));
* :data:`BIOT_RATIO` = 3.383: Biot's linear (wrinkling) threshold of a neo-Hookean
  half-space in plane strain, the surface compressed to 0.5437 of its length
  (1 / 0.5437^2 = 3.383; M. A. Biot, Appl. Sci. Res. A 12, 168 (1963)).

A 1-D run records ``r`` at every stored time (the ``surface_stretch_ratio`` series); its
summary gives the windows of time where ``r`` exceeds each threshold.
"""
from __future__ import annotations

import math

import numpy as np

#: creasing threshold of a neo-Hookean gel's surface (Hong, Zhao and Suo 2009)
CREASE_RATIO = 2.4
#: Biot's linear threshold of a neo-Hookean half-space in plane strain (Biot 1963)
BIOT_RATIO = 3.383


def surface_ratio(stretches):
    """r = lambda_n / min(in-plane stretches): ``stretches`` = (normal, in-plane a,
    in-plane b), numbers or arrays."""
    n, a, b = stretches
    return n / np.minimum(a, b)


def windows(t, r, threshold: float) -> list[list[float | None]]:
    """The intervals [start, end] of ``t`` where ``r`` exceeds ``threshold`` (the crossings
    interpolated linearly between stored times; end None: still above at the last time)."""
    t, r = np.asarray(t, dtype=float), np.asarray(r, dtype=float)
    above = r > threshold
    out: list[list[float | None]] = []
    start = None
    for i in range(len(t)):
        if above[i] and start is None:
            start = t[0] if i == 0 else _crossing(t[i - 1], t[i], r[i - 1], r[i], threshold)
        elif not above[i] and start is not None:
            out.append([start, _crossing(t[i - 1], t[i], r[i - 1], r[i], threshold)])
            start = None
    if start is not None:
        out.append([start, None])
    return out


def window_brackets(t, r, threshold: float) -> list[list]:
    """For each window of :func:`windows`, the stored times that bracket its start and its
    end, ``[[t_before, t_after], [t_before, t_after] or None]`` (the start of a window open
    at the first time: ``[t0, t0]``): the crossings lie somewhere between them, and the
    linear interpolation of :func:`windows` is only a guess within."""
    t, r = np.asarray(t, dtype=float), np.asarray(r, dtype=float)
    above = r > threshold
    out: list[list] = []
    start = None
    for i in range(len(t)):
        if above[i] and start is None:
            start = [float(t[0]), float(t[0])] if i == 0 else [float(t[i - 1]), float(t[i])]
        elif not above[i] and start is not None:
            out.append([start, [float(t[i - 1]), float(t[i])]])
            start = None
    if start is not None:
        out.append([start, None])
    return out


def _crossing(t0, t1, r0, r1, level) -> float:
    if r1 == r0:
        return float(t1)
    return float(t0 + (level - r0) * (t1 - t0) / (r1 - r0))


def report(t_h, r) -> dict:
    """The summary's ``surface_stability``: the largest ratio and when, and the windows (in
    hours) above the creasing and Biot thresholds."""
    t_h, r = np.asarray(t_h, dtype=float), np.asarray(r, dtype=float)
    ok = np.isfinite(r)
    if not np.any(ok):
        return {}
    i = int(np.argmax(np.where(ok, r, -math.inf)))
    return {"max_surface_stretch_ratio": float(r[i]), "time_of_max_h": float(t_h[i]),
            "crease_threshold": CREASE_RATIO, "crease_windows_h": windows(t_h, r, CREASE_RATIO),
            "biot_threshold": BIOT_RATIO, "biot_windows_h": windows(t_h, r, BIOT_RATIO),
            "definition": "r = lambda_n / min(in-plane stretches) at the bath face; a window is "
                          "[start, end] in hours where r exceeds the threshold (end null: still "
                          "above at the end of the run); docs/stability.md"}


def describe(rep: dict, covered: bool = False, least_margin: float | None = None) -> str | None:
    """One line for the end of a run: the creasing and Biot windows, or None if the run
    stayed below both.  ``covered``: a membrane covers the bath, whose thresholds are the
    bare surface's; ``least_margin`` the least local margin a mesh run found there."""
    if not rep or not rep["crease_windows_h"]:
        return None

    def span(ws):
        return ", ".join(f"{a:.3g}-{'end' if b is None else f'{b:.3g}'} h" for a, b in ws)

    crease = "the bare surface's creasing threshold" if covered else "the creasing threshold"
    words = (f"the surface stretch ratio exceeds {crease} "
             f"{rep['crease_threshold']:g} over {span(rep['crease_windows_h'])} "
             f"(largest {rep['max_surface_stretch_ratio']:.3g} at "
             f"{rep['time_of_max_h']:.3g} h)")
    if rep["biot_windows_h"]:
        words += (f" and Biot's {rep['biot_threshold']:g} over "
                  f"{span(rep['biot_windows_h'])}")
    if covered:
        held = ("a mesh run's local rule found the membrane-covered surface stable (least "
                f"margin {least_margin:.3g})" if least_margin is not None and least_margin >= 0
                else "whether the membrane holds it is what the run's rule (a mesh run) or "
                "gelswell stability (a 1-D run) tells")
        return words + f": those are a bare surface's thresholds; {held} (docs/stability.md)."
    return words + ": a real 2-D or 3-D gel's surface creases there; this symmetric solution " \
        "does not (docs/stability.md)."


__all__ = ["CREASE_RATIO", "BIOT_RATIO", "surface_ratio", "windows", "report", "describe"]
