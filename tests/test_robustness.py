"""Classes of hostile input (docs/robustness.md, "Classes of failure"): for each class its
example and at least one other case, answered by one sentence and the documented exit
status, before any computation where the input is bad, and by a give-up (exit 3, outputs
kept) where a run cannot progress."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import one_sentence, run_cli

import gelswell
from gelswell.errors import OutputError, ParameterError


# ---- accepted values that crash: refused with the key and the allowed range ----
@pytest.mark.parametrize("argv, words", [
    (["equilibrium", "--set", "material.beta=250"], "material.beta = 250.0 is not allowed: it "
                                                    "must lie in [0, 20]"),
    (["run", "--solver", "fd", "--set", "geometry.a=1e-300"], "the time unit a^2/D = 0.0 s"),
    (["run", "--solver", "fd", "--set", "numerics.max_step_ratio=1e-300"],
     "must lie in [1e-6, 10]"),
    (["run", "--solver", "fd", "--set", "numerics.n_profiles=100000"], "at most 1000"),
])
def test_values_that_crashed_are_refused(argv, words, capsys, tmp_path):
    rc, _, err = run_cli(argv + ["--out", tmp_path / "o"] if argv[0] == "run" else argv, capsys)
    assert rc == 2 and words in one_sentence(err)
    assert not (tmp_path / "o").exists()


# ---- runs that end wrong or never end ----
@pytest.mark.parametrize("key", ["numerics.snes_atol=1e10", "numerics.snes_rtol=0.5"])
def test_tolerances_that_accept_no_solution_are_refused(key, capsys, tmp_path):
    """snes_atol = 1e10 used to end 'complete' at the initial stretch 1.0066 (root 3.1886)."""
    rc, _, err = run_cli(["run", "--hours", "1e9", "--set", key, "--out", tmp_path / "o"],
                         capsys)
    assert rc == 2 and "would end complete and wrong" in one_sentence(err)


@pytest.mark.slow
def test_a_crawling_run_gives_up(capsys, tmp_path):
    """material.J0 = 1.0001 used to run for ever, every step halved once and then accepted
    (tau advancing by 1.5e-13 per step); it now gives up after 100 such steps in a row:
    exit 3, one sentence, the outputs kept (7 s here)."""
    out = tmp_path / "o"
    rc, _, err = run_cli(["run", "--set", "material.J0=1.0001", "--no-fields", "--out", out],
                         capsys)
    assert rc == 3 and "100 steps in a row each needed a halving" in one_sentence(err)
    res = gelswell.SwellingResult.load(out)
    assert not res.complete and res.tau.size > 100


class _FakeClock:
    """A wall clock that advances 10 s per reading."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        self.t += 10.0
        return self.t


def test_a_stalled_run_gives_up_within_a_minute(monkeypatch, tmp_path):
    """A mesh run (J0 = 10 on the 9k-dof axisymmetric sphere) crept on accepted steps of
    1e-15 h, alternately halved and doubled, for minutes: the crawl rule never fired. A run
    now gives up once 40 s of wall time (or 3 times its slowest step attempt, if longer) and
    4 completed step attempts pass without its time growing by 1e-3 of itself: here with a
    clock that runs 10 s per reading, on the crawling J0 = 1.0001 (exit 3, outputs kept)."""
    from gelswell import stepping
    from gelswell.errors import SolverFailure
    monkeypatch.setattr(stepping, "clock", _FakeClock())
    p = gelswell.preset("free").with_values({"material.J0": 1.0001})
    with pytest.raises(SolverFailure, match="s of wall time and [0-9]+ step attempts: the "
                       "run has stalled") as exc:
        gelswell.simulate(p, "fem", hours=1, out_dir=tmp_path / "o")
    assert str(exc.value).startswith("the run stopped at tau = ")
    assert "step halvings" not in str(exc.value)      # not a Newton failure
    res = gelswell.SwellingResult.load(tmp_path / "o")
    assert not res.complete and res.tau[0] == 0.0


