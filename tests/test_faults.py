"""Fault injection: the CLI as a user runs it (a fresh process each), fed hostile input,
interrupted, killed, given a full disk or a file as its output folder, and under mpirun.

Every probe asserts the documented exit status (docs/robustness.md), one sentence on stderr
and no traceback, within a timeout (no hang), and that no file is corrupted or mixed with
the files of another run.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import fresh_env, gelswell_process, one_sentence, run_cli, run_process

from gelswell.model import equilibrium
from gelswell.model.presets import preset
from gelswell.results import read_history_csv

ROOT = Path(__file__).resolve().parent.parent
UNDER_MPI = int(os.environ.get("OMPI_COMM_WORLD_SIZE", "1")) > 1
pytestmark = pytest.mark.skipif(UNDER_MPI, reason="starts its own processes and mpirun")


gelswell = gelswell_process


def start(*args, env=None):
    return subprocess.Popen([sys.executable, "-m", "gelswell", *map(str, args)],
                            env=env or fresh_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def no_temporary_files(folder: Path) -> None:
    left = [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]
    assert not left, left


# ------------------------------------------------------------------ bad input, exit 2 ----
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("faults")
    (d / "a_file").write_text("x\n")
    (d / "latin1.toml").write_bytes(b"[material]\nchi0 = 0.5 # \xe9\xff\n")
    (d / "folder.toml").mkdir()
    (d / "data_folder").mkdir()
    return d


BAD_INPUT = {
    "equilibrium chi0=1000": (["equilibrium", "--set", "material.chi0=1000"],
                              "no equilibrium"),
    "equilibrium N=1e-40": (["equilibrium", "--set", "material.N=1e-40"], "no equilibrium"),
    "equilibrium N=1e40": (["equilibrium", "--set", "material.N=1e40"],
                           "cannot be resolved in double precision"),
    "n_steps=1": (["run", "--set", "numerics.stepping=geometric", "--set", "numerics.n_steps=1",
                   "--out", "{d}/o"], "n_steps"),
    "first_step=1e-300": (["run", "--set", "numerics.first_step=1e-300", "--out", "{d}/o"],
                          "first_step"),
    "first_step past the end": (["run", "--hours", "0.01", "--set", "numerics.first_step=1",
                                 "--out", "{d}/o"], "not shorter than the run"),
    "--hours inf": (["run", "--hours", "inf", "--out", "{d}/o"], "inf h"),
    "--hours -1": (["run", "--hours", "-1", "--out", "{d}/o"], "-1.0 h"),
    "TOML folder": (["equilibrium", "--config", "{d}/folder.toml"], "is a folder"),
    "TOML not UTF-8": (["equilibrium", "--config", "{d}/latin1.toml"], "UTF-8"),
    "--config ''": (["equilibrium", "--config", ""], "--config ''"),
    "--preset ''": (["equilibrium", "--preset", ""], "--preset ''"),
    "1_000": (["run", "--set", "numerics.stepping=geometric", "--set", "numerics.n_steps=1_000",
               "--out", "{d}/o"], "underscores"),
    "J0 above equilibrium": (["run", "--set", "material.J0=40", "--out", "{d}/o"],
                             "equilibrium swelling ratio"),
    "unknown permeability": (["run", "--set", "material.permeability=darcy", "--out",
                              "{d}/o"], "material.permeability = 'darcy'"),
    "permeability not importable": (["equilibrium", "--set",
                                     "material.permeability=nosuch:Law"], "cannot be imported"),
    "fd with n_elements": (["run", "--solver", "fd", "--set", "numerics.n_elements=40",
                            "--out", "{d}/o"], "numerics.fd_points"),
    "snes_type foo": (["run", "--hours", "0.1", "--out", "{d}/o", "-gelswell_snes_type", "foo"],
                      "-gelswell_snes_type foo"),
    "snes_monitr": (["run", "--hours", "0.1", "--out", "{d}/o", "-gelswell_snes_monitr"],
                    "-gelswell_snes_monitr is not used"),
    "fit data folder": (["fit", "{d}/data_folder", "--fit", "material.chi0", "--out", "{d}/f"],
                        "is a folder"),
    "run --out file": (["run", "--out", "{d}/a_file"], "not a folder"),
    "run fd --out file": (["run", "--solver", "fd", "--out", "{d}/a_file"], "not a folder"),
    "run --out /proc/x": (["run", "--out", "/proc/x"], "/proc/x"),
    "fit --out /proc/x": (["fit", str(ROOT / "demos/data/free.csv"), "--fit", "material.chi0",
                           "--out", "/proc/x"], "/proc/x"),
    "sweep --out file": (["sweep", "--param", "material.chi0", "--values", "0.5", "--out",
                          "{d}/a_file"], "not a folder"),
    "paper --out file": (["paper", "--quick", "--out", "{d}/a_file"], "not a folder"),
    "linear --out file": (["linear", "--initial-radius", "1", "--final-radius", "1.5", "--D",
                           "1e-9", "--out", "{d}/a_file"], "not a folder"),
}


#: the cases run as a process of their own (the others run ``gelswell.cli.main`` in this
#: process: the console script's body, the same exit status and stderr, without the second
#: or so a process takes to import dolfinx): PETSc's own options, and one of each command
IN_A_PROCESS = {"snes_type foo", "snes_monitr", "n_steps=1", "TOML not UTF-8",
                "run fd --out file", "fit data folder", "sweep --out file",
                "paper --out file", "linear --out file", "equilibrium N=1e40"}


@pytest.mark.parametrize("name", list(BAD_INPUT))
def test_bad_input_is_one_sentence_and_exit_2(name, files, capsys):
    args, words = BAD_INPUT[name]
    args = [a.replace("{d}", str(files)) for a in args]
    t0 = time.perf_counter()
    if name in IN_A_PROCESS:
        proc = gelswell(*args, timeout=60)
        rc, err = proc.returncode, proc.stderr
    else:
        rc, _, err = run_cli(args, capsys)
    line = one_sentence(err)
    assert rc == 2, err
    assert words in line, line
    assert time.perf_counter() - t0 < 30   # refused before computing


def test_unwritable_compiler_cache(tmp_path):
    proc = gelswell("run", "--hours", "0.1", "--out", tmp_path / "o",
                    env=fresh_env(XDG_CACHE_HOME="/proc"))
    assert proc.returncode == 2
    assert "compiler cache" in one_sentence(proc.stderr)


def test_broken_pipe_exits_quietly():
    p = start("equilibrium", "--json")
    p.stdout.close()                       # the reader is gone before the first line
    err = p.stderr.read()
    assert p.wait(timeout=60) == 141
    assert err == ""


@pytest.mark.slow
def test_no_progress_bar_into_a_log(tmp_path):
    proc = gelswell("run", "--solver", "fd", "--hours", "2", "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""               # stderr is a pipe, not a terminal: no bar


# ------------------------------------------------------------------------- MPI ----
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_mpi_file_as_out_ends_with_one_message(files):
    proc = gelswell("run", "--preset", "free", "--hours", "2", "--out", files / "a_file",
                    mpi=2, timeout=90)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("exists and is not a folder") == 1, proc.stderr


ONE_RANK_FAILS = """
import sys
from mpi4py import MPI
import gelswell.cli as cli
import gelswell.cli.equilibrium as command

