"""A peer solver: SciPy method of lines (BDF) for the swelling sphere, independent of gelswell.

    PYTHONPATH=src .venv/bin/python benchmarks/peer_bdf.py            # agreement with the FEM
    PYTHONPATH=src .venv/bin/python benchmarks/peer_bdf.py --rtol 1e-8 --cells 400

What a user would write in an afternoon from docs/model.md sections 2-8, sharing no code with
gelswell's solvers (it reads only parameter values, the paper time unit and the equilibrium
root from gelswell):

- the reduced J-form on graded cells (faces ``rho_i = 1 - (1 - i/N)^grading``); J is the only
  field, held as its running volume integral: the state is ``y_i = lambda_t^3`` at the faces,
  ``y_i rho_i^3 = int_0^rho_i 3 x^2 J dx`` (the closure, eq. 19), so the cell averages are
  ``J_i = (y_i rho_i^3 - y_{i-1} rho_{i-1}^3) / (rho_i^3 - rho_{i-1}^3)``.  The cell balances
  ``dJ_i/dtau |cell| = F_i - F_{i-1}`` summed from the centre are ``dy_i/dtau = 3 F_i / rho_i^3``
  (a linear change of variables of the same ODE system), which makes the Jacobian tridiagonal;
- mechanical equilibrium makes mu local: ``mu = g(J, lambda_t) - sigma_r`` with
  ``g = mu_mix(J) + n (lambda_r^2 - 1)/J`` and ``d sigma_r/d rho = -f``,
  ``f = 2 n (lambda_r^2 - lambda_t^2)/(lambda_t^3 rho)``, integrated by the trapezoidal rule
  between cell centres from ``sigma_r(1) = -P_m(lambda_t(1))``; only differences of mu enter
  the fluxes, ``mu_{i+1} - mu_i = g_{i+1} - g_i + (f_i + f_{i+1}) (rc_{i+1} - rc_i) / 2``;
- the surface value J_s solved algebraically in every right-hand side from ``mu(1) = 0``, i.e.
  ``g(J_s, lambda_t(1)) + P_m(lambda_t(1)) = 0`` (monotone in J_s: Newton in log(J_s - 1));
  this is the jump at t = 0+: the state starts uniform at J0 (mu0 inside) and the surface is
  at the bath's mu = 0 from the first right-hand side on;
- face fluxes ``F = rho^2 m dmu/drho`` with ``m = (J - 1 + delta) J^(beta-1) (J - 1)
  lambda_t^4 / J^2`` (J linearly interpolated to the face; at the surface the mean of J_N and
  J_s);
- ``scipy.integrate.solve_ivp(method="BDF")`` with the tridiagonal ``jac_sparsity`` (finite-
  difference Jacobian by column groups, vectorised right-hand side), ``rtol``/``atol``, and the
  requested times as ``t_eval`` (BDF's dense output).
"""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.sparse import diags

from gelswell import equilibrium_state
from gelswell.model.parameters import Parameters
from gelswell.model.presets import preset
from gelswell.model.timescale import time_unit_s

HOURS = np.array([0.5, 1, 2, 5, 10, 15])
CASES = ("free", "membrane-1.14MPa", "membrane-2.24MPa")


