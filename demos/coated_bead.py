"""How much stress does a membrane buy?  A bead in a 3 MPa membrane, through the Python API.

Run as (serially or under MPI; the outputs are the same)::

    .venv/bin/python demos/coated_bead.py [outdir]              # default results/coated_bead
    mpirun -n 2 .venv/bin/python demos/coated_bead.py [outdir]

It takes the paper's 2.24 MPa case, stiffens the membrane to 3 MPa, runs the FEM solver to
20 h, and sets the transient result beside the exact final state: the stretch, the
compressive surface stress (the actuation stress) and the time to 95 % of the swelling.
"""
import sys
from pathlib import Path

import gelswell

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results") / "coated_bead"

# %% Parameters: a preset, one value changed (keys as in TOML files and --set)
params = gelswell.preset("membrane-2.24MPa").with_values({"membrane.G_m": 3e6},
                                                         name="membrane-3MPa")

# %% The exact final state (docs/model.md section 6)
final = gelswell.equilibrium_state(params)

# %% The transient run; under MPI every rank takes part, rank 0 gets the result
res = gelswell.simulate(params, solver="fem", hours=20, out_dir=out)

if res is not None:
    t95 = res.time_to_fraction(0.95) / 3600.0
    print(f"final stretch at 20 h {res.final_stretch:.8f} (equilibrium {final.stretch:.8f})")
    print(f"surface stress at 20 h {res.series['surface_stress_Pa'][-1] / 1e6:.6f} MPa "
          f"(equilibrium {final.surface_stress_Pa / 1e6:.6f} MPa)")
    print(f"95 % of the swelling after {t95:.3f} h; outputs in {out}/")
