#!/usr/bin/env python3
"""The outputs of a set of runs, made by two versions of gelswell, compared to 1e-12.

A refactor proves itself with it: the same cases are run by the version before and the
version after, and every number of every file they write is compared.

    # the version before, from a clean checkout of it (git worktree), into BEFORE:
    git worktree add /tmp/gelswell-before <commit>
    PYTHONPATH=/tmp/gelswell-before/src .venv/bin/python scripts/compare_runs.py run BEFORE
    # the version after (this checkout), into AFTER, then the comparison:
    .venv/bin/python scripts/compare_runs.py run AFTER
    .venv/bin/python scripts/compare_runs.py compare BEFORE AFTER [--rtol 1e-12]

The cases (:data:`CASES`): the three paper presets on both solvers (1-D sphere, adaptive
steps), the cylinder and the bonded layer on both, the geometric grid on both, a run that
stops after failed steps (its partial files), and one coarse mesh of each kind (the
axisymmetric sphere and the 3-D octant).  ``run`` calls the command line (``gelswell run``),
so that every file a run writes is made as a user's run makes it.

``compare`` reads, for each case present in both folders: ``history.csv`` (every column),
``profiles.npz`` (every array), ``summary.json`` (every number and string, except the wall
times; the run folder's path in a message reads DIR) and, where written, ``fields.h5``
(every dataset).  A number differs when
``|a - b| > rtol * max(|a|, |b|, scale)`` with ``scale`` the largest magnitude of its
column or array (so that values crossing zero are compared at the column's size).  It
prints one line per case and file and exits 1 if anything differs or is missing; a key that
only the second version writes (a new parameter, a new output) passes only if named by
``--allow-added`` (a summary key, which allows everything below it, or ``history.COLUMN``
for a new column of ``history.csv``), and is listed.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / "meshes"
#: case name -> the arguments of ``gelswell run`` after ``--out DIR``
CASES: dict[str, list[str]] = {}
for _p, _tag in (("free", "free"), ("membrane-1.14MPa", "m114"), ("membrane-2.24MPa", "m224")):
    for _solver in ("fem", "fd"):
        CASES[f"{_solver}-{_tag}"] = ["--preset", _p, "--solver", _solver]
for _solver in ("fem", "fd"):
    CASES[f"{_solver}-cylinder-m114"] = ["--preset", "membrane-1.14MPa", "--solver", _solver,
                                        "--set", "geometry.shape=cylinder"]
    CASES[f"{_solver}-slab-free"] = ["--preset", "free", "--solver", _solver,
                                     "--set", "geometry.shape=slab"]
    CASES[f"{_solver}-geometric-m224"] = ["--preset", "membrane-2.24MPa", "--solver", _solver,
                                          "--set", "numerics.stepping=geometric"]
# a run whose steps fail (one Newton iteration allowed): the partial result and its message
CASES["fem-fails"] = ["--preset", "free", "--set", "numerics.snes_max_it=1",
                      "--set", "numerics.max_cutbacks=1"]
CASES["fd-fails"] = ["--preset", "free", "--solver", "fd", "--set", "numerics.snes_max_it=1",
                     "--set", "numerics.max_cutbacks=1"]
CASES["mesh-axisymmetric-free"] = [
    "--preset", "free", "--hours", "5", "--set", "material.J0=15",
    "--set", "geometry.shape=axisymmetric",
    "--set", f"geometry.mesh={MESHES / 'sphere-axisymmetric-coarse.msh'}"]
CASES["mesh-octant-m224"] = [
    "--preset", "membrane-2.24MPa", "--hours", "2", "--set", "material.J0=2",
    "--set", "geometry.shape=solid",
    "--set", f"geometry.mesh={MESHES / 'sphere-octant-coarse.msh'}"]
#: summary.json keys whose values are measured, not computed (never compared)
UNCOMPARED = {"wall_s"}


def run(out: Path, only: list[str] | None) -> int:
    """Every case (or those of ``only``) into ``out/<case>/``; the exit codes in
    ``out/exit_codes.json``."""
    out.mkdir(parents=True, exist_ok=True)
    codes = {}
    exe = [sys.executable, "-m", "gelswell"]
    for name, args in CASES.items():
        if only and name not in only:
            continue
        folder = out / name
        if folder.exists():
            subprocess.run(["rm", "-rf", str(folder)], check=True)
        r = subprocess.run([*exe, "run", "--quiet", "--out", str(folder), *args],
                           capture_output=True, text=True, env=dict(os.environ))
        codes[name] = r.returncode
        last = (r.stdout.strip().splitlines() or r.stderr.strip().splitlines() or [""])[-1]
        print(f"{name:<26} exit {r.returncode}  {last[:110]}", flush=True)
    (out / "exit_codes.json").write_text(json.dumps(codes, indent=1) + "\n")
    return 0


def _worst(a: np.ndarray, b: np.ndarray) -> float:
    """The largest |a - b| / max(|a|, |b|, the array's largest magnitude); arrays that are
    not numbers (names) are equal (0) or not (inf)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind not in "biuf" or b.dtype.kind not in "biuf":
        return 0.0 if a.shape == b.shape and bool(np.all(a == b)) else math.inf
    a, b = a.astype(float), b.astype(float)
    if a.shape != b.shape:
        return math.inf
    if a.size == 0:
        return 0.0
    if not np.array_equal(np.isnan(a), np.isnan(b)):
        return math.inf
    ok = ~np.isnan(a)
    a, b = a[ok], b[ok]
    if a.size == 0:
        return 0.0
    scale = max(float(np.max(np.abs(a))), float(np.max(np.abs(b))))
    if scale == 0.0:
        return 0.0
    return float(np.max(np.abs(a - b)) / scale)


def _history(path: Path) -> dict[str, np.ndarray]:
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    head = lines[0].split(",")
    rows = [[float(x) if x else math.nan for x in ln.split(",")] for ln in lines[1:]]
    data = np.array(rows, dtype=float).reshape(len(rows), len(head))
    return {h: data[:, j] for j, h in enumerate(head)}


def _leaves(obj, prefix=""):
    """(path, value) of every leaf of a JSON tree."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def _added(key: str, added) -> bool:
    """Whether ``key`` (a summary leaf, ``a.b[0].c``) is one of ``added`` or lies below one."""
    return any(key == k or key.startswith(k + ".") or key.startswith(k + "[") for k in added)


def _summary_diff(a: dict, b: dict, added=()) -> tuple[float, list[str], bool]:
    """(the largest difference of the numbers, notes, whether anything but a number
    differs: a key in one only, not allowed by ``added``, or another string)."""
    la = {k: v for k, v in _leaves(a) if k.split(".")[-1] not in UNCOMPARED}
    lb = {k: v for k, v in _leaves(b) if k.split(".")[-1] not in UNCOMPARED}
    allowed = {k for k in set(lb) - set(la) if _added(k, added)}
    other = sorted((set(la) ^ set(lb)) - allowed)
    notes = [f"only in one: {k}" for k in other]
    notes += [f"added (allowed): {k} = {lb[k]!r}" for k in sorted(allowed)]
    worst = 0.0
    for k in sorted(set(la) & set(lb)):
        x, y = la[k], lb[k]
        num = (int, float)
        if isinstance(x, num) and isinstance(y, num) and not isinstance(x, bool):
            w = _worst(np.array([x]), np.array([y]))
            worst = max(worst, w)
            if w > 0:
                notes.append(f"{k}: {x!r} / {y!r}")
        elif x != y:
            notes.append(f"{k}: {x!r} / {y!r}")
            other.append(k)
    return worst, notes, bool(other)


def _fields(path: Path) -> dict[str, np.ndarray]:
    import h5py
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()])
                     if isinstance(obj, h5py.Dataset) else None)
    return out


def compare(a: Path, b: Path, rtol: float, added=()) -> int:
    names = sorted(p.name for p in a.iterdir() if p.is_dir())
    names_b = sorted(p.name for p in b.iterdir() if p.is_dir())
    ok = names == names_b and bool(names)
    if names != names_b:
        print(f"the cases differ: {sorted(set(names) ^ set(names_b))}")
    codes = [json.loads((d / "exit_codes.json").read_text()) for d in (a, b)]
    if codes[0] != codes[1]:
        print(f"the exit codes differ: {codes[0]} / {codes[1]}")
        ok = False
    print(f"{'case':<26} {'file':<14} {'items':>6} {'largest difference':>20}")
    for name in names:
        if name not in names_b:
            continue
        da, db = a / name, b / name
        files_a = sorted(p.name for p in da.iterdir() if not p.name.startswith("."))
        files_b = sorted(p.name for p in db.iterdir() if not p.name.startswith("."))
        if files_a != files_b:
            print(f"{name:<26} files differ: {files_a} / {files_b}")
            ok = False
        for fname in ("history.csv", "profiles.npz", "summary.json", "fields.h5"):
            if not ((da / fname).is_file() and (db / fname).is_file()):
                continue
            notes = []
            other = False
            if fname == "history.csv":
                ha, hb = _history(da / fname), _history(db / fname)
                new = [k for k in hb if k not in ha and f"history.{k}" in added]
                notes = [f"added column (allowed): {k}" for k in new]
                hb = {k: v for k, v in hb.items() if k not in new}
                items = list(ha)
                worst = (max(_worst(ha[k], hb[k]) for k in ha) if list(ha) == list(hb)
                         else math.inf)
            elif fname == "profiles.npz":
                with np.load(da / fname) as za, np.load(db / fname) as zb:
                    items = list(za.files)
                    worst = (max((_worst(za[k], zb[k]) for k in za.files), default=0.0)
                             if sorted(za.files) == sorted(zb.files) else math.inf)
            elif fname == "summary.json":
                # the folder's own name in a message is no difference
                sa = json.loads((da / fname).read_text().replace(str(da), "DIR"))
                sb = json.loads((db / fname).read_text().replace(str(db), "DIR"))
                items = list(_leaves(sa))
                worst, notes, other = _summary_diff(sa, sb, added)
            else:
                fa, fb = _fields(da / fname), _fields(db / fname)
                items = list(fa)
                worst = (max((_worst(fa[k], fb[k]) for k in fa), default=0.0)
                         if sorted(fa) == sorted(fb) else math.inf)
            bad = worst > rtol or other
            ok = ok and not bad
            print(f"{name:<26} {fname:<14} {len(items):>6} {worst:>20.3e}"
                  + ("  DIFFERS" if bad else ""))
            for n in notes[:8]:
                print(f"{'':<26}   {n[:150]}")
    print("identical to rtol %g" % rtol if ok else "DIFFER (rtol %g)" % rtol)
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the cases into OUT")
    r.add_argument("out", type=Path)
    r.add_argument("--only", nargs="+", choices=sorted(CASES), help="these cases only")
    c = sub.add_parser("compare", help="compare two folders of runs")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    c.add_argument("--rtol", type=float, default=1e-12)
    c.add_argument("--allow-added", nargs="+", default=[], metavar="KEY",
                   help="summary.json keys that may appear in B only (a new parameter, e.g. "
                   "parameters.material.permeability); each is listed")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        return run(args.out, args.only)
    return compare(args.a, args.b, args.rtol, set(args.allow_added))


if __name__ == "__main__":
    sys.exit(main())
