"""Fit the model to measured swelling curves (``gelswell fit``; docs/fitting.md).

A *curve* is the diameter of one bead against time, for one *case* (free, or coated with a
membrane of given ``G_m`` and ``h``).  Several curves are fitted together: the fitted
parameters are shared by every curve they apply to (the material), unless a key is written
``KEY@CURVE`` (then it belongs to that curve only).

Quantity fitted
---------------
``r_i = ln(model_i) - ln(measured_i)`` of the diameter ratio: the right residual for a
relative (multiplicative) measurement error, the same weight for every point.

* ``diameter_ratio`` = d/d0, d0 the diameter at t = 0: the model is
  ``lambda(t) / lambda(0)`` (``lambda(0) = J0^(1/3)``, the not perfectly dry start).
  Rows at t = 0 are not fitted (the model is 1 there by definition).
* ``diameter_mm`` with ``reference = first`` (default): d0 is the first row's diameter,
  the model ``lambda(t) / lambda(t_first)``, the first row is not fitted;
  ``reference = dry``: the model is ``2 a lambda(t)`` with the dry radius ``geometry.a``,
  every row is fitted.

Strategy (the *staged* estimate, the default)
---------------------------------------------
1. *Plateau*: the final-state keys (:data:`FINAL_STATE_KEYS`: chi0, chi1, N, alpha, J0,
   G_m, ...) from the exact equilibrium (a scalar root, ~1 ms) against the mean of
   ``ln(measured)`` over each curve's plateau points (the last ``plateau_fraction`` of its
   time span).
2. *Kinetics*: the kinetic keys (``D0``, ``beta``, ``delta``) by least squares on every point
   with the transient solver.  ``D0`` is a pure time-scale factor (MODEL.md section 7: the
   dimensionless solution ``lambda(tau)`` does not depend on it, ``t = tau a^2 / D``,
   ``D`` proportional to ``D0``), so it is fitted by rescaling time on one cached solve.
3. The curves need not have reached their plateau: after stage 2 the transient model gives
   each curve's *gap* (mean of ``ln model`` over its plateau points minus the equilibrium
   value) and stage 1 is repeated with the gap taken into account, until the gaps settle.
   At the fixed point the plateau-averaged model matches the plateau-averaged data.
4. Optional *refinement* (``refine=True``): ordinary least squares of every key against the
   transient model on every point, from the staged estimate.  It is done automatically
   when the plateaus cannot determine the final-state keys (fewer curves than such keys, or
   a singular plateau Jacobian).

Standard errors
---------------
From one Jacobian ``J`` of the full transient model with respect to every fitted key on
every point at the estimate (forward differences).  An estimate defined by estimating
equations ``M r = 0`` has ``cov = s^2 H^-1 M M^T H^-T`` with ``H = M J`` and
``s^2 = RSS / (n - p)``; least squares (the refinement) has ``M = J^T`` and this is
``s^2 (J^T J)^-1``; the staged estimate has the plateau equations and the kinetic normal
equations in ``M``.  So the reported errors belong to the estimate actually reported.
"""
from __future__ import annotations

import csv
import inspect
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from gelswell.errors import ParameterError, SolverFailure
from gelswell.model import constitutive as cl
from gelswell.model import equilibrium, timescale
from gelswell.model.parameters import Parameters, split_key
from gelswell.model.presets import PRESETS, preset
from gelswell.results import jsonable

#: Keys that change the final (equilibrium) size: fitted against the plateaus in stage 1.
FINAL_STATE_KEYS = ("material.chi0", "material.chi1", "material.N", "material.alpha",
                    "material.T", "material.Omega", "material.J0", "membrane.G_m",
                    "membrane.h")
#: Keys that only change the kinetics: fitted against the whole curves in stage 2.
KINETIC_KEYS = ("material.D0", "material.beta", "material.delta")
FITTABLE_KEYS = FINAL_STATE_KEYS + KINETIC_KEYS
#: Positive keys, optimised (and differentiated) in ln(value).
LOG_KEYS = frozenset({"material.N", "material.alpha", "material.T", "material.Omega",
                      "material.D0", "membrane.G_m", "membrane.h"})
#: Default bounds of the keys optimised in their own value (the log keys: start / 1e3 to
#: start * 1e3).
LINEAR_BOUNDS = {"material.chi0": (-1.0, 2.0), "material.chi1": (-2.0, 2.0),
                 "material.J0": (1.0 + 1e-6, 10.0), "material.beta": (0.0, 6.0),
                 "material.delta": (0.0, 10.0)}
LOG_BOUND_FACTOR = 1e3

TIME_COLUMNS = {"time_s": 1.0, "time_min": 60.0, "time_h": 3600.0}
SIZE_COLUMNS = ("diameter_ratio", "diameter_mm")
REFERENCES = ("first", "dry")

#: Fraction of a curve's time span (at its end) whose points are its plateau (stage 1).
PLATEAU_FRACTION = 0.25
PLATEAU_MIN_POINTS = 3
#: The transient is solved to this multiple of the largest data time (in tau).
TAU_MARGIN = 3.0
#: Forward-difference steps of the Jacobian: in ln(value) for the log keys, relative to
#: max(|value|, 0.1) for the others.
FD_STEP = 1e-4
#: A pair of keys correlated more than this is reported as not separately determined.
CORRELATION_WARNING = 0.98      # each standard error >= 5x what it is with the other fixed
#: Column-normalised Jacobian with a larger condition number: the keys are not determined.
SINGULAR_CONDITION = 1e10
MAX_CYCLES = 8
#: The plateau/kinetics cycles stop when one moves every final-state key by less than this
#: fraction of its standard error.
CYCLE_TOL = 0.05


class FitError(RuntimeError):
    """The model could not be evaluated during a fit (the message is one sentence)."""


# ====================================================================== data ====
@dataclass
class Curve:
    """One measured curve of one case.

    ``size`` holds the column ``size_column``: ``diameter_ratio`` (d/d0, d0 at t = 0) or
    ``diameter_mm`` (with ``reference`` ``first`` or ``dry``, see the module docstring).
    ``case``: parameter overrides of this case (``{"membrane.law": "paper",
    "membrane.G_m": 2.24e6}``), applied after the base parameters of the fit.
    """

    time_s: np.ndarray
    size: np.ndarray
    name: str = "curve"
    size_column: str = "diameter_ratio"
    reference: str | None = None
    case: dict[str, Any] = field(default_factory=dict)
    case_preset: str | None = None
    source: str | None = None
    lines: np.ndarray | None = None     # file line of each point (for messages)
    time_column: str = "time_s"

    def __post_init__(self) -> None:
        self.time_s = np.asarray(self.time_s, dtype=float).ravel()
        self.size = np.asarray(self.size, dtype=float).ravel()
        if self.size_column not in SIZE_COLUMNS:
            raise ParameterError(f"size column {self.size_column!r} is not allowed: choose "
                                 + " or ".join(SIZE_COLUMNS) + ".")
        if self.size_column == "diameter_ratio":
            if self.reference not in (None, "start"):
                raise ParameterError(
                    f"{self._where()}: reference = {self.reference!r} applies to diameter_mm "
                    "only (diameter_ratio is d/d0 with d0 the diameter at t = 0).")
            self.reference = "start"
        else:
            self.reference = self.reference or "first"
            if self.reference not in REFERENCES:
                raise ParameterError(f"{self._where()}: reference = {self.reference!r} is not "
                                     "allowed: choose 'first' (d0 = the first row's diameter) "
                                     "or 'dry' (d0 = the dry diameter 2 geometry.a).")
        if self.time_s.size != self.size.size:
            raise ParameterError(f"{self._where()}: {self.time_s.size} times but "
                                 f"{self.size.size} sizes.")
        if self.lines is None:
            self.lines = np.arange(1, self.time_s.size + 1)
        _validate_curve(self)

    @classmethod
    def from_arrays(cls, time_s, diameter_ratio=None, *, diameter_mm=None, name: str = "curve",
                    case: Mapping[str, Any] | None = None, reference: str | None = None,
                    case_preset: str | None = None) -> "Curve":
        """A curve from arrays (exactly one of ``diameter_ratio`` and ``diameter_mm``)."""
        if (diameter_ratio is None) == (diameter_mm is None):
            raise ParameterError("give exactly one of diameter_ratio and diameter_mm.")
        col = "diameter_ratio" if diameter_ratio is not None else "diameter_mm"
        vals = diameter_ratio if diameter_ratio is not None else diameter_mm
        c = dict(_membrane_section(case_preset)) if case_preset else {}
        c.update(case or {})
        return cls(time_s=time_s, size=vals, name=name, size_column=col, reference=reference,
                   case=c, case_preset=case_preset)

    def _where(self, i: int | None = None) -> str:
        src = repr(self.source) if self.source else f"curve {self.name!r}"
        if i is None:
            return src
        if self.source:
            return f"{src}, line {int(self.lines[i])}"
        return f"{src}, point {i + 1}"

    @property
    def fitted_mask(self) -> np.ndarray:
        """Points that enter the fit (not the reference rows)."""
        m = np.ones(self.time_s.size, dtype=bool)
        if self.reference == "start":
            m &= self.time_s > 0
        elif self.reference == "first":
            m[0] = False
        return m

    def measured_ratio(self, a: float | None = None) -> np.ndarray:
        """The measured quantity as a ratio: d/d0 (start, first) or d/(2a) (dry)."""
        if self.size_column == "diameter_ratio":
            return self.size.copy()
        if self.reference == "first":
            return self.size / self.size[0]
        return self.size * 1e-3 / (2.0 * a)

    @property
    def quantity(self) -> str:
        return {"start": "d/d0 (d0 at t = 0)", "first": "d/d_first (the first row)",
                "dry": "d/(2a) (a = geometry.a, the dry radius)"}[self.reference]


