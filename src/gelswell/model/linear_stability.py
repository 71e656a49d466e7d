"""Linear stability of the transient 1-D state against surface modes (docs/stability.md):
the tangent, the modes and their discretisation.  :mod:`gelswell.studies.stability` applies
them to a run's stored states (``gelswell stability``).

A 1-D run computes the symmetric branch: at each time a radial (or through-thickness) state
``F0 = diag(l1, l2, l3)(rho)`` with the chemical potential ``mu(rho)``, in mechanical
equilibrium.  This module perturbs that state with a displacement of a surface mode,

* the bonded slab: ``u = (U(Z) cos kX, V(Z) sin kX)``, plane strain, the wavenumber ``k H``
  (``H`` = 1, the dry thickness);
* the cylinder: ``u = (U cos n th cos kz, V sin n th cos kz, W cos n th sin kz)``, the
  azimuthal number ``n`` and the axial wavenumber ``k`` (default 0: plane strain, ``W`` = 0);
* the sphere: ``u = U(R) P_l(cos th) e_R + V(R) dP_l/dth e_th``, the degree ``l`` (the modes
  of one ``l`` share their stability whatever their order ``m``),

and asks whether the energy's second variation is positive.  The energy is the run's:
``Pi(F) = W_net(I1, J) + W_mix(J) - mu (J - 1)`` per dry volume plus the membrane's
``(h/a) w(I1_s, J_s)`` per reference area of the bath face (its second variation enters
through the surface's stretches).  Two limits of the solvent's motion during the
perturbation:

* **drained** (fast diffusion): ``mu`` stays at its value at each material point, the
  solvent content follows the perturbation; the second variation of ``int Pi``;
* **undrained** (slow diffusion): the solvent content, hence ``J``, stays at each point's:
  the same second variation on the perturbations with ``tr(F0^-1 grad du) = 0``.

The angular (and axial) integrals are done in closed form, which leaves a 1-D quadratic form
in the radial functions; it is discretised with quadratic elements on a grid graded towards
the bath face (the undrained constraint on linear multipliers, Taylor-Hood, imposed by a
penalty; ``exact=True`` of the analysis eliminates it through its null space).  The
**margin** of a mode is the smallest eigenvalue of the generalised problem
``K x = m M x`` with ``M = n int |grad du|^2`` (``n`` = N Omega, the dry shear modulus):
dimensionless, about 1 for an unstressed gel, negative when the mode grows.

This discretisation is independent of the solvers' (the FEM's UFL residual and the FD
scheme): it shares only the laws (:mod:`gelswell.model.laws`), whose second derivatives it
takes by complex steps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from gelswell.errors import ParameterError
from gelswell.model import constitutive as cl
from gelswell.model import membrane

LIMITS = ("drained", "undrained")
#: 1-D shapes and the name of their mode number
MODE_NAMES = {"sphere": "l", "hollow-sphere": "l", "cylinder": "n", "hollow-cylinder": "n",
              "slab": "kH"}

_H = 1e-30      # complex step
#: the undrained constraint's penalty, relative to the largest entry of the tangent over
#: the shear modulus n, or to PENALTY_FLOOR if that is larger (tests/test_linear_stability.py
#: measures it against the exact elimination); larger penalties lose digits to rounding (a
#: near-dry core's tangent is 1e5 n), smaller ones leave the constraint loose
PENALTY = 100.0
PENALTY_FLOOR = 1e4


def _cs(f, x, *rest):
    """df/dx by a complex step (f analytic in x; arrays welcome)."""
    return np.imag(f(x + 1j * _H, *rest)) / _H


# ------------------------------------------------------------ the state's tangent ----
@dataclass
class Tangent:
    """The Hessian d^2 Pi / dF dF of the drained energy at the diagonal ``F0`` of each point
    (arrays along the points), in the principal frame: ``d[a][b] = H_aabb``, ``shear =
    H_abab`` (a != b, the same for every pair: G = 2 dW/dI1), ``cross[a][b] = H_abba``;
    ``lam`` the principal stretches (3, npts), ``J``, and ``s`` the coefficient of
    ``J F^-T`` in the nominal stress."""

    lam: np.ndarray
    J: np.ndarray
    d: np.ndarray
    shear: np.ndarray
    cross: np.ndarray
    s: np.ndarray


def tangent(lam, c: cl.Coefficients, *, mu=None, sigma=None) -> Tangent:
    """:class:`Tangent` of the principal stretches ``lam`` (3, npts) and, at each point,
    either the chemical potential ``mu`` (kT) or the true stress ``sigma`` along the first
    stretch (kT/Omega).  The nominal stress is ``P = G F + J s F^-T`` with
    ``G = shear(I1, J)``, ``s = volumetric(I1, J) + mu_mix(J) - mu = sigma - G l1^2/J``;
    its derivative:

        H_ijkl = G d_ik d_jl + F_ij dG/dF_kl + F^-T_ij d(J s)/dF_kl - J s F^-1_jk F^-1_li
    """
    lam = np.asarray(lam, dtype=float)
    l1, l2, l3 = lam
    J = l1 * l2 * l3
    I1 = l1**2 + l2**2 + l3**2
    net = c.network
    G = np.broadcast_to(np.real(net.shear(I1 + 0j, J + 0j, c)), J.shape).astype(float)
    G_I = _cs(lambda x: net.shear(x, J, c), I1) + 0 * J
    G_J = _cs(lambda x: net.shear(I1, x, c), J) + 0 * J
    vol = np.real(net.volumetric(I1 + 0j, J + 0j, c)) + 0 * J
    vol_I = _cs(lambda x: net.volumetric(x, J, c), I1) + 0 * J
    vol_J = _cs(lambda x: net.volumetric(I1, x, c), J) + 0 * J
    s = vol + cl.mu_mix(J, c) - mu if sigma is None else sigma - G * l1**2 / J
    scale = np.max(np.abs(G_J)) + 2 * np.max(np.abs(vol_I)) + 1e-300
    if np.max(np.abs(G_J - 2 * vol_I)) > 1e-6 * scale + 1e-12 * np.max(np.abs(G)):
        raise ParameterError(
            f"the network law {getattr(net, 'name', net)!r} is not the derivative of one "
            "energy (d shear/dJ differs from 2 d volumetric/dI1), so its tangent is not "
            "symmetric: the stability analysis needs shear = 2 dW/dI1, volumetric = dW/dJ.")
    s_J = vol_J + cl.dmu_mix_dJ(J, c)
    d = np.empty((3, 3) + J.shape)
    for a in range(3):
        for b in range(3):
            d[a, b] = (lam[a] * (2 * G_I * lam[b] + G_J * J / lam[b])
                       + ((s + J * s_J) * J / lam[b] + 2 * J * vol_I * lam[b]) / lam[a])
            if a == b:
                d[a, b] += G - J * s / lam[a] ** 2
    cross = np.empty((3, 3) + J.shape)
    for a in range(3):
        for b in range(3):
            cross[a, b] = -J * s / (lam[a] * lam[b])
    return Tangent(lam=lam, J=J, d=d, shear=G, cross=cross, s=s)


def membrane_tangent(lam2, lam3, c: cl.Coefficients):
    """The membrane energy's derivatives in its invariants at the bath face: ``w_I, w_J`` and
    ``w_II, w_IJ, w_JJ`` of ``w(I1_s, J_s)`` (:func:`gelswell.model.membrane.energy_invariants`)
    at ``I1_s = l2^2 + l3^2``, ``J_s = l2 l3``; the second derivatives by central differences
    of complex-step first derivatives."""
    I1s, Js = lam2**2 + lam3**2, lam2 * lam3

    def wI(x, y):
        return _cs(lambda z: membrane.energy_invariants(z, y, c), x)

    def wJ(x, y):
        return _cs(lambda z: membrane.energy_invariants(x, z, c), y)

    hI, hJ = 1e-6 * I1s, 1e-6 * Js
    return (wI(I1s, Js), wJ(I1s, Js),
            (wI(I1s + hI, Js) - wI(I1s - hI, Js)) / (2 * hI),
            (wI(I1s, Js + hJ) - wI(I1s, Js - hJ)) / (2 * hJ),
            (wJ(I1s, Js + hJ) - wJ(I1s, Js - hJ)) / (2 * hJ))


# ------------------------------------------------------------------ the modes ----
# A mode's gradient is written as "channels": a component (a, b) of grad du in the principal
# frame times an angular function; each channel's value is a linear combination of the
# radial fields and their derivatives.  Channel = (a, b, angular, {(field, derivative): coef}).
# ``coef`` may depend on R (arrays of the points): callables of R.

def _legendre_gram(deg: int) -> dict:
    """<f, g> / <P, P> over the sphere for f, g in {P, w = x dP/dx, dP/dth} (closed forms:
    tests/test_linear_stability.py checks them by quadrature)."""
    L = deg * (deg + 1)
    return {("P", "P"): 1.0, ("P", "w"): float(deg), ("w", "w"): L * (2 * deg - 1) / 2.0,
            ("Pt", "Pt"): float(L)}


@dataclass
class Mode:
    """One surface mode of one shape: the fields it moves, those held at the fixed end (the
    axis, the centre or the substrate), its channels, their angular Gram matrix and the
    angular function of the diagonal components the undrained constraint acts on."""

    shape: str
    number: float
    fields: tuple
    channels: list
    gram: dict
    constrained: str
    held: tuple = ()
    axial_k: float = 0.0

    def gram_of(self, f, g) -> float:
        return self.gram.get((f, g), self.gram.get((g, f), 0.0))


def mode(shape: str, number: float, *, axial_k: float = 0.0) -> Mode:
    """The channels of the mode ``number`` (``l``, ``n`` or ``k H``) of a 1-D shape.

    A channel is ``(a, b, angular, terms)``: the component ``(grad du)_ab`` of the principal
    frame (0 = the resolved direction, 1 and 2 in the surface) carries the angular function
    ``angular`` times ``sum coef(R) * d^j F/dR^j`` over ``terms = {(F, j): coef}`` (``coef`` a
    number or a function of R).  The Gram matrix holds the angular integrals of the
    products, divided by the diagonal components' own."""
    base = shape.replace("hollow-", "")
    solid = not shape.startswith("hollow-")
    if base == "sphere":
        deg = int(number)
        L = deg * (deg + 1)
        ch = [(0, 0, "P", {("U", 1): 1.0}),
              (1, 1, "P", {("U", 0): lambda R: 1 / R, ("V", 0): lambda R: -L / R}),
              (1, 1, "w", {("V", 0): lambda R: 1 / R}),
              (2, 2, "P", {("U", 0): lambda R: 1 / R}),
              (2, 2, "w", {("V", 0): lambda R: -1 / R}),
              (0, 1, "Pt", {("U", 0): lambda R: 1 / R, ("V", 0): lambda R: -1 / R}),
              (1, 0, "Pt", {("V", 1): 1.0})]
        return Mode(shape, deg, ("U", "V"), ch, _legendre_gram(deg), "P",
                    ("U", "V") if solid else ())
    if base == "cylinder":
        n, k = int(number), float(axial_k)
        cn, sn = (2.0, 0.0) if n == 0 else (1.0, 1.0)
        ck, sk = (1.0, 0.0) if k == 0 else (0.5, 0.5)
        norm = cn * ck
        gram = {("d", "d"): 1.0, ("s", "s"): sn * ck / norm, ("z", "z"): cn * sk / norm,
                ("sz", "sz"): sn * sk / norm}
        ch = [(0, 0, "d", {("U", 1): 1.0}),
              (1, 1, "d", {("U", 0): lambda R: 1 / R, ("V", 0): lambda R: n / R}),
              (0, 1, "s", {("U", 0): lambda R: -n / R, ("V", 0): lambda R: -1 / R}),
              (1, 0, "s", {("V", 1): 1.0})]
        fields = ("U", "V")
        if k != 0:
            fields = ("U", "V", "W")
            ch += [(2, 2, "d", {("W", 0): k}),
                   (0, 2, "z", {("U", 0): -k}), (2, 0, "z", {("W", 1): 1.0}),
                   (1, 2, "sz", {("V", 0): -k}), (2, 1, "sz", {("W", 0): lambda R: -n / R})]
        if n == 0:      # no azimuthal motion: V drops out
            fields = tuple(f for f in fields if f != "V")
            ch = [(a, b, g, {t: v for t, v in terms.items() if t[0] != "V"})
                  for a, b, g, terms in ch]
        held = ("U", "V") if n else ("U",)
        return Mode(shape, n, fields, ch, gram, "d", held if solid else (), axial_k=k)
    if base == "slab":
        k = float(number)
        ch = [(0, 0, "d", {("U", 1): 1.0}), (1, 1, "d", {("V", 0): k}),
              (0, 1, "s", {("U", 0): -k}), (1, 0, "s", {("V", 1): 1.0})]
        return Mode(shape, k, ("U", "V"), ch, {("d", "d"): 1.0, ("s", "s"): 1.0}, "d",
                    ("U", "V"))
    raise ParameterError(f"the linear stability analysis takes a 1-D shape (sphere, cylinder, "
                         f"slab and their hollow forms), not {shape!r}.")


