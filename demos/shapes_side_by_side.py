"""The paper's gel as a sphere, a long fibre and a bonded layer, side by side.

Run as::

    .venv/bin/python demos/shapes_side_by_side.py [outdir]    # default results/shapes

Each shape has the same dry size (radius or thickness 2 mm) and material; time is physical
(t = tau a^2 / D0, one permeability law for all shapes: ``numerics.time_scale=physical``), so
the curves are comparable.  It draws ``shapes.png``: (a) outward stretch of the bath face
against time, free sphere, fibre and layer, and the fibre in the 2.24 MPa membrane under both
membrane laws; (b) the volume ratio; and prints the final states (stretch, J, and the
stress that the substrate holds in the layer).
"""
import sys
from pathlib import Path

import gelswell
from gelswell.studies.plotting import pyplot, save

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results") / "shapes"
out.mkdir(parents=True, exist_ok=True)
HOURS = 2e4             # physical time: the free layer needs about 1e4 h of it
PHYSICAL = {"numerics.time_scale": "physical"}

CASES = {
    "sphere": ("free", {"geometry.shape": "sphere"}),
    "fibre": ("free", {"geometry.shape": "cylinder"}),
    "layer": ("free", {"geometry.shape": "slab"}),
    "coated fibre (paper law)": ("membrane-2.24MPa", {"geometry.shape": "cylinder"}),
    "coated fibre (thin-shell)": ("membrane-2.24MPa", {"geometry.shape": "cylinder",
                                                       "membrane.law": "thin-shell"}),
}

results, finals = {}, {}
for label, (name, values) in CASES.items():
    p = gelswell.preset(name).with_values({**values, **PHYSICAL}, name=label)
    finals[label] = gelswell.equilibrium_state(p)
    results[label] = gelswell.simulate(p, hours=HOURS)

for label, st in finals.items():
    held = f", held stress {st.held_stress_Pa / 1e6:.3f} MPa" if st.shape != "sphere" else ""
    print(f"{label:>27}: final stretch {st.stretch:.4f} (at {HOURS:g} h "
          f"{results[label].final_stretch:.4f}), J {st.J:.3f}, surface stress "
          f"{st.surface_stress_Pa / 1e6:.3f} MPa{held}")

plt = pyplot()
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
for label, res in results.items():
    style = "--" if "coated" in label else "-"
    line, = ax1.semilogx(res.time_h[1:], res.series["stretch"][1:], style, label=label)
    ax1.axhline(finals[label].stretch, color=line.get_color(), lw=0.6, ls=":")
    ax2.semilogx(res.time_h[1:], res.series["mean_swelling_ratio"][1:], style, label=label)
    ax2.axhline(finals[label].J, color=line.get_color(), lw=0.6, ls=":")
ax1.set(xlabel="t (h), physical time scale", ylabel="outward stretch of the bath face",
        title="(a) stretch (r/R; h/H for the layer)")
ax2.set(xlabel="t (h), physical time scale", ylabel="V / V_dry",
        title="(b) volume ratio (dotted: exact final states)")
ax1.legend(loc="upper left")
paths = save(fig, out, "shapes", tight=False)
print("written:", ", ".join(str(x) for x in paths))
