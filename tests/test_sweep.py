"""Parameter sweeps (gelswell.studies.sweep): parallel runs give the same sweep.csv, the cache
survives a killed run, failures are rows, transient final values equal the exact roots, and bad
input is refused before anything runs.  The paper's Fig. 7 on top of them: tests/test_fig7.py."""
from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli
from mpi4py import MPI

import gelswell.fem.solver  # noqa: F401  (PETSc initialised on every rank, collectively)
from gelswell.errors import ParameterError
from gelswell.model.presets import preset
from gelswell.studies import sweep

KEY = "membrane.G_m"
GM = [1e5, 1e6, 3e6, 1e7]
#: cheap transient runs (the geometric grid to 200 h with 60 steps instead of 240)
FAST = {"numerics.stepping": "geometric", "numerics.n_steps": 60}


def membrane(**values):
    return preset("membrane-2.24MPa").with_values({**FAST, **values})


def finished_cases(cases: Path) -> dict[str, int]:
    """Finished case folders (not the hidden temporary ones) -> mtime of their summary."""
    return {d.name: (d / "summary.json").stat().st_mtime_ns
            for d in cases.iterdir() if not d.name.startswith(".") and (d / "case.json").exists()}


# ----------------------------------------------------------- parallel modes ----
@pytest.mark.slow
def test_serial_and_jobs2_give_identical_csv(tmp_path):
    a = sweep.run_sweep(membrane(), KEY, GM, solver="fd", out=tmp_path / "serial",
                        comm=MPI.COMM_SELF)
    b = sweep.run_sweep(membrane(), KEY, GM, solver="fd", out=tmp_path / "jobs2", jobs=2,
                        comm=MPI.COMM_SELF, plots=False)
    assert a.ok and b.ok and a.computed == b.computed == len(GM)
    assert len({r["pid"] for r in b.rows}) == 2        # two processes really shared the cases
    csv_a = (tmp_path / "serial" / "sweep.csv").read_bytes()
    assert csv_a == (tmp_path / "jobs2" / "sweep.csv").read_bytes()
    rows = sweep.read_csv(tmp_path / "serial" / "sweep.csv")
    assert tuple(rows[0]) == sweep.csv_columns(KEY)
    assert [float(r[KEY]) for r in rows] == GM              # in the order of the values
    for r in rows:
        assert not Path(r["path"]).is_absolute()
        summ = json.loads((tmp_path / "serial" / r["path"] / "summary.json").read_text())
        assert float(r["final_stretch"]) == summ["final_stretch"]
        assert float(r["time_to_95pct_h"]) == summ["time_to_95pct_h"]
        # against the exact root (independent of the transient solver)
        assert abs(float(r["final_stretch"]) / float(r["equilibrium_stretch"]) - 1) < 1e-5
        assert r["status"] == "ok" and r["message"] == ""
    for name in ("sweep_kinetics", "sweep_final"):
        for ext in ("png", "pdf"):
            assert (tmp_path / "serial" / f"{name}.{ext}").stat().st_size > 1000
    info = json.loads((tmp_path / "jobs2" / "sweep.json").read_text())
    assert info["jobs"] == 2 and info["computed"] == len(GM)
    # a rerun loads every case and writes the same bytes
    c = sweep.run_sweep(membrane(), KEY, GM, solver="fd", out=tmp_path / "serial",
                        comm=MPI.COMM_SELF, plots=False)
    assert c.reused == len(GM) and c.computed == 0
    assert (tmp_path / "serial" / "sweep.csv").read_bytes() == csv_a


