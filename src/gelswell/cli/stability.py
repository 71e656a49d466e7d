"""``gelswell stability``: the linear stability of a 1-D run's stored states against surface
modes (:mod:`gelswell.model.linear_stability`; docs/stability.md)."""
from __future__ import annotations

import math
from pathlib import Path

from gelswell.cli.common import check_out, out_arg
from gelswell.errors import ParameterError
from gelswell.model import linear_stability as ls
from gelswell.studies import stability as st


def add(subparsers) -> None:
    """Register ``gelswell stability`` (called by :func:`gelswell.cli.build_parser`)."""
    q = subparsers.add_parser(
        "stability", help="linear stability of a 1-D run's states against surface modes",
        description="Perturbs every stored profile of a 1-D run (gelswell run --out RUN; "
        "numerics.n_profiles sets how many) with surface modes (sphere: degree l; cylinder: "
        "azimuthal n, with --axial-k; slab: k H) in the drained and the undrained limit, and "
        "writes stability.csv (margin per time and mode), stability.json (the windows, the "
        "onset, the critical mode and its wavelength) and stability.png/pdf into the run's "
        "folder or --out. A negative margin: the mode grows (docs/stability.md).")
    q.add_argument("run", metavar="RUN", help="the folder of a 1-D run")
    q.add_argument("--modes", metavar="LIST", help="comma-separated mode numbers (default: "
                   "30 spread logarithmically from 2, or k H = 0.5, to 2000)")
    q.add_argument("--elements", type=int, default=24, metavar="N",
                   help="quadratic elements of the analysis grid (default 24)")
    q.add_argument("--axial-k", type=float, default=0.0, metavar="K",
                   help="cylinder: the axial wavenumber k a of the modes (default 0)")
    q.add_argument("--limit", choices=["both", *ls.LIMITS], default="both",
                   help="the limit of the solvent's motion (default both)")
    q.add_argument("--no-figure", action="store_true", help="skip stability.png/pdf")
    q.add_argument("--out", metavar="DIR", help="folder of the outputs (default: RUN)")
    q.set_defaults(func=cmd_stability)


#: a window end bracketed by stored times wider than this fraction of it is flagged
WINDOW_RESOLUTION = 0.02


def _modes(text):
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        vals = []
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ParameterError(f"--modes {text!r} is not a comma-separated list of numbers.")
    return vals


def _length(m: float) -> str:
    return f"{m * 1e6:.3g} um" if m < 1e-4 else f"{m * 1e3:.3g} mm"


def cmd_stability(args) -> int:
    import json

    from gelswell.results import SwellingResult
    run = Path(args.run)
    if not (run / "summary.json").is_file():
        raise ParameterError(f"{str(run)!r} is not the folder of a run (no summary.json): "
                             "give the --out of gelswell run.")
    try:
        shape = json.loads((run / "summary.json").read_text())["parameters"]["geometry.shape"]
    except (ValueError, KeyError, TypeError, OSError):
        raise ParameterError(f"{str(run / 'summary.json')!r} is not a run's summary (no "
                             "parameters.geometry.shape in it).") from None
    if shape not in ls.MODE_NAMES:
        raise ParameterError(f"gelswell stability analyses a 1-D run (sphere, cylinder, slab "
                             f"and their hollow forms); the run in {str(run)!r} is "
                             f"{shape!r}: a mesh run watches its own surface instead "
                             "(docs/stability.md).")
    if not (run / "profiles.npz").is_file():
        raise ParameterError(f"{str(run)!r} has no profiles.npz: the analysis needs the run's "
                             "stored profiles.")
    out = check_out(out_arg(args.out, run))
    limits = ls.LIMITS if args.limit == "both" else (args.limit,)
    res = SwellingResult.load(run)
    an = st.analyse(res, _modes(args.modes), limits=limits, elements=args.elements,
                    axial_k=args.axial_k)
    paths = an.save(out)
    if not args.no_figure:
        paths += an.figure(out)
    for lim in limits:
        on = an.onset(lim)
        if on["onset_h"] is None:
            print(f"{lim}: stable at every stored time (least margin {on['least_margin']:.3g} "
                  f"at {on['least_margin_h']:.3g} h)")
            continue
        start = on.get("from_start")
        wins = ", ".join(("0+" if start and k == 0 else f"{a:.3g}") + "-"
                         + ("end" if b is None else f"{b:.3g}")
                         for k, (a, b) in enumerate(on["windows_h"]))
        when = "from the start (unstable at the first stored time)" if start else \
            f"{on['onset_h']:.3g} h"
        if on.get("critical") == "short-wave":
            face = ", ".join(("0+" if isinstance(a, str) else f"{a:.3g}") + "-"
                             + ("end" if b is None else f"{b:.3g}")
                             for a, b in on["short_wave_windows_h"]) or "none"
            print(f"{lim}: unstable over {wins} h; onset {when}, critical: the bath face's "
                  f"short-wave limit (the shortest mode computed, {an.mode_name} = "
                  f"{on['mode']:g}, is the least stable; the face's local criterion is "
                  f"unstable over {face} h, margin {on['short_wave_margin_at_onset']:.3g} at "
                  "the onset)")
            continue
        print(f"{lim}: unstable over {wins} h; onset {when}, critical {an.mode_name} = "
              f"{on['mode']:g}, wavelength {_length(on['wavelength_dry_m'])} dry, "
              f"{_length(on['wavelength_current_m'])} swollen")
    for lim in limits:
        on = an.onset(lim)
        res_ = on.get("window_end_resolution", 0.0)
        if res_ > WINDOW_RESOLUTION:
            b = max(on["window_end_brackets_h"], key=lambda x: (x[1] - x[0]) / x[1])
            print(f"{lim}: the stored times bracket the window's end only between {b[0]:.3g} "
                  f"and {b[1]:.3g} h ({100 * res_:.0f} % of the later): the end may be off by "
                  "up to that; a run with more profiles (numerics.n_profiles) gives a sharper "
                  "end")
    print("outputs: " + ", ".join(p.name for p in paths) + f" in {out}/")
    return 0
