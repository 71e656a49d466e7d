"""Inputs of the Tanaka-Fillmore model (:class:`TFParameters`) and the surface number ``beta``
(docs/linear.md section 1)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gelswell.errors import ParameterError

#: Largest |beta| accepted (beyond, the membrane is rigid for all practical purposes).
BETA_MAX = 1e4


def check_positive(name: str, value, unit: str = "") -> float:
    """``value`` as a positive finite float, or a ParameterError naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be a number.") from None
    if not (math.isfinite(x) and x > 0):
        raise ParameterError(f"{name} = {value!r}{unit} is not allowed: it must be a positive "
                             "finite number.")
    return x


def check_non_negative(name: str, value) -> float:
    """``value`` as a finite float >= 0, or a ParameterError naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be a number.") from None
    if not (math.isfinite(x) and x >= 0):
        raise ParameterError(f"{name} = {value!r} is not allowed: it must be zero or a positive "
                             "finite number.")
    return x


def check_radii(a0: float, a: float) -> None:
    """The model describes swelling: the final radius ``a`` must exceed the initial ``a0``."""
    if not a > a0:
        raise ParameterError(
            f"the final radius ({a!r}) must be larger than the initial radius ({a0!r}): the "
            "Tanaka-Fillmore model here describes swelling.")


@dataclass(frozen=True)
class TFParameters:
    """Inputs of the TF model.  Lengths in metres (or any unit L; ``D`` is then in L^2/s).

    ``shear_ratio = mu_s/K`` and ``membrane_ratio = E_m/K`` are all the kinetics needs;
    ``bulk_modulus`` (Pa) is only used to report stresses in Pa.
    """

    initial_radius: float
    final_radius: float
    D: float
    shear_ratio: float = 0.0
    membrane_ratio: float = 0.0
    bulk_modulus: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial_radius",
                           check_positive("the initial radius", self.initial_radius))
        object.__setattr__(self, "final_radius",
                           check_positive("the final radius", self.final_radius))
        check_radii(self.initial_radius, self.final_radius)
        object.__setattr__(self, "D", check_positive("D", self.D, " m^2/s"))
        object.__setattr__(self, "shear_ratio",
                           check_non_negative("the shear ratio mu_s/K", self.shear_ratio))
        object.__setattr__(self, "membrane_ratio",
                           check_non_negative("the membrane ratio E_m/K", self.membrane_ratio))
        if self.bulk_modulus is not None:
            object.__setattr__(self, "bulk_modulus",
                               check_positive("the bulk modulus", self.bulk_modulus, " Pa"))
        if abs(self.beta) > BETA_MAX:
            raise ParameterError(
                f"the membrane is too stiff for this model: beta = E_m a/(K a0) ... = "
                f"{self.beta:.3g} exceeds {BETA_MAX:g} (the surface would be clamped at t = 0+).")

    @classmethod
    def from_moduli(cls, initial_radius: float, final_radius: float, D: float, *,
                    bulk_modulus: float, shear_modulus: float = 0.0,
                    membrane_modulus: float = 0.0) -> "TFParameters":
        """From moduli in Pa: ``K`` (bulk), ``mu_s`` (shear), ``E_m`` (membrane)."""
        K = check_positive("the bulk modulus", bulk_modulus, " Pa")
        mu = check_non_negative("the shear modulus", shear_modulus)
        Em = check_non_negative("the membrane modulus", membrane_modulus)
        return cls(initial_radius, final_radius, D, shear_ratio=mu / K,
                   membrane_ratio=Em / K, bulk_modulus=K)

    # ---- derived ----
    @property
    def delta_a0(self) -> float:
        """a - a0."""
        return self.final_radius - self.initial_radius

    @property
    def beta(self) -> float:
        """The one surface number: (E_m a/a0 - 4 mu_s) / (K + 4/3 mu_s)."""
        return beta_of(self.membrane_ratio, self.shear_ratio,
                       self.final_radius / self.initial_radius)

    @property
    def final_stretch(self) -> float:
        return self.final_radius / self.initial_radius

    @property
    def seconds_per_tau(self) -> float:
        """a^2 / D: seconds per unit of tau = D t / a^2."""
        return self.final_radius**2 / self.D

    @property
    def tau_TF(self) -> float:
        """a^2 / (pi^2 D), s: the time constant of the free series."""
        return self.seconds_per_tau / math.pi**2

    @property
    def membrane_modulus(self) -> float:
        """E_m in Pa (NaN if the bulk modulus is not given and E_m > 0)."""
        if self.membrane_ratio == 0:
            return 0.0
        return self.membrane_ratio * self.bulk_modulus if self.bulk_modulus else math.nan

    @property
    def final_surface_stress(self) -> float:
        """-E_m Delta a0 / a0, Pa: the total radial stress of the final state."""
        return -self.membrane_modulus * self.delta_a0 / self.initial_radius + 0.0

    def surface_stress(self, v_surface) -> np.ndarray:
        """Total radial stress at the surface, Pa: -E_m (u(a) + Delta a0)/a0."""
        return -self.membrane_modulus * self.delta_a0 * (1.0 + np.asarray(v_surface)) \
            / self.initial_radius + 0.0

    def stretch(self, v_surface) -> np.ndarray:
        """lambda = (a + Delta a0 v(1)) / a0."""
        return (self.final_radius + self.delta_a0 * np.asarray(v_surface)) / self.initial_radius

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "Tanaka-Fillmore linear (gelswell.reduced.tanaka_fillmore)",
            "initial_radius_m": self.initial_radius,
            "final_radius_m": self.final_radius,
            "reference_radius_m": self.initial_radius,
            "stretch_definition": "radius / initial radius",
            "D_m2_s": self.D,
            "shear_ratio": self.shear_ratio,
            "membrane_ratio": self.membrane_ratio,
            "bulk_modulus_Pa": self.bulk_modulus,
            "membrane_modulus_Pa": self.membrane_modulus,
            "beta": self.beta,
            "tau_TF_s": self.tau_TF,
            "tau_definition": "D t / a^2 with a the final radius",
            "surface_condition": "sigma_rr(u)(a) = -E_m u(a)/a0 (u from the final state); total "
                                 "surface stress -E_m (u(a) + Delta a0)/a0",
        }


def beta_of(membrane_ratio: float, shear_ratio: float, final_stretch: float) -> float:
    """beta = (e a/a0 - 4 s) / (1 + 4 s/3), e = E_m/K, s = mu_s/K, final_stretch = a/a0."""
    s = shear_ratio
    return (membrane_ratio * final_stretch - 4.0 * s) / (1.0 + 4.0 * s / 3.0)


def membrane_ratio_of(beta: float, shear_ratio: float, final_stretch: float) -> float:
    """Inverse of :func:`beta_of` for E_m/K."""
    s = shear_ratio
    return (beta * (1.0 + 4.0 * s / 3.0) + 4.0 * s) / final_stretch
