"""The per-shape parts of the reduced finite-volume solver (:mod:`gelswell.reduced.fd`).

A 1-D shape resolves one direction, the dry coordinate ``rho`` in [0, 1] (the radius of the
sphere and of the cylinder, the height ``Z`` of the bonded slab), and holds the others at
the prepared stretch ``l0 = J0^(1/3)`` (docs/model.md section 11).  With ``d`` the shape's
dimension (3, 2, 1: its surface-to-volume ratio), the reference volume below ``rho`` is
``rho^d`` (in units of 4 pi a^3 / 3, pi a^2 per reference length, a per reference area), the
current one ``V(rho) = int_0^rho d x^(d-1) J dx``, water is conserved as
``dJ/dtau = rho^(1-d) d/drho (rho^(d-1) m dmu/drho)`` and the shared scheme of
:mod:`gelswell.reduced.fd` needs from the shape only:

================  ============================  ============================  ===============
                  sphere                        cylinder (plane strain)       slab (bonded)
================  ============================  ============================  ===============
F                 diag(lr, lt, lt)              diag(lr, lt, l0)              diag(lz, l0, l0)
closure           lt^3 rho^3 = V                l0 lt^2 rho^2 = V             none: lz = J/l0^2
resolved stretch  lr = J / lt^2                 lr = J / (l0 lt)              lz = J / l0^2
-d sigma_1/d rho  2 n (lr^2 - lt^2)/(lt^3 rho)  n (lr^2 - lt^2)/(l0 lt^2 rho)  0 (sigma_zz = 0)
membrane, true    P_m(lt(1)) (sphere)           (dw/dl1)(lt(1), l0)/(lt l0)   none
bath stretch      lt(1)                         lt(1)                         int_0^1 lz dZ
================  ============================  ============================  ===============

The true-stress equilibrium ``d sigma_1/dr + k (sigma_1 - sigma_2)/r = 0`` (k = 2 sphere,
1 cylinder, 0 slab) has ``sigma_1 - sigma_2 = n (l1^2 - l2^2)/J`` (the pore pressure
cancels), which gives the rate ``-d sigma_1/d rho`` of the table with ``dr = l1 d rho``,
``r = l2 rho``.  With ``g = mu_mix(J) + n (l1^2 - 1)/J`` and ``mu = g - sigma_1``,
``d mu/d rho = d g/d rho + rate``: a local expression.  The bath face has ``mu(1) = 0`` and
``sigma_1(1) = -P``, the algebraic equation ``g(J_s) + P = 0`` for its value ``J_s``.  The
mobility is the resolved component of (D/D0)(J - 1) C^-1, ``m = (D/D0)(J - 1)/l1^2``.

Layout of the unknowns: the shapes with a closure interleave ``J_i`` with
``L_i = V(rho_{i+1/2}) / rho_{i+1/2}^d`` (= lt^3 sphere, l0 lt^2 cylinder: the volume ratio
of the part below the face; J0 initially) so that the Jacobian is banded with 3 sub- and 2
super-diagonals; the slab needs no closure, its unknowns are the ``J_i`` and ``J_s`` (one
band each side).  The last unknown is always ``J_s``.
"""
from __future__ import annotations

import numpy as np

from gelswell.errors import ParameterError
from gelswell.geometry.radial import RadialShape
from gelswell.model import constitutive as cl

#: Bandwidths (lower, upper) of the Jacobian in the interleaved (J, L) ordering.
RADIAL_BANDS = (3, 2)


# ------------------------------------------------------------------ grid ----
def radial_faces(n_points: int, grading: float = 1.0, inner: float = 0.0) -> np.ndarray:
    """Cell faces on [inner, 1]: ``rho = 1 - (1 - inner) (1 - xi)^grading`` of a uniform
    ``xi`` (1 = uniform)."""
    xi = np.linspace(0.0, 1.0, n_points + 1)
    rf = 1.0 - (1.0 - xi) ** grading
    rf[0], rf[-1] = 0.0, 1.0
    if inner:
        rf = inner + (1.0 - inner) * rf
        rf[0], rf[-1] = inner, 1.0
    return rf