@pytest.mark.mpi
@pytest.mark.skipif(MPI.COMM_WORLD.size < 2, reason="needs mpirun -n 2")
def test_mpi_sweep_equals_serial(tmp_path_factory):
    world = MPI.COMM_WORLD
    root = world.rank == 0
    d = Path(world.bcast(str(tmp_path_factory.mktemp("sweep-mpi")) if root else None))
    if root:   # the serial reference: FEM (the main solver), every case on COMM_SELF
        serial = sweep.run_sweep(membrane(), KEY, GM[:3], solver="fem", out=d / "serial",
                                 comm=MPI.COMM_SELF, plots=False)
        assert serial.ok
    world.barrier()
    par = sweep.run_sweep(membrane(), KEY, GM[:3], solver="fem", out=d / "mpi", comm=world)
    assert par.ok and len(par.rows) == 3            # every rank gets the rows
    if root:
        assert (d / "mpi" / "sweep.csv").read_bytes() == (d / "serial" / "sweep.csv").read_bytes()
        assert len({r["pid"] for r in par.rows}) == world.size
        assert (d / "mpi" / "sweep_final.png").exists()
    with pytest.raises(ParameterError, match="cannot be combined"):
        sweep.run_sweep(membrane(), KEY, GM[:2], solver="fd", out=d / "no", comm=world, jobs=2)


# -------------------------------------------------------------------- cache ----
@pytest.mark.slow
def test_killed_sweep_restarts_without_recomputing(tmp_path):
    out = tmp_path / "killed"
    values = [1e5, 2e5, 5e5, 1e6, 2e6, 5e6]
    steps = 120
    cmd = [sys.executable, "-m", "gelswell.cli", "sweep", "--preset", "membrane-2.24MPa",
           "--param", KEY, "--values", ",".join(f"{v:g}" for v in values), "--solver", "fd",
           "--set", "numerics.stepping=geometric", "--set", f"numerics.n_steps={steps}",
           "--out", str(out), "--no-plots", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "cases").is_dir() and finished_cases(out / "cases"):
                break
            time.sleep(0.02)
        proc.kill()                                   # SIGKILL: no clean-up at all
    finally:
        proc.wait()
    done = finished_cases(out / "cases")
    assert 1 <= len(done) < len(values), "the sweep was not killed in the middle"
    assert not (out / "sweep.csv").exists()
    base = preset("membrane-2.24MPa").with_values({"numerics.stepping": "geometric",
                                                   "numerics.n_steps": steps})
    s = sweep.run_sweep(base, KEY, values, solver="fd", out=out, comm=MPI.COMM_SELF,
                        plots=False)
    assert s.ok
    assert s.reused == len(done) and s.computed == len(values) - len(done)
    after = finished_cases(out / "cases")
    assert len(after) == len(values)
    for name, mtime in done.items():                 # the finished ones were not rewritten
        assert after[name] == mtime
    reused_paths = {Path(r["path"]).name for r in s.rows if r["reused"]}
    assert reused_paths == set(done)
    assert not list((out / "cases").glob(".tmp-*"))  # the killed run's half case is gone
    first = (out / "sweep.csv").read_bytes()
    again = sweep.run_sweep(base, KEY, values, solver="fd", out=out, comm=MPI.COMM_SELF,
                            plots=False)
    assert again.reused == len(values) and (out / "sweep.csv").read_bytes() == first


# ----------------------------------------------------------------- failures ----
@pytest.mark.slow
def test_failed_case_is_a_row_and_the_others_finish(tmp_path, capsys):
    out = tmp_path / "fail"
    # one Newton iteration per step cannot converge: a real SolverFailure in case 1
    rc, stdout, err = run_cli(["sweep", "--preset", "membrane-2.24MPa", "--param",
                               "numerics.snes_max_it", "--values", "30,1,20", "--solver", "fd",
                               "--set", "numerics.stepping=geometric", "--set",
                               "numerics.n_steps=60", "--set", "numerics.max_cutbacks=1",
                               "--out", str(out), "--quiet", "--no-plots"], capsys)
    assert rc == 3
    assert "1 of 3 cases failed" in err and "Traceback" not in err
    rows = sweep.read_csv(out / "sweep.csv")
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "did not converge" in rows[1]["message"] and rows[1]["final_stretch"] == ""
    assert (out / rows[1]["path"] / "history.csv").exists()     # the partial result is kept
    assert rows[1]["path"].endswith(".failed")
    for r in (rows[0], rows[2]):
        assert abs(float(r["final_stretch"]) / float(r["equilibrium_stretch"]) - 1) < 1e-5
    # a value the solver refuses (ParameterError inside the case) and a short run
    s = sweep.run_sweep(membrane(), "numerics.first_step", [1e-8, 1e4], solver="fd",
                        tau_end=10.0, comm=MPI.COMM_SELF)
    assert [r["status"] for r in s.rows] == ["ok", "failed"]
    assert "first_step" in s.rows[1]["message"]
    short = sweep.run_sweep(membrane(), KEY, [1e6], solver="fd", hours=2.0, comm=MPI.COMM_SELF)
    assert short.ok and "not at equilibrium" in short.rows[0]["message"]
    assert short.rows[0]["time_to_95pct_h"] is None        # not reached in 2 h