def test_a_first_step_that_never_converges_stalls(monkeypatch):
    """The cube octant at J0 = 15 spent 5 minutes doubling a first step that never converged
    (time 0 counted as progress): a loop whose first step keeps failing now stalls after 40 s
    of wall time and 4 attempts too (a stepper that asks for a longer first step for ever,
    the merge limit lifted; the clock 10 s per reading)."""
    from gelswell import stepping
    from gelswell.errors import SolverFailure
    monkeypatch.setattr(stepping, "clock", _FakeClock())
    monkeypatch.setattr(stepping, "MAX_MERGES", 10**6)

    class Never:
        def solve_step(self, tau, step, theta, guess, first):
            return stepping.MERGE

    class Listener:
        def output(self, tau):
            pass

        def give_up(self, tau, dt, reason):
            return f"gave up at tau = {tau}: {reason}"

    sched = stepping.Schedule(tau_end=1.0, outputs=np.array([0.5, 1.0]), theta=0.5,
                              n_startup=2, max_cutbacks=8, first_step=1e-8, tol=1e-3)
    with pytest.raises(SolverFailure, match="gave up at tau = 0.0: .* the run has stalled"):
        stepping.march_adaptive(sched, Never(), Listener(), stepping.Counts())


@pytest.mark.parametrize("solver", ["fd", "fem"])
def test_a_run_that_progresses_does_not_stall(solver, monkeypatch):
    """The same clock (10 s per reading) on the paper's free gel: every step grows the time
    by more than 1e-3 of itself or reaches an output time, so the run completes."""
    from gelswell import stepping
    monkeypatch.setattr(stepping, "clock", _FakeClock())
    res = gelswell.simulate(gelswell.preset("free"), solver, hours=20)
    assert res.complete and res.final_stretch == pytest.approx(3.1876, abs=2e-3)


# ---- --resume silently ignored options ----
@pytest.mark.parametrize("extra, name", [(["--preset", "membrane-2.24MPa"], "--preset"),
                                         (["--no-fields"], "--no-fields"),
                                         (["--hours", "3"], "--hours")])
def test_resume_refuses_options_it_would_ignore(extra, name, capsys, tmp_path):
    rc, _, err = run_cli(["run", "--resume", tmp_path, *extra], capsys)
    assert rc == 2
    words = one_sentence(err)
    assert "--resume continues a run with its own parameters" in words and name in words


# ---- the Python API: a wrong argument is a gelswell error with one sentence ----
def test_the_api_refuses_a_wrong_argument():
    with pytest.raises(ParameterError, match=r"gelswell.preset\('free'\)"):
        gelswell.simulate("free", hours=0.5)
    with pytest.raises(ParameterError, match="takes a gelswell.Parameters"):
        gelswell.equilibrium_state(None)
    with pytest.raises(ParameterError, match="has no option 'n_point'"):
        gelswell.simulate(gelswell.preset("free"), solver="fd", n_point=50)
    with pytest.raises(OutputError, match="takes the folder of a run"):
        gelswell.SwellingResult.load(3)


# ---- output paths ----
@pytest.mark.parametrize("argv", [["run", "--out", ""], ["run", "--solver", "fd", "--out", " "],
                                  ["sweep", "--param", "material.chi0", "--values", "0.5",
                                   "--out", ""],
                                  ["paper", "--out", ""]])
def test_an_empty_output_folder_is_refused(argv, capsys):
    """--out '' used to be taken as no --out (and wrote into results/free)."""
    rc, _, err = run_cli(argv, capsys)
    assert rc == 2 and "--out '' is not allowed" in one_sentence(err)