class Material:
    """The constitutive formulas of docs/model.md sections 3-5, written out for NumPy."""

    def __init__(self, p: Parameters):
        m = p.material
        self.n, self.alpha, self.chi0, self.chi1 = p.n, m.alpha, m.chi0, m.chi1
        self.beta, self.delta, self.J0 = m.beta, m.delta, m.J0
        self.law = p.membrane.law
        self.c_m = 2.0 * p.g_m * p.h_over_a if p.membrane.present else 0.0

    def mu_mix(self, J):
        c0, c1 = self.chi0, self.chi1
        return (np.log((J - 1.0) / J) + (1.0 - 1.0 / self.alpha) / J + (c0 - c1) / J**2
                + 4.0 * c1 / J**3 - 3.0 * c1 / J**4)

    def dmu_mix(self, J):
        c0, c1 = self.chi0, self.chi1
        return (1.0 / (J - 1.0) - 1.0 / J - (1.0 - 1.0 / self.alpha) / J**2
                - 2.0 * (c0 - c1) / J**3 - 12.0 * c1 / J**4 + 12.0 * c1 / J**5)

    def g(self, J, lt):
        """mu + sigma_r: mu_mix(J) + n (lambda_r^2 - 1)/J with lambda_r = J / lambda_t^2."""
        return self.mu_mix(J) + self.n * (J / lt**4 - 1.0 / J)

    def f(self, J, lt, rho):
        """-d sigma_r / d rho = 2 n (lambda_r^2 - lambda_t^2) / (lambda_t^3 rho)."""
        lr = J / lt**2
        return 2.0 * self.n * (lr**2 - lt**2) / (lt**3 * rho)

    def mobility(self, J, lt):
        return (J - 1.0 + self.delta) * J**(self.beta - 1.0) * (J - 1.0) * lt**4 / J**2

    def pressure(self, lam):
        """Membrane pressure P_m(lambda) (eq. 21 for ``paper``)."""
        if self.law == "paper":
            return self.c_m * (lam**2 - lam**-4)
        if self.law == "thin-shell":
            return self.c_m * (lam**-1 - lam**-7)
        return 0.0 * lam

    def surface_J(self, lt, guess=None):
        """J_s with g(J_s, lt) + P_m(lt) = 0 (vectorised Newton in x = log(J_s - 1))."""
        target = -self.pressure(lt)
        x = np.log(np.full_like(lt, 1.0) if guess is None else guess - 1.0)
        polish = 0
        for _ in range(80):
            J = 1.0 + np.exp(x)
            r = self.g(J, lt) - target
            dr = (self.dmu_mix(J) + self.n * (1.0 / lt**4 + 1.0 / J**2)) * (J - 1.0)
            dx = np.clip(-r / dr, -2.0, 2.0)
            x = x + dx
            polish += bool(np.all(np.abs(dx) < 1e-10))
            if polish == 2:  # converged, then one more (quadratic) step: round-off level
                break
        return 1.0 + np.exp(x)


class Grid:
    def __init__(self, n_cells: int, grading: float):
        s = np.linspace(0.0, 1.0, n_cells + 1)
        self.rf = 1.0 - (1.0 - s)**grading          # faces, rf[0] = 0, rf[-1] = 1
        self.rc = 0.5 * (self.rf[1:] + self.rf[:-1])  # cell centres
        self.r3 = self.rf**3
        self.vol = np.diff(self.r3)                   # 3 int x^2 dx over each cell
        dc = np.diff(self.rc)
        self.dc = dc
        self.w = (self.rf[1:-1] - self.rc[:-1]) / dc  # weight of the outer cell at a face
        self.half = 1.0 - self.rc[-1]