def _validate_curve(c: Curve) -> None:
    t, y = c.time_s, c.size
    col = c.time_column
    if t.size == 0:
        raise ParameterError(f"{c._where()} has no data points.")
    for i in range(t.size):
        if not math.isfinite(t[i]):
            raise ParameterError(f"{c._where(i)}, column {col}: the time {t[i]!r} is not a "
                                 "finite number.")
        if not math.isfinite(y[i]):
            raise ParameterError(f"{c._where(i)}, column {c.size_column}: {y[i]!r} is not a "
                                 "finite number.")
        if t[i] < 0:
            raise ParameterError(f"{c._where(i)}, column {col}: the time {_num(t[i], c)} is "
                                 "negative; times are counted from the start of swelling (>= 0).")
        if i and t[i] < t[i - 1]:
            raise ParameterError(f"{c._where(i)}, column {col}: the time {_num(t[i], c)} comes "
                                 f"after {_num(t[i - 1], c)}; the times must not decrease.")
        if not y[i] > 0:
            raise ParameterError(f"{c._where(i)}, column {c.size_column}: {y[i]!r} is not "
                                 "allowed, a diameter must be positive.")
    if c.size_column == "diameter_ratio":
        bad = np.nonzero(y < 1.0)[0]
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{c._where(i)}, column diameter_ratio: {y[i]!r} is below 1, "
                                 "but d/d0 of a swelling bead cannot be below 1 (d0 is its "
                                 "diameter at t = 0).")
    elif c.reference == "first":
        bad = np.nonzero(y < y[0])[0]
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{c._where(i)}, column diameter_mm: {y[i]!r} mm is below the "
                                 f"first diameter {y[0]!r} mm, but a swelling bead cannot "
                                 "shrink.")
    if not np.any(c.fitted_mask):
        what = "after t = 0" if c.reference == "start" else "after the first row (the reference)"
        raise ParameterError(f"{c._where()} has no measurement {what}, so there is nothing "
                             "to fit.")


def _num(t_s: float, c: Curve) -> str:
    """A time in the unit of the curve's time column (for messages)."""
    return f"{t_s / TIME_COLUMNS.get(c.time_column, 1.0):g}"


def _membrane_section(name: str) -> dict[str, Any]:
    """The membrane settings of preset ``name`` (what a case takes from a preset)."""
    p = preset(name)
    d: dict[str, Any] = {"membrane.law": p.membrane.law}
    if p.membrane.present:
        d.update({"membrane.G_m": p.membrane.G_m, "membrane.h": p.membrane.h})
    return d


_CASE_WORDS = ("preset", "name", "reference")
#: Single case values are checked against a case with a membrane (so that membrane keys are
#: accepted on their own).
_CHECK_BASE = preset("membrane-2.24MPa")


def parse_case_items(items: Sequence[tuple[str, str]], where: str) -> dict[str, Any]:
    """``[("preset", "membrane-2.24MPa"), ("membrane.h", "2e-4"), ...]`` ->
    ``{"preset": ..., "name": ..., "reference": ..., "keys": {section.name: text}}``."""
    out: dict[str, Any] = {"keys": {}}
    for key, value in items:
        key, value = key.strip(), value.strip()
        if key in _CASE_WORDS:
            if key == "preset" and value not in PRESETS:
                raise ParameterError(f"{where}: unknown preset {value!r}; choose one of "
                                     + ", ".join(PRESETS) + ".")
            if key == "reference" and value not in REFERENCES:
                raise ParameterError(f"{where}: reference = {value!r} is not allowed: choose "
                                     "'first' or 'dry'.")
            if key == "name" and not value:
                raise ParameterError(f"{where}: the curve name is empty.")
            out[key] = value
            continue
        try:
            split_key(key)
            # the value alone (type and range; combinations are checked by the fit)
            typed = _CHECK_BASE.with_values({key: value}).to_dict()[key]
        except ParameterError as exc:
            raise ParameterError(f"{where}: {exc}") from None
        out["keys"][key] = typed
    return out


def parse_spec(spec: str, where: str) -> dict[str, Any]:
    """The ``SPEC`` of ``FILE:SPEC``: comma-separated preset names and ``KEY=VALUE`` items."""
    items = []
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        if "=" in part:
            k, _, v = part.partition("=")
            items.append((k, v))
        else:
            items.append(("preset", part))
    return parse_case_items(items, where)


_COMMENT_OPTION = re.compile(r"^#\s*([A-Za-z_][\w.]*)\s*=\s*(.*?)\s*$")


def read_curve(path: str | Path, case: Mapping[str, Any] | None = None, *,
               preset: str | None = None, name: str | None = None,
               reference: str | None = None) -> Curve:
    """Read one curve from a CSV file (format: docs/fitting.md).

    The header (the first line that is neither blank nor a ``#`` comment) names one time
    column (``time_s``, ``time_min`` or ``time_h``) and one size column (``diameter_ratio``
    or ``diameter_mm``); other columns are ignored.  Comma, semicolon or tab separated.
    ``# KEY = VALUE`` comment lines above the header set the case: ``preset`` (its membrane
    settings), ``name``, ``reference`` (``first``/``dry``, for diameter_mm) and parameter keys
    such as ``membrane.G_m``; other comment lines are free text.  The arguments override the
    file (a ``preset`` argument replaces the file's membrane settings).  Every problem is a
    :class:`ParameterError` of one sentence naming the file, the line and the column.
    """
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise ParameterError(f"the data file {src!r} does not exist.")
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            raw = fh.read().splitlines()
    except UnicodeDecodeError:
        raise ParameterError(f"{src!r} is not a text CSV file.") from None
    header_idx = None
    file_case: dict[str, Any] = {"keys": {}}
    for i, ln in enumerate(raw):
        s = ln.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _COMMENT_OPTION.match(s)
            if m and (m.group(1) in _CASE_WORDS or "." in m.group(1)):
                # one option at a time, so that an error names its line
                one = parse_case_items([(m.group(1), m.group(2))], f"{src!r}, line {i + 1}")
                file_case.update({k: v for k, v in one.items() if k != "keys"})
                file_case["keys"].update(one["keys"])
            continue
        header_idx = i
        break
    if header_idx is None:
        raise ParameterError(f"{src!r} has no header line (it is empty or only comments).")

    header_line = raw[header_idx]
    delim = "," if "," in header_line else (";" if ";" in header_line else
                                           ("\t" if "\t" in header_line else ","))
    header = [h.strip().strip('"').strip().lower() for h in
              next(csv.reader([header_line], delimiter=delim))]
    hl = header_idx + 1
    dup = sorted({h for h in header if header.count(h) > 1 and h})
    if dup:
        raise ParameterError(f"{src!r}, line {hl}: the header names the column {dup[0]!r} "
                             "twice.")
    tcols = [h for h in header if h in TIME_COLUMNS]
    scols = [h for h in header if h in SIZE_COLUMNS]
    if len(tcols) != 1:
        what = ("has no time column" if not tcols else
                f"has several time columns ({', '.join(tcols)})")
        raise ParameterError(f"{src!r} {what}: its header (line {hl}) must name exactly one of "
                             "time_s, time_min, time_h (it names " + ", ".join(header) + ").")
    if len(scols) != 1:
        what = ("has no size column" if not scols else
                f"has several size columns ({', '.join(scols)})")
        raise ParameterError(f"{src!r} {what}: its header (line {hl}) must name exactly one of "
                             "diameter_ratio, diameter_mm (it names " + ", ".join(header) + ").")
    tcol, scol = tcols[0], scols[0]
    it, iz = header.index(tcol), header.index(scol)
    t, z, lines = [], [], []
    for j in range(header_idx + 1, len(raw)):
        s = raw[j].strip()
        if not s or s.startswith("#"):
            continue
        row = next(csv.reader([raw[j]], delimiter=delim))
        if len(row) != len(header):
            raise ParameterError(f"{src!r}, line {j + 1} has {len(row)} fields but the header "
                                 f"has {len(header)}.")
        for col, idx, dest in ((tcol, it, t), (scol, iz, z)):
            text = row[idx].strip()
            try:
                x = float(text)
            except ValueError:
                shown = "the field is empty" if not text else f"{text!r} is not a number"
                raise ParameterError(f"{src!r}, line {j + 1}, column {col}: {shown}.") from None
            if not math.isfinite(x):
                raise ParameterError(f"{src!r}, line {j + 1}, column {col}: {text!r} is not a "
                                     "finite number.")
            dest.append(x)
        lines.append(j + 1)
    if not t:
        raise ParameterError(f"{src!r} has a header but no data rows.")

    # the case: file, then the arguments
    arg_case = {"keys": dict(case or {})}
    for k in arg_case["keys"]:
        split_key(k)
    case_vals: dict[str, Any] = {}
    if preset is not None:
        if preset not in PRESETS:
            raise ParameterError(f"unknown preset {preset!r} for {src!r}: choose one of "
                                 + ", ".join(PRESETS) + ".")
        case_vals.update(_membrane_section(preset))
        case_vals.update({k: v for k, v in file_case["keys"].items()
                          if not k.startswith("membrane.")})
        case_preset = preset
    else:
        case_preset = file_case.get("preset")
        if case_preset:
            case_vals.update(_membrane_section(case_preset))
        case_vals.update(file_case["keys"])
    case_vals.update(arg_case["keys"])
    ref = reference if reference is not None else file_case.get("reference")
    if ref is not None and scol == "diameter_ratio":
        raise ParameterError(f"{src!r}: reference = {ref!r} applies to diameter_mm only "
                             "(diameter_ratio is d/d0 with d0 the diameter at t = 0).")
    return Curve(time_s=np.array(t) * TIME_COLUMNS[tcol], size=np.array(z),
                 name=name or file_case.get("name") or p.stem, size_column=scol,
                 reference=ref, case=case_vals, case_preset=case_preset, source=src,
                 lines=np.array(lines), time_column=tcol)


