"""FEM against FD: radial profiles of J, mu, sigma_r, sigma_t and p at every profile time.

    .venv/bin/python benchmarks/profiles_fem_fd.py [--presets free,membrane-2.24MPa] [--fd N]

For each preset (default settings, 20 h) the FEM and the FD solver run on the same time grid
(``numerics.n_steps``, ``numerics.first_step``), so their profile times coincide.  Printed:

* max over rho of |X_fem - X_fd| / max|X_fd| per field at every profile time (FD values are
  interpolated onto the FEM vertices by a monotone cubic in rho; FD's rho grid is its cell
  centres plus rho = 1);
* the FD reference has ``--fd`` points (default 800; the keyword ``n_points`` of
  :func:`gelswell.reduced.fd.solve`); its own convergence is shown by FD at N against FD at
  4N points (FD's own error, 4N interpolated onto the N-point grid);
* min sigma_r / max|sigma_r| at every profile time (free gel: >= 0 by equilibrium);
* the wall time of each solver run.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.interpolate import PchipInterpolator

import gelswell
from gelswell.model.presets import preset

FIELDS = ("J", "mu_normalised", "sigma_r_Pa", "sigma_t_Pa", "pore_pressure_Pa")
SHORT = ("J", "mu", "sigma_r", "sigma_t", "p")


def on_grid(res_from, rho_to):
    """Profiles of ``res_from`` interpolated onto ``rho_to`` (monotone cubic in rho)."""
    out = {}
    for f in FIELDS:
        Y = res_from.profiles[f]
        out[f] = np.array([PchipInterpolator(res_from.rho, y)(rho_to) for y in Y])
    return out


def compare(a, b, rho_b=None):
    """rows (t_h, per-field max|a - b| / max|b|) with b interpolated onto a's rho."""
    assert np.allclose(a.profile_tau, b.profile_tau, rtol=1e-12), (a.profile_tau, b.profile_tau)
    bi = on_grid(b, a.rho)
    rows = []
    for k, tau in enumerate(a.profile_tau):
        if tau == 0:
            continue
        t_h = tau * a.seconds_per_tau / 3600
        errs = []
        for f in FIELDS:
            ref = bi[f][k]
            errs.append(np.max(np.abs(a.profiles[f][k] - ref)) / np.max(np.abs(b.profiles[f][k])))
        rows.append((t_h, errs))
    return rows


def table(title, rows):
    print(f"\n{title}")
    print("| t (h) | " + " | ".join(SHORT) + " |")
    print("|---" * (len(SHORT) + 1) + "|")
    for t_h, errs in rows:
        print(f"| {t_h:.2e} | " + " | ".join(f"{e:.1e}" for e in errs) + " |")


def check(rows, t_min=1e-3):
    """(worst relative difference from t_min h on, from 0.1 h on)."""
    early = max((max(e) for t, e in rows if t >= t_min), default=np.nan)
    late = max((max(e) for t, e in rows if t >= 0.1), default=np.nan)
    return early, late


def timed(params, solver, **kw):
    t0 = time.perf_counter()
    res = gelswell.simulate(params, solver=solver, hours=20, **kw)
    return res, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", default="free,membrane-2.24MPa")
    ap.add_argument("--fd", type=int, default=800, help="points of the FD reference")
    ap.add_argument("--no-self-check", action="store_true",
                    help="skip FD at 4x the points (FD's own convergence)")
    args = ap.parse_args(argv)
    summary = []
    for name in args.presets.split(","):
        p = preset(name)
        fem, w_fem = timed(p, "fem")
        fd, w_fd = timed(p, "fd", n_points=args.fd)
        print(f"\n## {name}: FEM {p.numerics.n_elements} cells, FD {fd.stats['n_points']} points, "
              f"{p.numerics.n_steps} steps; wall FEM {w_fem:.2f} s, FD {w_fd:.2f} s")
        rows = compare(fem, fd)
        table(f"FEM vs FD-{args.fd} ({name}): max_rho |X_fem - X_fd| / max|X_fd|", rows)
        e1, e2 = check(rows)
        summary.append((name, f"FEM vs FD-{args.fd}", e1, e2))
        if not args.no_self_check:
            fd4, _ = timed(p, "fd", n_points=4 * args.fd)
            rows4 = compare(fd, fd4)
            table(f"FD-{args.fd} vs FD-{4 * args.fd} ({name})", rows4)
            e1, e2 = check(rows4)
            summary.append((name, f"FD-{args.fd} vs FD-{4 * args.fd}", e1, e2))
        print(f"\nmin sigma_r / max|sigma_r| ({name})")
        print("| t (h) | FEM | FD |")
        print("|---|---|---|")
        for k, tau in enumerate(fem.profile_tau):
            if tau == 0:
                continue
            s_fem, s_fd = fem.profiles["sigma_r_Pa"][k], fd.profiles["sigma_r_Pa"][k]
            print(f"| {tau * fem.seconds_per_tau / 3600:.2e} | "
                  f"{s_fem.min() / np.abs(s_fem).max():+.2e} | "
                  f"{s_fd.min() / np.abs(s_fd).max():+.2e} |")
        print(f"final stretch FEM {fem.final_stretch:.7f}  FD {fd.final_stretch:.7f}")
    print("\n| preset | pair | worst from 1e-3 h (need < 2e-2) | worst from 0.1 h (need < 2e-3) |")
    print("|---|---|---|---|")
    for name, pair, e1, e2 in summary:
        print(f"| {name} | {pair} | {e1:.2e} | {e2:.2e} |")


if __name__ == "__main__":
    main()