def fails_on_rank_1(args):
    if MPI.COMM_WORLD.rank == 1:
        raise RuntimeError("a bug on rank 1")
    MPI.COMM_WORLD.barrier()     # rank 0 waits for rank 1, as in a run's collective calls
    return 0

add = command.add
def add_failing(sub):
    add(sub)
    sub.choices["equilibrium"].set_defaults(func=fails_on_rank_1)
command.add = add_failing
sys.exit(cli.main(["equilibrium", "--preset", "free"]))
"""


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
def test_mpi_an_exception_on_one_rank_ends_the_job(tmp_path):
    """An unexpected exception on one rank (a bug) ends the whole mpirun job with its
    traceback: the other rank, waiting for it in a collective call, hung for ever before."""
    script = tmp_path / "one_rank_fails.py"
    script.write_text(ONE_RANK_FAILS)
    proc = run_process([script], mpi=2, timeout=90)
    assert proc.returncode != 0
    assert "RuntimeError: a bug on rank 1" in proc.stderr, proc.stderr
    assert "rank 1 failed (above); ending the mpirun job." in proc.stderr, proc.stderr


# --------------------------------------------------------- interrupts and folders ----
def _other_run(folder: Path) -> None:
    """The files of another, complete run, and a file of the user's."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(
        {"complete": True, "parameters": {"name": "membrane-2.24MPa"}}))
    (folder / "history.csv").write_text("time_s\n1.0\n")
    (folder / "notes.txt").write_text("mine\n")


