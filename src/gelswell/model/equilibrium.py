"""The final homogeneous state (docs/model.md sections 6 and 11), to machine precision.

At equilibrium the gel is homogeneous and ``mu = 0``.  With ``lambda`` the outward stretch of
the bath face and ``l0 = J0^(1/3)`` the prepared stretch of the directions a shape holds:

* sphere: ``J = lambda^3``, ``mu_mix(J) + n (lambda^2 - 1)/J + P_m(lambda) = 0``;
* cylinder (plane strain at l0): ``J = l0 lambda^2``, the same with the cylinder's membrane
  pressure;
* slab (bonded at l0 in plane, lambda its thickness stretch): ``J = l0^2 lambda``,
  ``mu_mix(J) + n (lambda^2 - 1)/J = 0``; the substrate holds the in-plane stress
  ``n (l0^2 - lambda^2)/J``.

The root is bracketed by a log-spaced scan (first sign change above ``J = 1``), found by
Brent's method and polished by Newton's method (the exact derivative for the sphere, a
complex-step derivative for the other shapes).

A gel on a mesh (``axisymmetric``, ``solid``) has the state of the sphere of dry radius
``geometry.a`` (:func:`reference_shape`): exact for free swelling of any shape (homogeneous
and isotropic) and for a sphere's mesh; for another shape with a membrane only a reference,
since its final state is not homogeneous (docs/meshes.md).
"""
from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import EquilibriumError
from . import constitutive as cl
from . import shapes
from .parameters import Parameters, require

#: the 1-D shapes (:data:`gelswell.model.shapes.SHAPES`)
SHAPES = tuple(shapes.SHAPES)
#: a root must solve its equation to this tolerance, relative to the size of its terms
RESIDUAL_RTOL = 1e-9


@dataclass(frozen=True)
class EquilibriumState:
    stretch: float                 # outward stretch of the bath face (r/R; h/H for the slab)
    J: float                       # swelling ratio
    fluid_fraction: float          # 1 - 1/J
    polymer_fraction: float        # 1/J
    surface_stress_Pa: float       # total true radial stress at the surface, -P_m (compressive < 0)
    membrane_pressure_Pa: float    # P_m(lambda)
    pore_pressure_Pa: float        # p = mu - mu_mix = -mu_mix(J)
    osmotic_pressure_Pa: float     # Pi = mu_mix(J) kT/Omega
    effective_stress_Pa: float     # sigma' = n (lambda^2 - 1)/J kT/Omega
    D_inf_m2_s: float              # D0 (J-1)/J J^beta (eq. 15, unshifted, as the paper quotes)
    residual: float                # of the scalar equation, in kT
    chi: float                     # chi(J_inf)
    shape: str = "sphere"
    # true stress in the directions a shape holds at the prepared stretch l0 (slab: in plane,
    # held by the substrate; cylinder: axial); the sphere holds none: its isotropic stress
    held_stress_Pa: float = 0.0
    # |residual| over the sum of the magnitudes of its terms (at most RESIDUAL_RTOL)
    relative_residual: float = 0.0

    def as_dict(self) -> dict:
        return asdict(self)


def reference_shape(shape: str) -> str:
    """The 1-D shape whose homogeneous state stands for ``shape`` (a mesh's: the sphere)."""
    return shape if shape in SHAPES else "sphere"


def _desc(shape: str, l0: float):
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}")
    return shapes.shape(shape, l0)


def homogeneous_J(lam, shape: str = "sphere", l0: float = 1.0):
    """Swelling ratio of the homogeneous state whose bath face has the stretch ``lam``."""
    return _desc(shape, l0).homogeneous_J(lam)


def membrane_pressure(lam, c: cl.Coefficients, shape: str = "sphere", l0: float = 1.0):
    """True pressure of the membrane on the bath face of the homogeneous state."""
    return _desc(shape, l0).membrane_pressure(lam, c)


def _effective(d, l1, l2, J, c: cl.Coefficients, along=None):
    """The effective true stress along ``along`` (default: the resolved stretch ``l1``) of the
    shape ``d`` at the stretches (l1, l2) (neo-Hookean: n (along^2 - 1)/J)."""
    return cl.principal_effective(l1 if along is None else along, d.principal(l1, l2), J, c)


def residual(lam, c: cl.Coefficients, shape: str = "sphere", l0: float = 1.0):
    """mu at the bath face of the homogeneous state of stretch lam (in kT); zero at
    equilibrium."""
    d = _desc(shape, l0)
    J = d.homogeneous_J(lam)
    return cl.mu_mix(J, c) + _effective(d, lam, lam, J, c) + d.membrane_pressure(lam, c)


def residual_dlam(lam, c: cl.Coefficients, shape: str = "sphere", l0: float = 1.0):
    """d residual / d lam: in closed form where the shape gives it (the sphere), by complex
    step otherwise."""
    exact = _desc(shape, l0).residual_dlam(lam, c)
    if exact is not None:
        return exact
    h = 1e-30
    return float(np.imag(residual(lam + 1j * h, c, shape, l0)) / h)


