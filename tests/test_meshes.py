"""Gels on gmsh meshes (docs/meshes.md): the committed meshes, their checks, the surface
energy of the membrane, the prepared state, and what bad mesh input gets (exit 2, one
sentence)."""
from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import fresh_env, gelswell_process, one_sentence

import gelswell
from gelswell.errors import ParameterError
from gelswell.model import constitutive as cl
from gelswell.model import membrane
from gelswell.model.presets import preset

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT / "meshes"
UNDER_MPI = int(os.environ.get("OMPI_COMM_WORLD_SIZE", "1")) > 1


def _on(shape: str, mesh: str, name: str = "free"):
    return preset(name).with_values({"geometry.shape": shape, "geometry.mesh": mesh})


def test_a_mesh_shape_needs_a_mesh_and_a_1d_shape_refuses_one():
    with pytest.raises(ParameterError, match="needs geometry.mesh"):
        preset("free").with_values({"geometry.shape": "solid"})
    with pytest.raises(ParameterError, match="one-dimensional"):
        preset("free").with_values({"geometry.mesh": "sphere-octant"})


@pytest.mark.parametrize("law", ["paper", "thin-shell"])
def test_surface_energy_from_invariants_is_the_energy_of_the_stretches(law):
    c = cl.Coefficients(n=1e-3, alpha=300, chi0=0.49, chi1=0.04, beta=1.5, delta=0.1,
                        g_m=0.5, h_over_a=0.1, law=law)
    rng = np.random.default_rng(3)
    l1, l2 = rng.uniform(0.7, 3.0, 20), rng.uniform(0.7, 3.0, 20)
    np.testing.assert_allclose(membrane.energy_invariants(l1**2 + l2**2, l1 * l2, c),
                               membrane.energy(l1, l2, c), rtol=1e-13)


