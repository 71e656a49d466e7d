"""Parameters of a swelling run: SI units, validated on construction.

Four sections, each a frozen dataclass: :class:`Material`, :class:`Geometry`,
:class:`Membrane`, :class:`Numerics`, gathered in :class:`Parameters`.  Keys are
``section.name`` with the names of docs/model.md section 2 (``material.chi0``,
``membrane.G_m``, ...), the same in TOML tables and in ``--set KEY=VALUE``.

Every value that could make a run meaningless is rejected with one sentence naming the
key, the value and what is allowed (:class:`ParameterError`, a ``ValueError``).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

from ..errors import ParameterError
from . import laws, shapes

#: Boltzmann constant, J/K (exact, SI 2019).
K_B = 1.380649e-23

MEMBRANE_LAWS = laws.names("membrane")   # the built-in ones (gelswell.model.laws)
RADIAL_SHAPES = tuple(shapes.SHAPES)      # the 1-D shapes (gelswell.model.shapes)
#: shapes of a gmsh mesh named by ``geometry.mesh`` (docs/meshes.md)
MESH_SHAPES = ("axisymmetric", "solid")
SHAPES = RADIAL_SHAPES + MESH_SHAPES
AXIAL = ("held",)
TIME_SCALES = ("paper", "physical")
STEPPINGS = ("adaptive", "geometric")
#: the largest permeability exponent (J^beta overflows double precision beyond ~J = 1e15)
MAX_BETA = 20.0
#: numerics.linear_solver: the Newton systems of mesh runs (fem/snes.py, docs/meshes.md)
LINEAR_SOLVERS = ("auto", "direct", "iterative")


def _positive(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{key} = {value!r} is not allowed: it must be a positive number.")


def _non_negative(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ParameterError(f"{key} = {value!r} is not allowed: it must be zero or positive.")


def _finite(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise ParameterError(f"{key} = {value!r} is not allowed: it must be a finite number.")


@dataclass(frozen=True)
class Material:
    """The gel (docs/model.md section 2).  SI units."""

    T: float = 298.0            # temperature, K
    Omega: float = 2.99e-29     # volume of a water molecule, m^3
    # chains per dry volume, m^-3 (G = N k T / J^(1/3), G = 23.89 kPa at J = 32)
    N: float = 1.843e25
    alpha: float = 300.0        # polymer / solvent molecular volume ratio
    chi0: float = 0.49          # chi = chi0 + chi1 phi (1 - phi)
    chi1: float = 0.04
    beta: float = 1.5           # permeability exponent, eq. 15
    D0: float = 5.76e-11        # permeability parameter, m^2/s
    J0: float = 1.02            # initial swelling ratio (not perfectly dry)
    delta: float = 0.1          # start-up shift of the permeability, paper section 2.8
    permeability: str = "paper"  # the law D(J)/D0 by name (gelswell.model.laws)
    mixing: str = "paper"        # the law chi(J) by name (gelswell.model.laws)
    network: str = "neo-hookean"  # the network's energy W(I1, J) by name (gelswell.model.laws)

    def __post_init__(self) -> None:
        for name in ("T", "Omega", "N", "alpha", "D0"):
            _positive(f"material.{name}", getattr(self, name))
        for name in ("chi0", "chi1"):
            _finite(f"material.{name}", getattr(self, name))
        for name in ("beta", "delta"):
            _non_negative(f"material.{name}", getattr(self, name))
        if self.beta > MAX_BETA:
            raise ParameterError(
                f"material.beta = {self.beta!r} is not allowed: it must lie in [0, {MAX_BETA:g}] "
                "(the permeability exponent of eq. 15, 1.5 in the paper; J^beta must stay "
                "finite for the swelling ratios of a run).")
        _finite("material.J0", self.J0)
        for kind in ("permeability", "mixing", "network"):
            name = getattr(self, kind)
            if not isinstance(name, str):
                raise ParameterError(f"material.{kind} = {name!r} is not allowed: it is the "
                                     "name of a law (gelswell.model.laws).")
            laws.get(name, kind)
        if self.J0 <= 1.0:
            raise ParameterError(
                f"material.J0 = {self.J0!r} is not allowed: the initial swelling ratio must be "
                "greater than 1 (J = 1 is the perfectly dry state, where the model is singular).")

    @property
    def kT(self) -> float:
        """Thermal energy k_B T, J."""
        return K_B * self.T

    @property
    def stress_unit(self) -> float:
        """kT / Omega, Pa: the unit of every dimensionless stress in the solvers."""
        return self.kT / self.Omega


@dataclass(frozen=True)
class Geometry:
    """The dry gel: a sphere or a long cylinder of radius ``a``, or a layer of thickness ``a``
    bonded to a rigid substrate (docs/model.md section 11); or a gmsh mesh in units of ``a``,
    2-D axisymmetric or 3-D solid (docs/meshes.md)."""

    a: float = 2.0e-3           # dry radius (sphere, cylinder) or dry thickness (slab), m
    shape: str = "sphere"       # "sphere", "cylinder", "slab", "axisymmetric" or "solid"
    axial: str = "held"         # cylinder only: the axial stretch stays at J0^(1/3)
    mesh: str = ""              # axisymmetric and solid: a .msh file, or a name in meshes/
    inner_radius: float = 0.0   # a hollow shape's dry inner radius, in units of a (0: solid)

    def __post_init__(self) -> None:
        _positive("geometry.a", self.a)
        if self.shape not in SHAPES:
            raise ParameterError(
                f"geometry.shape = {self.shape!r} is not allowed: choose one of "
                + ", ".join(repr(x) for x in SHAPES) + ".")
        if self.axial not in AXIAL:
            raise ParameterError(
                f"geometry.axial = {self.axial!r} is not allowed: only 'held' (plane strain "
                "at the prepared axial stretch) is available.")
        if self.shape in MESH_SHAPES and not self.mesh:
            raise ParameterError(
                f"geometry.shape = {self.shape!r} needs geometry.mesh: a gmsh .msh file with "
                "the physical groups of docs/meshes.md, or the name of a mesh in meshes/ "
                "(e.g. geometry.mesh=sphere-axisymmetric).")
        hollow = self.shape in RADIAL_SHAPES and shapes.SHAPES[self.shape].hollow
        if not (isinstance(self.inner_radius, (int, float)) and 0.0 <= self.inner_radius < 1.0
                and (self.inner_radius > 0.0) == hollow):
            raise ParameterError(
                f"geometry.inner_radius = {self.inner_radius!r} is not allowed with "
                f"geometry.shape = {self.shape!r}: "
                + ("a hollow shape needs its dry inner radius, a number between 0 and 1 "
                   "(in units of geometry.a, the outer radius)." if hollow else
                   "only a hollow shape (" + ", ".join(
                       repr(k) for k, v in shapes.SHAPES.items() if v.hollow)
                   + ") has an inner radius; leave it at 0."))
        if self.shape not in MESH_SHAPES and self.mesh:
            raise ParameterError(
                f"geometry.mesh = {self.mesh!r} was set but geometry.shape = {self.shape!r} is "
                "one-dimensional (its own radial mesh): use geometry.shape=axisymmetric or "
                "geometry.shape=solid with a mesh.")

    @property
    def on_mesh(self) -> bool:
        """The gel is a gmsh mesh (axisymmetric or solid), not a 1-D shape."""
        return self.shape in MESH_SHAPES


@dataclass(frozen=True)
class Membrane:
    """The semi-permeable membrane; ``law = "none"`` is free swelling (docs/model.md section 5)."""

    law: str = "none"           # "none" (free), "paper" (eq. 21) or "thin-shell"
    G_m: float = 2.24e6         # membrane shear modulus, Pa
    h: float = 250e-6           # membrane thickness, m

    def __post_init__(self) -> None:
        if not isinstance(self.law, str):
            raise ParameterError(f"membrane.law = {self.law!r} is not allowed: it is the "
                                 "name of a law (gelswell.model.laws).")
        laws.get(self.law, "membrane")
        _positive("membrane.G_m", self.G_m)
        _positive("membrane.h", self.h)

    @property
    def present(self) -> bool:
        return self.law != "none"


@dataclass(frozen=True)
class Numerics:
    """Discretisation and solver settings (dimensionless time ``tau = D0 t / a^2``)."""

    n_elements: int = 120        # cells of the radial mesh
    grading: float = 2.0         # mesh grading exponent toward the surface (1 = uniform)
    degree_u: int = 2            # displacement degree
    degree_mu: int = 1           # chemical-potential degree
    quadrature_degree: int = 6   # set by hand: UFL's estimate for ln/powers is far too high
    theta: float = 0.5           # theta-method on the flux term (0.5 = Crank-Nicolson)
    n_steps: int = 240           # time steps to the end time (cut-backs add more)
    first_step: float = 1e-8     # first time step, in tau units
    n_startup: int = 4           # backward-Euler steps at the start (Rannacher start-up)
    stepping: str = "adaptive"   # "adaptive": error-controlled steps (time_tol); "geometric":
    #                              n_steps growing steps from first_step (docs/model.md s. 8)
    time_tol: float = 3e-4       # adaptive: local error per unit log-time, relative to the
    #                              displacement (FEM) or J (fd); about 1e-4 in the stretch
    max_step_ratio: float = 0.5  # adaptive: the longest step as a fraction of the time reached
    n_profiles: int = 12         # radial profiles stored at log-spaced times
    max_cutbacks: int = 8        # step halvings allowed for one step before the run stops
    log_floor: float = 1e-4      # FEM: ln(J - 1) continued below this value in Newton iterates
    snes_rtol: float = 1e-10
    snes_atol: float = 1e-10     # round-off floor of the residual is about 3e-12
    snes_max_it: int = 30
    fd_points: int = 200         # cells of the fd solver (its own radial grid)
    bath_ramp: float = 0.0       # fem: tau over which the bath's mu goes linearly from mu0 to
    #                              0 (0: the jump at t = 0+ of the model; docs/meshes.md)
    time_scale: str = "paper"    # "paper": t = tau a^2 / D(J_inf); "physical": t = tau a^2 / D0
    linear_solver: str = "auto"  # meshes: "direct" (MUMPS LU), "iterative" (FGMRES with the
    #                              block preconditioner, fem/blockpc.py) or "auto": direct below
    iterative_dofs: int = 100000  # unknowns, the block preconditioner from there (the measured
    #                              crossover, docs/performance.md section 6)
    on_instability: str = "stop"  # meshes: "stop" (exit 3) when the bath's stretch ratio
    #                              passes the creasing threshold, "warn": go on (docs/stability.md)
    surface_rule: str = "auto"    # meshes: "auto": a bare bath by the creasing ratio 2.4, a
    #                              membrane-covered one by its local linear rule; "crease": the
    #                              ratio 2.4 on every bath (docs/stability.md)
    pressure: str = "auto"        # meshes: the pore pressure "mixed" (a P1 field, p = mu -
    #                              mu_mix(J) weakly), "pointwise" (p = mu - mu_mix(J) in the
    #                              stress) or "auto": mixed for a near-dry start (the mixing's
    #                              stiffness above 50 n at J0), pointwise else (docs/meshes.md)

    def __post_init__(self) -> None:
        for name in ("n_elements", "degree_u", "degree_mu", "quadrature_degree", "n_steps",
                     "snes_max_it", "n_profiles", "fd_points", "iterative_dofs"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise ParameterError(
                    f"numerics.{name} = {v!r} is not allowed: it must be a positive integer.")
        for name in ("n_startup", "max_cutbacks"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
                raise ParameterError(
                    f"numerics.{name} = {v!r} is not allowed: it must be a non-negative integer.")
        self._check_reals()

    def _check_reals(self) -> None:
        for name in ("grading", "first_step", "snes_rtol", "snes_atol", "log_floor"):
            _positive(f"numerics.{name}", getattr(self, name))
        for name, most in (("snes_rtol", 1e-4), ("snes_atol", 1e-6), ("n_profiles", 1000)):
            if getattr(self, name) > most:
                raise ParameterError(
                    f"numerics.{name} = {getattr(self, name)!r} is not allowed: it must be at "
                    f"most {most:g} (" + _WHY_AT_MOST[name] + ").")
        _non_negative("numerics.bath_ramp", self.bath_ramp)
        _finite("numerics.theta", self.theta)
        if not 0.5 <= self.theta <= 1.0:
            raise ParameterError(
                f"numerics.theta = {self.theta!r} is not allowed: it must lie in [0.5, 1] "
                "(0.5 Crank-Nicolson, 1 backward Euler).")
        _finite("numerics.time_tol", self.time_tol)
        if not MIN_TIME_TOL <= self.time_tol < 1.0:
            raise ParameterError(
                f"numerics.time_tol = {self.time_tol!r} is not allowed: it must lie in "
                f"[{MIN_TIME_TOL:g}, 1) (a relative error per unit log-time; about 1e-4 gives "
                "1e-4 in the stretch; below 1e-10 it asks for less than Newton's own residual "
                "tolerance, numerics.snes_rtol, resolves).")
        _finite("numerics.max_step_ratio", self.max_step_ratio)
        if not 1e-6 <= self.max_step_ratio <= 10.0:
            raise ParameterError(
                f"numerics.max_step_ratio = {self.max_step_ratio!r} is not allowed: it must lie "
                "in [1e-6, 10] (the longest adaptive step as a fraction of the time reached).")
        for name, (allowed, words) in _CHOICES.items():
            if getattr(self, name) not in allowed:
                raise ParameterError(f"numerics.{name} = {getattr(self, name)!r} is not "
                                     f"allowed: {words}")


#: the smallest numerics.time_tol: the Newton tolerances' (snes_rtol, snes_atol: 1e-10)
MIN_TIME_TOL = 1e-10

#: why a numerics value has an upper bound
_WHY_AT_MOST = {
    "snes_rtol": "a looser Newton tolerance accepts states that are no solution: the run "
                 "would end complete and wrong",
    "snes_atol": "a looser Newton tolerance accepts states that are no solution: the run "
                 "would end complete and wrong",
    "n_profiles": "every profile output time rewrites the run's files",
}

#: the numerics fields with a fixed set of values: name -> (values, what to choose)
_CHOICES = {
    "stepping": (STEPPINGS, "choose 'adaptive' or 'geometric'."),
    "linear_solver": (LINEAR_SOLVERS, "choose 'auto', 'direct' or 'iterative' "
                                      "(docs/meshes.md)."),
    "time_scale": (TIME_SCALES, "choose 'paper' or 'physical'."),
    "on_instability": (("stop", "warn"), "choose 'stop' (a mesh run stops where its surface "
                                         "creases) or 'warn'."),
    "surface_rule": (("auto", "crease"), "choose 'auto' (a membrane-covered bath by its own "
                                         "local rule, a bare one by the creasing ratio) or "
                                         "'crease' (the creasing ratio on every bath)."),
    "pressure": (("auto", "mixed", "pointwise"), "choose 'auto', 'mixed' or 'pointwise' "
                                                 "(docs/meshes.md)."),
}


SECTIONS = {"material": Material, "geometry": Geometry, "membrane": Membrane, "numerics": Numerics}


def require(params, where: str) -> None:
    """Refuse, in one sentence, what is not a parameter set where one is needed (a preset's
    name, a dict, None)."""
    if not all(hasattr(params, s) for s in SECTIONS):
        hint = (f" (for the preset {params!r}: gelswell.preset({params!r}))"
                if isinstance(params, str) else "")
        raise ParameterError(f"{where} takes a gelswell.Parameters, from gelswell.preset or "
                             f"gelswell.load, not {type(params).__name__} {params!r:.60}{hint}.")


@dataclass(frozen=True)
class Parameters:
    """Everything a run needs.  Build with :func:`preset`, :func:`load` or directly."""

    material: Material = field(default_factory=Material)
    geometry: Geometry = field(default_factory=Geometry)
    membrane: Membrane = field(default_factory=Membrane)
    numerics: Numerics = field(default_factory=Numerics)
    name: str = "custom"

    def __post_init__(self) -> None:
        if self.membrane.present and self.geometry.shape == "slab":
            raise ParameterError(
                f"membrane.law = {self.membrane.law!r} is not allowed with geometry.shape = "
                "'slab': a flat membrane on a bonded layer carries no normal load, so it would "
                "change nothing; use membrane.law=none.")
        if self.membrane.present and self.membrane.h >= self.geometry.a:
            raise ParameterError(
                f"membrane.h = {self.membrane.h!r} is not allowed: the membrane must be thinner "
                f"than the dry radius geometry.a = {self.geometry.a!r}.")

    # ---- dimensionless groups (docs/model.md section 2) ----
    @property
    def n(self) -> float:
        """N Omega: the network modulus in units of kT/Omega."""
        return self.material.N * self.material.Omega

    @property
    def g_m(self) -> float:
        """G_m Omega / kT (0 for free swelling)."""
        if not self.membrane.present:
            return 0.0
        return self.membrane.G_m * self.material.Omega / self.material.kT

    @property
    def h_over_a(self) -> float:
        return self.membrane.h / self.geometry.a

    def to_dict(self) -> dict[str, Any]:
        """Flat ``{"section.name": value}`` plus ``"name"``."""
        out: dict[str, Any] = {"name": self.name}
        for sec in SECTIONS:
            obj = getattr(self, sec)
            for f in fields(obj):
                out[f"{sec}.{f.name}"] = getattr(obj, f.name)
        return out

    def to_toml(self) -> str:
        """TOML text that :func:`load` reads back to the same parameters."""
        lines = [f'# gelswell parameters ("{self.name}")', ""]
        for sec in SECTIONS:
            lines.append(f"[{sec}]")
            obj = getattr(self, sec)
            for f in fields(obj):
                if sec == "membrane" and not self.membrane.present and f.name != "law":
                    continue  # free swelling: G_m and h would be refused on loading
                if (sec, f.name) == ("geometry", "axial") and self.geometry.shape != "cylinder":
                    continue  # only a cylinder has an axial stretch
                if (sec, f.name) == ("geometry", "mesh") and not self.geometry.on_mesh:
                    continue  # the 1-D shapes make their own mesh
                if (sec, f.name) == ("geometry", "inner_radius") and not obj.inner_radius:
                    continue  # only a hollow shape has one
                v = getattr(obj, f.name)
                lines.append(f"{f.name} = " + (f'"{v}"' if isinstance(v, str) else repr(v)))
            lines.append("")
        return "\n".join(lines)

    def with_values(self, values: Mapping[str, Any], *, name: str | None = None) -> "Parameters":
        """A copy with ``{"section.name": value}`` overrides (values may be strings)."""
        return apply_values(self, values, name=name)

    def key(self) -> str:
        """Stable text of the full parameter set (for caches)."""
        d = self.to_dict()
        d.pop("name")
        return repr(sorted(d.items()))


def _field_types(cls) -> dict[str, type]:
    defaults = cls()
    return {f.name: type(getattr(defaults, f.name)) for f in fields(cls)}


def _convert(key: str, raw: Any, typ: type) -> Any:
    """Turn a TOML value or a ``--set`` string into the field's type, with a clear error."""
    if typ is str:
        if not isinstance(raw, str):
            raise ParameterError(f"{key} = {raw!r} is not allowed: it must be a text value.")
        return raw
    if isinstance(raw, bool):
        raise ParameterError(f"{key} = {raw!r} is not allowed: it must be a number.")
    if isinstance(raw, str):
        text = raw.strip()
        if "_" in text:
            raise ParameterError(f"{key} = {raw!r} is not allowed: write the number without "
                                 "underscores (e.g. 1000 or 1e3).")
        try:
            value = float(text)
        except ValueError:
            raise ParameterError(
                f"{key} = {raw!r} is not allowed: it must be a number.") from None
    elif isinstance(raw, (int, float)):
        value = float(raw)
    else:
        raise ParameterError(f"{key} = {raw!r} is not allowed: it must be a number.")
    if typ is int:
        if not value.is_integer():
            raise ParameterError(f"{key} = {raw!r} is not allowed: it must be an integer.")
        return int(value)
    return value