def equilibrium_stretch(c: cl.Coefficients, lam_max: float = 1e3, shape: str = "sphere",
                        l0: float = 1.0) -> float:
    """The smallest root lambda > 1 of :func:`residual`."""
    lam_lo = (1.0 + 1e-14) ** (1.0 / 3.0)
    grid = np.concatenate([[lam_lo], np.geomspace(1.0 + 1e-9, lam_max, 4000)])
    with np.errstate(all="ignore"):
        vals = np.asarray(residual(grid, c, shape, l0), dtype=float)   # vectorised: ~1 ms
    sign_change = np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0]
    if sign_change.size == 0:
        raise EquilibriumError(
            f"these parameters have no equilibrium: no stretch between 1 and {lam_max:g} "
            "balances mixing, network and membrane (the gel would dissolve or not swell; "
            "check material.chi0, material.chi1 and material.N).")
    i = int(sign_change[0])
    lam = brentq(residual, grid[i], grid[i + 1], args=(c, shape, l0), xtol=1e-15, rtol=1e-15,
                 maxiter=500)
    for _ in range(3):  # Newton polish: quadratic, from an already ~1e-15 accurate root
        f = residual(lam, c, shape, l0)
        lam_new = lam - f / residual_dlam(lam, c, shape, l0)
        if abs(residual(lam_new, c, shape, l0)) < abs(f):
            lam = lam_new
    return float(lam)


def _jump_layer(params: Parameters):
    """(lambda_n, l0, the membrane's pressure at l0 in kT/Omega, Coefficients) of the
    surface layer just after the jump (:func:`jump_surface_ratio`)."""
    c = cl.Coefficients.from_parameters(params)
    l0 = params.material.J0 ** (1.0 / 3.0)
    slab = shapes.shape("slab", l0)
    P = float(shapes.shape("sphere", l0).membrane_pressure(l0, c))

    def f(lam):
        J = slab.homogeneous_J(lam)
        return cl.mu_mix(J, c) + _effective(slab, lam, lam, J, c) + P

    lo = (1.0 + 1e-12) / l0**2
    grid = lo * np.geomspace(1.0, 1e4, 2000)
    with np.errstate(all="ignore"):
        vals = np.asarray(f(grid), dtype=float)
    k = np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0]
    if k.size == 0:
        raise EquilibriumError("no state of the surface layer at t = 0+ balances mixing, "
                               "network and membrane for these parameters.")
    lam = brentq(f, grid[k[0]], grid[k[0] + 1], xtol=1e-14, rtol=1e-14)
    return float(lam), l0, P, c


def face_normal_stretch(mu_b, la, lb, c: cl.Coefficients, sigma_n=0.0):
    """The normal stretch of the bath face in its local equilibrium with the bath: at
    ``mu_b`` (kT) and the in-plane stretches ``la``, ``lb`` (arrays alike), the face's true
    normal stress ``sigma_n`` (kT/Omega; 0 on a bare bath), the lambda_n > 1 / (la lb) that
    solves mu_mix(J) + sigma'_n(lambda_n, la, lb) = mu_b + sigma_n, J = lambda_n la lb (the
    bath's drained face, exact in the continuum; :func:`jump_surface_ratio` is its value at
    t = 0+).  Vectorised bisection in log lambda_n; NaN where no root lies below 1e4 / (la lb)."""
    la, lb = np.broadcast_arrays(np.asarray(la, dtype=float), np.asarray(lb, dtype=float))
    mu_b = np.broadcast_to(np.asarray(mu_b, dtype=float), la.shape)
    area = la * lb

    def g(lam):
        J = lam * area
        with np.errstate(all="ignore"):
            return (cl.mu_mix(J, c) + cl.principal_effective(lam, (lam, la, lb), J, c)
                    - mu_b - sigma_n)
    lo = np.log((1.0 + 1e-12) / area)
    hi = np.log(1e4 / area)
    ok = g(np.exp(hi)) > 0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        neg = g(np.exp(mid)) < 0
        lo, hi = np.where(neg, mid, lo), np.where(neg, hi, mid)
    return np.where(ok, np.exp(0.5 * (lo + hi)), np.nan)


def jump_surface_margin(params: Parameters) -> tuple:
    """(margin, limit): the least local stability margin of the membrane-covered bath face
    just after the jump (:func:`gelswell.model.linear_stability.local_margins` of the layer
    of :func:`jump_surface_ratio`, of zero depth, under the membrane's pressure at l0)."""
    from gelswell.model.linear_stability import local_margins
    lam, l0, P, c = _jump_layer(params)
    m = local_margins((lam, l0, l0), -P, 0.0, c)
    limit = min(m, key=m.get)
    return float(m[limit]), limit


