"""Measured curves: :class:`Curve`, reading them from CSV files (:func:`read_curve`) and the
case of a curve (``# KEY = VALUE`` lines, ``FILE:SPEC`` items; docs/fitting.md).

A *curve* is the diameter of one bead against time, for one *case* (free, or coated with a
membrane of given ``G_m`` and ``h``).  Its size column is

* ``diameter_ratio`` = d/d0, d0 the diameter at t = 0 (reference ``start``): the rows at
  t = 0 are not fitted (the model is 1 there by definition);
* ``diameter_mm`` with ``reference = first`` (default): d0 is the first row's diameter, the
  first row is not fitted; ``reference = dry``: relative to the dry diameter ``2 geometry.a``,
  every row is fitted.

Every problem with the data is a :class:`ParameterError` of one sentence naming the file,
the line and the column.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from gelswell.errors import ParameterError
from gelswell.model import presets
from gelswell.model.parameters import split_key
from gelswell.model.presets import PRESETS

TIME_COLUMNS = {"time_s": 1.0, "time_min": 60.0, "time_h": 3600.0}
SIZE_COLUMNS = ("diameter_ratio", "diameter_mm")
REFERENCES = ("first", "dry")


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
        self._set_reference()
        if self.time_s.size != self.size.size:
            raise ParameterError(f"{self.where()}: {self.time_s.size} times but "
                                 f"{self.size.size} sizes.")
        if self.lines is None:
            self.lines = np.arange(1, self.time_s.size + 1)
        _validate_curve(self)

    def _set_reference(self) -> None:
        if self.size_column == "diameter_ratio":
            if self.reference not in (None, "start"):
                raise ParameterError(
                    f"{self.where()}: reference = {self.reference!r} applies to diameter_mm "
                    "only (diameter_ratio is d/d0 with d0 the diameter at t = 0).")
            self.reference = "start"
        else:
            self.reference = self.reference or "first"
            if self.reference not in REFERENCES:
                raise ParameterError(f"{self.where()}: reference = {self.reference!r} is not "
                                     "allowed: choose 'first' (d0 = the first row's diameter) "
                                     "or 'dry' (d0 = the dry diameter 2 geometry.a).")

    @classmethod
    def from_arrays(cls, time_s, diameter_ratio=None, *, diameter_mm=None, name: str = "curve",
                    case: Mapping[str, Any] | None = None, reference: str | None = None,
                    case_preset: str | None = None) -> "Curve":
        """A curve from arrays (exactly one of ``diameter_ratio`` and ``diameter_mm``)."""
        if (diameter_ratio is None) == (diameter_mm is None):
            raise ParameterError("give exactly one of diameter_ratio and diameter_mm.")
        col = "diameter_ratio" if diameter_ratio is not None else "diameter_mm"
        vals = diameter_ratio if diameter_ratio is not None else diameter_mm
        c = dict(membrane_section(case_preset)) if case_preset else {}
        c.update(case or {})
        return cls(time_s=time_s, size=vals, name=name, size_column=col, reference=reference,
                   case=c, case_preset=case_preset)

    def where(self, i: int | None = None) -> str:
        """The curve (its file, or its name) and point ``i`` (its file line), for messages."""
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
    if c.time_s.size == 0:
        raise ParameterError(f"{c.where()} has no data points.")
    for i in range(c.time_s.size):
        _check_point(c, i)
    _check_no_shrinking(c)
    if not np.any(c.fitted_mask):
        what = "after t = 0" if c.reference == "start" else "after the first row (the reference)"
        raise ParameterError(f"{c.where()} has no measurement {what}, so there is nothing "
                             "to fit.")


def _check_point(c: Curve, i: int) -> None:
    t, y = c.time_s, c.size
    col = c.time_column
    if not math.isfinite(t[i]):
        raise ParameterError(f"{c.where(i)}, column {col}: the time {float(t[i])!r} is not a "
                             "finite number.")
    if not math.isfinite(y[i]):
        raise ParameterError(f"{c.where(i)}, column {c.size_column}: {float(y[i])!r} is not a "
                             "finite number.")
    if t[i] < 0:
        raise ParameterError(f"{c.where(i)}, column {col}: the time {_num(t[i], c)} is "
                             "negative; times are counted from the start of swelling (>= 0).")
    if i and t[i] < t[i - 1]:
        raise ParameterError(f"{c.where(i)}, column {col}: the time {_num(t[i], c)} comes "
                             f"after {_num(t[i - 1], c)}; the times must not decrease.")
    if not y[i] > 0:
        raise ParameterError(f"{c.where(i)}, column {c.size_column}: {float(y[i])!r} is not "
                             "allowed, a diameter must be positive.")


def _check_no_shrinking(c: Curve) -> None:
    y = c.size
    if c.size_column == "diameter_ratio":
        bad = np.nonzero(y < 1.0)[0]
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{c.where(i)}, column diameter_ratio: {float(y[i])!r} is "
                                 "below 1, but d/d0 of a swelling bead cannot be below 1 (d0 is "
                                 "its diameter at t = 0).")
    elif c.reference == "first":
        bad = np.nonzero(y < y[0])[0]
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{c.where(i)}, column diameter_mm: {float(y[i])!r} mm is "
                                 f"below the first diameter {float(y[0])!r} mm, but a swelling "
                                 "bead cannot shrink.")


def _num(t_s: float, c: Curve) -> str:
    """A time in the unit of the curve's time column (for messages)."""
    return f"{t_s / TIME_COLUMNS.get(c.time_column, 1.0):g}"


