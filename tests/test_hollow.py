"""The hollow shapes (``geometry.shape = "hollow-sphere"``, a spherical shell, and
``"hollow-cylinder"``, a tube in plane strain, of dry radii ``geometry.inner_radius`` and 1:
inner face impermeable and free of traction, outer face the bath), against independent
references:

* the final state (the shooting root of :class:`gelswell.model.shapes.Hollow`) against the
  solid shape's homogeneous root: equal for free swelling (a shell swells freely without
  stress), and converging as inner_radius^d in a membrane (d = 3 sphere, 2 cylinder: the
  far field of a small cavity in the Lame problem);
* the FEM (mixed weak form, the inner face a natural boundary) and the FD solver (the inner
  traction carried by the stress unknowns of :class:`gelswell.reduced.fd_shapes.HollowFV`)
  against that root at late times, each converging under refinement at its own order;
* FEM against FD over the transient;
* the FD water balance (volume change of the shell vs. the inflow through the bath face);
* the banded Jacobian against central differences; bad inner radii refused in one sentence.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_banded_jacobian_is_exact, one_sentence, run_cli

import gelswell
from gelswell.errors import ParameterError
from gelswell.model import equilibrium
from gelswell.model.parameters import Parameters, apply_values
from gelswell.reduced import fd

SHELL = {"geometry.inner_radius": 0.3, "membrane.law": "paper", "numerics.time_tol": 1e-5}
TIMES_H = (1.0, 5.0, 20.0)
#: hollow shape -> (its solid shape, its dimension)
HOLLOW = {"hollow-sphere": ("sphere", 3), "hollow-cylinder": ("cylinder", 2)}


def shell(shape="hollow-sphere", **kw) -> Parameters:
    return apply_values(Parameters(), {**SHELL, "geometry.shape": shape, **kw})


def solid_of(shape, law):
    return apply_values(Parameters(), {"geometry.shape": HOLLOW[shape][0], "membrane.law": law})


@pytest.mark.parametrize("shape", HOLLOW)
def test_free_shell_has_the_solid_root(shape):
    """Free swelling of a shell is homogeneous and stress free: the same stretch and J as
    the solid shape, found here by shooting (the hoop stretch of the inner face)."""
    solid = equilibrium.solve(solid_of(shape, "none"))
    for ri in (0.05, 0.3, 0.6):
        st = equilibrium.solve(shell(shape, **{"membrane.law": "none",
                                               "geometry.inner_radius": ri}))
        assert st.stretch == pytest.approx(solid.stretch, rel=1e-12)
        assert st.J == pytest.approx(solid.J, rel=1e-11)
        assert st.surface_stress_Pa == 0.0


@pytest.mark.parametrize("shape", HOLLOW)
def test_shell_root_tends_to_the_solid_as_the_hole_closes(shape):
    """In a membrane the shell's final state is not homogeneous; as the inner radius goes to
    0 its bath stretch and volume ratio tend to the solid shape's, the difference falling
    as inner_radius^d (the cavity's volume fraction): by 8 (sphere) or 4 (cylinder) per
    halving."""
    solid = equilibrium.solve(solid_of(shape, "paper"))
    factor = 2.0 ** HOLLOW[shape][1]
    d_lam, d_J = [], []
    for ri in (0.2, 0.1, 0.05):
        st = equilibrium.solve(shell(shape, **{"geometry.inner_radius": ri}))
        assert st.relative_residual <= 1e-12
        d_lam.append(st.stretch - solid.stretch)
        d_J.append(st.J - solid.J)
    assert all(d < 0 for d in d_lam) and all(d > 0 for d in d_J)
    for d in (d_lam, d_J):
        ratios = np.array(d[:-1]) / np.array(d[1:])
        assert np.all(np.abs(ratios - factor) < 0.04 * factor), ratios
    assert abs(d_lam[-1]) < 2e-3 * solid.stretch


@pytest.mark.parametrize("shape", HOLLOW)
def test_banded_jacobian_of_the_shell_is_exact(shape):
    prob = fd.ReducedProblem(shell(shape), n_points=10, grading=2.0)
    rng = np.random.default_rng(3)
    x = prob.initial_state()
    logs = ~prob.linear
    x[logs & (prob.shift > 0)] = 1.6 + 0.3 * rng.random(np.sum(logs & (prob.shift > 0)))
    x[logs & (prob.shift == 0)] = 1.8 + 0.3 * rng.random(np.sum(logs & (prob.shift == 0)))
    x[prob.linear] = 1e-2 * (1 + rng.random(np.sum(prob.linear)))
    J_old = prob.split(x)[0] * 0.98
    args = (J_old, 0.5 * prob.fluxes(x), 0.02, 0.5)
    assert_banded_jacobian_is_exact(prob, x, args, prob.bands)


@pytest.fixture(scope="module", params=list(HOLLOW))
def runs(request):
    """FD on 100 and 400 cells and FEM on 60 and 240 elements, to 400 h (the end is the
    final state to 1e-9); (shape, runs)."""
    shape = request.param
    p = shell(shape)
    out = {("fd", n): gelswell.simulate(p, solver="fd", hours=400, n_points=n)
           for n in (100, 400)}
    for n in (60, 240):
        out[("fem", n)] = gelswell.simulate(shell(shape, **{"numerics.n_elements": n}),
                                            solver="fem", hours=400)
    return shape, out


@pytest.mark.slow
def test_fd_and_fem_converge_to_the_shell_root(runs):
    """The late state of both solvers against the shooting root: FD second order in space
    (sphere: errors 2.5e-4, 7.6e-5, 2.1e-5 on 100-400 cells; cylinder 5.8e-4, 1.5e-4,
    3.9e-5), FEM faster (sphere 4.9e-5, 6.6e-6, 6.1e-7 on 60-240 elements; cylinder 1.7e-5,
    1.4e-6, 9.8e-8)."""
    shape, runs = runs
    root = equilibrium.solve(shell(shape)).stretch
    err = {k: abs(r.stretch[-1] - root) for k, r in runs.items()}
    fd_err = [err[("fd", n)] for n in (100, 400)]
    fem_err = [err[("fem", n)] for n in (60, 240)]
    fd_order = np.log(fd_err[0] / fd_err[1]) / np.log(4.0)       # over two halvings
    fem_order = np.log(fem_err[0] / fem_err[1]) / np.log(4.0)
    assert fd_order > 1.7, fd_order
    assert fem_order > 2.5, fem_order
    assert fd_err[-1] < 5e-5 and fem_err[-1] < 1e-6


@pytest.mark.slow
def test_fem_and_fd_agree_over_the_transient(runs):
    """The bath stretch of the finest runs at 1, 5 and 20 h agrees to 1e-4."""
    _, runs = runs
    a, b = runs[("fem", 240)], runs[("fd", 400)]
    for t in TIMES_H:
        sa = np.interp(t, a.time_h, a.stretch)
        sb = np.interp(t, b.time_h, b.stretch)
        assert abs(sa - sb) < 1e-4 * sb, (t, sa, sb)


@pytest.mark.slow
def test_shell_water_balance(runs):
    """The FD shell's volume change equals the theta-weighted inflow through its bath face
    (discrete conservation), and the FEM's its consistent inflow."""
    _, runs = runs
    for key in (("fd", 100), ("fem", 60)):
        res = runs[key]
        up, fl = res.water_uptake, res.flux_integral
        assert up[-1] > 0.1
        assert np.max(np.abs(fl - up)) <= 1e-7 * up[-1], key


@pytest.mark.parametrize("values, words", [
    ({"geometry.shape": "hollow-sphere"}, "needs its dry inner radius"),
    ({"geometry.shape": "hollow-sphere", "geometry.inner_radius": 1.0}, "between 0 and 1"),
    ({"geometry.shape": "sphere", "geometry.inner_radius": 0.2}, "only a hollow shape"),
])
def test_bad_inner_radius_is_refused(values, words):
    with pytest.raises(ParameterError, match=words):
        apply_values(Parameters(), values)


def test_cli_refuses_a_shell_without_its_radius(capsys):
    rc, _, err = run_cli(["run", "--solver", "fd", "--set", "geometry.shape=hollow-sphere"],
                         capsys)
    assert rc == 2
    assert "geometry.inner_radius" in one_sentence(err)
