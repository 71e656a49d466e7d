"""The demos run as a user runs them (a fresh process each), and say what they should."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import fresh_env, run_process

#: the whole module is part of the slow lane (make check-fast leaves it out)
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
DEMOS = ROOT / "demos"


def run(args, cwd, mpi: int = 0, timeout: float = 600):
    # a fresh process as a user starts it (the installed package)
    proc = run_process(args, cwd=cwd, env=fresh_env(src=False), mpi=mpi, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def _numbers(text: str, label: str) -> tuple[float, float]:
    m = re.search(label + r" [^\d-]*(-?[\d.]+)[^\d(]*\(equilibrium (-?[\d.]+)", text)
    assert m, text
    return float(m.group(1)), float(m.group(2))


def test_coated_bead_serial_and_mpi(tmp_path):
    serial = run([DEMOS / "coated_bead.py", tmp_path / "s"], tmp_path)
    lam, lam_eq = _numbers(serial, "final stretch at 20 h")
    assert 1.0 < lam < lam_eq < 1.56306            # stiffer than 2.24 MPa: swells less
    assert lam == pytest.approx(lam_eq, rel=2e-2)
    sig, sig_eq = _numbers(serial, "surface stress at 20 h")
    assert sig_eq < -1.27 and sig == pytest.approx(sig_eq, rel=5e-2)   # compressive, > 2.24 MPa's
    parallel = run([DEMOS / "coated_bead.py", tmp_path / "p"], tmp_path, mpi=2)
    assert parallel.splitlines()[:2] == serial.splitlines()[:2]
    a = json.loads((tmp_path / "s" / "summary.json").read_text())
    b = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert b["stats"]["mpi_size"] == 2
    assert b["final_stretch"] == pytest.approx(a["final_stretch"], rel=1e-8)


def test_fig6_kinetics(tmp_path):
    text = run([DEMOS / "fig6_kinetics.py", tmp_path], tmp_path)
    assert (tmp_path / "fig6.png").stat().st_size > 5000
    stretches = re.findall(r"stretch at 20 h ([\d.]+), equilibrium ([\d.]+)", text)
    assert len(stretches) == 3
    for lam, root in stretches:
        assert float(lam) == pytest.approx(float(root), rel=1e-2)


def test_synthetic_data_are_reproducible(tmp_path):
    run([DEMOS / "data" / "make_synthetic.py", tmp_path], tmp_path)
    for f in ("free.csv", "membrane-1.14MPa.csv", "membrane-2.24MPa.csv"):
        assert (tmp_path / f).read_text() == (DEMOS / "data" / f).read_text(), f


def test_fit_paper_beads_recovers_the_truth(tmp_path):
    run([DEMOS / "fit_paper_beads.py", tmp_path / "fit"], tmp_path)
    fit = json.loads((tmp_path / "fit" / "fit.json").read_text())
    truth = {"material.chi0": 0.49, "material.chi1": 0.04, "material.D0": 5.76e-11}
    for key, t in truth.items():
        v, se = fit["parameters"][key]["value"], fit["parameters"][key]["stderr"]
        assert abs(v - t) < 4 * se, (key, v, se, t)


def test_shapes_side_by_side(tmp_path):
    text = run([DEMOS / "shapes_side_by_side.py", tmp_path], tmp_path)
    assert (tmp_path / "shapes.png").stat().st_size > 5000
    rows = re.findall(r"final stretch ([\d.]+) \(at [\d.]+ h ([\d.]+)\)", text)
    assert len(rows) == 5
    for root, at_end in rows:      # every shape has reached its exact final state
        assert float(at_end) == pytest.approx(float(root), rel=2e-4)


def test_spheroid_bead_short(tmp_path):
    """The oblate bead and its sphere to 0.25 h: the figures, a spheroid rounding off (aspect
    ratio between 1 and 2) and a sphere that stays one, the axisymmetric sphere on the 1-D
    sphere's history (docs/meshes.md: within 5e-4)."""
    import gelswell
    from gelswell.model.presets import preset
    text = run([DEMOS / "spheroid_bead.py", "--hours", "0.25", "--out", tmp_path / "runs",
                "--figures", tmp_path / "figs"], tmp_path)
    for name in ("stretch", "outline", "stress"):
        assert (tmp_path / "figs" / f"spheroid-{name}.png").stat().st_size > 5000
    rows = {m[0]: [float(x) for x in m[1:]] for m in re.findall(
        r"^\| (spheroid|sphere) \| \d+ \| [\d.]+ \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| "
        r"([\d.]+) \| ([\d.]+) \|", text, re.M)}
    assert set(rows) == {"spheroid", "sphere"}, text
    assert 1.0 < rows["spheroid"][4] < 2.0
    assert rows["sphere"][4] == pytest.approx(1.0, abs=1e-3)
    sphere = json.loads((tmp_path / "runs" / "sphere" / "summary.json").read_text())
    one_d = gelswell.simulate(preset("membrane-2.24MPa").with_values({"material.J0": 2.0}),
                              hours=0.25, xdmf=False)
    assert sphere["final_stretch"] == pytest.approx(one_d.final_stretch, rel=5e-4)