def split_key(key: str) -> tuple[str, str]:
    """``"material.chi0"`` -> ``("material", "chi0")``, or a ParameterError naming the key."""
    sec, _, name = key.partition(".")
    if sec not in SECTIONS or not name:
        raise ParameterError(
            f"unknown parameter key {key!r}: keys are section.name with the sections "
            + ", ".join(SECTIONS) + ".")
    if name not in _field_types(SECTIONS[sec]):
        raise ParameterError(
            f"unknown parameter key {key!r}: section {sec!r} has "
            + ", ".join(_field_types(SECTIONS[sec])) + ".")
    return sec, name


def apply_values(base: Parameters, values: Mapping[str, Any], *,
                 name: str | None = None) -> Parameters:
    per_section: dict[str, dict[str, Any]] = {s: {} for s in SECTIONS}
    for key, raw in values.items():
        sec, fname = split_key(key)
        per_section[sec][fname] = _convert(key, raw, _field_types(SECTIONS[sec])[fname])
    geo = per_section["geometry"]
    if "axial" in geo and geo.get("shape", base.geometry.shape) != "cylinder":
        raise ParameterError(
            "geometry.axial was set but geometry.shape is not 'cylinder': only a cylinder has "
            "an axial stretch to hold or free.")
    mem = per_section["membrane"]
    law = mem.get("law", base.membrane.law)
    if law == "none" and ({"G_m", "h"} & mem.keys()):
        given = ", ".join(f"membrane.{k}" for k in sorted({"G_m", "h"} & mem.keys()))
        raise ParameterError(
            f"{given} was set but membrane.law is 'none' (free swelling), so it would be "
            "ignored: also set membrane.law=paper or membrane.law=thin-shell.")
    kwargs = {s: replace(getattr(base, s), **per_section[s]) for s in SECTIONS}
    return Parameters(**kwargs, name=name or base.name)


