"""Rows of the tables that set computed numbers beside reported ones (the paper table)."""
from __future__ import annotations

import math


def relative_difference(computed: float, paper: float) -> float:
    """(computed - paper) / |paper|, NaN where it has no meaning."""
    if paper is None or not math.isfinite(paper) or paper == 0 or not math.isfinite(computed):
        return math.nan
    return (computed - paper) / abs(paper)


def table_row(key, quantity, case, unit, paper, computed, comment="") -> dict:
    """One row of :func:`paper_table` (``rel_diff`` = (computed - paper) / |paper|)."""
    return dict(key=key, quantity=quantity, case=case, unit=unit, paper=paper,
                computed=float(computed), rel_diff=relative_difference(float(computed), paper),
                comment=comment)
