"""Stress and pressure profiles of the FEM solver against the independent FD solver
(docs/verification.md, "Profiles"; ``benchmarks/profiles_fem_fd.py`` prints the tables).

At default settings, for the free gel and the 2.24 MPa membrane, at every profile output time
from 1e-3 h on, the profiles of J, mu, sigma_r, sigma_t and the pore pressure agree within
2e-2 of each field's largest magnitude, and within 2e-3 from 0.1 h on.  The FD reference has
800 points (it agrees with itself at 3200 points within 4.4e-4 from 1e-3 h on); the free
gel's total radial stress is >= 0 (its core in tension) at every output time.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

import gelswell
from gelswell.model.presets import preset

FIELDS = ("J", "mu_normalised", "sigma_r_Pa", "sigma_t_Pa", "pore_pressure_Pa")
FD_POINTS = 800


@pytest.fixture(scope="module", params=["free", "membrane-2.24MPa"])
def pair(request):
    # the same (geometric) steps for both solvers: near equilibrium the stresses are small
    # differences, and two solvers on different adaptive steps differ there by their time
    # errors (percents of the late stress at 20 h), not by their profiles
    p = preset(request.param).with_values({"numerics.stepping": "geometric"})
    fem = gelswell.simulate(p, solver="fem", hours=20)
    fd = gelswell.simulate(p, solver="fd", hours=20, n_points=FD_POINTS)
    return request.param, fem, fd


def differences(fem, fd):
    """[(t_h, {field: max |fem - fd| / max |fd|})] at the common output times (tau > 0)."""
    np.testing.assert_allclose(fem.profile_tau, fd.profile_tau, rtol=1e-12)
    rows = []
    for k, tau in enumerate(fem.profile_tau):
        if tau == 0:
            continue
        d = {}
        for f in FIELDS:
            ref = PchipInterpolator(fd.coord, fd.profiles[f][k])(fem.coord)
            d[f] = float(np.max(np.abs(fem.profiles[f][k] - ref))
                         / np.max(np.abs(fd.profiles[f][k])))
        rows.append((tau * fem.seconds_per_tau / 3600.0, d))
    return rows


@pytest.mark.slow
def test_profiles_agree_with_fd(pair):
    name, fem, fd = pair
    rows = differences(fem, fd)
    assert sum(t >= 1e-3 for t, _ in rows) >= 8
    for t_h, d in rows:
        if t_h >= 0.1:
            assert max(d.values()) < 2e-3, (name, t_h, d)
        elif t_h >= 1e-3:
            assert max(d.values()) < 2e-2, (name, t_h, d)


def test_free_gel_radial_stress_is_not_negative(pair):
    name, fem, _ = pair
    if name != "free":
        pytest.skip("the free gel only")
    for k in range(1, len(fem.profile_tau)):
        s = fem.profiles["sigma_r_Pa"][k]
        assert s.min() >= -1e-3 * np.abs(s).max(), (k, s.min(), np.abs(s).max())


def test_recovered_stresses_are_consistent(pair):
    """sigma_t = sigma'_t - p and sigma_r = sigma'_r - p hold in the outputs."""
    _, fem, _ = pair
    P = fem.profiles
    p = P["pore_pressure_Pa"]
    np.testing.assert_allclose(P["sigma_r_Pa"], P["sigma_eff_r_Pa"] - p, atol=1e-6)
    np.testing.assert_allclose(P["sigma_t_Pa"], P["sigma_eff_t_Pa"] - p, atol=1e-6)