#: the largest mode number (l, n, k H) the analysis takes: its grid's outer element is a
#: twentieth of 1/k, and 1e5 is far beyond what any run resolves
LARGEST_MODE = 1e5


def check_mode(shape: str, number: float, axial_k: float = 0.0) -> None:
    """Refuse a mode the analysis does not describe, in one sentence."""
    base = shape.replace("hollow-", "")
    if not (math.isfinite(number) and abs(number) <= LARGEST_MODE
            and math.isfinite(axial_k) and axial_k <= LARGEST_MODE):
        raise ParameterError(f"the mode {number!r} (axial k {axial_k!r}) is out of range: "
                             f"mode numbers and wavenumbers up to {LARGEST_MODE:g}.")
    if base == "sphere" and not (float(number).is_integer() and number >= 2):
        raise ParameterError(f"the sphere's modes are the degrees l = 2, 3, ... (l = 0 is the "
                             f"symmetric swelling itself, l = 1 a translation), not {number!r}.")
    if base == "cylinder" and not (float(number).is_integer() and (
            number >= 2 or (number == 0 and axial_k > 0))):
        raise ParameterError(f"the cylinder's modes are the azimuthal numbers n = 2, 3, ... "
                             f"(and n = 0 with an axial wavenumber k > 0), not {number!r}.")
    if base == "slab" and not (math.isfinite(number) and number > 0):
        raise ParameterError(f"the slab's modes are wavenumbers k H > 0, not {number!r}.")


