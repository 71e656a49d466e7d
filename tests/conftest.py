"""Shared helpers of the test suite.

The reference formulas here are typed from docs/model.md (sections 3-6) on purpose,
independently of ``gelswell.model.constitutive``: the tests compare the library against them.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gelswell.model import constitutive as cl
from gelswell.model.presets import preset

ROOT = Path(__file__).resolve().parent.parent


# ------------------------------------------------------- processes, as a user runs them ----
def fresh_env(src: bool = True, **extra) -> dict:
    """The environment of a fresh process: this one's, without the MPI launcher's variables
    (a process a test starts under mpirun is a new MPI job), with ``src`` on the path
    (else the installed package)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}
    if src:
        env["PYTHONPATH"] = str(ROOT / "src")
    env.update(extra)
    return env


def run_process(args, *, timeout: float = 120, env=None, cwd=None, mpi: int = 0):
    """``python ARGS`` (under ``mpirun -n MPI`` if given) in a fresh process; its
    CompletedProcess (text output)."""
    cmd = [sys.executable, *map(str, args)]
    if mpi:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-n", str(mpi), *cmd]
    return subprocess.run(cmd, env=env or fresh_env(), cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def gelswell_process(*args, **kwargs):
    """``gelswell ARGS`` as a user runs it (:func:`run_process`)."""
    return run_process(["-m", "gelswell", *args], **kwargs)


def run_cli(argv, capsys):
    """(exit status, stdout, stderr) of ``gelswell ARGV`` run in-process."""
    from gelswell.cli import main
    try:
        rc = main(list(map(str, argv)))
    except SystemExit as exc:  # argparse: --help, usage errors
        rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    out, err = capsys.readouterr()
    return rc, out, err


PROGRESS_LINE = re.compile(r"^gelswell: \S+ \S+: t = \S+ h of \S+ h, \d+ steps")


def one_sentence(err: str) -> str:
    """The one line of an error message (no traceback, a full sentence)."""
    assert "Traceback" not in err, err
    # the progress lines of a run whose stderr is not a terminal (every 30 s) are no message
    lines = [ln for ln in err.splitlines() if ln.strip() and not PROGRESS_LINE.match(ln)]
    assert len(lines) == 1, err
    assert lines[0].rstrip().endswith((".", ")")), err
    return lines[0]


# ------------------------------------------------------------------ references ----
def ref_mu_mix(J, alpha, chi0, chi1):
    """docs/model.md section 3 (eq. 11), in kT."""
    return (np.log((J - 1) / J) + (1 - 1 / alpha) / J + (chi0 - chi1) / J**2
            + 4 * chi1 / J**3 - 3 * chi1 / J**4)


def ref_W_mix(J, alpha, chi0, chi1):
    """docs/model.md section 3: W_mix(J) = (J-1) ln((J-1)/J) - ln(J)/alpha + chi(J) (J-1)/J."""
    chi = chi0 + chi1 * (J - 1) / J**2
    return (J - 1) * np.log((J - 1) / J) - np.log(J) / alpha + chi * (J - 1) / J


def ref_permeability(J, beta, delta):
    """docs/model.md section 4: D(J)/D0 = (J - 1 + delta) J^(beta - 1)."""
    return (J - 1 + delta) * J ** (beta - 1)


def ref_membrane_pressure(lam, law, g_m, h_over_a):
    """docs/model.md section 5, in kT/Omega."""
    if law == "none":
        return 0.0
    if law == "paper":        # eq. 21 of the paper
        return 2 * g_m * h_over_a * (lam**2 - lam**-4)
    if law == "thin-shell":
        return 2 * g_m * h_over_a * (lam**-1 - lam**-7)
    raise AssertionError(law)


def ref_equilibrium_residual(lam, n, alpha, chi0, chi1, law, g_m, h_over_a):
    """docs/model.md section 6: mu_mix(lam^3) + n (lam^2 - 1)/lam^3 + P_m(lam)."""
    return (ref_mu_mix(lam**3, alpha, chi0, chi1) + n * (lam**2 - 1) / lam**3
            + ref_membrane_pressure(lam, law, g_m, h_over_a))


def reference_rtol() -> float:
    """Tolerance against the outputs of 0.2.0 (tests/data/reference-0.2.0/README.md): 1e-12
    with the dolfinx that wrote them (0.5.x), 1e-10 with another one (other round-off)."""
    import dolfinx
    return 1e-12 if dolfinx.__version__.startswith("0.5.") else 1e-10


def assert_banded_jacobian_is_exact(prob, x, args, bands):
    """The banded Jacobian of a reduced problem at ``x`` equals central differences of its
    residual (no entry outside the band: ``bands`` = (lower, upper))."""
    ab = prob.jacobian_banded(x, *args)
    lo, up = bands
    n = prob.size
    A = np.zeros((n, n))
    for j in range(n):
        for i in range(max(0, j - up), min(n, j + lo + 1)):
            A[i, j] = ab[up + i - j, j]
    A_fd = np.zeros((n, n))
    for j in range(n):
        h = 1e-6 * abs(x[j])
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        A_fd[:, j] = (prob.residual(xp, *args) - prob.residual(xm, *args)) / (2 * h)
    assert np.max(np.abs(A - A_fd)) <= 1e-7 * np.max(np.abs(A))


def observed_orders(values: dict[int, np.ndarray]) -> np.ndarray:
    """Observed orders between successive refinements (factor 2) against the last entry."""
    keys = sorted(values)
    ref = values[keys[-1]]
    err = [np.abs(values[k] - ref) for k in keys[:-1]]
    return np.array([np.log2(e0 / e1) for e0, e1 in zip(err[:-1], err[1:])])


def fd_time_orders(params) -> np.ndarray:
    """FD solver: refine n_steps (24, 48, 96; reference 384) at a fixed growth parameter c
    (nested grids) on 40 points to tau = 1; the observed orders of the surface stretch at
    four grid times."""
    from gelswell import stepping
    from gelswell.reduced import fd
    tau_end = 1.0
    c = stepping.growth_rate(tau_end, 240, params.numerics.first_step)
    s = np.array([0.5, 2 / 3, 5 / 6, 1.0])               # fractions of the map: grid points
    taus = tau_end * np.expm1(c * s) / np.expm1(c)
    values = {}
    for m in (24, 48, 96, 384):
        res = fd.solve(params, tau_end, seconds_per_tau=1.0, n_points=40, n_steps=m,
                       growth_rate=c)
        idx = [int(np.argmin(np.abs(res.tau - t))) for t in taus]
        assert np.allclose(res.tau[idx], taus, rtol=1e-12)
        values[m] = res.stretch[idx]
    return observed_orders(values)


def fd_space_orders(params) -> np.ndarray:
    """FD solver: refine n_points (25, 50, 100; reference 400) on one 60-step time grid to
    tau = 10; the observed orders of the surface stretch at tau = 0.07 and 10."""
    from gelswell.reduced import fd
    values = {}
    for n in (25, 50, 100, 400):
        res = fd.solve(params, 10.0, seconds_per_tau=1.0, n_points=n, n_steps=60)
        assert res.tau.size == 61                        # same time grid for every n
        values[n] = res.stretch[[45, 60]]
    return observed_orders(values)


def central_diff(f, x, h):
    """Fourth-order central difference f'(x) (error O(h^4))."""
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h)