def test_committed_meshes_pass_their_check():
    """meshes/generate.py check: names, dimensions, every boundary facet in one group, the
    bath on the exact surface (needs only meshio)."""
    proc = subprocess.run([sys.executable, str(MESHES / "generate.py"), "check"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert " 0 failed" in proc.stdout, proc.stdout


def _prepared_residual(params, mu_b=None):
    """(problem, residual vector with the Dirichlet rows, mu0) of the prepared state, the
    bath held at ``mu_b`` (default mu0: no jump)."""
    from mpi4py import MPI
    from petsc4py import PETSc

    from gelswell.fem import compat
    from gelswell.fem.problem import initial_state, setup
    prob = setup(MPI.COMM_WORLD, params)
    mu0 = initial_state(prob, params)
    prob.mu_b.value = mu0 if mu_b is None else mu_b
    L = compat.form(prob.residual)
    b = compat.create_vector(L)
    compat.assemble_vector(b, L)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    compat.set_bc(b, prob.bcs, compat.petsc_vec(prob.w), -1.0)
    return prob, b, mu0


@pytest.mark.parametrize("shape,mesh", [("axisymmetric", "sphere-axisymmetric-coarse"),
                                        ("solid", "sphere-octant-coarse")])
def test_prepared_state_is_an_exact_discrete_solution(shape, mesh):
    """The uniform, stress-free J0 with mu = mu0 solves the discrete equations (residual at
    round-off): kinematics, held boundaries and the (u, mu, p) coupling agree; the dry
    volume and bath area are those of the unit sphere's part."""
    from mpi4py import MPI

    from gelswell.fem.post_mesh import MeshPost
    p = _on(shape, mesh, "membrane-2.24MPa")
    _, b, mu0 = _prepared_residual(p)
    # the membrane's load on the prepared state is not zero: compare with the free case
    free, bf, _ = _prepared_residual(_on(shape, mesh), mu0)
    assert bf.norm() < 1e-12
    assert b.norm() > 1e3 * bf.norm()        # the membrane term is there
    post = MeshPost(free, _on(shape, mesh), MPI.COMM_WORLD)
    s = post.surface()
    l0 = p.material.J0 ** (1 / 3)
    assert abs(s["stretch"] - l0) < 1e-12
    assert abs(s["uptake"]) < 1e-12
    for name in post.points:
        assert abs(s[name] - l0) < 1e-12, name
    parts = 1 / 3 if shape == "axisymmetric" else math.pi / 6    # int r dA; octant volume
    assert abs(post.volume0 - parts) < 0.01 * parts


def test_homogeneous_deformation_has_the_exact_surface_invariants():
    """F = lambda I on the octant: l1^2 + l2^2 = 2 lambda^2, l1 l2 = lambda^2 on the bath."""
    import ufl
    from mpi4py import MPI

    from gelswell.fem import compat
    from gelswell.fem.problem import setup
    prob = setup(MPI.COMM_WORLD, _on("solid", "sphere-octant-coarse"))
    lam = 1.7
    prob.w.sub(0).interpolate(lambda x: (lam - 1) * x)
    u = ufl.split(prob.w)[0]
    I1, Js = prob.geom.surface_invariants(u)
    ds = prob.ds_of("bath")
    area = compat.assemble_scalar(MPI.COMM_WORLD, compat.form(1.0 * ds))
    for e, exact in ((I1, 2 * lam**2), (Js, lam**2)):
        val = compat.assemble_scalar(MPI.COMM_WORLD, compat.form(e * ds)) / area
        assert abs(val - exact) < 1e-12


# ------------------------------------------------------------------ bad input ----
def _run(*args, timeout=120):
    return gelswell_process("run", "--quiet", *args, timeout=timeout)


def _one_sentence(proc) -> str:
    assert proc.returncode == 2, proc.stderr
    return one_sentence(proc.stderr)


def _edited(tmp_path, name: str, old: str, new: str) -> Path:
    text = (MESHES / f"{name}.msh").read_text()
    assert old in text
    out = tmp_path / f"{name}-edited.msh"
    out.write_text(text.replace(old, new))
    return out


@pytest.mark.slow
@pytest.mark.skipif(UNDER_MPI, reason="starts its own processes")
@pytest.mark.parametrize("case", ["missing", "not-a-mesh", "2d-as-solid", "3d-as-axisym",
                                  "unknown-group", "no-bath", "fd", "creasing"])
def test_bad_mesh_input_is_one_sentence_and_exit_2(tmp_path, case):
    shape, mesh, extra = "axisymmetric", "sphere-axisymmetric-coarse", []
    if case == "missing":
        mesh = str(tmp_path / "nothing.msh")
        expect = "no such file"
    elif case == "not-a-mesh":
        mesh = str(tmp_path / "junk.msh")
        Path(mesh).write_text("this is not a mesh\n")
        expect = "cannot be read"
    elif case == "2d-as-solid":
        shape, expect = "solid", "2-D mesh"
    elif case == "3d-as-axisym":
        mesh, expect = "sphere-octant-coarse", "3-D mesh"
    elif case == "unknown-group":
        mesh = str(_edited(tmp_path, "sphere-axisymmetric-coarse", '"axis"', '"spindle"'))
        expect = "spindle"
    elif case == "no-bath":
        mesh = str(_edited(tmp_path, "sphere-axisymmetric-coarse", '"bath"', '"axis2"'))
        expect = "axis2"
    elif case == "fd":
        extra, expect = ["--solver", "fd"], "one-dimensional"
    else:                                   # the paper's near-dry J0 = 1.02
        expect = "creasing threshold"
    if case != "creasing":
        extra += ["--set", "material.J0=15"]
    proc = _run("--set", f"geometry.shape={shape}", "--set", f"geometry.mesh={mesh}",
                "--hours", "1", "--out", str(tmp_path / "o"), *extra)
    assert expect in _one_sentence(proc)


# ------------------------------------------------- against the 1-D sphere ----
#: a preswollen gel: from the paper's near-dry J0 = 1.02 the surface layer creases in 2-D and
#: 3-D (docs/meshes.md), and only the 1-D solution is the symmetric branch
#: preswollen gels below the creasing threshold; geometric steps, so that a mesh run and its
#: 1-D reference take the same steps and differ by the spatial discretisation only
PRESWOLLEN = {"free": {"material.J0": 15.0, "numerics.stepping": "geometric"},
              "membrane-2.24MPa": {"material.J0": 2.0, "numerics.stepping": "geometric"}}
HOURS = np.array([0.5, 1, 2, 5, 10, 15])


def _history_difference(res, ref) -> dict:
    T = HOURS * 3600.0
    lam = np.interp(T, ref.time_s, ref.stretch)
    return {k: float(np.max(np.abs(np.interp(T, res.time_s, v) - lam)))
            for k, v in res.series.items() if k.startswith("stretch")}


@pytest.mark.slow
@pytest.mark.skipif(UNDER_MPI, reason="serial runs")
@pytest.mark.parametrize("case,shape,mesh,tol,stepping", [
    ("free", "axisymmetric", "sphere-axisymmetric-coarse", 5e-4, "geometric"),
    ("membrane-2.24MPa", "axisymmetric", "sphere-axisymmetric-coarse", 5e-4, "geometric"),
    ("free", "solid", "sphere-octant-coarse", 5e-3, "adaptive")])
def test_sphere_meshes_reproduce_the_1d_sphere(case, shape, mesh, tol, stepping):
    """Surface stretch (area), the stretches on the axes, the water balance and the mean
    surface stress of the coarse sphere meshes against the 1-D sphere at 0.5-15 h, both runs
    with the same steps (geometric) or both at the default error control (adaptive: the
    octant, whose 240 geometric steps would take a minute; its time error, about 1e-4, is
    far below the tolerance).  The coarse octant (bath cells 0.15 a, 3k dofs) is allowed
    5e-3; the finer meshes come closer (docs/verification.md, benchmarks/meshes_vs_1d.py)."""
    import gelswell
    values = {**PRESWOLLEN[case], "numerics.stepping": stepping}
    ref = gelswell.simulate(preset(case).with_values(values), solver="fem", hours=15)
    p = preset(case).with_values({**values, "geometry.shape": shape, "geometry.mesh": mesh})
    res = gelswell.simulate(p, solver="fem", hours=15)
    diff = _history_difference(res, ref)
    assert set(diff) >= {"stretch", *(("stretch_axis", "stretch_equator")
                                      if shape == "axisymmetric" else
                                      ("stretch_x", "stretch_y", "stretch_z"))}
    assert max(diff.values()) < tol, diff
    # water: the consistent inflow through the bath equals the volume change (to round-off
    # with Newton converged to its residual test; to the Newton test of adaptive steps, about
    # 1e-5 of the uptake, docs/fem.md)
    imbalance = np.max(np.abs(res.flux_integral - res.water_uptake))
    assert imbalance < (1e-6 if stepping == "geometric" else 5e-5 * res.water_uptake[-1])
    T = HOURS * 3600.0
    s, s1 = (np.interp(T, r.time_s, r.surface_stress_Pa) for r in (res, ref))
    if case == "free":      # 0 in 1-D: compare with the network's modulus N k T
        assert np.max(np.abs(s)) < 0.01 * p.n * p.material.stress_unit
    else:
        assert np.max(np.abs(s - s1)) < 0.01 * np.max(np.abs(s1))


@pytest.mark.slow
@pytest.mark.skipif(UNDER_MPI, reason="serial runs")
def test_the_bonded_disc_runs_and_is_described_as_itself(tmp_path):
    """The committed disc bonded to a substrate (radius 2, thickness 0.5; meshes/generate.py
    disc) at J0 = 20 to 15 h: it completes; its summary quotes no sphere's equilibrium (none
    is homogeneous) and says why; every field is finite; the centre of the top face, far from
    the rim, swells as the bonded layer of the 1-D slab of the same thickness: its stretch
    through the thickness is within 1 % of the slab's exact root."""
    import gelswell
    p = preset("free").with_values({"material.J0": 20.0, "geometry.shape": "axisymmetric",
                                    "geometry.mesh": "disc-axisymmetric"})
    res = gelswell.simulate(p, solver="fem", hours=15, out_dir=tmp_path / "d")
    res.save(tmp_path / "d")
    s = res.summary()
    eq = s["equilibrium_stretch"]
    assert res.complete and (eq is None or not np.isfinite(eq))
    assert any("substrate" in w and "no exact one" in w for w in res.warnings)
    f = gelswell.read_fields(tmp_path / "d")
    for name in f.names:
        assert np.all(np.isfinite(f.data[name])), name
    x, u = f.points, f.at("displacement")
    top = int(np.argmin(np.hypot(x[:, 0], x[:, 1] - 0.5)))
    slab = gelswell.equilibrium_state(preset("free").with_values(
        {"material.J0": 20.0, "geometry.shape": "slab"})).stretch
    assert (0.5 + u[top, 1]) / 0.5 == pytest.approx(slab, rel=1e-2)


@pytest.mark.slow
@pytest.mark.skipif(UNDER_MPI, reason="serial runs")
def test_written_J_at_the_centre_is_the_1d_spheres(tmp_path):
    """The axisymmetric sphere's (9k dofs) written J at its centre vertex (on the axis, where
    1 + u_r/r was 0/0) equals the 1-D sphere's centre value at the same output times to 1e-3,
    before the swelling reaches the centre and after (5 h; the coarse mesh: 1.6e-3 as the
    front passes)."""
    import gelswell
    from gelswell.api import end_tau
    p = preset("free").with_values({"material.J0": 15.0})
    pm = p.with_values({"geometry.shape": "axisymmetric",
                        "geometry.mesh": "sphere-axisymmetric"})
    gelswell.simulate(pm, solver="fem", hours=5, out_dir=tmp_path / "m")
    f = gelswell.read_fields(tmp_path / "m")
    _, spt = end_tau(p, hours=5)
    ref = gelswell.simulate(p, solver="fem", hours=5, profile_tau=f.time_h * 3600 / spt)
    x = f.points
    centre = int(np.argmin(np.hypot(x[:, 0], x[:, 1])))
    assert np.hypot(*x[centre, :2]) < 1e-12
    J = f.data["J"].reshape(len(f.time_h), -1)[:, centre]
    J1 = np.array([ref.profiles["J"][int(np.argmin(np.abs(ref.profile_time_s / 3600 - t)))][0]
                   for t in f.time_h])
    assert J[-1] > 1.5 * 15.0                  # the centre has swollen
    np.testing.assert_allclose(J, J1, rtol=1e-3)


@pytest.mark.slow
@pytest.mark.skipif(UNDER_MPI, reason="serial runs")
def test_the_cube_octant_runs_from_the_j0_its_docs_give():
    """docs/meshes.md: the committed cube octant runs from J0 = 25 to 15 h (a free gel: its
    final state is the homogeneous root, whatever the shape), and keeps its water."""
    import gelswell
    p = preset("free").with_values({"material.J0": 25.0, "geometry.shape": "solid",
                                    "geometry.mesh": "cube-octant-coarse"})
    res = gelswell.simulate(p, solver="fem", hours=15)
    root = gelswell.equilibrium_state(p).stretch
    assert res.complete and res.equilibrium_stretch == pytest.approx(root, rel=1e-12)
    assert 0 < root - res.final_stretch < 5e-3
    assert np.max(np.abs(res.flux_integral - res.water_uptake)) < 1e-4 * res.water_uptake[-1]


#: the fixed-stress block preconditioner (fem/blockpc.py) with its defaults
@pytest.mark.parametrize("shape,mesh,sphere", [
    ("axisymmetric", "sphere-axisymmetric-coarse", True), ("solid", "sphere-octant-coarse", True),
    ("axisymmetric", "spheroid-2-axisymmetric", False), ("solid", "cube-octant-coarse", False)])
def test_a_spheres_mesh_is_told_from_other_shapes(shape, mesh, sphere):
    """A membrane run on a sphere's mesh has the 1-D sphere's exact final state and no
    warning that it has none (formulation.Mesh.annotate): its bath vertices lie on |X| = 1;
    those of a spheroid and a cube do not."""
    from mpi4py import MPI

    from gelswell.fem.post_mesh import MeshPost
    from gelswell.fem.problem import setup
    p = _on(shape, mesh, "membrane-2.24MPa")
    post = MeshPost(setup(MPI.COMM_WORLD, p), p, MPI.COMM_WORLD)
    assert post.bath_is_unit_sphere() is sphere


BLOCK = {"pc_type": "python", "pc_python_type": "gelswell.fem.blockpc.FixedStress"}


def _block_case(shape, mesh):
    from gelswell.api import end_tau
    p = preset("membrane-2.24MPa").with_values(
        {**PRESWOLLEN["membrane-2.24MPa"], "geometry.shape": shape, "geometry.mesh": mesh,
         "numerics.stepping": "geometric", "numerics.n_steps": 12})
    return (p, *end_tau(p, hours=0.05))


@functools.lru_cache(maxsize=None)
def _direct_run(shape, mesh):
    """The serial run of :func:`_block_case` with the default (direct) solver, made once for
    the tests that compare other solvers with it."""
    from gelswell.fem.solver import solve
    p, tau, spt = _block_case(shape, mesh)
    return solve(p, tau, seconds_per_tau=spt, xdmf=False)


@pytest.mark.slow
@pytest.mark.parametrize("shape,mesh", [("solid", "sphere-octant-coarse"),
                                        ("axisymmetric", "sphere-axisymmetric-coarse")])
def test_the_block_preconditioner_gives_the_direct_solvers_result(shape, mesh):
    """FGMRES with the fixed-stress block preconditioner (algebraic multigrid on u and on
    the chemical potential's approximate Schur complement) takes the direct solver's Newton
    iterations and gives its run to the outer tolerance (docs/meshes.md); it is iterative:
    many more Krylov iterations than GMRES around the (lagged) LU of the default."""
    from gelswell.fem.solver import solve
    p, tau, spt = _block_case(shape, mesh)
    a = _direct_run(shape, mesh)
    b = solve(p, tau, seconds_per_tau=spt, xdmf=False, petsc_options=BLOCK)
    assert a.stats["steps"] == b.stats["steps"] == 12
    assert b.stats["newton_iterations"] == a.stats["newton_iterations"]
    assert b.stats["linear_iterations"] > 5 * a.stats["linear_iterations"]
    np.testing.assert_allclose(b.stretch, a.stretch, rtol=1e-9)
    np.testing.assert_allclose(b.water_uptake, a.water_uptake, rtol=1e-6,
                               atol=1e-8 * np.max(np.abs(a.water_uptake)))


@pytest.mark.slow
def test_the_block_preconditioner_refuses_a_1d_run(tmp_path):
    """The block preconditioner is for the (u, mu, p) systems of meshes: a 1-D run with it
    stops with one sentence and exit status 2, and its options leave PETSc's database."""
    from petsc4py import PETSc

    from gelswell.api import end_tau
    from gelswell.fem.solver import solve
    p = preset("free")
    tau, spt = end_tau(p, hours=0.05)
    with pytest.raises(ParameterError, match="for gels on meshes"):
        solve(p, tau, seconds_per_tau=spt, xdmf=False, petsc_options=BLOCK)
    assert not [k for k in PETSc.Options().getAll() if k.startswith("gelswell_")]
    r = gelswell_process("run", "--preset", "free", "--hours", "0.05", "--quiet",
                         "--out", tmp_path / "run",
                         env=fresh_env(PETSC_OPTIONS="-gelswell_pc_type python "
                                       "-gelswell_pc_python_type "
                                       "gelswell.fem.blockpc.FixedStress"))
    assert r.returncode == 2, r.stderr
    assert "for gels on meshes" in one_sentence(r.stderr)


def test_a_python_preconditioner_that_does_not_load_or_a_bad_inner_option_is_one_sentence():
    from petsc4py import PETSc

    from gelswell.fem.solver import solve
    p, tau, spt = _block_case("axisymmetric", "sphere-axisymmetric-coarse")
    with pytest.raises(ParameterError, match="names no class that loads"):
        solve(p, tau, seconds_per_tau=spt, xdmf=False,
              petsc_options={**BLOCK, "pc_python_type": "gelswell.fem.blockpc.Missing"})
    assert not [k for k in PETSc.Options().getAll() if k.startswith("gelswell_")]
    # an unknown type for one of its inner solvers: PETSc's refusal, naming the option
    with pytest.raises(ParameterError, match="PETSc refused .*-gelswell_fs_u_pc_type nonsense"):
        solve(p, tau, seconds_per_tau=spt, xdmf=False,
              petsc_options={**BLOCK, "fs_u_pc_type": "nonsense"})
    assert not [k for k in PETSc.Options().getAll() if k.startswith("gelswell_")]


@pytest.mark.slow
def test_the_default_takes_the_block_preconditioner_from_iterative_dofs_on():
    """numerics.linear_solver = auto: MUMPS's LU below numerics.iterative_dofs unknowns, the
    block preconditioner from there (the same run to the outer tolerance: steps, Newton
    iterations, stretch to 1e-8); a PETSc choice of the user's is left alone; 1-D runs stay
    direct whatever the threshold."""
    from gelswell.fem.solver import solve
    p, tau, spt = _block_case("solid", "sphere-octant-coarse")
    below = _direct_run("solid", "sphere-octant-coarse")
    above = solve(p.with_values({"numerics.iterative_dofs": 2000}), tau, seconds_per_tau=spt,
                  xdmf=False)
    assert below.stats["linear_solver"] == "direct"
    assert above.stats["linear_solver"] == "iterative"
    assert above.stats["newton_iterations"] == below.stats["newton_iterations"]
    assert above.stats["linear_iterations"] > 5 * below.stats["linear_iterations"]
    np.testing.assert_allclose(above.stretch, below.stretch, rtol=1e-8)
    # (two steps: the user's LU takes the few Krylov iterations of the direct default)
    mine = solve(p.with_values({"numerics.iterative_dofs": 2000, "numerics.n_steps": 2}),
                 tau / 6, seconds_per_tau=spt, xdmf=False, petsc_options={"pc_type": "lu"})
    assert mine.stats["linear_solver"] == "options"
    assert mine.stats["linear_iterations"] <= 8 * mine.stats["newton_iterations"]
    assert below.stats["linear_iterations"] <= 8 * below.stats["newton_iterations"]
    from gelswell.api import end_tau
    q = preset("free").with_values({"numerics.iterative_dofs": 1})
    tau1, spt1 = end_tau(q, hours=0.05)
    assert "linear_solver" not in solve(q, tau1, seconds_per_tau=spt1, xdmf=False).stats


#: gelswell 0.3.0's block preconditioner: the plain split, one V-cycle with Gauss-Seidel
PLAIN = {"fs_beta": "0", "fs_u_ksp_type": "preonly",
         "fs_u_pc_hypre_boomeramg_relax_type_all": "symmetric-SOR/Jacobi"}


@pytest.mark.slow
def test_the_augmentation_is_what_makes_the_free_gels_system_cheap():
    """The augmented fixed-stress split (fem/blockpc.py) against gelswell 0.3.0's plain one
    on the free gel at J0 = 15, where the displacement block alone is indefinite (the swollen
    layer's pore pressure): the same run, and at least a third fewer Krylov iterations (839
    against 1385 measured; docs/meshes.md: the plain split with the new, more exact
    displacement solve does not converge at all); a negative beta is one sentence.  The
    split is of the mixed pressure's system (numerics.pressure = mixed; auto takes the
    pointwise one at J0 = 15, whose system the split solves in 1423 iterations)."""
    from gelswell.api import end_tau
    from gelswell.fem.solver import solve
    p = preset("free").with_values({"material.J0": 15.0, "geometry.shape": "solid",
                                    "geometry.mesh": "sphere-octant-coarse",
                                    "numerics.pressure": "mixed",
                                    "numerics.linear_solver": "iterative",
                                    "numerics.stepping": "geometric", "numerics.n_steps": 12})
    tau, spt = end_tau(p, hours=0.05)
    new = solve(p, tau, seconds_per_tau=spt, xdmf=False)
    old = solve(p, tau, seconds_per_tau=spt, xdmf=False, petsc_options=PLAIN)
    assert new.stats["newton_iterations"] == old.stats["newton_iterations"]
    np.testing.assert_allclose(new.stretch, old.stretch, rtol=1e-8)
    assert new.stats["linear_iterations"] < 0.67 * old.stats["linear_iterations"]
    with pytest.raises(ParameterError, match="fs_beta -1.0 is not allowed"):
        solve(p, tau, seconds_per_tau=spt, xdmf=False, petsc_options={"fs_beta": "-1"})


def test_a_bad_linear_solver_is_one_sentence():
    with pytest.raises(ParameterError, match="numerics.linear_solver = 'lu' is not allowed"):
        preset("free").with_values({"numerics.linear_solver": "lu"})
    with pytest.raises(ParameterError, match="numerics.iterative_dofs = 0 is not allowed"):
        preset("free").with_values({"numerics.iterative_dofs": 0})


@pytest.mark.mpi
@pytest.mark.skipif(not UNDER_MPI, reason="needs mpirun -n 2")
def test_the_block_preconditioner_in_parallel_equals_the_serial_direct_run():
    """The default of big meshes (numerics.linear_solver = auto, here from 2000 unknowns on,
    so that the small octant takes it) on two ranks equals the serial direct run to 1e-8."""
    from mpi4py import MPI

    from gelswell.fem.solver import solve
    p, tau, spt = _block_case("solid", "sphere-octant-coarse")
    par = solve(p.with_values({"numerics.iterative_dofs": 2000}), tau, seconds_per_tau=spt,
                comm=MPI.COMM_WORLD, xdmf=False)
    serial = solve(p, tau, seconds_per_tau=spt, comm=MPI.COMM_SELF, xdmf=False)
    if MPI.COMM_WORLD.rank == 0:
        assert par.stats["linear_solver"] == "iterative"
        assert serial.stats["linear_solver"] == "direct"
        assert par.stats["newton_iterations"] == serial.stats["newton_iterations"]
        np.testing.assert_allclose(par.stretch, serial.stretch, rtol=1e-8)


@pytest.mark.mpi
@pytest.mark.skipif(not UNDER_MPI, reason="needs mpirun -n 2")
def test_octant_in_parallel_equals_serial():
    from mpi4py import MPI

    from gelswell.fem.solver import solve
    p = preset("membrane-2.24MPa").with_values(
        {**PRESWOLLEN["membrane-2.24MPa"], "geometry.shape": "solid",
         "geometry.mesh": "sphere-octant-coarse",
         "numerics.stepping": "geometric", "numerics.n_steps": 40})
    # the parallel run first: its forms are compiled by rank 0 alone (dolfinx's mpi_jit);
    # two serial runs compiling the same 3-D forms at once wait on each other's cache file
    # and one may time out, leaving the other rank alone in the next collective call
    par = solve(p, 0.5, seconds_per_tau=1.0, comm=MPI.COMM_WORLD, xdmf=False)
    serial = solve(p, 0.5, seconds_per_tau=1.0, comm=MPI.COMM_SELF, xdmf=False)
    if MPI.COMM_WORLD.rank == 0:
        assert par.stats["mpi_size"] == 2 and par.stats["dofs"] == serial.stats["dofs"]
        for k, v in serial.series.items():
            np.testing.assert_allclose(par.series[k], v, rtol=1e-8, atol=1e-8 * np.max(
                np.abs(v)) + 1e-12, err_msg=k)


#: a field split (u | the scalar fields) with exact sub-solves: a preconditioner that
#: solves the Jacobian exactly (Schur complement, full factorisation), built from the
#: fields' index sets of fem/snes.py
FIELD_SPLIT_LU = {"ksp_type": "fgmres", "ksp_rtol": "1e-12", "pc_type": "fieldsplit",
                  "pc_fieldsplit_type": "schur", "pc_fieldsplit_schur_fact_type": "full",
                  "pc_fieldsplit_schur_precondition": "selfp",
                  "fieldsplit_u_ksp_type": "preonly", "fieldsplit_u_pc_type": "lu"}


@pytest.mark.slow
@pytest.mark.parametrize("shape,mesh", [("sphere", None),
                                        ("axisymmetric", "sphere-axisymmetric-coarse")])
def test_a_field_split_by_name_gives_the_direct_solvers_result(shape, mesh):
    """-gelswell_pc_type fieldsplit splits the displacement from the scalar fields (mu in
    1-D, mu and p on a mesh: fieldsplit_mu / fieldsplit_mu_p); with exact sub-solves it
    gives the run of the default direct solver (docs/meshes.md)."""
    from gelswell.api import end_tau
    from gelswell.fem.solver import solve
    values = {"numerics.stepping": "geometric", "numerics.n_steps": 12}
    if mesh:
        values.update({**PRESWOLLEN["membrane-2.24MPa"], "geometry.shape": shape,
                       "geometry.mesh": mesh})
    p = preset("membrane-2.24MPa").with_values(values)
    tau, spt = end_tau(p, hours=0.05)
    scalars = "mu_p" if mesh else "mu"
    split = {**FIELD_SPLIT_LU, f"fieldsplit_{scalars}_ksp_type": "preonly",
             f"fieldsplit_{scalars}_pc_type": "lu"}
    a = solve(p, tau, seconds_per_tau=spt, xdmf=False)
    b = solve(p, tau, seconds_per_tau=spt, xdmf=False, petsc_options=split)
    assert a.stats["steps"] == b.stats["steps"] == 12
    np.testing.assert_allclose(b.stretch, a.stretch, rtol=1e-9)
    np.testing.assert_allclose(b.water_uptake, a.water_uptake, rtol=1e-7,
                               atol=1e-9 * np.max(np.abs(a.water_uptake)))


def _field_steps(folder: Path, name: str):
    """(vertex coordinates, {time: values}) of one field of fields.h5, vertices sorted by
    their coordinates (so that two partitions compare)."""
    import h5py
    with h5py.File(folder / "fields.h5") as f:
        geo = f["Mesh/mesh/geometry"][()]
        order = np.lexsort(geo.T[::-1])
        g = f[f"Function/{name}"]
        return geo[order], {k: g[k][()].reshape(len(geo), -1)[order] for k in g}


@pytest.mark.slow
@pytest.mark.skipif(UNDER_MPI, reason="starts its own processes")
def test_written_J_is_defined_on_the_axis_and_partition_free(tmp_path):
    """J in fields.xdmf was NaN on the axis (1 + u_r/r is 0/0 at the vertex) and depended on
    the MPI partition by up to 0.12 (det F of the P2 displacement in whichever cell owned
    the vertex); it is now lumped onto the vertices from the cells around each: finite
    everywhere, serial and mpirun -n 2 equal to 1e-10, and J0 in the stress-free start."""
    args = ["run", "--quiet", "--preset", "free", "--set", "material.J0=15", "--set",
            "geometry.shape=axisymmetric", "--set", "geometry.mesh=sphere-axisymmetric-coarse",
            "--hours", "0.5", "--set", "numerics.stepping=geometric",
            "--set", "numerics.n_steps=20"]
    assert gelswell_process(*args, "--out", tmp_path / "s").returncode == 0
    assert gelswell_process(*args, "--out", tmp_path / "p", mpi=2,
                            timeout=300).returncode == 0
    gs, js = _field_steps(tmp_path / "s", "J")
    gp, jp = _field_steps(tmp_path / "p", "J")
    np.testing.assert_allclose(gs, gp, atol=1e-14)
    assert set(js) == set(jp)
    for k in js:
        assert np.all(np.isfinite(js[k])) and np.all(np.isfinite(jp[k]))
        np.testing.assert_allclose(jp[k], js[k], rtol=1e-10)
    first = min(js, key=lambda k: float(k.replace("_", ".")))
    np.testing.assert_allclose(js[first], 15.0, rtol=1e-12)


@pytest.mark.slow
def test_a_failed_lagged_solve_is_retried_with_a_fresh_factorisation():
    """A mesh run reuses its LU for three Newton iterations (MESH_OPTIONS); where GMRES with
    the stale factorisation fails, the Newton solve is retried from the same start with the
    factorisation rebuilt at every iteration (fem/snes.py, snes_solve).  Forced here by one
    GMRES iteration at most: the run completes, counts its retried solves, and gives the
    default run's result (both converge Newton to the same tolerances)."""
    p = _on("axisymmetric", "sphere-axisymmetric-coarse", "membrane-2.24MPa").with_values(
        {"material.J0": 2.0})
    default = gelswell.simulate(p, hours=0.5)
    forced = gelswell.simulate(p, hours=0.5, petsc_options={"ksp_max_it": "1"})
    assert "refactored_solves" not in default.stats
    assert forced.stats["refactored_solves"] > 0
    t = default.time_s
    np.testing.assert_allclose(np.interp(t, forced.time_s, forced.series["stretch"]),
                               default.series["stretch"], atol=2e-5)


@pytest.mark.slow
@pytest.mark.parametrize("shape,mesh,tol", [("axisymmetric", "sphere-axisymmetric-coarse", 2e-3),
                                            ("solid", "sphere-octant-coarse", 1e-2)])
def test_the_stress_at_the_pole_and_the_equator_of_a_sphere_is_its_mean(shape, mesh, tol):
    """The bath's normal stress recorded where the axes leave it (stress_axis_Pa, ...) is,
    on a sphere, the bath's mean normal stress (the membrane's pressure), to the mesh's
    lumping error (measured 1.0e-3 and 8.5e-3 of it)."""
    p = _on(shape, mesh, "membrane-2.24MPa").with_values({"material.J0": 2.0})
    res = gelswell.simulate(p, hours=2)
    names = [k for k in res.series if k.startswith("stress_") and k.endswith("_Pa")]
    assert len(names) == (2 if shape == "axisymmetric" else 3)
    mean = res.series["surface_stress_Pa"]
    for name in names:
        assert np.max(np.abs(res.series[name] - mean)) < tol * np.max(np.abs(mean)), name
    assert not res.warnings