# ------------------------------------------------------------ discretisation ----
_XI, _WQ = np.polynomial.legendre.leggauss(3)


def _basis(xi):
    """The quadratic Lagrange basis on [-1, 1] (nodes -1, 0, 1) and its derivative."""
    return (np.stack([xi * (xi - 1) / 2, 1 - xi**2, xi * (xi + 1) / 2], axis=-1),
            np.stack([xi - 0.5, -2 * xi, xi + 0.5], axis=-1))


def graded_grid(inner: float, elements: int, h_bath: float) -> np.ndarray:
    """``elements + 1`` nodes on [inner, 1], the element at the bath face of size ``h_bath``
    and the others growing geometrically inwards (uniform if that is finer)."""
    length = 1.0 - inner
    if h_bath * elements >= length:
        return np.linspace(inner, 1.0, elements + 1)
    lo, hi = 1.0, 2.0
    while h_bath * (hi**elements - 1) / (hi - 1) < length:
        hi *= 2
    for _ in range(200):
        q = 0.5 * (lo + hi)
        if h_bath * (q**elements - 1) / (q - 1) < length:
            lo = q
        else:
            hi = q
    sizes = h_bath * q ** np.arange(elements)
    sizes *= length / sizes.sum()
    x = np.concatenate([[inner], inner + np.cumsum(sizes[::-1])])
    x[-1] = 1.0
    return x