@pytest.fixture(scope="session")
def ref():
    """The reference formulas of docs/model.md, typed independently of the library."""
    return SimpleNamespace(mu_mix=ref_mu_mix, W_mix=ref_W_mix, permeability=ref_permeability,
                           membrane_pressure=ref_membrane_pressure,
                           equilibrium_residual=ref_equilibrium_residual,
                           central_diff=central_diff)


# --------------------------------------------------------------- coefficients ----
@pytest.fixture(scope="session")
def paper_coeffs():
    """Dimensionless groups of the paper's 2.24 MPa case (membrane law eq. 21)."""
    return cl.Coefficients.from_parameters(preset("membrane-2.24MPa"))


#: A made-up material with a strong chi1 and a shifted permeability, so that every term of
#: the constitutive law matters in the derivative checks (not only the paper's values).
STRONG = dict(n=3e-2, alpha=50.0, chi0=0.3, chi1=0.6, beta=2.0, delta=0.07, g_m=0.02,
              h_over_a=0.1)


@pytest.fixture
def strong_values():
    """The made-up material as a dict of Coefficients arguments (without the law)."""
    return dict(STRONG)


@pytest.fixture(scope="session", params=["paper", "strong"])
def coeffs(request):
    if request.param == "paper":
        return cl.Coefficients.from_parameters(preset("membrane-2.24MPa"))
    return cl.Coefficients(**STRONG, law="paper")


# ------------------------------------------------------------------ test order ----
#: the files whose tests take longest (seconds of one process, measured: make check's
#: durations), run first, so that pytest-xdist's processes (make check: one file each at a
#: time) finish together; the other files follow in their usual order
HEAVY_FILES = ("test_paper.py", "test_meshes.py", "test_demos.py", "test_stability.py",
               "test_faults.py", "test_robustness.py", "test_fitting.py", "test_hollow.py",
               "test_sweep.py", "test_fem.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(HEAVY_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))   # stable: file order
