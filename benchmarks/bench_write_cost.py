"""The cost of writing a run's files every ``driver.EVERY_S`` of wall time (30 s), so that a
SIGKILL loses at most the last 30 s of work: a long 1-D run timed with the default and with
writes every second (about 30 times more of them), interleaved; the difference per write
gives the cost of the default's writes as a fraction of the run.

    .venv/bin/python benchmarks/bench_write_cost.py [--steps 8000] [--repeats 3]

Nothing here asserts.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import gelswell
import gelswell.driver as driver


def one(every: float, steps: int, out: Path) -> tuple[float, int]:
    """(wall time, files written) of the free gel's FD run on ``steps`` geometric steps."""
    driver.EVERY_S = every
    calls = [0]
    write = driver.Run._write

    def counted(self, *a, **k):
        calls[0] += 1
        return write(self, *a, **k)

    driver.Run._write = counted
    try:
        p = gelswell.preset("free").with_values({"numerics.stepping": "geometric",
                                                 "numerics.n_steps": steps})
        t0 = time.perf_counter()
        gelswell.simulate(p, "fd", hours=20, out_dir=out)
        return time.perf_counter() - t0, calls[0]
    finally:
        driver.Run._write = write


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=8000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    base, often = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            base.append(one(30.0, args.steps, Path(tmp) / f"a{k}"))
            often.append(one(1.0, args.steps, Path(tmp) / f"b{k}"))
    b = min(w for w, _ in base)
    o = min(w for w, _ in often)
    n = max(n for _, n in often) - min(n for _, n in base)
    print(f"{args.steps} steps: {b:.2f} s with writes every 30 s, {o:.2f} s every 1 s "
          f"({n} writes)")
    if n:
        per = max(o - b, 0.0) / n
        print(f"cost per write {per * 1e3:.2f} ms: {per / 30.0:.2e} of the run's time at one "
              "write per 30 s")


if __name__ == "__main__":
    main()