class Discretisation:
    """Quadratic elements on the nodes ``grid`` of the dry coordinate, for one shape.

    The state enters through its values at the quadrature points: three Gauss points on
    every piece of an element between the ``breaks`` (the run's own grid, on which its
    profiles are linear), so that a steep swelling front inside an element is integrated
    as the run stored it."""

    def __init__(self, shape: str, grid: np.ndarray, breaks=None):
        self.shape = shape
        self.base = shape.replace("hollow-", "")
        self.dim = {"sphere": 3, "cylinder": 2, "slab": 1}[self.base]
        x = np.asarray(grid, dtype=float)
        self.grid = x
        self.E = len(x) - 1
        self.nodes = 2 * self.E + 1
        h = np.diff(x)
        brk = np.asarray([] if breaks is None else breaks, dtype=float)
        R, wt, xi, elem = [], [], [], []
        for e in range(self.E):
            inside = brk[(brk > x[e]) & (brk < x[e + 1])]
            cuts = np.concatenate([[x[e]], np.sort(inside), [x[e + 1]]])
            a, b = cuts[:-1, None], cuts[1:, None]
            r = (0.5 * (a + b) + 0.5 * (b - a) * _XI[None, :]).ravel()
            R.append(r)
            wt.append((0.5 * (b - a) * _WQ[None, :]).ravel())
            xi.append(2 * (r - x[e]) / h[e] - 1)
            elem.append(np.full(r.size, e))
        self.R = np.concatenate(R)                                  # the points, (P,)
        self.wt = np.concatenate(wt) * self.R ** (self.dim - 1)
        self.xi = np.concatenate(xi)
        self.elem = np.concatenate(elem)
        self.starts = np.searchsorted(self.elem, np.arange(self.E))
        self.N, dN = _basis(self.xi)                                # (P, 3)
        self.dNdR = dN * (2.0 / h)[self.elem][:, None]
        self.local = 2 * np.arange(self.E)[:, None] + np.arange(3)[None, :]  # node indices
        self._modes: dict = {}

    # the channels' values at the points: (E, q, nch, nloc)
    def _channel_matrix(self, m: Mode):
        nf = len(m.fields)
        B = np.zeros(self.R.shape + (len(m.channels), 3 * nf))
        Bf = np.zeros((len(m.channels), 3 * nf))   # at the bath face (the last node)
        Nf = np.array([0.0, 0.0, 1.0])
        for ci, (_, _, _, terms) in enumerate(m.channels):
            for (f, der), coef in terms.items():
                j = m.fields.index(f)
                cR = coef(self.R) if callable(coef) else coef * np.ones_like(self.R)
                basis = self.dNdR if der else self.N
                B[:, ci, 3 * j:3 * j + 3] += cR[:, None] * basis
                if der == 0:
                    cf = coef(1.0) if callable(coef) else coef
                    Bf[ci, 3 * j:3 * j + 3] += cf * Nf
        return B, Bf

    def prepare(self, m: Mode):
        """What a mode needs at every time: its channel matrices, the global indices, the
        free unknowns, the angular Gram of every channel pair and the mass matrix."""
        key = (m.shape, m.number, m.axial_k)
        if key in self._modes:
            return self._modes[key]
        B, Bf = self._channel_matrix(m)
        nf = len(m.fields)
        glob = np.concatenate([self.local + j * self.nodes for j in range(nf)], axis=1)
        n = nf * self.nodes
        held = set()
        if m.held:
            for f in m.held:
                if f in m.fields:
                    held.add(m.fields.index(f) * self.nodes)     # node 0 of that field
        free = np.array([i for i in range(n) if i not in held])
        nch = len(m.channels)
        gram = np.array([[m.gram_of(m.channels[i][2], m.channels[j][2]) for j in range(nch)]
                         for i in range(nch)])
        same = np.array([[float(m.channels[i][:2] == m.channels[j][:2]) for j in range(nch)]
                         for i in range(nch)])
        Bw = B * self.wt[:, None, None]
        Mloc = self._per_element(np.einsum("pai,paj->pij", Bw,
                                           np.einsum("ab,pbj->paj", same * gram, B)))
        prep = dict(B=B, Bw=Bw, Bf=Bf, glob=glob, n=n, free=free, gram=gram,
                    rows=np.repeat(glob, glob.shape[1], axis=1).ravel(),
                    cols=np.tile(glob, (1, glob.shape[1])).ravel())
        prep["M"] = self._scatter(Mloc, prep)
        self._modes[key] = prep
        return prep

    def _per_element(self, a):
        """Sums of the points' values ``a`` (P, ...) over each element's points."""
        return np.add.reduceat(a, self.starts, axis=0)

    @staticmethod
    def _scatter(loc, prep):
        """The global matrix of the elements' matrices ``loc`` (E, nloc, nloc), through the
        mode's element-to-global indices."""
        A = np.zeros((prep["n"], prep["n"]))
        np.add.at(A, (prep["rows"], prep["cols"]), loc.ravel())
        return A

    # ------------------------------------------------------------------ a state ----
    def coupling(self, m: Mode, t: Tangent, at=slice(None)):
        """The channels' coupling by the Hessian, (..., nch, nch): diagonal components by
        ``d``, a component with itself by the shear modulus, (a, b) with (b, a) by ``cross``;
        ``t`` holds the points' tangents (arrays shaped like the points)."""
        ch = m.channels
        nch = len(ch)
        T = np.zeros(t.J.shape + (nch, nch))
        for i, (a, b, _, _) in enumerate(ch):
            for j, (c, d, _, _) in enumerate(ch):
                if a == b and c == d:
                    T[..., i, j] = t.d[a, c]
                elif a != b and (a, b) == (c, d):
                    T[..., i, j] = t.shear
                elif a != b and (a, b) == (d, c):
                    T[..., i, j] = t.cross[a, b]
        return T

    def membrane_coupling(self, m: Mode, lam, c: cl.Coefficients):
        """The second variation of the membrane's energy at the bath face as a coupling of
        the channels (nch, nch): ``w_I d2I + w_J d2Js + (w_II dI^2 + 2 w_IJ dI dJs +
        w_JJ dJs^2)/2`` with ``dI = 2 (l1 F11 + l2 F22)``, ``dJs = l2 F11 + l1 F22``,
        ``d2I = sum_a (F_a1^2 + F_a2^2)``, ``d2Js = F11 F22 - F21 F12
        + (l2^2 F01^2 + l1^2 F02^2) / (2 l1 l2)`` (1, 2: the surface's directions)."""
        ch = m.channels
        nch = len(ch)
        T = np.zeros((nch, nch))
        l1, l2 = float(lam[1]), float(lam[2])
        wI, wJ, wII, wIJ, wJJ = (float(v) for v in membrane_tangent(l1, l2, c))
        if wI == wJ == wII == wIJ == wJJ == 0.0:
            return T
        dI = {1: 2 * l1, 2: 2 * l2}
        dJ = {1: l2, 2: l1}
        for i, (a, b, _, _) in enumerate(ch):
            for j, (p, q, _, _) in enumerate(ch):
                v = 0.0
                if a == b and p == q and a in (1, 2) and p in (1, 2):
                    v += wI * (a == p) + (0.5 * wJ if a != p else 0.0)
                    v += 0.5 * (wII * dI[a] * dI[p] + wIJ * (dI[a] * dJ[p] + dI[p] * dJ[a])
                                + wJJ * dJ[a] * dJ[p])
                elif (a, b) == (p, q) and b in (1, 2) and a != b:
                    v += wI
                    if (a, b) == (0, 1):
                        v += wJ * l2 / (2 * l1)
                    elif (a, b) == (0, 2):
                        v += wJ * l1 / (2 * l2)
                elif {(a, b), (p, q)} == {(1, 2), (2, 1)}:
                    v -= 0.5 * wJ
                T[i, j] = v
        return T

    def matrices(self, m: Mode, t: Tangent, lam_face=None, c=None):
        """The stiffness ``K`` (``x^T K x`` = the second variation, twice the energy's
        quadratic term) and the mass ``M`` of the mode ``m`` in the state ``t`` (the points'
        tangents), on the free unknowns; with the membrane's term if ``lam_face`` is given."""
        pr = self.prepare(m)
        T = self.coupling(m, t) * pr["gram"]
        Kloc = self._per_element(np.einsum("pai,paj->pij", pr["Bw"],
                                           np.einsum("pab,pbj->paj", T, pr["B"])))
        K = self._scatter(Kloc, pr)
        if lam_face is not None and c is not None and c.law != "none":
            Tm = 2 * self.membrane_coupling(m, lam_face, c) * pr["gram"]
            nf = len(m.fields)
            dofs = [j * self.nodes + self.nodes - 1 for j in range(nf)]
            Bf = pr["Bf"][:, [3 * j + 2 for j in range(nf)]]
            K[np.ix_(dofs, dofs)] += Bf.T @ Tm @ Bf
        f = pr["free"]
        return K[np.ix_(f, f)], pr["M"][np.ix_(f, f)]

    def constraint(self, m: Mode, lam):
        """The undrained constraint ``int psi_j tr(F0^-1 grad du) R^(d-1) dR = 0`` for the
        linear hat functions ``psi_j`` of the vertices: (E + 1, free unknowns)."""
        pr = self.prepare(m)
        E = self.E
        rows = [i for i, chn in enumerate(m.channels) if chn[0] == chn[1] and
                chn[2] == m.constrained]
        # tr(F0^-1 grad du) on the constrained angular function, per point and local unknown
        alpha = sum(pr["B"][:, i, :] / lam[m.channels[i][0]][:, None] for i in rows)
        psi = np.stack([(1 - self.xi) / 2, (1 + self.xi) / 2], axis=-1)         # (P, 2)
        loc = self._per_element(np.einsum("pa,pi,p->pai", psi, alpha, self.wt))  # (E, 2, nloc)
        Bc = np.zeros((E + 1, pr["n"]))
        vert = np.arange(E)[:, None] + np.arange(2)[None, :]
        np.add.at(Bc, (np.repeat(vert, loc.shape[2], axis=1).ravel(),
                       np.tile(pr["glob"], (1, 2)).ravel()), loc.ravel())
        return Bc[:, pr["free"]]

    def lumped(self):
        """The lumped mass of the vertices' hat functions, int psi_j R^(d-1) dR."""
        D = np.zeros(self.E + 1)
        psi = np.stack([(1 - self.xi) / 2, (1 + self.xi) / 2], axis=-1)
        loc = self._per_element(psi * self.wt[:, None])
        np.add.at(D, np.arange(self.E)[:, None] + np.arange(2)[None, :], loc)
        return D


