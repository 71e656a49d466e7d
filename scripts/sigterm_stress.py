"""SIGTERM at random times into runs: every one must end with status 143, a complete
``summary.json`` (valid JSON, ``complete: false``, its series of equal lengths) and no
temporary files (docs/robustness.md).

    .venv/bin/python scripts/sigterm_stress.py [--count 50] [--solvers fem,fd] [--seed 1]

The FEM run is the free preset on geometric steps (numerics.n_steps = 400000, as the probe
that found a signal landing inside the recorder), the FD run the same with the fd solver.
Each run is signalled after a uniformly random delay between 0.2 s and 6 s after it starts
(in the first half second Python is still starting: the default action ends it, status -15,
143 in a shell, and it must leave no folder).
Prints one line per run and a summary; exit 1 if any run ends otherwise.
"""
from __future__ import annotations

import argparse
import json
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RUNS = {
    "fem": ["--preset", "free", "--set", "numerics.stepping=geometric", "--set",
            "numerics.n_steps=400000"],
    "fd": ["--preset", "free", "--solver", "fd", "--set", "numerics.stepping=geometric",
           "--set", "numerics.n_steps=400000"],
}


def check(folder: Path, rc: int) -> str | None:
    """What is wrong with the interrupted run in ``folder``, or None.  A process that the
    signal ends while Python is still starting (before gelswell's handler is installed) is
    killed by the default action: status -15, which a shell reports as 143; it must have
    left no folder, since it made none."""
    if rc == -signal.SIGTERM and not folder.exists():
        return None
    if rc != 143:
        return f"status {rc}"
    left = [p.name for p in folder.iterdir() if p.name.endswith(".tmp")] if folder.exists() \
        else []
    if left:
        return "temporary files " + ", ".join(left)
    summary = folder / "summary.json"
    if not summary.exists():
        return None if not folder.exists() or not any(folder.iterdir()) else "no summary.json"
    try:
        s = json.loads(summary.read_text())
    except ValueError as e:
        return f"summary.json is not JSON ({e})"
    if s.get("complete") is not False:
        return f"summary.json says complete = {s.get('complete')!r}"
    if "in progress" in str(s.get("message", "")):
        return "summary.json still says the run is in progress"
    history = folder / "history.csv"
    if history.exists():
        lines = [ln for ln in history.read_text().splitlines() if ln and not ln.startswith("#")]
        widths = {len(ln.split(",")) for ln in lines}
        if len(widths) > 1:
            return f"history.csv rows of unequal widths {sorted(widths)}"
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument("--solvers", default="fem,fd")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--most", type=float, default=6.0, help="the longest delay (s)")
    a = ap.parse_args(argv)
    rng = random.Random(a.seed)
    bad = early = 0
    with tempfile.TemporaryDirectory() as tmp:
        for solver in a.solvers.split(","):
            for i in range(a.count):
                out = Path(tmp) / f"{solver}-{i}"
                proc = subprocess.Popen([sys.executable, "-m", "gelswell", "run", "--quiet",
                                         *RUNS[solver], "--out", str(out)],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                        text=True)
                delay = rng.uniform(0.2, a.most)
                time.sleep(delay)
                proc.send_signal(signal.SIGTERM)
                try:
                    rc = proc.wait(timeout=120)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    rc = proc.wait()
                err = proc.stderr.read()
                wrong = check(out, rc)
                if wrong is not None and "Traceback" in err:
                    wrong += " (a traceback)"
                bad += wrong is not None
                early += wrong is None and rc < 0
                print(f"{solver} {i:3d} after {delay:.2f} s: "
                      + ("ok" if wrong is None and rc > 0 else
                         "ok, killed before its run began (-15, no folder)" if wrong is None
                         else f"WRONG: {wrong}"), flush=True)
                if wrong is not None:
                    print(err[-2000:], flush=True)
    total = a.count * len(a.solvers.split(","))
    print(f"{total - bad} of {total} runs ended with 143, a complete summary and no "
          f"temporary files ({early} of them killed before their run began, with no folder)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