def membrane_section(name: str) -> dict[str, Any]:
    """The membrane settings of preset ``name`` (what a case takes from a preset)."""
    p = presets.preset(name)
    d: dict[str, Any] = {"membrane.law": p.membrane.law}
    if p.membrane.present:
        d.update({"membrane.G_m": p.membrane.G_m, "membrane.h": p.membrane.h})
    return d


# ------------------------------------------------------------------- cases ----
_CASE_WORDS = ("preset", "name", "reference")
#: Single case values are checked against a case with a membrane (so that membrane keys are
#: accepted on their own).
_CHECK_BASE = presets.preset("membrane-2.24MPa")


def parse_case_items(items: Sequence[tuple[str, str]], where: str) -> dict[str, Any]:
    """``[("preset", "membrane-2.24MPa"), ("membrane.h", "2e-4"), ...]`` ->
    ``{"preset": ..., "name": ..., "reference": ..., "keys": {section.name: text}}``."""
    out: dict[str, Any] = {"keys": {}}
    for key, value in items:
        key, value = key.strip(), value.strip()
        if key in _CASE_WORDS:
            _check_case_word(key, value, where)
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


def _check_case_word(key: str, value: str, where: str) -> None:
    if key == "preset" and value not in PRESETS:
        raise ParameterError(f"{where}: unknown preset {value!r}; choose one of "
                             + ", ".join(PRESETS) + ".")
    if key == "reference" and value not in REFERENCES:
        raise ParameterError(f"{where}: reference = {value!r} is not allowed: choose "
                             "'first' or 'dry'.")
    if key == "name" and not value:
        raise ParameterError(f"{where}: the curve name is empty.")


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


# -------------------------------------------------------------- CSV files ----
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
    raw = _read_lines(p, src)
    header_idx, file_case = _find_header(raw, src)
    delim, header, tcol, scol = _columns(raw[header_idx], header_idx + 1, src)
    t, z, lines = _data_rows(raw, header_idx, delim, header, tcol, scol, src)
    case_vals, case_preset = _case_values(file_case, case, preset, src)
    ref = reference if reference is not None else file_case.get("reference")
    if ref is not None and scol == "diameter_ratio":
        raise ParameterError(f"{src!r}: reference = {ref!r} applies to diameter_mm only "
                             "(diameter_ratio is d/d0 with d0 the diameter at t = 0).")
    return Curve(time_s=np.array(t) * TIME_COLUMNS[tcol], size=np.array(z),
                 name=name or file_case.get("name") or p.stem, size_column=scol,
                 reference=ref, case=case_vals, case_preset=case_preset, source=src,
                 lines=np.array(lines), time_column=tcol)