def _wait_for(path: Path, proc, timeout: float = 60) -> None:
    t0 = time.perf_counter()
    while not path.exists():
        assert proc.poll() is None, proc.stderr.read()
        assert time.perf_counter() - t0 < timeout
        time.sleep(0.05)


def _consistent(folder: Path) -> tuple[dict, dict]:
    s = json.loads((folder / "summary.json").read_text())
    h = read_history_csv(folder / "history.csv")
    assert s["parameters"]["name"] == "free"
    assert (folder / "notes.txt").read_text() == "mine\n"
    assert np.all(np.isfinite(h["stretch"])) and np.all(np.diff(h["tau"]) > 0)
    with np.load(folder / "profiles.npz") as z:
        assert "rho" in z.files
    no_temporary_files(folder)
    return s, h


LONG_RUN = ["run", "--quiet", "--set", "numerics.stepping=geometric", "--set",
            "numerics.n_steps=1200"]   # about 6 s


@pytest.mark.slow
@pytest.mark.parametrize("sig,status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_interrupt_keeps_history_and_summary(tmp_path, sig, status):
    out = tmp_path / "o"
    _other_run(out)
    p = start(*LONG_RUN, "--out", out)
    # at once after the first profile output time: early in the run on any machine (a pause
    # here let a fast machine, or a process starved by a parallel test, finish first)
    _wait_for(out / "checkpoint.npz", p)
    p.send_signal(sig)
    rc = p.wait(timeout=60)
    err = p.stderr.read()
    assert rc == status, err[-3000:]       # what the run said, if it ended otherwise
    one_sentence(err)
    s, h = _consistent(out)
    assert s["complete"] is False and sig.name in s["message"]
    assert s["tau_end"] == pytest.approx(h["tau"][-1], rel=1e-15)


#: the same with adaptive steps (the checkpoint holds the predictor's last states)
LONG_ADAPTIVE_RUN = ["run", "--quiet", "--set", "numerics.time_tol=1e-6"]   # about 5 s
#: the fd solver's runs (the same run driver and checkpoints): about 2 s each
LONG_FD_RUN = ["run", "--quiet", "--solver", "fd", "--set", "numerics.stepping=geometric",
               "--set", "numerics.n_steps=300"]
LONG_FD_ADAPTIVE_RUN = ["run", "--quiet", "--solver", "fd", "--preset", "membrane-1.14MPa",
                        "--set", "numerics.time_tol=1e-5"]


@pytest.mark.slow
@pytest.mark.parametrize("run", [LONG_RUN, LONG_ADAPTIVE_RUN, LONG_FD_RUN,
                                 LONG_FD_ADAPTIVE_RUN],
                         ids=["geometric", "adaptive", "fd-geometric", "fd-adaptive"])
def test_sigkill_then_resume_gives_the_uninterrupted_history(tmp_path, run):
    ref, out = tmp_path / "ref", tmp_path / "o"
    p = start(*run, "--out", out)
    _wait_for(out / "checkpoint.npz", p)     # the first profile output time: early
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    assert gelswell(*run, "--out", ref).returncode == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] is False                 # the last periodic summary says so
    proc = gelswell("run", "--resume", out)
    assert proc.returncode == 0, proc.stderr
    a, b = read_history_csv(ref / "history.csv"), read_history_csv(out / "history.csv")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_allclose(b[k], a[k], rtol=1e-10, atol=1e-300, err_msg=k)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True
    assert summary["solver"] == ("fd" if "fd" in run else "fem")
    ref_stats = json.loads((ref / "summary.json").read_text())["stats"]
    for key in ("steps", "newton_iterations", "rejected", "cutbacks"):
        assert summary["stats"][key] == ref_stats[key], key
    assert not (out / "checkpoint.npz").exists()