def test_own_permeability_on_both_solvers(tmp_path):
    """demos/own_permeability.py: a law written once, from Python, gives the same histories
    on the FEM and the FD solver (1e-4), the same final state as the paper's law and other
    kinetics."""
    out = run([DEMOS / "own_permeability.py"], tmp_path)
    rows = {tuple(ln.split()[:2]): [float(x) if x != "-" else None for x in ln.split()[2:]]
            for ln in out.splitlines()[1:] if ln.strip()}
    assert len(rows) == 4, out
    for (case, law), (at_1h, at_20h, eq, diff) in rows.items():
        assert (diff is None) == (law == "paper")
        assert law == "paper" or diff < 1e-4, (case, law, diff)
        assert 1.0 < at_1h < at_20h < eq
    for case in ("free", "membrane-2.24MPa"):
        own, paper = rows[(case, "holmes-mow")], rows[(case, "paper")]
        assert own[2] == paper[2]                    # the final state: no permeability in it
        assert own[1] < paper[1] * 0.95              # the kinetics: slower at every J > 1


def test_a_law_by_module_and_attribute_on_the_command_line(tmp_path):
    """``material.permeability = module:attribute`` imports the law (here the demo's); the
    fd run then differs from the paper law's run of the same settings."""
    env = fresh_env(src=False, PYTHONPATH=str(DEMOS))
    stretch = {}
    for law in ("own_permeability:HolmesMow", "paper"):
        proc = run_process(["-m", "gelswell", "run", "--solver", "fd", "--quiet", "--hours",
                            "2", "--set", f"material.permeability={law}", "--set",
                            "numerics.time_scale=physical", "--out", tmp_path / law],
                           env=env, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        summary = json.loads((tmp_path / law / "summary.json").read_text())
        assert summary["parameters"]["material.permeability"] == law
        stretch[law] = summary["final_stretch"]
    assert stretch["own_permeability:HolmesMow"] < 0.97 * stretch["paper"]


def test_own_mesh_from_a_gmsh_script_serial_and_mpi(tmp_path):
    """demos/own_mesh.py: a gmsh script of the user's (a dome bonded to a substrate) to a
    checked mesh, a run and a figure of its fields; serial and mpirun -n 2 print the same."""
    pytest.importorskip("gmsh")
    serial = run([DEMOS / "own_mesh.py", tmp_path / "s"], tmp_path)
    assert serial.startswith("ok ") and "final stretch at 15 h" in serial
    assert "substrate" in serial and (tmp_path / "s" / "dome_J.png").stat().st_size > 10_000
    lam = float(re.search(r"final stretch at 15 h ([\d.]+)", serial).group(1))
    assert 2.7 < lam < 3.3     # J0 = 20 (stretch 2.71) swells towards the free root 3.19
    parallel = run([DEMOS / "own_mesh.py", tmp_path / "p"], tmp_path, mpi=2)
    assert parallel.splitlines()[:2] == serial.splitlines()[:2]