def from_dict(d: Mapping[str, Any]) -> Parameters:
    """The Parameters of a :meth:`Parameters.to_dict` (as a summary.json stores it)."""
    values = {k: v for k, v in d.items() if k != "name"}
    if values.get("membrane.law", "none") == "none":
        values.pop("membrane.G_m", None)
        values.pop("membrane.h", None)
    if values.get("geometry.shape", "sphere") != "cylinder":
        values.pop("geometry.axial", None)
    if values.get("geometry.shape", "sphere") not in MESH_SHAPES:
        values.pop("geometry.mesh", None)
    return apply_values(Parameters(), values, name=d.get("name", "custom"))


def read_toml(path: str | Path) -> dict[str, Any]:
    """Flat ``{"section.name": value}`` from a TOML file with tables per section."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"config file {str(path)!r} does not exist.") from None
    except IsADirectoryError:
        raise ParameterError(f"config file {str(path)!r} is a folder, not a TOML file.") from None
    except OSError as exc:
        raise ParameterError(f"config file {str(path)!r} cannot be read "
                             f"({exc.strerror or type(exc).__name__}).") from None
    except UnicodeDecodeError:
        raise ParameterError(f"config file {str(path)!r} is not UTF-8 text, as TOML must "
                             "be.") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"config file {str(path)!r} is not valid TOML ({exc}).") from None
    flat: dict[str, Any] = {}
    for sec, table in data.items():
        if sec == "name" and isinstance(table, str):
            continue
        if sec not in SECTIONS:
            raise ParameterError(
                f"unknown section [{sec}] in {str(path)!r}: the sections are "
                + ", ".join(SECTIONS) + ".")
        if not isinstance(table, dict):
            raise ParameterError(f"[{sec}] in {str(path)!r} must be a table of name = value.")
        for k, v in table.items():
            flat[f"{sec}.{k}"] = v
    return flat


def parse_set(items: list[str] | None) -> dict[str, str]:
    """``["material.chi0=0.5", ...]`` -> ``{"material.chi0": "0.5"}``."""
    out: dict[str, str] = {}
    for item in items or []:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ParameterError(f"--set {item!r} is not allowed: write it as KEY=VALUE.")
        split_key(key.strip())
        out[key.strip()] = value.strip()
    return out


__all__ = [
    "K_B", "Material", "Geometry", "Membrane", "Numerics", "Parameters", "ParameterError",
    "read_toml", "parse_set", "split_key", "apply_values", "from_dict",
    "MEMBRANE_LAWS", "TIME_SCALES",
]