#: the run of tests/data/checkpoint-0.3 (gelswell 0.3.0, killed at step 59 of 400)
RUN_0_3 = ["run", "--quiet", "--preset", "membrane-2.24MPa", "--set",
           "numerics.stepping=geometric", "--set", "numerics.n_steps=400", "--hours", "2",
           "--no-fields"]


@pytest.mark.slow
def test_a_checkpoint_of_0_3_resumes(tmp_path):
    """A format-1 checkpoint written by gelswell 0.3.0 continues with this version to the
    history of this version's uninterrupted run (1e-10), with the same steps."""
    out, ref = tmp_path / "o", tmp_path / "ref"
    shutil.copytree(ROOT / "tests" / "data" / "checkpoint-0.3", out)
    (out / "README.md").unlink()
    proc = gelswell("run", "--resume", out)
    assert proc.returncode == 0, proc.stderr
    assert gelswell(*RUN_0_3, "--out", ref).returncode == 0
    a, b = read_history_csv(ref / "history.csv"), read_history_csv(out / "history.csv")
    for k in a:
        if k == "surface_stretch_ratio":   # new in 0.4: unknown (NaN) before the resume
            known = np.isfinite(b[k])
            assert 0 < np.argmax(known) and np.all(known[np.argmax(known):])
            np.testing.assert_allclose(b[k][known], a[k][known], rtol=1e-10)
            continue
        np.testing.assert_allclose(b[k], a[k], rtol=1e-10, atol=1e-300, err_msg=k)
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (ref, out))
    assert sb["complete"] is True and sb["stats"]["steps"] == sa["stats"]["steps"] == 400
    assert not (out / "checkpoint.npz").exists()


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty", "not-an-array"])
def test_a_damaged_checkpoint_is_refused_in_one_sentence(tmp_path, damage):
    """--resume on a checkpoint that was cut short (a full disk, a copy interrupted), is not
    a zip at all, is empty, or lacks its parts: one sentence naming the file and what to do,
    exit 2, no traceback (a truncated one ended in a BadZipFile traceback)."""
    out = tmp_path / "o"
    shutil.copytree(ROOT / "tests" / "data" / "checkpoint-0.3", out)
    ck = out / "checkpoint.npz"
    raw = ck.read_bytes()
    if damage == "truncated":
        ck.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        ck.write_bytes(b"\x00\x01 not a checkpoint" * 100)
    elif damage == "empty":
        ck.write_bytes(b"")
    else:
        np.savez(ck, something=np.zeros(3))
    proc = gelswell("run", "--resume", out)
    assert proc.returncode == 2, proc.stderr
    words = one_sentence(proc.stderr)
    assert "checkpoint.npz" in words and "cannot be read" in words and "without --resume" \
        in words
    assert "Traceback" not in proc.stderr


def test_resume_without_checkpoint(tmp_path):
    proc = gelswell("run", "--resume", tmp_path)
    assert proc.returncode == 2
    assert "no checkpoint" in one_sentence(proc.stderr)


