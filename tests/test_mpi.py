"""Serial and parallel runs agree (run by `make test` under mpirun -n 2)."""
from __future__ import annotations

import numpy as np
import pytest
from mpi4py import MPI

from gelswell.fem.solver import solve
from gelswell.model.presets import preset


@pytest.mark.mpi
@pytest.mark.skipif(MPI.COMM_WORLD.size < 2, reason="needs mpirun -n 2")
@pytest.mark.parametrize("name", ["free", "membrane-2.24MPa"])
def test_parallel_equals_serial(name, tmp_path_factory):
    params = preset(name).with_values({"numerics.stepping": "geometric", "numerics.n_steps": 80})
    world = MPI.COMM_WORLD
    serial = solve(params, 3.0, seconds_per_tau=1.0, comm=MPI.COMM_SELF, xdmf=False)
    out = world.bcast(str(tmp_path_factory.mktemp("par")) if world.rank == 0 else None)
    par = solve(params, 3.0, seconds_per_tau=1.0, comm=world, out_dir=out)
    if world.rank == 0:
        assert par.stats["mpi_size"] == world.size
        assert np.allclose(par.tau, serial.tau, rtol=1e-12, atol=0)
        rel = np.abs(par.stretch - serial.stretch) / serial.stretch
        assert rel.max() < 1e-8
        assert np.allclose(par.surface_stress_Pa, serial.surface_stress_Pa, rtol=1e-8, atol=1e-6)
        assert np.allclose(par.profiles["stretch_t"], serial.profiles["stretch_t"], rtol=1e-8)
        assert np.allclose(par.rho, serial.rho, rtol=0, atol=1e-14)
    else:
        assert par is None  # only rank 0 holds (and writes) the result