# ============================================================== fitted keys ====
@dataclass(frozen=True)
class FitKey:
    """A fitted parameter: ``key`` shared by every curve it applies to, or of one ``curve``."""

    key: str
    curve: str | None = None

    @property
    def label(self) -> str:
        return self.key if self.curve is None else f"{self.key}@{self.curve}"

    @property
    def log(self) -> bool:
        return self.key in LOG_KEYS

    @property
    def final_state(self) -> bool:
        return self.key in FINAL_STATE_KEYS


def parse_keys(keys: str | Sequence[str]) -> list[FitKey]:
    """``"material.chi0,membrane.G_m@coated"`` (or a list) -> :class:`FitKey` list."""
    if isinstance(keys, (str, FitKey)):
        keys = [keys]
    items: list[str] = []
    for item in keys:
        if isinstance(item, FitKey):
            items.append(item.label)
        else:
            items.extend(k.strip() for k in str(item).split(",") if k.strip())
    if not items:
        raise ParameterError("give at least one parameter to fit (--fit KEY[,KEY...]).")
    out: list[FitKey] = []
    for item in items:
        key, at, curve = item.partition("@")
        key = key.strip()
        split_key(key)
        if key not in FITTABLE_KEYS:
            raise ParameterError(f"{key} cannot be fitted: the fittable keys are "
                                 + ", ".join(FITTABLE_KEYS) + ".")
        if at and not curve.strip():
            raise ParameterError(f"{item!r}: name the curve after '@' (KEY@CURVE).")
        fk = FitKey(key, curve.strip() if at else None)
        if fk in out:
            raise ParameterError(f"{fk.label} is given twice in the keys to fit.")
        out.append(fk)
    for fk in out:
        if fk.curve is None and any(o.key == fk.key and o.curve for o in out):
            raise ParameterError(f"{fk.key} is fitted both as one shared value and per curve: "
                                 "choose one.")
    return out


# =============================================================== the model ====
def equilibrium_stretch(params: Parameters) -> float:
    """The equilibrium stretch of ``params`` (:func:`gelswell.model.equilibrium.equilibrium_stretch`)."""
    return equilibrium.equilibrium_stretch(cl.Coefficients.from_parameters(params))


def tau_end_for(tau_needed: float) -> float:
    """End time (tau) of the transient runs of a fit: a power of 2 above TAU_MARGIN times the
    largest data time, so that nearby parameter values share one time grid."""
    return float(2.0 ** math.ceil(math.log2(TAU_MARGIN * tau_needed)))


def seconds_per_tau(p: Parameters) -> float:
    """Seconds per tau unit: :func:`gelswell.model.equilibrium.time_unit_s` (MODEL.md section 7).
    Proportional to 1/D0 under both time scales, which is why D0 is fitted by rescaling
    time."""
    return timescale.time_unit_s(p)


def solve_transient(p: Parameters, tau_end: float, solver: str = "fem",
                    options: Mapping[str, Any] | None = None) -> "_Transient":
    """One transient run to ``tau_end``, as an interpolant of the surface stretch in tau."""
    import importlib

    from gelswell.api import SOLVERS
    module = importlib.import_module(SOLVERS[solver])   # as api.simulate, time unit known
    opts = dict(options or {})
    opts.setdefault("profile_tau", np.array([tau_end]))
    try:
        res = module.solve(p, tau_end, seconds_per_tau=seconds_per_tau(p), **opts)
    except SolverFailure as exc:
        # nothing of a fit's solve is kept: drop the solver's note about partial results
        msg = re.sub(r"; the result up to that time is kept( in [^.]*)?", "", str(exc))
        raise FitError(f"the {solver} solver failed: {msg}") from None
    except equilibrium.EquilibriumError as exc:
        raise FitError(str(exc)) from None
    tau, lam = np.asarray(res.tau, float), np.asarray(res.stretch, float)
    keep = np.concatenate([[True], np.diff(tau) > 0])
    tau, lam = tau[keep], lam[keep]
    spline = CubicSpline(np.log(tau[1:]), lam[1:])
    change = abs(lam[-1] - lam[0]) or 1.0
    half = float(spline(math.log(tau[-1] / 2.0)))
    flat = abs(lam[-1] - half) < 1e-8 * change
    return _Transient(tau=tau, lam=lam, spline=spline, tau_end=float(tau[-1]), flat=flat)


def synthetic_curve(params: Parameters, times_s, *, noise: float = 0.01, seed: int | None = 0,
                    solver: str = "fem", solver_options: Mapping[str, Any] | None = None,
                    name: str = "synthetic", case: Mapping[str, Any] | None = None,
                    case_preset: str | None = None) -> Curve:
    """A ``diameter_ratio`` curve of ``params`` (which should include the ``case``) at
    ``times_s``, with multiplicative noise: ``ratio (1 + noise * N(0, 1))`` at t > 0 (the
    t = 0 rows are exactly 1, d0 being the diameter at t = 0).  Uses the time grid a fit
    uses, so that a noise-free curve is the fitted model exactly."""
    t = np.asarray(times_s, dtype=float)
    spt = seconds_per_tau(params)
    tr = solve_transient(params, tau_end_for(t.max() / spt), solver, solver_options)
    ratio = tr.at(t / spt) / tr.lam[0]
    ratio[t == 0] = 1.0
    if noise:
        eps = np.random.default_rng(seed).standard_normal(t.size)
        ratio = np.where(t > 0, ratio * (1.0 + noise * eps), 1.0)
    return Curve(time_s=t, size=ratio, name=name, size_column="diameter_ratio",
                 case=dict(case or {}), case_preset=case_preset)


@dataclass
class _Transient:
    tau: np.ndarray
    lam: np.ndarray
    spline: CubicSpline     # lambda against ln(tau) (tau > 0)
    tau_end: float
    flat: bool              # reached its plateau within the run (safe to hold beyond tau_end)

    def at(self, tau: np.ndarray) -> np.ndarray:
        tau = np.asarray(tau, dtype=float)
        out = np.empty_like(tau)
        early = tau <= self.tau[1]
        late = tau >= self.tau_end
        mid = ~(early | late)
        out[early] = np.interp(tau[early], self.tau[:2], self.lam[:2])
        out[late] = self.lam[-1]
        if np.any(mid):
            out[mid] = self.spline(np.log(tau[mid]))
        return out


@dataclass
class _Prepared:
    curve: Curve
    params0: Parameters              # base + case (the starting point of this curve)
    y: np.ndarray                    # measured ratio, all points
    mask: np.ndarray                 # fitted points
    t_fit: np.ndarray
    ln_y: np.ndarray                 # ln(measured) at the fitted points
    plateau: np.ndarray              # indices into the fitted points
    keys: list[int]                  # indices of the fitted keys that apply to this curve
    offset: int = 0                  # position of its residuals in the full vector


