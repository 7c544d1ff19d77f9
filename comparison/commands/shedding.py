"""``spacer-xcheck shedding``: jump height against Δf, the wave's speed and start, per support.

Runs the study of :mod:`comparison.studies.shedding` (docs/model.md §16) on the span formulation
with the reference engine, and a few points on the multibody engine as a cross-check: the single
conductor's jump against the sag difference (instant), and every bundle's jump, rotation, spacer
force and support tension against the propagation speed and start, with fixed supports and in a
3-span section on 3 m strings; each published trend is judged per support.  Writes shedding.csv,
shedding.png, shedding.md and shedding.html into ``--out``.  Runs are stored under ``--store``
as they finish, so a rerun only does missing work; ``--scheduler ADDRESS`` runs them on a Dask
cluster.  Exit 0 ok, 3 a run failed or timed out, 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from comparison.commands.common import (add_execution_arguments, add_output_arguments,
                                        ArgumentError, bundle_list, check_workers, number_list,
                                        study_store, sweep_executor, thickness_list)
from comparison.errors import EXIT_OK, EXIT_SOLVER_FAILURE
from comparison.studies.shedding import SUPPORTS, SheddingPlan

_DEFAULT = SheddingPlan()


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("shedding", help="jump height against Δf, wave speed and start, per "
                                        "support (docs/model.md §16)",
                       description=__doc__.splitlines()[0])
    add_output_arguments(p)
    p.add_argument("--thicknesses", default=",".join(f"{t:g}" for t in _DEFAULT.thicknesses_mm),
                   help="ice of the Δf part [mm], comma-separated (default 10,...,60)")
    p.add_argument("--bundles", default=",".join(_DEFAULT.bundles),
                   help="bundles of the wave part, comma-separated (default single,twin,quad)")
    p.add_argument("--wave-ice-mm", type=float, default=_DEFAULT.wave_ice_mm,
                   help="ice of the wave part [mm] (default 30)")
    p.add_argument("--speeds", default=",".join(f"{v:g}" for v in _DEFAULT.speeds),
                   help="propagation speeds [m/s], comma-separated (default 10,...,500)")
    p.add_argument("--starts", default=",".join(f"{s:g}" for s in _DEFAULT.starts),
                   help="shedding.start values, comma-separated (default 0.5,0)")
    p.add_argument("--supports", default=",".join(_DEFAULT.supports),
                   help=f"comma-separated, of {', '.join(SUPPORTS)} (default both)")
    p.add_argument("--segments", type=int, default=_DEFAULT.segments,
                   help="links per span N (default 20)")
    p.add_argument("--t-end", type=float, default=_DEFAULT.t_end,
                   help="end time of every run [s] (default 20)")
    add_execution_arguments(p)
    p.set_defaults(func=main)


def plan_from_args(args: argparse.Namespace) -> SheddingPlan:
    """The study's plan from the command line (bad input: ArgumentError, exit 2)."""
    supports = tuple(s.strip() for s in args.supports.split(",") if s.strip())
    for s in supports:
        if s not in SUPPORTS:
            raise ArgumentError(f"--supports: {s!r} must be one of {', '.join(SUPPORTS)}")
    if not (args.segments >= 2 and args.segments % 2 == 0):
        raise ArgumentError(f"--segments = {args.segments}: must be an even integer >= 2")
    if not (math.isfinite(args.t_end) and args.t_end > 0):
        raise ArgumentError(f"--t-end = {args.t_end!r}: must be a number > 0 [s]")
    return SheddingPlan(
        thicknesses_mm=tuple(thickness_list(args.thicknesses)),
        bundles=tuple(bundle_list(args.bundles)), wave_ice_mm=args.wave_ice_mm,
        speeds=number_list(args.speeds, "speeds", 0.1, 1e4),
        starts=number_list(args.starts, "starts", 0.0, 1.0), supports=supports,
        segments=args.segments, t_end=args.t_end)


def main(args: argparse.Namespace) -> int:
    """Run the study, write its files, print the verdicts; exit 0 or 3."""
    from comparison.output.shedding_report import write_shedding
    from comparison.studies.shedding import run_shedding

    plan = plan_from_args(args)
    check_workers(args)
    out: Path = args.out
    store = study_store(args)
    with sweep_executor(args):
        result = run_shedding(plan, store, workers=args.workers,
                              progress=False if args.no_progress else None)
    written = write_shedding(result, out)
    print(f"{len(result.points)} runs ({result.n_run} computed, {result.n_cached} from the "
          f"store) in {result.wall_time_s:.1f} s; wrote " + ", ".join(p.name for p in written))
    for fit in result.fits:
        print(f"  jump vs Δf, {fit.support}: slope {fit.slope:.4f}, intercept "
              f"{fit.intercept:.4f} m, R² {fit.r2:.5f}")
    for v in result.verdicts:
        print(f"  {v.support}: {v.trend}: {v.verdict} ({v.numbers})")
    for s, b, speed, ref, mb in result.cross_checks:
        print(f"  cross-check {s} {b} {speed:g} m/s: jump reference {ref:.5f} m, multibody "
              f"{mb:.5f} m")
    for p in result.failed:
        first = p.record.message.splitlines()[0] if p.record.message else ""
        sys.stderr.write(f"spacer-xcheck shedding: {p.support} {p.bundle} {p.ice_mm:g} mm "
                         f"{p.speed:g} m/s {p.record.status}: {first}\n")
    return EXIT_SOLVER_FAILURE if result.failed else EXIT_OK