class PeerModel:
    """Right-hand side dy/dtau of the state y_i = lambda_t^3 at faces 1..N."""

    def __init__(self, p: Parameters, n_cells: int, grading: float):
        self.mat = Material(p)
        self.grid = Grid(n_cells, grading)
        self.n = n_cells
        self._js = None

    def rhs(self, t, y):
        mat, gr = self.mat, self.grid
        y2 = y.reshape(self.n, -1)
        V = y2 * gr.r3[1:, None]
        Vin = np.vstack([np.zeros((1, y2.shape[1])), V[:-1]])
        J = (V - Vin) / gr.vol[:, None]
        rc = gr.rc[:, None]
        ltc = np.cbrt((Vin + J * (rc**3 - gr.r3[:-1, None])) / rc**3)
        g = mat.g(J, ltc)
        f = mat.f(J, ltc, rc)
        # surface: lambda_t(1) from the closure, J_s from mu(1) = 0
        lt1 = np.cbrt(y2[-1])
        guess = self._js if self._js is not None and self._js.shape == lt1.shape else None
        Js = mat.surface_J(lt1, guess)
        self._js = Js
        gs = -mat.pressure(lt1)
        fs = mat.f(Js, lt1, 1.0)
        flux = np.empty_like(y2)
        w = gr.w[:, None]
        Jf = (1.0 - w) * J[:-1] + w * J[1:]
        ltf = np.cbrt(y2[:-1])
        dmu = (g[1:] - g[:-1]) / gr.dc[:, None] + 0.5 * (f[1:] + f[:-1])
        flux[:-1] = gr.rf[1:-1, None]**2 * mat.mobility(Jf, ltf) * dmu
        dmu_s = (gs - g[-1]) / gr.half + 0.5 * (fs + f[-1])
        flux[-1] = mat.mobility(0.5 * (J[-1] + Js), lt1) * dmu_s
        dy = 3.0 * flux / gr.r3[1:, None]
        return dy.reshape(y.shape)

    def sparsity(self):
        return diags([1, 1, 1], [-1, 0, 1], shape=(self.n, self.n))


@dataclass
class PeerResult:
    hours: np.ndarray
    stretch: np.ndarray        # lambda_t(1) at ``hours``
    equilibrium_stretch: float
    nfev: int
    njev: int
    nlu: int
    n_steps: int
    wall_s: float


def solve(p: Parameters, hours=HOURS, *, rtol: float = 1e-6, atol: float | None = None,
          n_cells: int = 200, grading: float | None = None,
          first_step: float = 1e-10) -> PeerResult:
    """Surface stretch at ``hours`` (under the parameters' time scale) by BDF."""
    t0 = time.perf_counter()
    hours = np.asarray(hours, dtype=float)
    spt = time_unit_s(p)
    tau = hours * 3600.0 / spt
    model = PeerModel(p, n_cells, p.numerics.grading if grading is None else grading)
    y0 = np.full(n_cells, p.material.J0)
    sol = solve_ivp(model.rhs, (0.0, float(tau[-1])), y0, method="BDF", t_eval=tau,
                    rtol=rtol, atol=rtol * 1e-2 if atol is None else atol,
                    jac_sparsity=model.sparsity(), vectorized=True, first_step=first_step)
    if not sol.success:
        raise RuntimeError(f"peer BDF failed: {sol.message}")
    stretch = np.cbrt(sol.y[-1])
    return PeerResult(hours, stretch, equilibrium_state(p).stretch, sol.nfev, sol.njev, sol.nlu,
                      len(sol.t), time.perf_counter() - t0)


def compare(rtol: float, n_cells: int) -> None:
    from gelswell import simulate
    print(f"peer: BDF rtol {rtol:g}, {n_cells} cells; FEM: default settings, 20 h")
    print("| preset | h | peer stretch | FEM stretch | rel. difference |")
    print("|---|---|---|---|---|")
    worst = {}
    for name in CASES:
        p = preset(name)
        fem = simulate(p, solver="fem", hours=20).stretch_at(HOURS * 3600.0)
        peer = solve(p, rtol=rtol, n_cells=n_cells)
        d = np.abs(peer.stretch - fem) / fem
        worst[name] = (d.max(), peer)
        for h, a, b, e in zip(HOURS, peer.stretch, fem, d):
            print(f"| {name} | {h:g} | {a:.7f} | {b:.7f} | {e:.2e} |")
    print()
    print("| preset | max rel. difference | peer wall s | nfev | njev | nlu | equilibrium root |")
    print("|---|---|---|---|---|---|---|")
    for name, (e, r) in worst.items():
        print(f"| {name} | {e:.2e} | {r.wall_s:.2f} | {r.nfev} | {r.njev} | {r.nlu} | "
              f"{r.equilibrium_stretch:.5f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--cells", type=int, default=200)
    args = ap.parse_args(argv)
    compare(args.rtol, args.cells)


if __name__ == "__main__":
    main()