class _Model:
    """The fitted model of every curve, with a cache of transient solves."""

    def __init__(self, preps: list[_Prepared], keys: list[FitKey], solver: str,
                 options: dict[str, Any]):
        self.preps, self.keys = preps, keys
        self.solver, self.options = solver, options
        self.cache: dict[tuple, _Transient] = {}
        self.eq_cache: dict[str, float] = {}
        self.tau_end: dict[int, float] = {}
        self.n_solves = 0
        off = 0
        for pr in preps:
            pr.offset = off
            off += pr.t_fit.size
        self.n = off

    # ---- parameters ----
    def params(self, ci: int, theta: np.ndarray) -> Parameters:
        pr = self.preps[ci]
        vals = {self.keys[j].key: float(theta[j]) for j in pr.keys}
        if not vals:
            return pr.params0
        try:
            return pr.params0.with_values(vals)
        except ParameterError as exc:
            raise FitError(f"curve {pr.curve.name!r}: {exc}") from None

    @staticmethod
    def _shape_key(p: Parameters) -> str:
        return p.with_values({"material.D0": 1.0}).key()

    # ---- equilibrium ----
    def lam_inf(self, p: Parameters) -> float:
        k = self._shape_key(p)
        if k not in self.eq_cache:
            try:
                self.eq_cache[k] = equilibrium_stretch(p)
            except equilibrium.EquilibriumError as exc:
                raise FitError(f"{exc} ({_describe(p, self.keys)}).") from None
        return self.eq_cache[k]

    def plateau_model(self, ci: int, theta: np.ndarray) -> float:
        """E_c: ln of the final ratio (reference lambda(0) = J0^(1/3), or 1 for 'dry')."""
        p = self.params(ci, theta)
        e = math.log(self.lam_inf(p))
        if self.preps[ci].curve.reference != "dry":
            e -= math.log(p.material.J0) / 3.0
        return e

    # ---- transient ----
    def transient(self, ci: int, p: Parameters, tau_needed: float) -> _Transient:
        """The cached transient of ``p`` (its shape: D0 does not matter) up to at least
        ``tau_needed``.  The end time of a curve's runs is kept fixed during a fit (a smooth
        model for the finite differences) unless a larger D0 needs a longer run."""
        if ci not in self.tau_end:
            self.tau_end[ci] = tau_end_for(tau_needed)
        k = (self._shape_key(p), self.tau_end[ci])
        tr = self.cache.get(k)
        if tr is not None and (tau_needed <= tr.tau_end or tr.flat):
            return tr
        if tau_needed > self.tau_end[ci]:      # a later D0 needs a longer run
            self.tau_end[ci] = tau_end_for(tau_needed)
            k = (k[0], self.tau_end[ci])
            tr = self.cache.get(k)
            if tr is not None:
                return tr
        try:
            tr = solve_transient(p, self.tau_end[ci], self.solver, self.options)
        except FitError as exc:
            raise FitError(f"{exc} ({_describe(p, self.keys)})") from None
        self.n_solves += 1
        self.cache[k] = tr
        return tr

    def _spt(self, ci: int, p: Parameters) -> float:
        key = ("spt", self._shape_key(p))
        if key not in self.cache:
            self.cache[key] = seconds_per_tau(p) * p.material.D0    # at D0 = 1
        return self.cache[key] / p.material.D0

    def curve_ratio(self, ci: int, theta: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Model ratio (the fitted quantity) of curve ``ci`` at ``times`` (s)."""
        pr = self.preps[ci]
        p = self.params(ci, theta)
        spt = self._spt(ci, p)
        tau = np.asarray(times, float) / spt
        tr = self.transient(ci, p, float(max(np.max(tau), pr.t_fit.max() / spt)))
        lam = tr.at(tau)
        ref = pr.curve.reference
        if ref == "start":
            lam = lam / tr.lam[0]
        elif ref == "first":
            lam = lam / float(tr.at(np.array([pr.curve.time_s[0] / spt]))[0])
        return lam

    def ref_stretch(self, ci: int, theta: np.ndarray) -> float:
        """The stretch the fitted ratio is relative to: lambda(0), lambda(t_first) or 1."""
        pr = self.preps[ci]
        ref = pr.curve.reference
        if ref == "dry":
            return 1.0
        p = self.params(ci, theta)
        spt = self._spt(ci, p)
        tr = self.transient(ci, p, pr.t_fit.max() / spt)
        if ref == "start":
            return float(tr.lam[0])
        return float(tr.at(np.array([pr.curve.time_s[0] / spt]))[0])

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        r = np.empty(self.n)
        for ci, pr in enumerate(self.preps):
            m = self.curve_ratio(ci, theta, pr.t_fit)
            r[pr.offset:pr.offset + pr.t_fit.size] = np.log(m) - pr.ln_y
        return r

    def completion(self, ci: int, theta: np.ndarray) -> float:
        """(lambda(t_last) - lambda(0)) / (lambda_inf - lambda(0)) of curve ``ci``."""
        pr = self.preps[ci]
        p = self.params(ci, theta)
        spt = self._spt(ci, p)
        tr = self.transient(ci, p, pr.t_fit.max() / spt)
        lam_last = float(tr.at(np.array([pr.curve.time_s[-1] / spt]))[0])
        lam_inf = self.lam_inf(p)
        return (lam_last - tr.lam[0]) / (lam_inf - tr.lam[0])


def _describe(p: Parameters, keys: list[FitKey]) -> str:
    d = p.to_dict()
    return "at " + ", ".join(f"{k.key} = {d[k.key]:.6g}" for k in dict.fromkeys(
        FitKey(k.key) for k in keys)) + f" with membrane.law {p.membrane.law!r}"


# ========================================================= internal variables ====
def _to_int(keys: list[FitKey], theta: np.ndarray) -> np.ndarray:
    return np.array([math.log(v) if k.log else v for k, v in zip(keys, theta)])


def _to_nat(keys: list[FitKey], u: np.ndarray) -> np.ndarray:
    return np.array([math.exp(x) if k.log else x for k, x in zip(keys, u)])


def _steps(keys: list[FitKey], theta: np.ndarray) -> np.ndarray:
    return np.array([FD_STEP if k.log else FD_STEP * max(abs(v), 0.1)
                     for k, v in zip(keys, theta)])


def _fd_jacobian(fun: Callable[[np.ndarray], np.ndarray], u: np.ndarray, cols: Sequence[int],
                 steps: np.ndarray, f0: np.ndarray | None = None,
                 upper: np.ndarray | None = None) -> np.ndarray:
    """Forward differences of ``fun`` (of the internal variables ``u``) in columns ``cols``;
    a step that would leave the upper bound is taken backwards."""
    f0 = fun(u) if f0 is None else f0
    Jm = np.empty((f0.size, len(cols)))
    for jj, j in enumerate(cols):
        h = steps[j]
        if upper is not None and u[j] + h > upper[j]:
            h = -h
        uu = u.copy()
        uu[j] += h
        Jm[:, jj] = (fun(uu) - f0) / h
    return Jm


# ================================================================= results ====
@dataclass
class CurveFit:
    """Data and model of one curve after a fit."""

    name: str
    source: str | None
    case: dict[str, Any]
    case_preset: str | None
    size_column: str
    reference: str
    quantity: str
    time_s: np.ndarray
    measured: np.ndarray            # measured ratio (the fitted quantity)
    fitted_mask: np.ndarray
    plateau_mask: np.ndarray
    model: np.ndarray               # fitted model at the data times
    model_start: np.ndarray | None  # model at the starting values
    residual_rms: float
    completion: float               # of the fitted model at the last data time
    equilibrium_ratio: float        # fitted final value of the fitted quantity
    dense_time_s: np.ndarray
    dense_model: np.ndarray
    dense_start: np.ndarray | None
    params: Parameters = field(repr=False, default=None)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "source": self.source, "case": self.case,
                "case_preset": self.case_preset, "size_column": self.size_column,
                "reference": self.reference, "quantity": self.quantity,
                "n_points": int(self.time_s.size), "n_fitted": int(self.fitted_mask.sum()),
                "n_plateau": int(self.plateau_mask.sum()),
                "residual_rms": self.residual_rms,
                "completion_at_last_point": self.completion,
                "fitted_final_ratio": self.equilibrium_ratio,
                "time_s": self.time_s, "measured": self.measured,
                "fitted": self.fitted_mask, "plateau": self.plateau_mask,
                "model": self.model, "model_start": self.model_start,
                "dense_time_s": self.dense_time_s, "dense_model": self.dense_model,
                "dense_model_start": self.dense_start}


@dataclass
class FitResult:
    """What :func:`fit` returns.  ``values``/``stderr``/``start`` are keyed by the key labels
    (``material.chi0``, ``membrane.G_m@coated``); ``covariance`` and ``correlation`` are in
    the order of ``keys``.  ``params`` is the base with the shared fitted values,
    ``curve_params`` each curve's full parameters."""

    keys: list[str]
    values: dict[str, float]
    stderr: dict[str, float]
    start: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    covariance: np.ndarray
    correlation: np.ndarray
    residual_norm: float             # sqrt(RSS), RSS of the ln residuals
    rss: float
    s2: float                        # RSS / (n - p)
    n_points: int
    n_params: int
    estimator: str                   # "staged" or "refined"
    solver: str
    solver_options: dict[str, Any]
    time_scale: str
    warnings: list[str]
    notes: list[str]
    stages: list[dict[str, Any]]
    seconds: float
    transient_solves: int
    cycles: int
    curves: list[CurveFit]
    params: Parameters = field(repr=False, default=None)
    curve_params: dict[str, Parameters] = field(repr=False, default_factory=dict)

    @property
    def residual_rms(self) -> float:
        return math.sqrt(self.rss / self.n_points)

    def to_dict(self) -> dict[str, Any]:
        d = {
            "parameters": {k: {"value": self.values[k], "stderr": self.stderr[k],
                               "start": self.start[k], "bounds": list(self.bounds[k])}
                           for k in self.keys},
            "keys": self.keys,
            "correlation": self.correlation,
            "covariance": self.covariance,
            "residual_norm": self.residual_norm,
            "residual_rms": self.residual_rms,
            "rss": self.rss, "s2": self.s2,
            "n_points": self.n_points, "n_params": self.n_params,
            "degrees_of_freedom": self.n_points - self.n_params,
            "residual_quantity": "ln(model) - ln(measured) of the diameter ratio (see "
                                 "curves[].quantity), every fitted point with weight 1",
            "estimator": self.estimator,
            "standard_errors": "from one forward-difference Jacobian J of the full transient "
                               "model w.r.t. every fitted key on every fitted point at the "
                               "estimate: cov = s^2 H^-1 M M^T H^-T, H = M J, M the estimating "
                               "equations of the estimator (M = J^T for the refined least "
                               "squares: cov = s^2 (J^T J)^-1), s^2 = RSS/(n - p)",
            "warnings": self.warnings, "notes": self.notes,
            "solver": self.solver, "solver_options": self.solver_options,
            "time_scale": self.time_scale,
            "stages": self.stages, "seconds": self.seconds,
            "transient_solves": self.transient_solves, "cycles": self.cycles,
            "curves": [c.to_dict() for c in self.curves],
            "fitted_parameters": self.params.to_dict() if self.params else None,
        }
        return jsonable(d)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        """The fitted values as a text table."""
        w = max(len(k) for k in self.keys)
        lines = [f"  {'key':<{w}}  {'value':>13}  {'stderr':>10}  {'rel.':>8}  {'start':>12}"]
        for k in self.keys:
            v, s = self.values[k], self.stderr[k]
            rel = f"{abs(s / v):8.2%}" if math.isfinite(s) and v != 0 else "       -"
            ss = f"{s:10.3g}" if math.isfinite(s) else "  not det."
            lines.append(f"  {k:<{w}}  {v:13.6g}  {ss}  {rel}  {self.start[k]:12.6g}")
        return "\n".join(lines)

    def toml_fitted(self) -> str:
        """TOML with the shared fitted ``material.*`` values (combine with any preset)."""
        lines = ["# gelswell fit: the fitted values (shared material keys); stderr in the comments.",
                 "# Combine with a case, e.g.:  gelswell run --preset membrane-2.24MPa "
                 "--config fitted.toml",
                 "# Complete parameters of each fitted curve: CURVE.toml next to this file.", ""]
        per_sec: dict[str, list[str]] = {}
        skipped = []
        for k in self.keys:
            if "@" in k or not k.startswith("material."):
                skipped.append(k)
                continue
            sec, name = split_key(k)
            s = self.stderr[k]
            per_sec.setdefault(sec, []).append(
                f"{name} = {self.values[k]!r}" + (f"  # +/- {s:.3g}" if math.isfinite(s) else
                                                   "  # not determined"))
        for sec, items in per_sec.items():
            lines.append(f"[{sec}]")
            lines.extend(items)
            lines.append("")
        if skipped:
            lines.append("# fitted per case (see the curves' TOML files): " + ", ".join(skipped))
        return "\n".join(lines) + "\n"

    def save(self, out_dir: str | Path, *, plot: bool = True) -> Path:
        """Write ``fit.json``, ``fitted.toml``, ``CURVE.toml`` per curve and ``fit.png`` into
        ``out_dir``; the files are made in a temporary folder and moved in at the end."""
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise ParameterError(f"--out {str(out)!r} exists and is not a folder.")
        parent = out.parent if str(out.parent) else Path(".")
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".fit-tmp-", dir=parent))
        try:
            files = {"fit.json": self.to_json() + "\n", "fitted.toml": self.toml_fitted()}
            for c in self.curves:
                files[_safe(c.name) + ".toml"] = (
                    f"# gelswell fit: complete parameters of curve {c.name!r} with the fitted "
                    f"values\n# reproduce: gelswell run --config {_safe(c.name)}.toml\n"
                    + c.params.to_toml())
            for name, text in files.items():
                (tmp / name).write_text(text)
            if plot:
                self.plot(tmp / "fit.png")
            out.mkdir(parents=True, exist_ok=True)
            for f in tmp.iterdir():
                os.replace(f, out / f.name)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return out

    def plot(self, path: str | Path) -> Path:
        """Data against the fitted model (and the model at the starting values)."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(7.5, 7.0), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.3]})
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for i, c in enumerate(self.curves):
            col = colours[i % len(colours)]
            th = c.time_s / 3600.0
            ax.plot(th[c.fitted_mask], c.measured[c.fitted_mask], "o", ms=4, color=col,
                    mfc="none", label=f"{c.name} (data)")
            if np.any(~c.fitted_mask):
                ax.plot(th[~c.fitted_mask], c.measured[~c.fitted_mask], "x", ms=5, color=col)
            ax.plot(c.dense_time_s / 3600.0, c.dense_model, "-", color=col, lw=1.6,
                    label=f"{c.name} (fitted)")
            if c.dense_start is not None:
                ax.plot(c.dense_time_s / 3600.0, c.dense_start, "--", color=col, lw=1.0,
                        alpha=0.7, label=f"{c.name} (start values)")
            r = np.log(c.measured[c.fitted_mask]) - np.log(c.model[c.fitted_mask])
            axr.plot(th[c.fitted_mask], 100 * r, "o", ms=3.5, color=col)
        axr.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel("diameter ratio (fitted quantity)")
        axr.set_ylabel("ln(data/model) (%)")
        axr.set_xlabel("time (h)")
        txt = ", ".join(f"{k.split('.')[-1]} = {self.values[k]:.4g}" for k in self.keys)
        ax.set_title(f"gelswell fit ({self.estimator}, {self.solver}): {txt}", fontsize=9)
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        axr.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=130)
        plt.close(fig)
        return Path(path)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name) or "curve"


# ===================================================================== fit ====
def _prepare(curves: Sequence[Curve], base: Parameters, keys: list[FitKey],
             plateau_fraction: float) -> list[_Prepared]:
    if not curves:
        raise ParameterError("give at least one data curve to fit.")
    names = [c.name for c in curves]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"two curves are named {dup[0]!r}: give each curve its own name "
                             "(name=... after the file name or '# name = ...' in the file).")
    for k in keys:
        if k.curve is not None and k.curve not in names:
            raise ParameterError(f"{k.label}: there is no curve named {k.curve!r} (the curves: "
                                 + ", ".join(names) + ").")
    preps = []
    for c in curves:
        try:
            p0 = base.with_values(c.case, name=c.name)
        except ParameterError as exc:
            raise ParameterError(f"curve {c.name!r}"
                                 + (f" ({c.source!r})" if c.source else "") + f": {exc}") from None
        applies = []
        for j, k in enumerate(keys):
            if k.curve is not None and k.curve != c.name:
                continue
            if k.key.startswith("membrane.") and not p0.membrane.present:
                if k.curve is not None:
                    raise ParameterError(f"{k.label}: curve {c.name!r} has no membrane "
                                         "(membrane.law is 'none').")
                continue
            applies.append(j)
        a = p0.geometry.a
        y = c.measured_ratio(a)
        if c.reference == "dry":
            bad = np.nonzero(y < 1.0)[0]
            if bad.size:
                i = int(bad[0])
                raise ParameterError(f"{c._where(i)}, column diameter_mm: {c.size[i]!r} mm is "
                                     f"below the dry diameter 2 geometry.a = {2e3 * a:g} mm.")
        mask = c.fitted_mask
        t_fit = c.time_s[mask]
        t_last = float(c.time_s[-1])
        plat = np.nonzero(t_fit >= (1.0 - plateau_fraction) * t_last)[0]
        if plat.size < min(PLATEAU_MIN_POINTS, t_fit.size):
            plat = np.arange(max(t_fit.size - PLATEAU_MIN_POINTS, 0), t_fit.size)
        preps.append(_Prepared(curve=c, params0=p0, y=y,
                               mask=mask, t_fit=t_fit, ln_y=np.log(y[mask]), plateau=plat,
                               keys=applies))
    for j, k in enumerate(keys):
        users = [pr for pr in preps if j in pr.keys]
        if not users:
            raise ParameterError(f"{k.label} is fitted but applies to no curve (no curve has a "
                                 "membrane)." if k.key.startswith("membrane.") else
                                 f"{k.label} applies to no curve.")
        starts = {float(pr.params0.to_dict()[k.key]) for pr in users}
        if len(starts) > 1:
            raise ParameterError(
                f"{k.label} is fitted as one value for the curves "
                + ", ".join(pr.curve.name for pr in users) + " but they start from different "
                "values (" + ", ".join(f"{s:g}" for s in sorted(starts)) + "): fit it per curve ("
                + ", ".join(f"{k.key}@{pr.curve.name}" for pr in users) + ").")
    return preps


def _bounds(keys: list[FitKey], theta0: np.ndarray,
            user: Mapping[str, tuple[float, float]] | None,
            a_min: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of every key: the user's, else the defaults (``a_min``: the smallest dry
    radius of the curves, which bounds membrane.h)."""
    user = dict(user or {})
    labels = [k.label for k in keys]
    for name in user:
        if name not in labels and name not in {k.key for k in keys}:
            raise ParameterError(f"bounds are given for {name}, which is not fitted (fitted: "
                                 + ", ".join(labels) + ").")
    lo, hi = np.empty(len(keys)), np.empty(len(keys))
    for j, (k, v) in enumerate(zip(keys, theta0)):
        if k.label in user or k.key in user:
            b = user.get(k.label, user.get(k.key))
            try:
                a, b2 = float(b[0]), float(b[1])
            except (TypeError, ValueError, IndexError):
                raise ParameterError(f"the bounds of {k.label} must be two numbers LO:HI.") \
                    from None
            if not (math.isfinite(a) and math.isfinite(b2) and a < b2):
                raise ParameterError(f"the bounds {a!r}:{b2!r} of {k.label} are not allowed: "
                                     "they must be finite with LO < HI.")
            if k.log and a <= 0:
                raise ParameterError(f"the lower bound {a!r} of {k.label} is not allowed: the "
                                     "parameter is positive, give LO > 0.")
        elif k.log:
            a, b2 = v / LOG_BOUND_FACTOR, v * LOG_BOUND_FACTOR
            if k.key == "membrane.h":       # the membrane must stay thinner than the bead
                b2 = min(b2, 0.5 * a_min)
        else:
            a, b2 = LINEAR_BOUNDS[k.key]
        if not a <= v <= b2:
            raise ParameterError(f"the starting value {v!r} of {k.label} lies outside its bounds "
                                 f"{a!r}:{b2!r}; change the start (--set, --config) or the "
                                 "bounds (--bounds).")
        lo[j], hi[j] = a, b2
    return lo, hi