class FVGrid:
    """Cell-centred grid of [inner, 1] graded toward rho = 1, with the volume weights of a
    shape of dimension ``dim`` (reference volume below rho = rho^dim)."""

    def __init__(self, n_points: int, grading: float, dim: int, inner: float = 0.0):
        self.N = int(n_points)
        self.dim = dim
        rf = radial_faces(self.N, grading, inner)
        rc = 0.5 * (rf[:-1] + rf[1:])
        self.rf, self.rc = rf, rc
        self.w = rf[1:] ** dim - rf[:-1] ** dim               # dim int_cell x^(dim-1) dx
        self.rfd = rf ** dim
        self.rcd = rc ** dim
        self.dcd = rc ** dim - rf[:-1] ** dim                 # inner half of each cell
        self.rfi = rf[1:-1]                                   # interior faces
        self.area_i = self.rfi ** (dim - 1)                   # flux weight rho^(dim-1)
        self.dri = rc[1:] - rc[:-1]
        self.ai = (self.rfi - rc[:-1]) / self.dri             # linear interpolation weight
        self.dr_s = 1.0 - rc[-1]


# -------------------------------------------------------------- strategies ----
class FVShape:
    """The discrete kinematics, equilibrium rate, mobility, surface law and unknown layout of
    one shape (see the module docstring): its description's formulas
    (:mod:`gelswell.model.shapes`) on the grid.  Every method accepts arrays with leading
    axes (complex too: the Jacobian is a complex step)."""

    stride = 1                  # unknowns per cell
    bands = (1, 1)              # (lower, upper) bandwidths of the Jacobian
    #: the unknowns Newton updates linearly (a stress), or None: all are positive
    linear = None

    def __init__(self, shape: RadialShape, c: cl.Coefficients, grid: FVGrid, J0: float):
        self.desc = shape.desc
        self.dim = self.desc.dim
        if grid.dim != self.dim:
            raise ValueError(f"{shape.name}: the grid's dimension {grid.dim} is not the "
                             f"shape's {self.dim}")
        self.shape, self.c, self.n, self.grid, self.J0 = shape, c, c.n, grid, J0
        self.l0 = shape.l0
        N = grid.N
        self.size = self.stride * N + 1
        self.j_rows = slice(0, self.stride * N, self.stride)
        #: 1 at the J-like unknowns (Newton works in log(J - 1)), 0 at L (log L)
        self.shift = np.zeros(self.size)
        self.shift[self.j_rows] = 1.0
        self.shift[-1] = 1.0

    def initial_state(self) -> np.ndarray:
        """Uniform J0, stress-free (docs/model.md section 4.6): every unknown is J0."""
        return np.full(self.size, self.J0)

    def split(self, x):
        """(J at the cell centres, L at the outer faces or None, J_s)."""
        raise NotImplementedError

    def weights(self) -> np.ndarray:
        """The reference volume each unknown stands for (the adaptive step's error norm)."""
        w = np.repeat(self.grid.w, self.stride)
        return np.append(w, w[-1])

    def nodes(self, J, L, Js):
        """(l1, l2, aux): the resolved and the second principal stretch at the N cell centres
        and (last) the bath face; aux what :meth:`closure` needs."""
        raise NotImplementedError

    def faces(self, J_f, L):
        """(l1, l2) at the interior faces, from the interpolated J_f."""
        raise NotImplementedError

    def rate(self, l1, l2, rho):
        """-d sigma_1 / d rho from equilibrium (true stresses)."""
        return self.desc.rate(l1, l2, rho, self.c)

    def mobility(self, l1, l2, J):
        """m = (D/D0) (J - 1) / l1^2."""
        return self.desc.mobility(l1, l2, J, self.c)

    def surface_pressure(self, l2_s):
        """True pressure of the membrane on the bath face."""
        return self.desc.membrane_pressure(l2_s, self.c)

    def closure(self, r, J, L, aux) -> None:
        """Write the closure rows of the residual ``r`` (none by default)."""

    def principal(self, l1, l2):
        """The three principal stretches, in the order of ``shape.directions`` (arrays)."""
        return tuple(x if np.ndim(x) else np.full_like(l1, x)
                     for x in self.desc.principal(l1, l2))

    def bath(self, x) -> tuple[float, float, float]:
        """(outward stretch of the bath face, J_s, water uptake = volume ratio - J0)."""
        raise NotImplementedError