def undrained_penalty(t: Tangent, c: cl.Coefficients) -> float:
    """The penalty of the undrained constraint in the state ``t`` (:data:`PENALTY`)."""
    return PENALTY * max(float(np.max(np.abs(t.d))) / c.n, PENALTY_FLOOR)


def penalised(K, Bc, lumped, penalty: float):
    """``K`` with the undrained constraint ``Bc`` imposed by ``penalty`` on the multipliers'
    equations (``lumped``: their lumped mass, :meth:`Discretisation.lumped`)."""
    return K + penalty * Bc.T @ (Bc / lumped[:, None])


def smallest(K, M, Z=None) -> float:
    """The smallest eigenvalue of ``K x = m M x`` (on the null space ``Z`` of a constraint)."""
    if Z is not None:
        K, M = Z.T @ K @ Z, Z.T @ M @ Z
    return float(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 0], lower=True,
                          check_finite=False)[0])


# ------------------------------------------------------------------ the modes of a run ----
#: the shortest mode the analysis takes by default (l, n or k H): the shortest wave it
#: counts, 2 pi a / 2000 (the model has no length below which a wave is excluded)
SHORTEST_MODE = 2000.0


def default_modes(shape: str, count: int = 30, largest: float = SHORTEST_MODE) -> np.ndarray:
    """``count`` modes spread logarithmically: the degrees or azimuthal numbers from 2 to
    ``largest`` (distinct integers), the slab's k H from 0.5."""
    base = shape.replace("hollow-", "")
    if base == "slab":
        return np.geomspace(0.5, largest, count)
    samples = count
    while True:
        modes = np.unique(np.round(np.geomspace(2, largest, samples)))
        if modes.size >= count or samples > 100 * count:
            return modes[np.round(np.linspace(0, modes.size - 1, count)).astype(int)] \
                if modes.size > count else modes
        samples += 1


