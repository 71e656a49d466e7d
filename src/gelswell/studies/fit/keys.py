"""The fitted parameters: which keys can be fitted (:data:`FITTABLE_KEYS`), a fitted key
(:class:`FitKey`, shared or of one curve), their bounds and the internal variables the
optimiser works in (ln(value) for the positive keys)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from gelswell.errors import ParameterError
from gelswell.model.parameters import split_key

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
#: Forward-difference steps of the Jacobian: in ln(value) for the log keys, relative to
#: max(|value|, 0.1) for the others.
FD_STEP = 1e-4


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
        fk = _parse_key(item)
        if fk in out:
            raise ParameterError(f"{fk.label} is given twice in the keys to fit.")
        out.append(fk)
    for fk in out:
        if fk.curve is None and any(o.key == fk.key and o.curve for o in out):
            raise ParameterError(f"{fk.key} is fitted both as one shared value and per curve: "
                                 "choose one.")
    return out


def _parse_key(item: str) -> FitKey:
    key, at, curve = item.partition("@")
    key = key.strip()
    split_key(key)
    if key not in FITTABLE_KEYS:
        raise ParameterError(f"{key} cannot be fitted: the fittable keys are "
                             + ", ".join(FITTABLE_KEYS) + ".")
    if at and not curve.strip():
        raise ParameterError(f"{item!r}: name the curve after '@' (KEY@CURVE).")
    return FitKey(key, curve.strip() if at else None)


# ------------------------------------------------------------------ bounds ----
def key_bounds(keys: list[FitKey], theta0: np.ndarray,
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
            a, b2 = _user_bounds(k, user.get(k.label, user.get(k.key)))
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


def _user_bounds(k: FitKey, b) -> tuple[float, float]:
    try:
        a, b2 = float(b[0]), float(b[1])
    except (TypeError, ValueError, IndexError):
        raise ParameterError(f"the bounds of {k.label} must be two numbers LO:HI.") from None
    if not (math.isfinite(a) and math.isfinite(b2) and a < b2):
        raise ParameterError(f"the bounds {a!r}:{b2!r} of {k.label} are not allowed: "
                             "they must be finite with LO < HI.")
    if k.log and a <= 0:
        raise ParameterError(f"the lower bound {a!r} of {k.label} is not allowed: the "
                             "parameter is positive, give LO > 0.")
    return a, b2


# ----------------------------------------------------- internal variables ----
def to_internal(keys: list[FitKey], theta: np.ndarray) -> np.ndarray:
    """The optimiser's variables of the values ``theta``: ln(value) for the log keys."""
    return np.array([math.log(v) if k.log else v for k, v in zip(keys, theta)])


def to_natural(keys: list[FitKey], u: np.ndarray) -> np.ndarray:
    """The values of the optimiser's variables ``u`` (the inverse of :func:`to_internal`)."""
    return np.array([math.exp(x) if k.log else x for k, x in zip(keys, u)])


def fd_steps(keys: list[FitKey], theta: np.ndarray) -> np.ndarray:
    """Forward-difference steps in the internal variables at the values ``theta``."""
    return np.array([FD_STEP if k.log else FD_STEP * max(abs(v), 0.1)
                     for k, v in zip(keys, theta)])
