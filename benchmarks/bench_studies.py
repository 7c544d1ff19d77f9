"""Wall and CPU time of the evidence-page studies, each with a fresh store (run by hand).

    python benchmarks/bench_studies.py [--workers 2] [--tree DIR ...] [--only NAME ...]

Runs ``reproduce``, ``work-precision --bundle quad --ice-mm 40`` and ``stability --bundle quad``
(the default; ``--only readings`` and ``--only adequacy`` time the page's two longer studies)
as separate processes (``python -m comparison``) in a new temporary directory each, so
nothing comes from a store, and prints for each: wall time, the CPU time of the command and
its worker processes (user + system of the reaped children), and the load average before and
after.  ``--tree`` names source trees to time (default: this checkout); give the main branch's
and this one's to compare before and after in one run, on the same machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STUDIES = {
    "reproduce": ["reproduce"],
    "work-precision": ["work-precision", "--bundle", "quad", "--ice-mm", "40"],
    "stability": ["stability", "--bundle", "quad"],
    "readings": ["readings"],
    "adequacy": ["adequacy"],
}
DEFAULT_STUDIES = ("reproduce", "work-precision", "stability")
"""The three the issue's "evidence page in minutes" goal is about."""


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def time_study(tree: Path, name: str, workers: int) -> dict[str, str | float]:
    """Run one study from ``tree`` in a fresh directory; its wall and CPU time [s], load."""
    with tempfile.TemporaryDirectory(prefix=f"bench_{name}_") as out:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        load_start = _load()
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "comparison", *STUDIES[name], "--out", out,
                               "--workers", str(workers), "--no-progress"], cwd=tree,
                              env={**os.environ, "PYTHONPATH": str(tree)},
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "load_start": load_start, "load_end": _load(),
            "exit": done.returncode, "stderr": done.stderr.strip().splitlines()[-1:]}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tree", type=Path, action="append",
                        help="source tree to time (repeat; default: this checkout)")
    parser.add_argument("--only", action="append", choices=tuple(STUDIES),
                        help="time only these studies (repeat)")
    args = parser.parse_args(argv)
    trees = args.tree or [Path(__file__).resolve().parents[1]]
    names = args.only or list(DEFAULT_STUDIES)
    print(f"{'tree':40s} {'study':15s} {'wall [s]':>9s} {'CPU [s]':>9s}  load start -> end")
    for tree in trees:
        total = 0.0
        for name in names:
            r = time_study(tree.resolve(), name, args.workers)
            total += r["wall_s"]
            note = "" if r["exit"] in (0, 1) else f"  exit {r['exit']}: {r['stderr']}"
            print(f"{str(tree):40s} {name:15s} {r['wall_s']:9.1f} {r['cpu_s']:9.1f}  "
                  f"{r['load_start']} -> {r['load_end']}{note}", flush=True)
        print(f"{str(tree):40s} {'total':15s} {total:9.1f}", flush=True)


if __name__ == "__main__":
    main()