def wavenumber(shape: str, number: float, axial_k: float = 0.0, stretches=(1.0, 1.0)) -> float:
    """The mode's wavenumber along the bath face (units 1/a): sqrt(l (l + 1)) on the unit
    sphere (Jeans), sqrt(n^2 + k^2) on the unit cylinder, k H on the slab; dry, or, with the
    face's two in-plane ``stretches`` (the hoop or lateral one first, then the axial or
    second), swollen."""
    base = shape.replace("hollow-", "")
    s1, s2 = stretches
    if base == "sphere":
        return math.sqrt(number * (number + 1)) / s1
    if base == "cylinder":
        return math.hypot(number / s1, axial_k / s2)
    return float(number) / s1


# ------------------------------------------------ the local rule at a bath face ----
# A mesh run has no profile along its bath normal to analyse; it has its bath face's state.
# The local problem (docs/stability.md, "The rule of a membrane-covered bath") is the
# half-space in that state, homogeneous, covered by the membrane in its state: with no
# length of its own, its bulk margin is the same at every wavenumber k, while the membrane's
# share grows as k (its energy goes as k^2 |du|^2 per area, the bulk's and the norm's as k).
# The margin is the least eigenvalue of K_bulk + k K_membrane, a concave function of k, so
# on a band of wavenumbers it is least at one of the band's ends.  The band: from the
# longest wave the swollen surface layer carries, k = 1/delta (delta the layer's depth;
# longer waves reach the core, which holds them), or the shape's lowest surface mode, to the
# shortest wave the analysis counts (SHORTEST_MODE / a).