def _read_lines(p: Path, src: str) -> list[str]:
    if p.is_dir():
        raise ParameterError(f"the data file {src!r} is a folder, not a CSV file.")
    if not p.is_file():
        raise ParameterError(f"the data file {src!r} does not exist.")
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            return fh.read().splitlines()
    except UnicodeDecodeError:
        raise ParameterError(f"{src!r} is not a text CSV file.") from None


def _find_header(raw: list[str], src: str) -> tuple[int, dict[str, Any]]:
    """The index of the header line, and the case of the ``# KEY = VALUE`` lines above it."""
    file_case: dict[str, Any] = {"keys": {}}
    for i, ln in enumerate(raw):
        s = ln.strip()
        if not s:
            continue
        if not s.startswith("#"):
            return i, file_case
        m = _COMMENT_OPTION.match(s)
        if m and (m.group(1) in _CASE_WORDS or "." in m.group(1)):
            # one option at a time, so that an error names its line
            one = parse_case_items([(m.group(1), m.group(2))], f"{src!r}, line {i + 1}")
            file_case.update({k: v for k, v in one.items() if k != "keys"})
            file_case["keys"].update(one["keys"])
    raise ParameterError(f"{src!r} has no header line (it is empty or only comments).")


def _columns(header_line: str, hl: int, src: str) -> tuple[str, list[str], str, str]:
    """(delimiter, column names, time column, size column) of the header on line ``hl``."""
    delim = "," if "," in header_line else (";" if ";" in header_line else
                                           ("\t" if "\t" in header_line else ","))
    header = [h.strip().strip('"').strip().lower() for h in
              next(csv.reader([header_line], delimiter=delim))]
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
    return delim, header, tcols[0], scols[0]


def _data_rows(raw: list[str], header_idx: int, delim: str, header: list[str], tcol: str,
               scol: str, src: str) -> tuple[list[float], list[float], list[int]]:
    """Times, sizes and file lines of the data rows below the header."""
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
        t.append(_field(row[it], f"{src!r}, line {j + 1}, column {tcol}"))
        z.append(_field(row[iz], f"{src!r}, line {j + 1}, column {scol}"))
        lines.append(j + 1)
    if not t:
        raise ParameterError(f"{src!r} has a header but no data rows.")
    return t, z, lines


def _field(text: str, where: str) -> float:
    text = text.strip()
    try:
        x = float(text)
    except ValueError:
        shown = "the field is empty" if not text else f"{text!r} is not a number"
        raise ParameterError(f"{where}: {shown}.") from None
    if not math.isfinite(x):
        raise ParameterError(f"{where}: {text!r} is not a finite number.")
    return x


def _case_values(file_case: dict[str, Any], case: Mapping[str, Any] | None,
                 preset: str | None, src: str) -> tuple[dict[str, Any], str | None]:
    """The case of a curve: the file's, then the arguments'; (values, preset name)."""
    arg_keys = dict(case or {})
    for k in arg_keys:
        split_key(k)
    case_vals: dict[str, Any] = {}
    if preset is not None:
        if preset not in PRESETS:
            raise ParameterError(f"unknown preset {preset!r} for {src!r}: choose one of "
                                 + ", ".join(PRESETS) + ".")
        case_vals.update(membrane_section(preset))
        case_vals.update({k: v for k, v in file_case["keys"].items()
                          if not k.startswith("membrane.")})
        case_preset = preset
    else:
        case_preset = file_case.get("preset")
        if case_preset:
            case_vals.update(membrane_section(case_preset))
        case_vals.update(file_case["keys"])
    case_vals.update(arg_keys)
    return case_vals, case_preset
