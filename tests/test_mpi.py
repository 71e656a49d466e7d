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


@pytest.mark.mpi
@pytest.mark.skipif(MPI.COMM_WORLD.size < 2, reason="needs mpirun -n 2")
def test_fit_under_mpi_is_refused_in_one_sentence(tmp_path_factory, capsys):
    """``mpirun -n 2 gelswell fit ...`` crashed on rank 1 (simulate returns None there); it is
    refused on every rank before any run, exit 2, one sentence from rank 0."""
    from pathlib import Path

    from gelswell.cli import main
    world = MPI.COMM_WORLD
    out = world.bcast(str(tmp_path_factory.mktemp("fit")) if world.rank == 0 else None)
    data = Path(__file__).resolve().parent.parent / "demos" / "data" / "free.csv"
    rc = main(["fit", str(data), "--fit", "material.chi0", "--out", str(Path(out) / "f")])
    err = capsys.readouterr().err
    assert rc == 2
    if world.rank == 0:
        assert "runs serially" in err and err.count("\n") == 1
    assert not (Path(out) / "f" / "fit.json").exists()