#: the half-space is a slab of this k H, held at its base (exp(-2 k H) ~ 4e-11: no base)
HALF_SPACE_KH = 12.0
#: the lowest surface mode's wavenumber, 1/a (a sphere's l = 2 has sqrt(6), a cylinder's
#: n = 2 has 2)
LONGEST_WAVENUMBER = 2.0
_HALF_SPACE: dict = {}


def _half_space():
    if not _HALF_SPACE:
        disc = Discretisation("slab", graded_grid(0.0, 16, 0.05 / HALF_SPACE_KH))
        _HALF_SPACE.update(disc=disc, lumped=disc.lumped(), mode=mode("slab", HALF_SPACE_KH))
    return _HALF_SPACE


def half_space_margins(face, sigma_n: float, c: cl.Coefficients, k: float,
                       along: str = "both") -> dict:
    """The margins (drained, undrained) of the homogeneous half-space in the bath face's
    state at the wavenumber ``k`` (1/a, dry), with the membrane of ``c``: ``face`` the
    stretches (normal, in-plane a, in-plane b), ``sigma_n`` the true normal stress at the
    face (kT/Omega).  The least over waves along a and along b (``along = "a"``: along a
    only, the waves a 1-D analysis of hoop modes counts)."""
    hs = _half_space()
    disc, m = hs["disc"], hs["mode"]
    lam_n, la, lb = (float(x) for x in face)
    # the membrane's thickness in units of the slab's dry thickness H = kH / k
    cm = replace(c, h_over_a=c.h_over_a * k / HALF_SPACE_KH) if c.law != "none" else c
    out = {"drained": math.inf, "undrained": math.inf}
    orders = ((la, lb),) if (along == "a" or abs(la - lb) <= 1e-9 * max(la, lb)) \
        else ((la, lb), (lb, la))
    for l_wave, l_across in orders:
        lf = np.array([lam_n, l_wave, l_across])
        lam = np.repeat(lf[:, None], disc.R.size, axis=1)
        t = tangent(lam, c, sigma=np.full(disc.R.size, float(sigma_n)))
        K, M = disc.matrices(m, t, lf, cm)
        K = K / c.n
        out["drained"] = min(out["drained"], smallest(K, M))
        Kc = penalised(K, disc.constraint(m, lam), hs["lumped"], undrained_penalty(t, c))
        out["undrained"] = min(out["undrained"], smallest(Kc, M))
    return out


