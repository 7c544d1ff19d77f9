"""Benchmark of the spacer-damper frame (docs/model.md §15) against the bars, run by hand.

``python benchmarks/bench_frame.py [--bundle quad] [--ice-mm 30] [--t-end 20] [--repeat 3]
[--formulation lumped|span] [--segments N]``

For each engine, the frame run and the bars run of the same scene, interleaved (bars, frame,
bars, frame, ...) so that a drift of the machine's speed hits both alike; CPU time (this
process) and wall time of the whole ``comparison.engines.run`` (build, integration, static
solve), medians, and the frame/bars ratio of the medians.  Each engine at its default method in
each model: the reference's LSODA for both, the multibody engine's DOPRI5 for the bars and
GeneralizedAlpha for the frame (its explicit integrators do not take joints); in the span
formulation the reference's Radau for both.  ``--formulation span`` runs the span of
docs/model.md §13 with bars or with a frame at every station (§15.4 of docs/model.md), with
``--segments`` links per chain (default the scene's, 20).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from comparison.engines import ENGINES, MethodSpec, run  # noqa: E402
from comparison.formulations import formulation_of  # noqa: E402
from reference.scene import preset  # noqa: E402


def timed_run(scene, engine: str, t_end: float) -> tuple[float, float, dict]:
    """(CPU [s], wall [s], metrics) of one run at the engine's default in the scene's model."""
    method = ENGINES[engine].default_for(formulation_of(scene))
    spec = MethodSpec(engine, method, {"t_end": t_end})
    cpu, wall = time.process_time(), time.perf_counter()
    outcome = run(scene, spec)
    return time.process_time() - cpu, time.perf_counter() - wall, outcome.metrics


def main(argv: list[str] | None = None) -> int:
    """Print one row per engine: bars and frame medians and their ratio."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", default="quad")
    p.add_argument("--ice-mm", type=float, default=30.0)
    p.add_argument("--t-end", type=float, default=20.0)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--engine", action="append", choices=("reference", "multibody"))
    p.add_argument("--formulation", choices=("lumped", "span"), default="lumped")
    p.add_argument("--segments", type=int)
    args = p.parse_args(argv)
    base = preset(args.bundle).with_({"ice.thickness": args.ice_mm / 1000.0,
                                      "model.formulation": args.formulation})
    if args.segments is not None:
        base = base.with_({"span.segments": args.segments})
    scenes = {"bars": base, "frame": base.with_({"spacer.model": "frame"})}
    print(f"{args.bundle} {args.ice_mm:g} mm, {args.formulation}, t_end {args.t_end:g} s, "
          f"median of {args.repeat} (interleaved after one warm-up each)")
    print(f"{'engine':<10} {'model':<6} {'method':<18} {'CPU [s]':>9} {'wall [s]':>9} "
          f"{'peak force [N]':>15}")
    for engine in args.engine or ("reference", "multibody"):
        for scene in scenes.values():
            timed_run(scene, engine, min(args.t_end, 0.05))        # warm-up: imports, caches
        samples = {name: [] for name in scenes}
        for _ in range(args.repeat):
            for name, scene in scenes.items():
                samples[name].append(timed_run(scene, engine, args.t_end))
        medians = {}
        for name, runs in samples.items():
            cpu = statistics.median(r[0] for r in runs)
            wall = statistics.median(r[1] for r in runs)
            medians[name] = (cpu, wall)
            method = ENGINES[engine].default_for(formulation_of(scenes[name]))
            print(f"{engine:<10} {name:<6} {method:<18} {cpu:9.3f} {wall:9.3f} "
                  f"{runs[-1][2]['max_spacer_force_N']:15.1f}")
        print(f"{engine:<10} frame/bars: CPU x{medians['frame'][0] / medians['bars'][0]:.1f}, "
              f"wall x{medians['frame'][1] / medians['bars'][1]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
