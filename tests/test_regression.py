"""Outputs are unchanged against version 0.2.0 (reference files in tests/data/reference-0.2.0).

The references were written by ``gelswell run --preset P --quiet`` (20 h, the defaults of
0.2.0, which are today's with ``numerics.stepping = geometric``) and
``gelswell paper --quick`` of version 0.2.0 with dolfinx 0.5.2, before the code was
restructured.  Every number of ``history.csv`` and of ``summary.json`` (except wall times)
must agree to 1e-12 relative (1e-10 under another dolfinx version, whose round-off differs);
the ``paper_table.csv`` numbers are compared in tests/test_paper.py.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import reference_rtol

from gelswell.cli import main
from gelswell.model.presets import PAPER_CASES
from gelswell.results import read_history_csv

REF = Path(__file__).parent / "data" / "reference-0.2.0"


RTOL = reference_rtol()
#: summary entries that are measurements of the machine, not results
VOLATILE = {"wall_s"}


def _numbers(d, prefix=""):
    """Flat {path: number} of the numeric leaves of a JSON object."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_numbers(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and k not in VOLATILE:
            out[key] = float(v)
    return out


def assert_close(new: float, old: float, what: str) -> None:
    if math.isnan(old):
        assert math.isnan(new), what
        return
    assert new == pytest.approx(old, rel=RTOL, abs=1e-300), what


@pytest.fixture(scope="module", params=PAPER_CASES)
def run_dir(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param)
    # geometric steps: the time grid of 0.2.0 (adaptive steps are the default since 0.3.0),
    # and MUMPS, the LU of 0.2.0 (serial 1-D runs use PETSc's own LU since 0.3.0: the same
    # results but for round-off, up to 2e-11 in surface_osmotic_normalised)
    from petsc4py import PETSc
    opts = PETSc.Options()
    opts["gelswell_pc_factor_mat_solver_type"] = "mumps"
    try:
        assert main(["run", "--preset", request.param, "--quiet", "--set",
                     "numerics.stepping=geometric", "--out", str(out)]) == 0
    finally:
        opts.delValue("gelswell_pc_factor_mat_solver_type")
    return request.param, out


@pytest.mark.slow
def test_history_matches_0_2_0(run_dir):
    case, out = run_dir
    old = read_history_csv(REF / case / "history.csv")
    new = read_history_csv(out / "history.csv")
    assert set(old) <= set(new), "a column of 0.2.0 is missing"
    for col, ref in old.items():
        assert new[col].shape == ref.shape, col
        np.testing.assert_allclose(new[col], ref, rtol=RTOL, atol=0, err_msg=col)


def test_summary_matches_0_2_0(run_dir):
    case, out = run_dir
    old = json.loads((REF / case / "summary.json").read_text())
    new = json.loads((out / "summary.json").read_text())
    assert set(old) <= set(new), "a key of 0.2.0 is missing"
    for key in ("solver", "complete", "message", "time_scale", "time_to_fraction_definition"):
        assert new[key] == old[key], key
    new_n, old_n = _numbers(new), _numbers(old)
    assert set(old_n) <= set(new_n)
    for key, v in old_n.items():
        assert_close(new_n[key], v, key)