def local_band(depth: float) -> tuple:
    """The band of wavenumbers (1/a) of the local rule for a swollen layer ``depth`` deep
    (units of a; inf: no layer, a homogeneous gel)."""
    shortest = SHORTEST_MODE
    if not depth < math.inf:        # no layer (or no measure of it): the whole band
        return (LONGEST_WAVENUMBER, shortest)
    longest = shortest if depth <= 0 else max(LONGEST_WAVENUMBER, 1.0 / depth)
    return (min(longest, shortest), shortest)


def local_margins(face, sigma_n: float, depth: float, c: cl.Coefficients,
                  along: str = "both") -> dict:
    """The least margin (drained, undrained) of the membrane-covered bath face over the
    band :func:`local_band` of ``depth``: its two ends (the margin is concave in k)."""
    lo, hi = local_band(depth)
    ends = [half_space_margins(face, sigma_n, c, k, along) for k in sorted({lo, hi})]
    return {lim: min(e[lim] for e in ends) for lim in LIMITS}


def layer_depth(rho, J, dim: int) -> float:
    """The depth of the swollen surface layer of a 1-D profile ``J(rho)`` (rho the dry
    coordinate, the bath at its end; ``dim`` 3 sphere, 2 cylinder, 1 slab): the excess
    swelling over the core's, per bath area, over the face's excess,
    int (J - J_core) rho^(dim-1) drho / (J_face - J_core), J_core = min J (inf where the
    profile is homogeneous)."""
    rho, J = np.asarray(rho, dtype=float), np.asarray(J, dtype=float)
    core = float(np.min(J))
    face = float(J[-1]) - core
    if not face > 1e-9 * float(J[-1]):
        return math.inf
    w = rho ** (dim - 1)
    excess = float(np.sum(0.5 * ((J[1:] - core) * w[1:] + (J[:-1] - core) * w[:-1])
                          * np.diff(rho)))
    return excess / (face * float(rho[-1]) ** (dim - 1))