# ---- files trusted without checking ----
@pytest.mark.parametrize("damage", ["truncate-history", "edit-summary", "remove-profiles"])
def test_a_damaged_sweep_case_is_computed_again(damage, capsys, tmp_path):
    """A truncated cases/*/history.csv used to be reused (sweep.csv: 1.266 instead of
    1.819, exit 0); case.json now vouches for its files by SHA-256."""
    argv = ["sweep", "--param", "material.chi0", "--values", "0.49,0.5", "--solver", "fd",
            "--hours", "1", "--set", "numerics.fd_points=40", "--out", tmp_path / "s"]
    assert run_cli(argv, capsys)[0] == 0
    first = (tmp_path / "s" / "sweep.csv").read_text()
    case = sorted((tmp_path / "s" / "cases").iterdir())[0]
    if damage == "truncate-history":
        f = case / "history.csv"
        f.write_text(f.read_text()[:1500])
    elif damage == "edit-summary":
        f = case / "summary.json"
        f.write_text(f.read_text().replace('"complete": true', '"complete": false'))
    else:
        (case / "profiles.npz").unlink()
    rc, out, _ = run_cli(argv, capsys)
    assert rc == 0 and "(1 reused from" in out
    assert (tmp_path / "s" / "sweep.csv").read_text() == first


