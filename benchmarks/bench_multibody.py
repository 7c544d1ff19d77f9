"""Benchmark of the Exudyn formulation, run by hand: ``python benchmarks/bench_multibody.py``.

Quad bundle, 30 mm ice, 60 s, default DOPRI5 (rtol = atol = 1e-10, fine first phase).
Reports medians of ``--repeat`` timed runs after one warm-up:

* symbolic vs Python user functions (integration wall time and the ratio);
* where the time of one symbolic end-to-end run goes: lumping, building (incl. Assemble),
  the two integration phases, and turning sensor data into a Trajectory;
* the per-phase step counts;
* the 18-run paper sweep (3 bundles x 10..60 mm, static solve included), median of 3.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from comparison.engines import MethodSpec, run  # noqa: E402
from reference.lumping import lump  # noqa: E402
from reference.scene import preset  # noqa: E402

from multibody.build import build  # noqa: E402
from multibody.solve import FINE_PHASE_END, solve  # noqa: E402


def _median_of(repeat, function):
    function()                                   # warm-up: imports, caches, first allocation
    values = [function() for _ in range(repeat)]
    return statistics.median(values), values


def _timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def breakdown(scene, t_end: float = 60.0):
    """Wall time [s] of each stage of one symbolic end-to-end run."""
    t_lump, system = _timed(lambda: lump(scene))
    t_build, _ = _timed(lambda: build(system))
    t_total, run = _timed(lambda: solve(system, t_end=t_end))
    # solve() = build + integration + post-processing; the integration is run.wall_time_s.
    return {"lump": t_lump, "build": t_build, "integrate": run.wall_time_s,
            "post": t_total - run.wall_time_s - run.stats["build_s"],
            "end_to_end": t_lump + t_total, "steps": run.stats["steps"],
            "rejected": run.stats["rejected_steps"]}


def phase_steps(system, t_end: float = 60.0):
    """Steps and wall time of the fine phase alone and of the full run."""
    fine = solve(system, t_end=FINE_PHASE_END)
    full = solve(system, t_end=t_end)
    return fine, full


def paper_sweep_seconds(thicknesses_mm=(10, 20, 30, 40, 50, 60), settings=None) -> float:
    """Twin, triple, quad at 10..60 mm through ``engines.run`` (static solve included) [s]."""
    start = time.perf_counter()
    for bundle in ("twin", "triple", "quad"):
        for mm in thicknesses_mm:
            run(preset(bundle).with_({"ice.thickness": mm / 1000}),
                MethodSpec("multibody", "DOPRI5", dict(settings or {})))
    return time.perf_counter() - start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--t-end", type=float, default=60.0, help="end time of every run [s]")
    parser.add_argument("--thicknesses-mm", type=float, nargs="+",
                        default=(10, 20, 30, 40, 50, 60), help="ice of the sweep's scenes [mm]")
    parser.add_argument("--sweeps", type=int, default=3, help="timed passes of the sweep")
    args = parser.parse_args(argv)
    t_end = args.t_end

    scene = preset("quad").with_({"ice.thickness": 0.03})
    system = lump(scene)

    results = {}
    for uf in ("symbolic", "python"):
        med, values = _median_of(args.repeat, lambda uf=uf: solve(system, uf=uf,
                                                                       t_end=t_end).wall_time_s)
        results[uf] = med
        print(f"{uf:>9s} UF: integration median {med * 1e3:7.1f} ms   "
              f"(runs: {', '.join(f'{v * 1e3:.0f}' for v in values)} ms)")
    print(f"python / symbolic = {results['python'] / results['symbolic']:.2f}")

    rows = [breakdown(scene, t_end) for _ in range(args.repeat + 1)][1:]
    print("\nsymbolic end-to-end, medians [ms]:")
    for key in ("lump", "build", "integrate", "post", "end_to_end"):
        print(f"  {key:>10s} {statistics.median(r[key] for r in rows) * 1e3:8.2f}")
    print(f"  steps {rows[0]['steps']}, rejected {rows[0]['rejected']}")

    settings = {"t_end": t_end}
    sweeps = [paper_sweep_seconds(args.thicknesses_mm, settings) for _ in range(args.sweeps)]
    print(f"\n{3 * len(args.thicknesses_mm)}-run paper sweep, multibody DOPRI5 defaults "
          f"(lumping to static solve): median "
          f"{statistics.median(sweeps):.2f} s (runs: {', '.join(f'{v:.2f}' for v in sweeps)} s)")

    fine, full = phase_steps(system, t_end)
    print(f"\nfine phase 0-{FINE_PHASE_END:g} s: {fine.stats['steps']} steps, "
          f"{fine.wall_time_s * 1e3:.1f} ms; rest: {full.stats['steps'] - fine.stats['steps']} "
          f"steps, {(full.wall_time_s - fine.wall_time_s) * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
