#!/usr/bin/env python3
"""Compare the history.csv of two gelswell runs (e.g. dolfinx 0.5 on Debian 12, 0.9 on Debian 13).

    python3 scripts/compare_versions.py A B [--column stretch] [--rtol 1e-10]

A and B are either two run folders (each with a history.csv) or two folders of run folders
(A/free/history.csv, A/membrane-2.24MPa/history.csv, ...: every sub-folder present in both is
compared). For each pair it prints the number of rows, the largest difference of the times
(time_s, relative) and the largest relative difference of each compared column, and exits
with status 1 if a history has another number of rows, other times, or a difference above
--rtol. Only the standard library is used, so any python3 runs it.

Typical use (from the project's root, as root):
    for P in free membrane-1.14MPa membrane-2.24MPa; do
        .venv/bin/gelswell run --preset $P --quiet --out /tmp/cmp/deb12/$P; done
    bash scripts/debian13.sh sh -c 'for P in free membrane-1.14MPa membrane-2.24MPa; do
        .venv/bin/gelswell run --preset $P --quiet --out /work/out/cmp/$P || exit; done'
    python3 scripts/compare_versions.py /tmp/cmp/deb12 \
        /var/cache/gelswell/debian13-chroot/work/out/cmp
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path


def read_history(path: Path) -> tuple[str, dict[str, list[float]]]:
    """(the '#' first line, {column: values}) of a history.csv."""
    with open(path, newline="") as fh:
        lines = fh.read().splitlines()
    comment = lines[0] if lines and lines[0].startswith("#") else ""
    rows = list(csv.reader(line for line in lines if line and not line.startswith("#")))
    head, data = rows[0], rows[1:]
    return comment, {name: [float(r[j]) for r in data] for j, name in enumerate(head)}


def max_rel_diff(a: list[float], b: list[float]) -> float:
    """max |a - b| / max(|a|, |b|) over the pairs (0 where both are 0)."""
    worst = 0.0
    for x, y in zip(a, b):
        scale = max(abs(x), abs(y))
        if scale > 0:
            worst = max(worst, abs(x - y) / scale)
        elif not (math.isfinite(x) and math.isfinite(y)):
            return math.inf
    return worst


def pairs(a: Path, b: Path) -> list[tuple[str, Path, Path]]:
    if (a / "history.csv").is_file() and (b / "history.csv").is_file():
        return [(a.name, a / "history.csv", b / "history.csv")]
    names = sorted(p.name for p in a.iterdir() if (p / "history.csv").is_file()
                   and (b / p.name / "history.csv").is_file()) if a.is_dir() else []
    return [(n, a / n / "history.csv", b / n / "history.csv") for n in names]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--column", action="append", default=None,
                    help="column to compare (repeatable; default: stretch)")
    ap.add_argument("--rtol", type=float, default=1e-10,
                    help="largest relative difference allowed (default 1e-10)")
    args = ap.parse_args(argv)
    columns = args.column or ["stretch"]
    found = pairs(args.a, args.b)
    if not found:
        print(f"no history.csv common to {args.a} and {args.b}", file=sys.stderr)
        return 2
    ok = True
    print(f"{'case':<24} {'rows':>6} {'time_s':>10} " + " ".join(f"{c:>18}" for c in columns))
    for name, pa, pb in found:
        ca, ha = read_history(pa)
        cb, hb = read_history(pb)
        na, nb = len(ha["time_s"]), len(hb["time_s"])
        if na != nb:
            print(f"{name:<24} rows differ: {na} against {nb}")
            ok = False
            continue
        dt = max_rel_diff(ha["time_s"], hb["time_s"])
        diffs = [max_rel_diff(ha[c], hb[c]) for c in columns]
        print(f"{name:<24} {na:>6} {dt:>10.2e} " + " ".join(f"{d:>18.3e}" for d in diffs))
        if ca != cb:
            print(f"{'':<24} first lines differ: {ca!r} / {cb!r}")
        ok = ok and dt <= args.rtol and all(d <= args.rtol for d in diffs)
    print("agree" if ok else f"DIFFER (rtol {args.rtol:g})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