class RadialFV(FVShape):
    """A shape with a hoop stretch (sphere, cylinder): the closure V = L rho^d with L, the
    volume ratio of the part below a face, interleaved."""

    stride = 2
    bands = RADIAL_BANDS

    def split(self, x):
        N = self.grid.N
        return x[..., 0:2 * N:2], x[..., 1:2 * N:2], x[..., 2 * N]

    def nodes(self, J, L, Js):
        gr, d = self.grid, self.desc
        V = L * gr.rfd[1:]                                       # V at outer faces
        Vin = np.concatenate([np.zeros_like(V[..., :1]), V[..., :-1]], axis=-1)
        lt_c = d.hoop_of_volume((Vin + J * gr.dcd) / gr.rcd)     # closure at cell centres
        lt_s = d.hoop_of_volume(L[..., -1:])                     # closure at rho = 1
        Jall = np.concatenate([J, Js[..., None]], axis=-1)
        lt = np.concatenate([lt_c, lt_s], axis=-1)
        return d.resolved(Jall, lt), lt, (V, Vin)

    def faces(self, J_f, L):
        lt_f = self.desc.hoop_of_volume(L[..., :-1])              # exact at faces
        return self.desc.resolved(J_f, lt_f), lt_f

    def closure(self, r, J, L, aux) -> None:
        V, Vin = aux
        r[..., 1:2 * self.grid.N:2] = (V - Vin) / self.grid.w - J   # dV = d rho^(d-1) J

    def bath(self, x):
        L_s = float(x[2 * self.grid.N - 1])
        return self.desc.hoop_of_volume(L_s), float(x[2 * self.grid.N]), L_s - self.J0


