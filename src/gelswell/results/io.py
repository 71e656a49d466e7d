"""Plain-file helpers of the results: CSV histories and JSON-safe values."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np


def read_history_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a ``history.csv`` (``#`` lines skipped) as float arrays."""
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if not ln.lstrip().startswith("#") and ln.strip()]
    reader = csv.reader(lines)
    header = next(reader)
    rows = [list(map(float, r)) for r in reader]
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def jsonable(obj):
    """``obj`` with NumPy scalars and arrays made plain and non-finite floats made None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    return obj
