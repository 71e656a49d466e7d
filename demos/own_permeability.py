"""Your own permeability law, from Python, on both solvers.

Run as::

    .venv/bin/python demos/own_permeability.py

A permeability law is an object of :class:`gelswell.model.laws.Permeability` whose call
gives ``D(J)/D0`` (docs/model.md section 4: the mobility is ``D0 (D(J)/D0) (J - 1) C^-1``).
Written with arithmetic, powers and ``laws.ops(J)`` (``exp``, ``ln``), one formula serves
the FEM solver (UFL: its Jacobian is UFL's derivative) and the FD solver (NumPy, complex
numbers too: its Jacobian is a complex step).  This one is exponential in the swelling,
after the strain-dependent permeabilities of Lai and Mow (Biorheology 17, 1980) and Holmes
and Mow (J. Biomech. 23, 1990), with the paper's start-up shift ``delta``:

    D(J)/D0 = (J - 1 + delta) / J  exp(k (J - 1)),   k = 0.1.

The demo registers it, runs the free gel and the 2.24 MPa membrane with both solvers to
20 h (physical time scale, ``numerics.time_tol = 1e-5``, 240 FEM cells, 480 FD cells), prints
the largest relative difference of their stretch histories at 0.1-20 h and, beside it, the
same gel with the paper's law (FEM): the final state is the same (it does not depend on the
permeability), the kinetics are not.

The command line finds a law by ``module:attribute`` (imported, a class made with no
arguments)::

    PYTHONPATH=demos .venv/bin/gelswell run --set material.permeability=own_permeability:HolmesMow
"""
import numpy as np

import gelswell
from gelswell.model import laws

HOURS = np.array([0.1, 0.2, 0.5, 1, 2, 5, 10, 20])


class HolmesMow(laws.Permeability):
    """D(J)/D0 = (J - 1 + delta) / J exp(k (J - 1))."""

    name = "holmes-mow"
    k = 0.1

    def __call__(self, J, c):
        return (J - 1 + c.delta) / J * laws.ops(J).exp(self.k * (J - 1))


def main() -> None:
    laws.register(HolmesMow())
    tight = {"numerics.time_tol": 1e-5, "numerics.time_scale": "physical"}
    print(f"{'case':<18} {'law':<11} {'stretch at 1 h':>15} {'at 20 h':>9} "
          f"{'equilibrium':>12} {'FEM - FD (0.1-20 h)':>20}")
    for case in ("free", "membrane-2.24MPa"):
        for law in ("holmes-mow", "paper"):
            base = gelswell.preset(case).with_values({"material.permeability": law, **tight})
            fem = gelswell.simulate(base.with_values({"numerics.n_elements": 240}),
                                    solver="fem", hours=20)
            a = fem.stretch_at(HOURS * 3600)
            diff = "-"                          # the paper's law: tests/test_cross.py
            if law != "paper":
                fd = gelswell.simulate(base.with_values({"numerics.fd_points": 480}),
                                       solver="fd", hours=20)
                b = fd.stretch_at(HOURS * 3600)
                diff = f"{float(np.max(np.abs(a - b) / b)):.2e}"
            print(f"{case:<18} {law:<11} {a[3]:>15.6f} {a[-1]:>9.6f} "
                  f"{fem.equilibrium_stretch:>12.6f} {diff:>20}")


if __name__ == "__main__":
    main()
