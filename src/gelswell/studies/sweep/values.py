"""The swept values: the three forms of the command line (``V1,V2,...``, log-spaced and evenly
spaced ``LO,HI,N``), the columns of ``sweep.csv`` they go into, and how a value is written
(exactly in files, shortly in labels)."""
from __future__ import annotations

import math

import numpy as np

from gelswell.errors import ParameterError
from gelswell.model.parameters import Parameters, split_key


def csv_columns(key: str) -> tuple[str, ...]:
    """Columns of ``sweep.csv``; the second is named by the swept key."""
    return ("case", key, "solver", "status", "final_stretch", "equilibrium_stretch",
            "final_surface_stress_Pa", "time_to_90pct_h", "time_to_95pct_h", "t_end_h", "path",
            "message")


#: The columns of ``sweep.csv`` that hold a case's computed numbers (filled by the case).
RESULT_COLUMNS = csv_columns("key")[4:10]


def field_type(base: Parameters, key: str) -> type:
    """The type of the value ``key`` holds in ``base`` (float, int, str, ...)."""
    sec, name = split_key(key)
    return type(getattr(getattr(base, sec), name))


def parse_number(text: str, what: str) -> float:
    """A finite float from ``text``; ParameterError naming ``what`` otherwise."""
    try:
        x = float(text.strip())
    except ValueError:
        raise ParameterError(f"{what} {text.strip()!r} is not a number.") from None
    if not math.isfinite(x):
        raise ParameterError(f"{what} {text.strip()!r} is not a finite number.")
    return x


def spaced_values(text: str, option: str, log: bool) -> list[float]:
    """``N`` values from ``LO`` to ``HI`` (``text`` = "LO,HI,N"), log-spaced or evenly
    spaced; the ends are exactly the bounds given."""
    parts = [s for s in text.split(",")]
    if len(parts) != 3:
        raise ParameterError(f"{option} {text!r} is not allowed: write it as LO,HI,N.")
    lo = parse_number(parts[0], f"{option}: the lower bound")
    hi = parse_number(parts[1], f"{option}: the upper bound")
    n = parse_number(parts[2], f"{option}: the number of values")
    if not n.is_integer() or n < 2:
        raise ParameterError(f"{option} {text!r} is not allowed: the number of values N must be "
                             "an integer of at least 2.")
    if log and not (lo > 0 and hi > 0):
        raise ParameterError(f"{option} {text!r} is not allowed: both bounds must be positive.")
    if lo == hi:
        raise ParameterError(f"{option} {text!r} is not allowed: the bounds must differ.")
    vals = np.geomspace(lo, hi, int(n)) if log else np.linspace(lo, hi, int(n))
    out = [float(v) for v in vals]
    out[0], out[-1] = lo, hi
    return out


def _listed_values(values: str, key: str, typ: type) -> list:
    items = [s.strip() for s in values.split(",")]
    if not items or any(s == "" for s in items):
        raise ParameterError(f"--values {values!r} is not allowed: write V1,V2,... "
                             "without empty items.")
    if typ is str:
        return items
    return [parse_number(s, f"--values: the value for {key}") for s in items]


def parse_values(base: Parameters, key: str, *, values: str | None = None,
                 logspace: str | None = None, linspace: str | None = None) -> list:
    """The swept values from exactly one of the CLI forms ``"V1,V2,..."``, ``"LO,HI,N"``
    (log-spaced) or ``"LO,HI,N"`` (evenly spaced).  Numbers for numeric keys (generated values
    are rounded for integer keys), text for text keys (``membrane.law``); ParameterError on
    bad input."""
    typ = field_type(base, key)
    given = [x is not None for x in (values, logspace, linspace)]
    if sum(given) != 1:
        raise ParameterError("give exactly one of --values, --logspace and --linspace.")
    if values is not None:
        return _listed_values(values, key, typ)
    if typ is str:
        raise ParameterError(f"{key} takes text values: give them with --values.")
    opt, text = ("--logspace", logspace) if logspace is not None else ("--linspace", linspace)
    out = spaced_values(text, opt, log=logspace is not None)
    if typ is int:
        out = [int(round(v)) for v in out]
    return out


def value_text(v) -> str:
    """A value as files hold it (floats as ``repr``: exact)."""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    return str(v)


def value_label(v) -> str:
    """Short label of a value (plots, progress)."""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