# ---- two runs into one folder ----
def test_a_second_run_into_a_busy_folder_is_refused(capsys, tmp_path):
    """Two runs with the same --out used to both exit 0, fields.xdmf and fields.h5 from
    different runs; the second is now refused before it touches the folder, and the first
    ends with its own files."""
    import subprocess
    import sys
    import time
    out = tmp_path / "same"
    first = subprocess.Popen([sys.executable, "-m", "gelswell", "run", "--hours", "20",
                              "--set", "numerics.time_tol=1e-7", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(600):
            if (out / ".gelswell-lock").exists() or first.poll() is not None:
                break
            time.sleep(0.05)
        rc, _, err = run_cli(["run", "--hours", "1", "--out", out], capsys)
        assert rc == 2 and "is in use by another gelswell run" in one_sentence(err)
        assert first.wait(timeout=300) == 0
    finally:
        first.kill()
    res = gelswell.SwellingResult.load(out)
    assert res.complete and res.time_h[-1] == pytest.approx(20.0)
    assert not (out / ".gelswell-lock").exists()


def test_a_lock_left_by_a_killed_run_is_taken_over(capsys, tmp_path):
    import socket
    out = tmp_path / "o"
    out.mkdir()
    (out / ".gelswell-lock").write_text(f"{socket.gethostname()} 999999999\n")
    rc, _, _ = run_cli(["run", "--solver", "fd", "--hours", "0.5", "--out", out], capsys)
    assert rc == 0 and not (out / ".gelswell-lock").exists()


# ---- meshes that are not refused ----
MESHES = __import__("pathlib").Path(__file__).resolve().parent.parent / "meshes"


@pytest.mark.parametrize("mesh, shape", [("sphere-axisymmetric-coarse", "axisymmetric"),
                                         ("sphere-octant-coarse", "solid")])
def test_a_mesh_with_a_degenerate_cell_is_refused(mesh, shape, capsys, tmp_path):
    """A zero-area triangle (a zero-volume tetrahedron): one vertex of one cell repeated.
    It used to compute and end in exit 3 with advice on the time step."""
    lines = (MESHES / f"{mesh}.msh").read_text().splitlines()
    start = lines.index("$Elements")
    width = 4 if shape == "axisymmetric" else 5          # id and the cell's vertices
    for k in range(start + 2, len(lines)):
        f = lines[k].split()
        if len(f) == width and all(x.isdigit() for x in f) and k > start + 200:
            f[-1] = f[-2]
            lines[k] = " ".join(f)
            break
    bad = tmp_path / "bad.msh"
    bad.write_text("\n".join(lines) + "\n")
    rc, _, err = run_cli(["run", "--set", "material.J0=15", "--set", f"geometry.shape={shape}",
                          "--set", f"geometry.mesh={bad}", "--out", tmp_path / "o"], capsys)
    words = one_sentence(err)
    assert rc == 2 and "degenerate cell(s) of zero" in words


# ---- a stalled run looks alive; a SIGKILL before the first output lost the run ----
BEATING = """
import sys
import gelswell.driver as driver
driver.EVERY_S = 0.3
from gelswell.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _killed_when(tmp_path, args: list, ready, polls: int) -> str:
    """Run ``gelswell ARGS`` with its stderr in a log (progress lines every 0.3 s, BEATING),
    SIGKILL it once ``ready(log text)`` holds (polled every 0.05 s, at most ``polls``
    times), and return the log."""
    import signal
    import subprocess
    import sys
    import time

    from conftest import fresh_env
    log = open(tmp_path / "log", "w")
    proc = subprocess.Popen([sys.executable, "-c", BEATING, *args],
                            stdout=subprocess.DEVNULL, stderr=log, env=fresh_env())
    try:
        for _ in range(polls):
            if ready((tmp_path / "log").read_text()):
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
        log.close()
    return (tmp_path / "log").read_text()


def test_a_run_in_a_log_reports_and_keeps_its_history(tmp_path):
    """A run whose stderr is a file prints a progress line every EVERY_S (30 s; 0.3 s here)
    and writes its files as it goes: SIGKILLed before its first profile output time (a
    4000-step geometric grid), it keeps a history.csv and a summary that says how far it
    came."""
    out = tmp_path / "o"
    text = _killed_when(tmp_path, ["run", "--solver", "fd", "--hours", "20", "--set",
                                   "numerics.stepping=geometric", "--set",
                                   "numerics.n_steps=4000", "--out", str(out)],
                        lambda log: (out / "history.csv").exists()
                        and log.count("gelswell: fd free: t = ") >= 2, 300)
    assert text.count("gelswell: fd free: t = ") >= 2 and " h of 20 h, " in text
    res = gelswell.SwellingResult.load(out)
    assert not res.complete and "in progress at t = " in res.message
    assert res.tau.size > 2


# ---- signals in bursts ----
@pytest.mark.slow
@pytest.mark.parametrize("solver, sig, status", [("fem", "SIGTERM", 143), ("fd", "SIGINT", 130)])
def test_a_burst_of_signals_stops_the_run_once(tmp_path, solver, sig, status):
    """Six signals 10 ms apart used to leave summary.json 'in progress' behind history.csv
    (the second signal cut the stop path short), and once a SystemError from a PETSc
    callback; now the first stops the run, the others are remembered only."""
    import signal
    import subprocess
    import sys
    import time

    from conftest import fresh_env
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "gelswell", "run", "--solver", solver,
                             "--hours", "20", "--set", "numerics.time_tol=1e-8",
                             "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=fresh_env())
    try:
        for _ in range(1200):
            if (out / "history.csv").exists():
                break
            time.sleep(0.05)
        time.sleep(0.3)
        for _ in range(6):
            proc.send_signal(getattr(signal, sig))
            time.sleep(0.01)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == status, err
    assert f"interrupted by {sig}" in one_sentence(err)
    res = gelswell.SwellingResult.load(out)
    assert not res.complete and res.message.startswith(f"interrupted by {sig} at t = ")
    assert f"t = {res.time_h[-1]:.6g} h" in res.message


# ---- meshio saw one field of five ----
@pytest.mark.slow
@pytest.mark.parametrize("extra, names", [
    ([], {"J", "stretch_r", "stretch_t", "mu_normalised", "sigma_r_Pa", "pore_pressure_Pa"}),
    (["--set", "material.J0=15", "--set", "geometry.shape=axisymmetric",
      "--set", "geometry.mesh=sphere-axisymmetric-coarse", "--set", "numerics.stepping=geometric",
      "--set", "numerics.n_steps=20"],
     {"J", "displacement", "mu_normalised", "pore_pressure_Pa", "surface_normal_stress_Pa"}),
    (["--set", "material.J0=15", "--set", "geometry.shape=solid",
      "--set", "geometry.mesh=sphere-octant-coarse", "--set", "numerics.stepping=geometric",
      "--set", "numerics.n_steps=20"],
     {"J", "displacement", "mu_normalised", "pore_pressure_Pa", "surface_normal_stress_Pa"}),
])
def test_meshio_reads_every_field_of_fields_xdmf(extra, names, capsys, tmp_path):
    """meshio's TimeSeriesReader returned one field of five for a mesh run (DOLFINx writes a
    collection per field) and could not read a 1-D run (PolyLine); fields.xdmf is now one
    temporal collection: every field at every output time, equal to the HDF5 data."""
    import h5py
    import meshio
    out = tmp_path / "o"
    rc, _, _ = run_cli(["run", "--hours", "0.5", "--out", out, *extra], capsys)
    assert rc == 0
    with meshio.xdmf.TimeSeriesReader(str(out / "fields.xdmf")) as reader:
        points, cells = reader.read_points_cells()
        assert reader.num_steps >= 12 and cells[0].type in ("line", "triangle", "tetra")
        times = []
        for k in range(reader.num_steps):
            t, data, _ = reader.read_data(k)
            times.append(t)
            assert names <= set(data)
        with h5py.File(out / "fields.h5") as f:
            key = sorted(f["Function/J"], key=lambda s: float(s.replace("_", ".")))[-1]
            np.testing.assert_array_equal(np.ravel(data["J"]), np.ravel(f["Function/J"][key]))
    assert times == sorted(times) and times[-1] == pytest.approx(0.5)
    # gelswell's own reader gives the same arrays, every field finite at every time
    fields = gelswell.read_fields(out)
    assert names <= set(fields.names) and np.allclose(fields.time_h, times, rtol=0, atol=0)
    for name in names:
        assert np.all(np.isfinite(fields.data[name]))
    for name, values in data.items():
        v = np.asarray(values)
        np.testing.assert_array_equal(fields.at(name), v[:, 0] if v.ndim == 2 and
                                      v.shape[1] == 1 else v)


def test_read_fields_refuses_what_is_not_a_run(tmp_path):
    with pytest.raises(OutputError, match="holds no fields.xdmf"):
        gelswell.read_fields(tmp_path)
    with pytest.raises(OutputError, match="takes the folder of a run"):
        gelswell.read_fields(None)
    (tmp_path / "fields.xdmf").write_text("<Xdmf><Domain></Xdmf>")
    with pytest.raises(OutputError, match="cannot be read"):
        gelswell.read_fields(tmp_path)
    # DOLFINx's own layout, one temporal collection per field: meshio would keep the last
    series = "".join(f'<Grid Name="{n}" GridType="Collection" CollectionType="Temporal"/>'
                     for n in ("J", "displacement"))
    (tmp_path / "fields.xdmf").write_text(f"<Xdmf><Domain>{series}</Domain></Xdmf>")
    with pytest.raises(OutputError, match="one time series per field"):
        gelswell.read_fields(tmp_path)


# ---- other shapes described as the sphere ----
@pytest.mark.slow
def test_a_held_mesh_has_no_sphere_equilibrium(capsys, tmp_path):
    """A mesh held on part of its boundary (here the finite cylinder's held_z end face) used
    to be summarised with the free sphere's equilibrium stretch 3.1886, no word said; its
    equilibrium_stretch is now null, with the reason under warnings."""
    import json
    out = tmp_path / "o"
    rc, _, _ = run_cli(["run", "--set", "material.J0=15", "--set",
                        "geometry.shape=axisymmetric", "--set",
                        "geometry.mesh=cylinder-axisymmetric", "--hours", "0.02", "--quiet",
                        "--no-fields", "--out", out], capsys)
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["equilibrium_stretch"] is None
    assert any("holds part of its boundary (held_z)" in w for w in s["warnings"])
    assert "its last stretch instead" in s["time_to_fraction_definition"]


@pytest.mark.slow
def test_a_run_stuck_on_its_first_step_still_reports(tmp_path):
    """The progress line of a run in a log comes every EVERY_S (0.3 s here) whether or not a
    step completes: the near-dry 2.24 MPa bead on the coarse octant to 0.3 h, whose first
    step (capped at 1e-2 of so short a run) has no solution, reports while Newton works on
    it, 0 steps done."""
    text = _killed_when(tmp_path, ["run", "--preset", "membrane-2.24MPa", "--set",
                                   "geometry.shape=solid", "--set",
                                   "geometry.mesh=sphere-octant-coarse", "--hours", "0.3",
                                   "--no-fields", "--out", str(tmp_path / "o")],
                        lambda log: log.count("working on the next step") >= 2, 1200)
    assert text.count("t = 0 h of 0.3 h, 0 steps") >= 2, text
    assert "working on the next step" in text


STALLING = """
import sys
import gelswell.stepping as stepping
stepping.STALL_S = 2.0
from gelswell.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("values", [
    # the probe: 8 cells, a 400000-step grid: no first step solves, merged from grid time to
    # grid time (0 steps in 200 s before)
    ["--set", "numerics.n_elements=8"],
    # a variant: the near-dry free gel's jump on a 6-cell mesh with a 1e-12 first step
    ["--set", "numerics.n_elements=6", "--set", "numerics.first_step=1e-12"],
])
def test_a_geometric_run_that_makes_no_step_stops_as_stalled(tmp_path, values):
    """Geometric steps have a stall rule too (STALL_S of wall time, 2 s here, without an
    accepted step): exit 3, one sentence, the outputs kept."""
    import subprocess
    import sys

    from conftest import fresh_env
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-c", STALLING, "run", "--preset", "free", "--set",
                           "numerics.stepping=geometric", "--set", "numerics.n_steps=400000",
                           *values, "--out", str(out), "--quiet"],
                          capture_output=True, text=True, env=fresh_env(), timeout=300)
    assert proc.returncode == 3, proc.stderr
    words = one_sentence(proc.stderr)
    assert "no step was accepted over" in words and "the run has stalled" in words
    res = gelswell.SwellingResult.load(out)
    assert not res.complete