@pytest.mark.slow
def test_run_into_the_folder_of_another_run_clears_its_files(tmp_path):
    out = tmp_path / "o"
    _other_run(out)
    (out / "fields.h5").write_text("old")
    proc = gelswell("run", "--solver", "fd", "--hours", "2", "--out", out)
    assert proc.returncode == 0, proc.stderr
    s, _ = _consistent(out)
    assert s["complete"] is True
    assert not (out / "fields.h5").exists()       # the fd solver writes none: the old is gone


# ------------------------------------------------------------------- full disk ----
def _tmpfs(folder: Path, size: str):
    """A tmpfs of ``size`` mounted at ``folder`` for a test (skipped where it cannot be)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    yield folder
    subprocess.run(["umount", str(folder)], capture_output=True)


@pytest.fixture
def tiny_disk(tmp_path):
    yield from _tmpfs(tmp_path / "tiny", "64k")


@pytest.mark.parametrize("solver", ["fem", "fd"])
def test_full_disk_is_one_sentence(tiny_disk, solver):
    proc = gelswell("run", "--solver", solver, "--hours", "2", "--out", tiny_disk / "o")
    assert proc.returncode == 2
    assert "free space" in one_sentence(proc.stderr)


# --------------------------------------------------------------------- ringing ----
@pytest.mark.slow
def test_crank_nicolson_ringing_is_damped(tmp_path):
    proc = gelswell("run", "--preset", "free", "--hours", "2", "--set",
                    "numerics.n_elements=40", "--set", "numerics.stepping=geometric",
                    "--set", "numerics.n_steps=60", "--set",
                    "geometry.a=1e-9", "--out", tmp_path)
    root = equilibrium.solve(preset("free")).stretch
    s = json.loads((tmp_path / "summary.json").read_text())
    if proc.returncode == 0:
        assert abs(s["final_stretch"] - root) < 1e-4
        assert any("ringing" in w for w in s["warnings"])
    else:
        assert proc.returncode == 3 and "oscillates" in proc.stderr
    assert math.isfinite(s["final_stretch"])


@pytest.mark.slow
def test_ringing_left_at_the_end_is_a_failure(tmp_path):
    # the fd solver does not damp: its ringing is caught by simulate() (exit 3)
    proc = gelswell("run", "--solver", "fd", "--preset", "free", "--hours", "2", "--set",
                    "numerics.stepping=geometric", "--set", "numerics.n_steps=60", "--set",
                    "geometry.a=1e-9", "--out", tmp_path)
    assert proc.returncode == 3
    assert "Traceback" not in proc.stderr and "oscillates" in proc.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["complete"] is False and "oscillates" in s["message"]


def test_write_atomic_keeps_the_old_file_on_a_full_disk(tiny_disk):
    from gelswell.errors import OutputError
    from gelswell.results.outdir import write_atomic
    target = tiny_disk / "summary.json"
    write_atomic(target, lambda fh: fh.write("old"))
    with pytest.raises(OutputError, match="the disk is full"):
        write_atomic(target, lambda fh: fh.write("x" * 200_000))
    assert target.read_text() == "old"            # the old file whole, no partial new one
    no_temporary_files(tiny_disk)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_while_writing_leaves_the_file_whole(tmp_path, sig):
    """A signal that arrives in the middle of a file write (here: from inside np.savez)
    takes effect after the file is whole and renamed, not inside the zip writer."""
    from gelswell import signals
    from gelswell.errors import RunInterrupted
    from gelswell.results.outdir import write_atomic

    def write(fh):
        np.savez(fh, a=np.arange(10.0))
        os.kill(os.getpid(), sig)          # delivered here, between two arrays
        np.savez(fh, b=np.ones(3))

    restore = signals.install()
    try:
        with pytest.raises(RunInterrupted):
            write_atomic(tmp_path / "c.npz", write, mode="wb")
    finally:
        restore()
    assert signals.received() == sig.name
    assert (tmp_path / "c.npz").stat().st_size > 0
    no_temporary_files(tmp_path)


def test_ringing_amplitude():
    from gelswell.stepping import ringing_amplitude
    assert ringing_amplitude([3.18299, 3.19415] * 3) == pytest.approx(0.01116)
    assert ringing_amplitude(np.linspace(1, 3, 10)) is None           # monotone swelling
    assert ringing_amplitude([1.0, 1 + 1e-9, 1.0, 1 + 1e-9, 1.0, 1 + 1e-9]) is None  # round-off
    assert ringing_amplitude([1.0, 1.1, 1.0]) is None                 # too few steps


@pytest.mark.slow
def test_fd_points_sets_the_fd_grid(tmp_path):
    proc = gelswell("run", "--solver", "fd", "--hours", "2", "--set", "numerics.fd_points=50",
                    "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "summary.json").read_text())["stats"]["n_points"] == 50
    proc = gelswell("run", "--set", "numerics.fd_points=50", "--out", tmp_path / "fem")
    assert proc.returncode == 2 and "numerics.n_elements" in one_sentence(proc.stderr)


@pytest.mark.slow
def test_ctrl_c_while_the_paper_draws_in_the_background(tmp_path):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) while the paper's
    figures are drawn in the second process: exit 130, one sentence, no traceback from
    either process, the finished cases kept."""
    out = tmp_path / "paper"
    p = subprocess.Popen([sys.executable, "-m", "gelswell", "paper", "--quick", "--quiet",
                          "--no-fig7", "--out", str(out)], env=fresh_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    _wait_for(out / "free-constant-chi", p)     # Figs. 3-6 are being drawn by now
    time.sleep(0.3)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=60) == 130
    one_sentence(p.stderr.read())
    for case in ("free", "membrane-1.14MPa", "membrane-2.24MPa"):
        assert json.loads((out / case / "summary.json").read_text())["complete"] is True


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="needs mpirun")
@pytest.mark.parametrize("args, status, words", [
    # a process without a cell of the 1-D mesh used to hang the job (serial: exit 3 in 3 s)
    (("--set", "numerics.n_elements=1"), 2, "every process needs a cell of the 1-D mesh"),
    # a failing fd run under mpirun (every rank computes it): exit 3, once
    (("--solver", "fd", "--set", "numerics.snes_max_it=1", "--set", "numerics.max_cutbacks=1"),
     3, "the fd solver stopped at tau"),
])
def test_mpi_failure_paths_end(tmp_path, args, status, words):
    proc = gelswell("run", "--preset", "free", "--hours", "1", "--out", tmp_path / "o", *args,
                    mpi=2, timeout=90)
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count(words) == 1, proc.stderr


@pytest.fixture
def small_disk(tmp_path):
    """A 120 KiB tmpfs: room for a sweep's table, not for its figures and json too."""
    yield from _tmpfs(tmp_path / "small", "120k")


def test_a_disk_that_fills_in_a_sweep_is_one_sentence(small_disk):
    """`gelswell paper` on a disk that filled gave 4 tracebacks, exit 1 and a half-written
    figure; every command now writes its files whole or not at all, and a write no command
    wrapped is one sentence, exit 2 (here a sweep: its table fits, its figures and json do
    not)."""
    proc = gelswell("sweep", "--param", "material.chi0", "--values", "0.45,0.47,0.49,0.5",
                    "--solver", "equilibrium", "--out", small_disk / "s")
    assert proc.returncode == 2, proc.stderr
    words = one_sentence(proc.stderr)
    assert "disk" in words or "space" in words
    for f in (small_disk / "s").glob("*.p*"):        # figures: whole ones only
        data = f.read_bytes()
        assert data.startswith((b"%PDF", b"\x89PNG")) and (
            data.rstrip().endswith(b"%%EOF") if f.suffix == ".pdf" else b"IEND" in data[-12:])
    assert not list((small_disk / "s").glob(".*.tmp"))
