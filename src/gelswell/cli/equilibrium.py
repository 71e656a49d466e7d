"""``gelswell equilibrium`` and ``gelswell presets``: the exact final states."""
from __future__ import annotations

import json

from gelswell.cli.common import add_param_args, params_from_args, print_table
from gelswell.model import equilibrium, shapes
from gelswell.model.presets import PRESETS, preset


def cmd_equilibrium(args) -> int:
    params = params_from_args(args)
    st = equilibrium.solve(params)
    if args.json:
        d = st.as_dict()
        d["preset"] = params.name
        print(json.dumps(d, indent=2))
        return 0
    own = st.shape in shapes.SHAPES and shapes.SHAPES[st.shape].hollow
    kind = ("final state (not homogeneous: stresses at the bath face, J the gel's volume "
            "ratio)" if own and params.membrane.present else "final homogeneous state")
    print(f"{kind} of '{params.name}' ({params.geometry.shape}, membrane law: "
          f"{params.membrane.law})")
    print_table(state_rows(st))
    return 0


def state_rows(st):
    """Table rows (name, value, unit) of an EquilibriumState."""
    return [
        ("stretch", f"{st.stretch:.6f}", "-"),
        ("J", f"{st.J:.5f}", "-"),
        ("fluid fraction", f"{st.fluid_fraction:.5f}", "-"),
        ("surface radial stress", f"{st.surface_stress_Pa / 1e6:.5f}", "MPa"),
        ("pore pressure", f"{st.pore_pressure_Pa / 1e6:.5f}", "MPa"),
        ("osmotic pressure", f"{st.osmotic_pressure_Pa / 1e6:.5f}", "MPa"),
        ("D(J_inf)", f"{st.D_inf_m2_s:.4e}", "m^2/s"),
    ] + _held_rows(st) + [
        ("residual", f"{st.residual:.2e}", "kT"),
    ]


def _held_rows(st):
    """The stress in the directions a slab or a cylinder holds at its prepared stretch."""
    what = {"slab": "in-plane stress (substrate)", "cylinder": "axial stress (held)"}
    if st.shape not in what:
        return []
    return [(what[st.shape], f"{st.held_stress_Pa / 1e6:.5f}", "MPa")]


def cmd_presets(args) -> int:
    head = f"{'preset':<32} {'stretch':>9} {'J':>9} {'fluid':>7} {'sigma_r MPa':>12} " \
           f"{'p MPa':>9} {'D_inf m2/s':>11}"
    print(head)
    print("-" * len(head))
    for name in PRESETS:
        st = equilibrium.solve(preset(name))
        print(f"{name:<32} {st.stretch:9.5f} {st.J:9.4f} {st.fluid_fraction:7.4f} "
              f"{st.surface_stress_Pa / 1e6:12.5f} {st.pore_pressure_Pa / 1e6:9.5f} "
              f"{st.D_inf_m2_s:11.4e}")
    return 0


def add(sub) -> None:
    q = sub.add_parser("equilibrium", help="final homogeneous state (exact root)",
                       description="Print the final homogeneous state (docs/model.md section 6).")
    add_param_args(q)
    q.add_argument("--json", action="store_true", help="print JSON instead of a table")
    q.set_defaults(func=cmd_equilibrium)

    q = sub.add_parser("presets", help="final states of every preset",
                       description="Print the final state of every preset (a table).")
    q.set_defaults(func=cmd_presets)
