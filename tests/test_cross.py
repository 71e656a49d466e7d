"""Cross-verification: the FEM mixed (u, mu) solver against the FD reduced J-form solver."""
from __future__ import annotations

import numpy as np
import pytest

from gelswell.api import simulate
from gelswell.model import equilibrium
from gelswell.model.presets import PAPER_CASES, preset

HOURS = np.array([0.5, 1, 2, 5, 10, 15])


@pytest.fixture(scope="module", params=PAPER_CASES)
def pair(request):
    p = preset(request.param)
    return p, simulate(p, solver="fem", hours=15), simulate(p, solver="fd", hours=15)


def test_fem_and_fd_agree_at_default_settings(pair):
    p, fem, fd = pair
    a = fem.stretch_at(HOURS * 3600)
    b = fd.stretch_at(HOURS * 3600)
    rel = np.abs(a - b) / b
    assert rel.max() < 2e-3, rel
    # not a trivially flat comparison: the stretch changes a lot over these times
    assert b[-1] - b[0] > 0.1


def test_both_conserve_water_and_share_the_equilibrium(pair):
    p, fem, fd = pair
    for res in (fem, fd):
        assert abs(res.water_uptake[-1] - res.flux_integral[-1]) / res.water_uptake[-1] < 1e-3
        assert res.equilibrium_stretch == equilibrium.solve(p).stretch
    assert fem.time_scale == fd.time_scale == "paper"
    assert np.isclose(fem.seconds_per_tau, fd.seconds_per_tau, rtol=1e-14)


#: the other shapes (docs/model.md section 11): preset and overrides
SHAPE_CASES = {
    "cylinder-free": ("free", {"geometry.shape": "cylinder"}),
    "cylinder-paper": ("membrane-2.24MPa", {"geometry.shape": "cylinder"}),
    "cylinder-thin-shell": ("membrane-2.24MPa", {"geometry.shape": "cylinder",
                                                 "membrane.law": "thin-shell"}),
    "sphere-thin-shell": ("membrane-2.24MPa", {"membrane.law": "thin-shell"}),
    "slab-free": ("free", {"geometry.shape": "slab"}),
}


@pytest.mark.parametrize("name", SHAPE_CASES)
def test_fem_and_fd_agree_for_the_other_shapes(name):
    """Measured (benchmarks/bench_fd_shapes.py --fem): 5.4e-5, 6.9e-5, 8.6e-5."""
    base, values = SHAPE_CASES[name]
    p = preset(base).with_values(values)
    fem, fd = simulate(p, solver="fem", hours=15), simulate(p, solver="fd", hours=15)
    a, b = fem.stretch_at(HOURS * 3600), fd.stretch_at(HOURS * 3600)
    rel = np.abs(a - b) / b
    assert rel.max() < 5e-4, rel
    assert b[-1] - b[0] > 0.1
    assert fem.coord_name == fd.coord_name and set(fem.profiles) == set(fd.profiles)
    for k in ("J", "pore_pressure_Pa"):
        x = np.interp(0.5, fem.rho, fem.profiles[k][-1])
        assert x == pytest.approx(np.interp(0.5, fd.rho, fd.profiles[k][-1]), rel=2e-3), k