class HollowFV(RadialFV):
    """A hollow shape (the spherical shell on [inner, 1]): RadialFV with a free, impermeable
    inner face.  Its radius is free, so the volume below a face counts the cavity,
    ``V = Lin inner^d + int_inner^rho d x^(d-1) J dx`` with ``Lin`` the volume ratio at the
    inner face (lt^3 there), and the inner face's traction ``sigma_1 = 0`` is a condition on
    the equilibrium across the whole shell.  It is kept banded by carrying the normal stress
    ``s_i = sigma_1 / n`` at the outer face of each cell:

        (s_i - s_{i-1}) / h_i + rate(centre of i) / n = 0,   s_{-1} = 0 (inner face),
        s_{N-1} + P_m(lt(1)) / n = 0 (bath face),

    the midpoint rule of ``d sigma_1/d rho = -rate`` (second order).  Unknowns
    ``x = [Lin, (J_i, L_i, s_i) per cell, J_s]``; rows: the stress of cell 0, then per cell
    its balance, its closure and the stress of the next cell (the last cell: the bath
    traction), then the surface equation; bands (5, 3).  Newton updates the ``s_i``
    linearly, the rest in logs."""

    stride = 3
    bands = (5, 3)

    def __init__(self, shape, c, grid, J0):
        super().__init__(shape, c, grid, J0)
        N = grid.N
        self.size = 3 * N + 2
        self.j_rows = slice(1, 3 * N, 3)
        self.shift = np.zeros(self.size)
        self.shift[self.j_rows] = 1.0
        self.shift[-1] = 1.0
        self.linear = np.zeros(self.size, dtype=bool)
        self.linear[3:3 * N + 1:3] = True
        self._L = np.concatenate([[0], np.arange(2, 3 * N, 3)])   # Lin, L_0 .. L_{N-1}
        self.h = grid.rf[1:] - grid.rf[:-1]

    def initial_state(self) -> np.ndarray:
        x = np.full(self.size, self.J0)
        x[self.linear] = 0.0                      # stress free
        return x

    def split(self, x):
        N = self.grid.N
        return x[..., 1:3 * N:3], (x[..., self._L], x[..., 3:3 * N + 1:3]), x[..., 3 * N + 1]

    def weights(self) -> np.ndarray:
        w = self.grid.w
        return np.concatenate([w[:1], np.repeat(w, 3), w[-1:]])

    def nodes(self, J, L, Js):
        gr, d = self.grid, self.desc
        Lf, s = L
        V, Vin = Lf[..., 1:] * gr.rfd[1:], Lf[..., :-1] * gr.rfd[:-1]
        lt_c = d.hoop_of_volume((Vin + J * gr.dcd) / gr.rcd)
        lt_s = d.hoop_of_volume(Lf[..., -1:])
        Jall = np.concatenate([J, Js[..., None]], axis=-1)
        lt = np.concatenate([lt_c, lt_s], axis=-1)
        l1 = d.resolved(Jall, lt)
        return l1, lt, (V, Vin, s, l1, lt)

    def faces(self, J_f, L):
        lt_f = self.desc.hoop_of_volume(L[0][..., 1:-1])
        return self.desc.resolved(J_f, lt_f), lt_f

    def closure(self, r, J, L, aux) -> None:
        V, Vin, s, l1, lt = aux
        N, n = self.grid.N, self.n
        r[..., 2:3 * N:3] = (V - Vin) / self.grid.w - J
        rate = self.rate(l1[..., :-1], lt[..., :-1], self.grid.rc)
        s_in = np.concatenate([np.zeros_like(s[..., :1]), s[..., :-1]], axis=-1)
        r[..., 0:3 * N:3] = (s - s_in) / self.h + rate / n
        r[..., 3 * N] = s[..., -1] + self.surface_pressure(lt[..., -1]) / n

    def bath(self, x):
        N, d = self.grid.N, self.desc
        lam = d.hoop_of_volume(float(x[3 * N - 1]))
        r_in = d.hoop_of_volume(float(x[0])) * d.inner
        return lam, float(x[3 * N + 1]), float(d.volume_ratio(lam, r_in)) - self.J0


class SlabFV(FVShape):
    """No closure: lz = J / l0^2 pointwise, sigma_zz = 0 everywhere; the thickness ratio is
    the cell sum of lz (exact for cell averages)."""

    def split(self, x):
        N = self.grid.N
        return x[..., 0:N], None, x[..., N]

    def nodes(self, J, L, Js):
        Jall = np.concatenate([J, Js[..., None]], axis=-1)
        lz = self.desc.resolved(Jall, self.l0)
        return lz, np.full_like(lz, self.l0), None

    def faces(self, J_f, L):
        lz = self.desc.resolved(J_f, self.l0)
        return lz, np.full_like(lz, self.l0)

    def bath(self, x):
        N = self.grid.N
        uptake = float(np.sum(self.grid.w * (x[:N] - self.J0)))   # int_0^1 (J - J0) dZ
        return (self.J0 + uptake) / self.l0**2, float(x[N]), uptake


def fv_shape(params, shape: RadialShape, c: cl.Coefficients, n_points: int,
             grading: float) -> FVShape:
    """The strategy of ``shape`` on its grid; refuses what the reduced form does not model."""
    if shape.name == "cylinder" and params.geometry.axial != "held":
        raise ParameterError(f"geometry.axial = {params.geometry.axial!r} is not allowed with "
                             "the fd solver: it solves the cylinder held at its prepared "
                             "axial stretch (plane strain).")
    desc = shape.desc
    kind = HollowFV if desc.fixed is None else RadialFV if desc.has_hoop else SlabFV
    return kind(shape, c, FVGrid(n_points, grading, desc.dim, desc.inner), params.material.J0)


__all__ = ["FVGrid", "FVShape", "RadialFV", "HollowFV", "SlabFV", "fv_shape", "radial_faces",
           "RADIAL_BANDS"]