def fit(curves: Sequence[Curve], base_params: Parameters, keys: str | Sequence[str], *,
        solver: str = "fem", solver_options: Mapping[str, Any] | None = None,
        refine: bool = False, bounds: Mapping[str, tuple[float, float]] | None = None,
        plateau_fraction: float = PLATEAU_FRACTION, with_start: bool = True,
        progress: Callable[[str], None] | None = None,
        max_cycles: int = MAX_CYCLES) -> FitResult:
    """Fit ``keys`` (e.g. ``"material.chi0,material.chi1,material.D0"``) to ``curves``.

    ``base_params``: the shared parameters and the starting values (each curve's ``case`` is
    applied on top).  ``solver``: ``"fem"`` (default) or ``"fd"``, with ``solver_options``
    passed to it (``n_points=...`` for fd).  ``refine``: also do the joint least-squares
    refinement (see the module docstring).  ``bounds``: ``{key: (lo, hi)}``.
    ``with_start``: compute the model at the starting values too (one more solve per curve,
    for the plot).  Raises :class:`ParameterError` for bad input (before any solve) and
    :class:`FitError` if the model fails during the fit.
    """
    wall0 = _time.perf_counter()
    say = progress or (lambda msg: None)
    from gelswell.api import SOLVERS
    if solver not in SOLVERS:
        raise ParameterError(f"unknown solver {solver!r}: choose one of " + ", ".join(SOLVERS)
                             + ".")
    options = _check_solver_options(solver, solver_options)
    if not (isinstance(plateau_fraction, (int, float)) and 0 < plateau_fraction <= 1):
        raise ParameterError(f"the plateau fraction {plateau_fraction!r} is not allowed: it must "
                             "lie in (0, 1].")
    fkeys = parse_keys(keys)
    preps = _prepare(curves, base_params, fkeys, plateau_fraction)
    n = sum(pr.t_fit.size for pr in preps)
    p = len(fkeys)
    if n <= p:
        raise ParameterError(f"{n} fitted data points cannot determine {p} parameters: the fit "
                             f"needs at least {p + 1} (rows at t = 0 and reference rows are not "
                             "fitted).")
    theta0 = np.array([float(next(pr.params0 for pr in preps if j in pr.keys).to_dict()[k.key])
                       for j, k in enumerate(fkeys)])
    lo, hi = _bounds(fkeys, theta0, bounds, min(pr.params0.geometry.a for pr in preps))
    ulo, uhi = _to_int(fkeys, lo), _to_int(fkeys, hi)
    model = _Model(preps, fkeys, solver, options)
    jf = [j for j, k in enumerate(fkeys) if k.final_state]
    jk = [j for j, k in enumerate(fkeys) if not k.final_state]
    warnings: list[str] = []
    notes: list[str] = []
    stages: list[dict[str, Any]] = []

    def stage(name, t0, solves0, **extra):
        stages.append({"name": name, "seconds": _time.perf_counter() - t0,
                       "transient_solves": model.n_solves - solves0, **extra})

    u = _to_int(fkeys, theta0)
    steps_u = lambda uu: _steps(fkeys, _to_nat(fkeys, uu))  # noqa: E731
    ybar = np.array([pr.ln_y[pr.plateau].mean() for pr in preps])
    nP = np.array([pr.plateau.size for pr in preps], dtype=float)

    def plateau_res(uf, u_all, gap):
        uu = u_all.copy()
        uu[jf] = uf
        th = _to_nat(fkeys, uu)
        E = np.array([model.plateau_model(ci, th) for ci in range(len(preps))])
        return np.sqrt(nP) * (E + gap - ybar)

    def full_res(uu):
        return model.residuals(_to_nat(fkeys, uu))

    # ---- can the plateaus determine the final-state keys? ----
    staged_ok = True
    if jf:
        A0 = _fd_jacobian(lambda uf: plateau_res(uf, u, 0.0), u[jf], range(len(jf)),
                          steps_u(u)[jf])
        rows = np.any(A0 != 0, axis=1).sum()
        An = A0 / np.maximum(np.linalg.norm(A0, axis=0), 1e-300)
        sv = np.linalg.svd(An, compute_uv=False)
        if rows < len(jf) or sv[-1] < 1e-6 * sv[0]:
            staged_ok = False
            names = ", ".join(fkeys[j].label for j in jf)
            warnings.append(
                f"the plateaus of {len(preps)} curve(s) cannot determine the {len(jf)} "
                f"final-state parameters ({names}): they were fitted against the whole transient "
                "curves (refinement), so the kinetics decide; see the correlations.")
    do_refine = bool(refine) or not staged_ok

    # ---- stages 1 and 2, cycled until the plateau gaps settle ----
    gap = np.zeros(len(preps))
    cycles = 0
    converged = not jf
    # a refinement follows: the cycles only give its starting point
    n_cycles = (2 if do_refine else max_cycles) if jf else 1
    for cycle in range(n_cycles):
        cycles += 1
        if jf:
            t0, s0 = _time.perf_counter(), model.n_solves
            sol = least_squares(lambda uf: plateau_res(uf, u, gap), u[jf],
                                bounds=(ulo[jf], uhi[jf]), method="trf", x_scale="jac",
                                xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * len(jf))
            u[jf] = sol.x
            stage(f"plateau (equilibrium), cycle {cycle + 1}", t0, s0, evaluations=int(sol.nfev))
        t0, s0 = _time.perf_counter(), model.n_solves
        if jk:
            def kin_res(uk):
                uu = u.copy()
                uu[jk] = uk
                return full_res(uu)

            def kin_jac(uk):
                uu = u.copy()
                uu[jk] = uk
                f0 = full_res(uu)
                return _fd_jacobian(kin_res, uk, range(len(jk)), steps_u(uu)[jk], f0,
                                    uhi[jk])
            sol = least_squares(kin_res, u[jk], jac=kin_jac, bounds=(ulo[jk], uhi[jk]),
                                method="trf", x_scale="jac", xtol=1e-10, ftol=1e-12,
                                gtol=1e-12, max_nfev=100)
            u[jk] = sol.x
            r = full_res(u)
            stage(f"kinetics (transient, D0 by time rescaling), cycle {cycle + 1}", t0, s0,
                  evaluations=int(sol.nfev))
        else:
            r = full_res(u)
            stage(f"transient at the plateau estimate, cycle {cycle + 1}", t0, s0,
                  evaluations=1)
        if not jf:
            break
        th = _to_nat(fkeys, u)
        E = np.array([model.plateau_model(ci, th) for ci in range(len(preps))])
        mean_r = np.array([r[pr.offset:pr.offset + pr.t_fit.size][pr.plateau].mean()
                           for pr in preps])
        new_gap = mean_r + ybar - E
        change = float(np.max(np.abs(new_gap - gap)))
        gap = new_gap
        say(f"cycle {cycle + 1}: " + ", ".join(f"{fkeys[j].label} = {_to_nat(fkeys, u)[j]:.6g}"
                                               for j in range(p))
            + "; plateau gaps " + ", ".join(f"{g:+.2e}" for g in gap))
        if do_refine:
            continue
        # Settled when the next plateau stage (cheap: equilibrium only) would move the
        # final-state keys by less than CYCLE_TOL of their plateau-only standard errors (the
        # cycles converge linearly and fast, so what would follow is smaller still), or when
        # the gaps no longer change at all.  The estimate then stays where the last transient
        # solves were made.
        s2_now = float(r @ r) / max(n - p, 1)
        Aw = _fd_jacobian(lambda uf: plateau_res(uf, u, gap), u[jf], range(len(jf)),
                          steps_u(u)[jf])
        try:
            se_f = np.sqrt(s2_now * np.abs(np.diag(np.linalg.inv(Aw.T @ Aw))))
        except np.linalg.LinAlgError:
            se_f = np.full(len(jf), np.inf)
        nxt = least_squares(lambda uf: plateau_res(uf, u, gap), u[jf],
                            bounds=(ulo[jf], uhi[jf]), method="trf", x_scale="jac",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * len(jf)).x
        moved = np.abs(nxt - u[jf]) / np.maximum(se_f, 1e-300)
        if np.all(moved < CYCLE_TOL) or change < 1e-10:
            converged = True
            break
    if jf and not converged and not do_refine:
        warnings.append(f"the staged estimate did not settle within {max_cycles} cycles "
                        "(plateau gaps still changing); use the refinement (--refine).")

    # ---- optional joint refinement ----
    # Tolerances: near the optimum (C - C_min)/C = |delta/sigma|^2 / (n - p), so ftol = 1e-6
    # stops within about 0.01 standard errors; a noise-free curve still converges fully
    # (its cost keeps falling by large factors).
    if do_refine:
        t0, s0 = _time.perf_counter(), model.n_solves

        def ref_jac(uu):
            return _fd_jacobian(full_res, uu, range(p), steps_u(uu), full_res(uu), uhi)
        sol = least_squares(full_res, u, jac=ref_jac, bounds=(ulo, uhi), method="trf",
                            x_scale="jac", xtol=1e-5, ftol=1e-6, gtol=1e-10, max_nfev=40)
        u = sol.x
        stage("refinement (all keys, transient model)", t0, s0, evaluations=int(sol.nfev),
              message=str(sol.message))
        if not sol.success:
            warnings.append(f"the refinement stopped before converging ({sol.message}).")
    estimator = "refined" if do_refine else "staged"
    theta = _to_nat(fkeys, u)

    # ---- one Jacobian of the full model on every point (natural parameters) ----
    t0, s0 = _time.perf_counter(), model.n_solves
    r = full_res(u)
    Ju = _fd_jacobian(full_res, u, range(p), steps_u(u), r, uhi)
    dnat = np.array([theta[j] if k.log else 1.0 for j, k in enumerate(fkeys)])
    J = Ju / dnat
    if estimator == "staged" and jf:
        Au = _fd_jacobian(lambda uf: plateau_res(uf, u, gap) / np.sqrt(nP), u[jf],
                          range(len(jf)), steps_u(u)[jf])
        A = Au / dnat[jf]
        S = np.zeros((len(preps), n))
        for ci, pr in enumerate(preps):
            S[ci, pr.offset + pr.plateau] = 1.0
        M = np.empty((p, n))
        for jj, j in enumerate(jf):
            M[j] = A[:, jj] @ S
        for j in jk:
            M[j] = J[:, j]
    else:
        M = J.T
    stage("final Jacobian (full model, all keys, all points)", t0, s0)
    rss = float(r @ r)
    s2 = rss / (n - p)
    cov, corr, singular = _covariance(J, M, s2)
    if singular:
        warnings.append("the data cannot determine every fitted parameter (the Jacobian is "
                        "singular): the standard errors are not determined; fit fewer keys or "
                        "add curves of other cases.")
    se = np.sqrt(np.abs(np.diag(cov))) if not singular else np.full(p, math.nan)
    for a_ in range(p):
        for b_ in range(a_ + 1, p):
            if math.isfinite(corr[a_, b_]) and abs(corr[a_, b_]) > CORRELATION_WARNING:
                warnings.append(
                    f"{fkeys[a_].label} and {fkeys[b_].label} are not separately determined by "
                    f"these data (correlation {corr[a_, b_]:+.4f}, which makes each standard "
                    f"error {1 / math.sqrt(1 - corr[a_, b_]**2):.0f} times what it is with the "
                    "other fixed): mainly a combination of them is; add a curve with another "
                    "final state (e.g. a constrained bead) or fix one of them.")
    for j, k in enumerate(fkeys):
        if abs(theta[j] - lo[j]) <= 1e-6 * max(abs(lo[j]), 1e-12) or \
                abs(theta[j] - hi[j]) <= 1e-6 * max(abs(hi[j]), 1e-12):
            warnings.append(f"{k.label} = {theta[j]:.6g} is at its bound: the estimate and its "
                            "standard error are not meaningful; widen the bounds (--bounds).")

    # ---- per-curve results ----
    t0, s0 = _time.perf_counter(), model.n_solves
    cfs = []
    rms_all = []
    for ci, pr in enumerate(preps):
        c = pr.curve
        pc = model.params(ci, theta)
        mfull = model.curve_ratio(ci, theta, c.time_s)
        dense_t = np.linspace(0.0, 1.02 * float(c.time_s[-1]), 300)
        dense = model.curve_ratio(ci, theta, dense_t)
        mstart = dstart = None
        if with_start:
            mstart = model.curve_ratio(ci, theta0, c.time_s)
            dstart = model.curve_ratio(ci, theta0, dense_t)
        rc = r[pr.offset:pr.offset + pr.t_fit.size]
        rms_c = math.sqrt(float(rc @ rc) / rc.size)
        rms_all.append(rms_c)
        comp = model.completion(ci, theta)
        final = model.lam_inf(pc) / model.ref_stretch(ci, theta)
        plat_mask = np.zeros(c.time_s.size, dtype=bool)
        plat_mask[np.nonzero(pr.mask)[0][pr.plateau]] = True
        cfs.append(CurveFit(
            name=c.name, source=c.source, case=dict(c.case), case_preset=c.case_preset,
            size_column=c.size_column, reference=c.reference, quantity=c.quantity,
            time_s=c.time_s, measured=pr.y, fitted_mask=pr.mask, plateau_mask=plat_mask,
            model=mfull, model_start=mstart, residual_rms=rms_c, completion=comp,
            equilibrium_ratio=final, dense_time_s=dense_t, dense_model=dense,
            dense_start=dstart, params=pc))
        if comp < 0.9:
            warnings.append(
                f"curve {c.name!r} is far from its plateau at its last point (the fitted model "
                f"has made {comp:.1%} of its swelling): its final size is extrapolated by the "
                "model's kinetics.")
        elif comp < 0.995:
            notes.append(
                f"curve {c.name!r}: the fitted model has made {comp:.2%} of its swelling at the "
                f"last point ({c.time_s[-1] / 3600:.3g} h); "
                + ("the plateau stage corrected for this with the transient model."
                   if estimator == "staged" else "the refinement fitted the whole curve."))
    if len(rms_all) > 1 and max(rms_all) > 3 * min(rms_all):
        notes.append("the curves' residual RMS differ by more than a factor 3 ("
                     + ", ".join(f"{c.name}: {x:.3g}" for c, x in zip(cfs, rms_all))
                     + "): the pooled s^2 is a compromise; the standard errors assume one "
                     "relative noise level for all points.")
    if with_start:
        stage("model at the starting values (for the plot)", t0, s0)

    shared = {k.key: float(theta[j]) for j, k in enumerate(fkeys)
              if k.curve is None and not k.key.startswith("membrane.")}
    fitted_base = base_params.with_values(shared, name=f"{base_params.name}+fit")
    labels = [k.label for k in fkeys]
    result = FitResult(
        keys=labels, values={lb: float(v) for lb, v in zip(labels, theta)},
        stderr={lb: float(s) for lb, s in zip(labels, se)},
        start={lb: float(v) for lb, v in zip(labels, theta0)},
        bounds={lb: (float(a), float(b)) for lb, a, b in zip(labels, lo, hi)},
        covariance=cov, correlation=corr, residual_norm=math.sqrt(rss), rss=rss, s2=s2,
        n_points=n, n_params=p, estimator=estimator, solver=solver,
        solver_options={k: v for k, v in options.items() if k != "profile_tau"},
        time_scale=base_params.numerics.time_scale, warnings=warnings, notes=notes,
        stages=stages, seconds=_time.perf_counter() - wall0, transient_solves=model.n_solves,
        cycles=cycles, curves=cfs, params=fitted_base,
        curve_params={c.name: c.params for c in cfs})
    return result


