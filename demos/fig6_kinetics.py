"""Fig. 6 of the paper: swelling kinetics of free and membrane-constrained hydrogel spheres.

Run as::

    .venv/bin/python demos/fig6_kinetics.py [outdir]      # default outdir: results/fig6_demo

It solves the paper's three cases with the FEniCSx solver through the Python API, compares the
surface stretch with the exact equilibrium root, fits the early-time power law
``lambda - 1 ~ t^k`` and draws the three panels of Fig. 6 (PNG and PDF).
"""
import argparse
from pathlib import Path

import gelswell
from gelswell.model import equilibrium
from gelswell.model.presets import PAPER_CASES
from gelswell.studies.paper.kinetics import fig6
from gelswell.studies.paper.table import power_law_fit

parser = argparse.ArgumentParser(description="Fig. 6 of the paper through the Python API.")
parser.add_argument("outdir", nargs="?", default=str(Path("results") / "fig6_demo"),
                    help="output folder (default results/fig6_demo)")
out = Path(parser.parse_args().outdir)
out.mkdir(parents=True, exist_ok=True)

# %% The three cases
# The paper's cases are presets: a free gel, and gels inside membranes of shear modulus
# G_m = 1.14 MPa and 2.24 MPa.  Each preset holds the material, geometry, membrane and numerics.
results = {}
for name in PAPER_CASES:
    params = gelswell.preset(name)

    # %% Final state
    # The final state is homogeneous; its stretch is the root of one scalar equation
    # (docs/model.md section 6).  It is the target of the transient run's late-time limit.
    state = equilibrium.solve(params)

    # %% Transient run
    # Solve the mixed (u, mu) problem with the FEM solver to 20 h.  Times use the paper's time
    # scale t = tau a^2 / D(J_inf) (docs/model.md section 7), the default of the presets.
    res = gelswell.simulate(params, solver="fem", hours=20, progress=True)
    results[name] = res

    # %% Early-time power law
    # Fit log(lambda - 1) against log(t) over the early window (past the start-up shift, up
    # to 30 % of the equilibrium strain); the paper finds exponents close to 0.5.
    fit = power_law_fit(res)
    t95 = res.time_to_fraction(0.95) / 3600.0
    print(f"{name:>17}: stretch at 20 h {res.final_stretch:.4f}, equilibrium "
          f"{state.stretch:.4f}; 95 % of the change after {t95:.2f} h; "
          f"early exponent {fit['exponent']:.3f} ({fit['t_start_h']:.2g}-{fit['t_end_h']:.2g} h); "
          f"surface stress at 20 h {res.surface_stress_Pa[-1] / 1e6:.3f} MPa")

# %% Figure
# (a) surface stretch with the equilibrium roots dashed, (b) surface total radial stress
# (negative: compressive), (c) strain against time, log-log, with the fitted power laws.
paths = fig6(results, out)
print("written:", ", ".join(str(p) for p in paths))