# ------------------------------------------------------ transient vs roots ----
@pytest.mark.slow
def test_transient_final_values_equal_the_roots(tmp_path):
    G = [1e3, 1e5, 1e7]       # nearly free to stiff; default end time (200 h)
    fem = sweep.run_sweep(preset("membrane-2.24MPa"), KEY, G, solver="fem",
                          out=tmp_path / "fem", comm=MPI.COMM_SELF, plots=False)
    eq = sweep.run_sweep(preset("membrane-2.24MPa"), KEY, G, solver="equilibrium",
                         out=tmp_path / "eq", comm=MPI.COMM_SELF)
    assert fem.ok and eq.ok
    lam, lam_eq = fem.column("final_stretch"), eq.column("final_stretch")
    sig, sig_eq = fem.column("final_surface_stress_Pa"), eq.column("final_surface_stress_Pa")
    assert np.max(np.abs(lam / lam_eq - 1)) < 1e-4
    assert np.max(np.abs(sig / sig_eq - 1)) < 1e-4
    assert all(r["message"] == "" for r in fem.rows)
    assert np.all(np.isfinite(fem.column("time_to_90pct_h")))
    assert np.all(np.isnan(eq.column("time_to_90pct_h")))
    assert (tmp_path / "eq" / "sweep_final.png").exists()
    assert not (tmp_path / "eq" / "sweep_kinetics.png").exists()


# ---------------------------------------------------------------- bad input ----
BAD = [
    (["--preset", "membrane-2.24MPa", "--param", "membrane.nope", "--values", "1,2"], "nope"),
    (["--preset", "membrane-2.24MPa", "--param", KEY, "--values", "1e6,abc"], "abc"),
    (["--preset", "membrane-2.24MPa", "--param", KEY, "--values", "1e6,-1e6"], "positive"),
    (["--preset", "membrane-2.24MPa", "--param", KEY, "--logspace", "0,1e7,5"], "positive"),
    (["--preset", "membrane-2.24MPa", "--param", KEY, "--logspace", "1e6,1e7,1"], "at least 2"),
    (["--preset", "membrane-2.24MPa", "--param", KEY, "--logspace", "1e6,1e7"], "LO,HI,N"),
    (["--preset", "free", "--param", KEY, "--values", "1e6,2e6"], "membrane.law"),
    (["--preset", "free", "--param", "numerics.n_steps", "--values", "10.5"], "integer"),
    (["--preset", "free", "--param", "material.chi0", "--values", "0.5", "--jobs", "0"], "jobs"),
    (["--preset", "free", "--param", "material.chi0", "--values", "0.5", "--hours", "-5"],
     "positive"),
    (["--preset", "free", "--param", "material.chi0", "--values", "0.5", "--solver", "x"],
     "solver"),
    (["--preset", "free", "--values", "0.5"], "--param"),
]


@pytest.mark.parametrize("argv,word", BAD, ids=[w for _, w in BAD])
def test_bad_input_exits_2_with_one_sentence_and_writes_nothing(argv, word, tmp_path, capsys):
    out = tmp_path / "never"
    rc, stdout, err = run_cli(["sweep", *argv, "--out", str(out)], capsys)
    assert rc == 2, (rc, err)
    assert "Traceback" not in err and err.count("\n") == 1 and err.strip().endswith(".")
    assert not re.search(r"[.!?]\s+[A-Z]", err.strip()), err
    assert word in err
    assert not out.exists()