def _covariance(J: np.ndarray, M: np.ndarray, s2: float):
    """cov = s2 H^-1 M M^T H^-T with H = M J; (cov, correlation, singular)."""
    p = J.shape[1]
    norms = np.linalg.norm(J, axis=0)
    if np.any(norms == 0) or not np.all(np.isfinite(J)):
        return np.full((p, p), math.nan), np.full((p, p), math.nan), True
    cond = np.linalg.cond(J / norms)
    if not math.isfinite(cond) or cond > SINGULAR_CONDITION:
        return np.full((p, p), math.nan), np.full((p, p), math.nan), True
    H = M @ J
    try:
        Hi = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full((p, p), math.nan), np.full((p, p), math.nan), True
    cov = s2 * Hi @ (M @ M.T) @ Hi.T
    cov = 0.5 * (cov + cov.T)
    se = np.sqrt(np.abs(np.diag(cov)))
    corr = cov / np.outer(se, se)
    return cov, corr, False


def _check_solver_options(solver: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    import importlib

    from gelswell.api import SOLVERS
    options = dict(options or {})
    if not options:
        return options
    mod = importlib.import_module(SOLVERS[solver])
    sig = inspect.signature(mod.solve)
    reserved = {"params", "tau_end", "seconds_per_tau", "out_dir", "progress", "comm"}
    allowed = [n for n, prm in sig.parameters.items()
               if prm.kind == prm.KEYWORD_ONLY and n not in reserved]
    for k in options:
        if k not in allowed:
            raise ParameterError(f"unknown option {k!r} of the {solver} solver: its options are "
                                 + ", ".join(allowed) + ".")
    return options


# ===================================================================== CLI ====
def add_cli(subparsers) -> None:
    """Register ``gelswell fit`` (called by :func:`gelswell.cli.build_parser`)."""
    from gelswell.cli.common import add_param_args as _add_param_args
    q = subparsers.add_parser(
        "fit", help="fit model parameters to measured swelling curves",
        description="Fit parameters (--fit) to one or more measured curves, jointly: the "
        "material is shared. Each DATA is a CSV file with a header naming one time column "
        "(time_s, time_min, time_h) and one size column (diameter_ratio = d/d0 with d0 at "
        "t = 0, or diameter_mm), optionally followed by :SPEC, comma-separated preset names "
        "(their membrane settings) and KEY=VALUE items (membrane.G_m=2.24e6, name=coated, "
        "reference=first|dry for diameter_mm); '# KEY = VALUE' lines at the top of the file "
        "do the same (SPEC wins). Writes fit.json, fitted.toml, CURVE.toml and fit.png into "
        "--out, only when the fit has succeeded (docs/fitting.md).")
    q.add_argument("data", nargs="+", metavar="DATA[:SPEC]", help="a curve: CSV file and "
                   "optional case, e.g. coated.csv:membrane-2.24MPa or "
                   "bead.csv:membrane.law=paper,membrane.G_m=1.5e6")
    q.add_argument("--fit", required=True, metavar="KEY[,KEY...]", dest="fit_keys",
                   help="parameters to fit, e.g. material.chi0,material.chi1,material.D0; "
                   "KEY@CURVE fits a value of that curve only")
    _add_param_args(q)
    q.add_argument("--solver", default="fem", choices=["fem", "fd"],
                   help="transient solver (default fem)")
    q.add_argument("--solver-option", action="append", metavar="KEY=VALUE", default=[],
                   help="option of the solver, e.g. n_points=100 for fd (repeatable)")
    q.add_argument("--refine", action="store_true",
                   help="after the staged estimate, refine every key jointly against the "
                   "transient model (least squares on every point)")
    q.add_argument("--bounds", action="append", metavar="KEY=LO:HI", default=[],
                   help="bounds of a fitted key (repeatable); defaults in docs/fitting.md")
    q.add_argument("--plateau-fraction", type=float, default=PLATEAU_FRACTION, metavar="F",
                   help=f"the plateau points are the last F of each curve's time span "
                   f"(default {PLATEAU_FRACTION})")
    q.add_argument("--out", default=str(Path("results") / "fit"), metavar="DIR",
                   help="output folder (default results/fit)")
    q.add_argument("--no-plot", action="store_true", help="do not draw fit.png")
    q.add_argument("--quiet", action="store_true", help="print only the result")
    q.set_defaults(func=cmd_fit)


def _parse_value(text: str):
    t = text.strip()
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def _data_arg(arg: str) -> tuple[str, dict[str, Any] | None]:
    if Path(arg).exists() or ":" not in arg:
        return arg, None
    path, _, spec = arg.rpartition(":")
    if not Path(path).exists():
        raise ParameterError(f"the data file {path!r} does not exist.")
    return path, parse_spec(spec, f"{arg!r}")


def cmd_fit(args) -> int:
    from gelswell.cli.common import EXIT_NOT_CONVERGED
    from gelswell.model.parameters import parse_set
    from gelswell.model.presets import load
    base = load(args.preset, args.config, parse_set(args.set))
    keys = parse_keys(args.fit_keys)
    curves = []
    for arg in args.data:
        path, spec = _data_arg(arg)
        spec = spec or {"keys": {}}
        curves.append(read_curve(path, spec["keys"], preset=spec.get("preset"),
                                 name=spec.get("name"), reference=spec.get("reference")))
    bounds = {}
    for item in args.bounds:
        k, eq, rng = item.partition("=")
        lo_s, colon, hi_s = rng.partition(":")
        if not eq or not colon:
            raise ParameterError(f"--bounds {item!r} is not allowed: write it as KEY=LO:HI.")
        try:
            bounds[k.strip()] = (float(lo_s), float(hi_s))
        except ValueError:
            raise ParameterError(f"--bounds {item!r}: LO and HI must be numbers.") from None
    opts = {}
    for item in args.solver_option:
        k, eq, v = item.partition("=")
        if not eq or not k.strip():
            raise ParameterError(f"--solver-option {item!r} is not allowed: write it as "
                                 "KEY=VALUE.")
        opts[k.strip()] = _parse_value(v)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {str(out)!r} exists and is not a folder.")
    say = None if args.quiet else (lambda msg: print("  " + msg, flush=True))
    if not args.quiet:
        print(f"fitting {', '.join(k.label for k in keys)} to {len(curves)} curve(s) "
              f"({', '.join(f'{c.name}: {c.time_s.size} points' for c in curves)}) with the "
              f"{args.solver} solver ...", flush=True)
    try:
        res = fit(curves, base, keys, solver=args.solver, solver_options=opts,
                  refine=args.refine, bounds=bounds, plateau_fraction=args.plateau_fraction,
                  with_start=not args.no_plot, progress=say)
    except FitError as exc:
        sys.stderr.write(f"gelswell fit: {exc}\n")
        return EXIT_NOT_CONVERGED
    res.save(out, plot=not args.no_plot)
    print(f"fit of {len(curves)} curve(s), {res.n_points} points, {res.estimator} estimate, "
          f"{args.solver} solver: {res.transient_solves} transient solves, "
          f"{res.seconds:.1f} s")
    print(res.table())
    print(f"  residual RMS {res.residual_rms:.4g} in ln(diameter ratio), {res.n_points} points, "
          f"{res.n_points - res.n_params} degrees of freedom")
    if res.n_params > 1:
        pairs = [f"{res.keys[a]} / {res.keys[b]} {res.correlation[a, b]:+.3f}"
                 for a in range(res.n_params) for b in range(a + 1, res.n_params)]
        print("  correlations: " + "; ".join(pairs))
    for c in res.curves:
        print(f"  curve {c.name}: RMS {c.residual_rms:.3g}, model at {c.completion:.2%} of its "
              f"swelling at the last point, final ratio {c.equilibrium_ratio:.5g}")
    for w in res.notes:
        print(f"  note: {w}")
    for w in res.warnings:
        print(f"  warning: {w}")
    print(f"  outputs in {out}/")
    return 0


__all__ = [
    "Curve", "CurveFit", "FitKey", "FitResult", "FitError", "read_curve", "parse_keys",
    "parse_spec", "fit", "equilibrium_stretch", "synthetic_curve", "solve_transient",
    "seconds_per_tau", "tau_end_for", "add_cli", "FINAL_STATE_KEYS",
    "KINETIC_KEYS", "FITTABLE_KEYS",
]