def jump_surface_ratio(params: Parameters) -> float:
    """The bath face's stretch ratio lambda_n / lambda_t just after the jump of the bath's
    potential at t = 0+ (docs/stability.md): the surface layer swells at once to mu = 0
    while the dry core still holds it at the prepared stretch l0 in plane, under the
    membrane's pressure at l0 (the sphere's: a mesh's reference shape).  Its normal stretch
    lambda solves mu_mix(l0^2 lambda) + sigma'_n(lambda, l0, l0) + P_m(l0) = 0 (a layer
    bonded at l0 under that pressure); the ratio is lambda / l0.  The 1-D runs' largest
    ratio is this to 2e-3 (tests/test_stability.py)."""
    lam, l0, _, _ = _jump_layer(params)
    return lam / l0


def solve(params: Parameters) -> EquilibriumState:
    """The final homogeneous state of ``params``, SI units (kept for the last parameter
    sets: a run asks for it three times, about 1 ms each)."""
    require(params, "gelswell.equilibrium_state")
    try:
        hash(params)
    except TypeError:   # unhashable parameters (a hand-made object): solve afresh
        return _solve(params)
    return _solve_kept(params)


@functools.lru_cache(maxsize=64)
def _solve_kept(params: Parameters) -> EquilibriumState:
    return _solve(params)


def _solve_own(params: Parameters, c: cl.Coefficients, desc) -> EquilibriumState:
    """The final state of a shape that solves its own (not homogeneous: the hollow sphere in a
    membrane); the pressures and stresses are those at the bath face, J the gel's volume
    ratio."""
    st = desc.equilibrium(c, equilibrium_stretch(c, shape=desc.solid, l0=desc.l0))
    unit = params.material.stress_unit
    lam, Js, l1s = st["stretch"], st["J_surface"], st["l1_surface"]
    P_m = float(desc.membrane_pressure(lam, c))
    mix = float(cl.mu_mix(Js, c))
    rel = abs(st["residual"]) / st["scale"] if st["scale"] > 0 else abs(st["residual"])
    if not rel <= RESIDUAL_RTOL:
        raise EquilibriumError(
            f"the equilibrium of these parameters cannot be resolved in double precision: the "
            f"{desc.name}'s best state leaves a residual of {abs(st['residual']):.3g} kT, "
            f"{rel:.2g} of the size of its terms (allowed: {RESIDUAL_RTOL:g}).")
    J = st["J"]
    return EquilibriumState(
        stretch=lam, J=J, fluid_fraction=1.0 - 1.0 / J, polymer_fraction=1.0 / J,
        surface_stress_Pa=-P_m * unit + 0.0, membrane_pressure_Pa=P_m * unit,
        pore_pressure_Pa=-mix * unit, osmotic_pressure_Pa=mix * unit,
        effective_stress_Pa=float(_effective(desc, l1s, lam, Js, c)) * unit,
        D_inf_m2_s=params.material.D0 * float(cl.permeability_unshifted(J, c)),
        residual=st["residual"], chi=float(cl.chi(J, c)), shape=desc.name,
        held_stress_Pa=0.0, relative_residual=rel)


def _solve(params: Parameters) -> EquilibriumState:
    c = cl.Coefficients.from_parameters(params)
    shape = reference_shape(params.geometry.shape)
    l0 = params.material.J0 ** (1.0 / 3.0)
    if shape in SHAPES and shapes.SHAPES[shape].hollow:
        return _solve_own(params, c, shapes.shape(shape, l0, params.geometry.inner_radius))
    lam = equilibrium_stretch(c, shape=shape, l0=l0)
    J = float(homogeneous_J(lam, shape, l0))
    unit = params.material.stress_unit
    P_m = float(membrane_pressure(lam, c, shape, l0))
    mix = float(cl.mu_mix(J, c))
    res = float(residual(lam, c, shape, l0))
    d = _desc(shape, l0)
    eff = float(_effective(d, lam, lam, J, c))
    scale = abs(mix) + abs(eff) + abs(P_m)
    rel = abs(res) / scale if scale > 0 else abs(res)
    if not rel <= RESIDUAL_RTOL:
        raise EquilibriumError(
            f"the equilibrium of these parameters cannot be resolved in double precision: the "
            f"best stretch {lam!r} leaves a residual of {abs(res):.3g} kT, {rel:.2g} of the "
            f"size of its terms (allowed: {RESIDUAL_RTOL:g}); the network is too stiff "
            f"(material.N = {params.material.N:g}) for a measurable swelling.")
    held = lam if all(shapes.shape(shape, l0).follows) else l0   # the sphere holds none
    return EquilibriumState(
        stretch=lam,
        J=J,
        fluid_fraction=1.0 - 1.0 / J,
        polymer_fraction=1.0 / J,
        surface_stress_Pa=-P_m * unit + 0.0,  # + 0.0: no "-0.0" for free swelling
        membrane_pressure_Pa=P_m * unit,
        pore_pressure_Pa=-mix * unit,
        osmotic_pressure_Pa=mix * unit,
        effective_stress_Pa=eff * unit,
        D_inf_m2_s=params.material.D0 * float(cl.permeability_unshifted(J, c)),
        residual=res,
        chi=float(cl.chi(J, c)),
        shape=shape,
        held_stress_Pa=float(_effective(d, lam, lam, J, c, held) + mix) * unit + 0.0,
        relative_residual=rel,
    )