@pytest.mark.parametrize("factor", [1000.0, 1e-3])
def test_a_mesh_in_other_units_is_refused(tmp_path, capsys, factor):
    """A mesh is drawn in units of geometry.a: the committed sphere scaled to millimetres (its
    bath at 1000) failed in Newton at t = 0 with advice about time steps; it, and the same in
    micrometres' inverse, are refused before computing, with the factor to rescale by."""
    from pathlib import Path

    import meshio
    m = meshio.read(str(Path(__file__).resolve().parent.parent / "meshes"
                        / "sphere-axisymmetric-coarse.msh"))
    m.points = m.points * factor
    path = tmp_path / "scaled.msh"
    meshio.write(str(path), m, file_format="gmsh22")
    rc, _, err = run_cli(["run", "--preset", "free", "--set", "material.J0=15", "--set",
                          "geometry.shape=axisymmetric", "--set", f"geometry.mesh={path}",
                          "--out", str(tmp_path / "o")], capsys)
    words = one_sentence(err)
    assert rc == 2 and "drawn in units of geometry.a" in words and f"{factor:.4g}" in words


class _SignalOnAppend(list):
    """A series that receives SIGTERM while a value is appended to it."""

    def append(self, value):
        import os
        import signal
        os.kill(os.getpid(), signal.SIGTERM)
        super().append(value)


@pytest.mark.parametrize("where", ["uptake", "stretch_axis"])
def test_a_signal_inside_the_recorder_leaves_its_series_whole(where):
    """A SIGTERM that lands while the recorder appends a time level (the probe's IndexError
    in stability.windows: series of unequal lengths) is deferred to the row's end: every
    series has the row, then RunInterrupted.  ``stretch_axis``: a series of the extra ones."""
    from gelswell import signals
    from gelswell.errors import RunInterrupted
    from gelswell.geometry.radial import shape_of
    from gelswell.model.presets import preset
    from gelswell.results.recorder import RunRecorder
    p = preset("free")
    rec = RunRecorder(p, "fem", 1.0, 3.19, shape_of(p))
    extra = {"stretch_axis": 1.0}
    rec.record(0.0, 1.0066, 1.02, 0.0, 0.0, extra=extra)
    rec.hist[where] = _SignalOnAppend(rec.hist[where])
    restore = signals.install()
    try:
        with pytest.raises(RunInterrupted):
            rec.record(1.0, 1.5, 5.0, 0.3, 0.3, extra=extra)
    finally:
        restore()
    assert len({len(v) for v in rec.hist.values()}) == 1
    assert rec.values("tau") == [0.0, 1.0]
