"""``spacer-xcheck frame``: where do the paper's bars suffice?  Bars against the frame with hinged arms.

Runs the study of :mod:`comparison.studies.frame_adequacy` (docs/model.md §15) with the reference
engine: every bundle and ice thickness of the paper with the bars and with the frame (default
hinge), in the lumped formulation and, with ``--formulations lumped,span``, in the span (a frame
at every spacer station: about a minute of CPU per frame run), and a sweep of the frame's hinge over
the published range (K_θ 1e2-1e4 N m/rad, block angle 3-10°) for the triple and the quad at
30 mm (lumped).  Says per formulation where the bars are within 2° / 5 % of the frame and how
their clamp forces compare, whether the quad's impact spike survives a real hinge, and judges
the paper's force claims under both spacer models.  Writes frame.csv, frame.png,
frame.md and frame.html into ``--out``.  Runs are stored under ``--store`` as they finish, so a
rerun only does missing work; ``--scheduler ADDRESS`` runs them on a Dask cluster.  Exit 0 ok,
3 a run failed or timed out, 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from comparison.commands.common import (add_execution_arguments, add_output_arguments,
                                        ArgumentError, bundle_list, check_workers, choice_list,
                                        number_list, study_store, sweep_executor, thickness_list)
from comparison.errors import EXIT_OK, EXIT_SOLVER_FAILURE
from comparison.studies.frame_adequacy import FORMULATIONS, FramePlan, scene_of
from reference.parameters import SceneError

_DEFAULT = FramePlan()


def _joined(values) -> str:
    return ",".join(v if isinstance(v, str) else f"{v:g}" for v in values)


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("frame", help="where the bars suffice: bars against the frame with hinged "
                                     "arms, and the hinge sweep (docs/model.md §15)",
                       description=__doc__.splitlines()[0])
    add_output_arguments(p)
    p.add_argument("--bundles", default=_joined(_DEFAULT.bundles),
                   help="bundles of the grid, comma-separated (default twin,triple,quad)")
    p.add_argument("--thicknesses", default=_joined(_DEFAULT.thicknesses_mm),
                   help="ice of the grid [mm], comma-separated (default 10,...,60)")
    p.add_argument("--sweep-bundles", default=_joined(_DEFAULT.sweep_bundles),
                   help="bundles of the hinge sweep (default triple,quad; 'none' for no sweep)")
    p.add_argument("--sweep-ice-mm", type=float, default=_DEFAULT.sweep_ice_mm,
                   help="ice of the hinge sweep [mm] (default 30)")
    p.add_argument("--hinge-stiffnesses", default=_joined(_DEFAULT.hinge_stiffnesses),
                   help="K_θ of the sweep [N m/rad], comma-separated (default 100,...,10000)")
    p.add_argument("--block-angles", default=_joined(_DEFAULT.block_angles_deg),
                   help="ψ_b of the sweep [deg], comma-separated (default 3,5,7,10)")
    p.add_argument("--t-end", type=float, default=None,
                   help="end time of every run [s] (default the engine's, 60 s)")
    p.add_argument("--formulations", default=_joined(_DEFAULT.formulations),
                   help="formulations of the grid, comma-separated, of lumped,span (default "
                        "lumped; a span frame run costs about a minute of CPU; the hinge sweep stays "
                        "lumped)")
    p.add_argument("--span-segments", type=int, default=None,
                   help="links per chain of the span runs (span.segments; default the "
                        "scene's, 20)")
    add_execution_arguments(p)
    p.set_defaults(func=main)


def _spacer_bundles(text: str, flag: str) -> tuple[str, ...]:
    if text.strip() == "none" and flag == "sweep-bundles":
        return ()
    try:
        bundles = bundle_list(text)
    except ArgumentError as exc:
        raise ArgumentError(str(exc).replace("--bundles", f"--{flag}")) from None
    if "single" in bundles:
        raise ArgumentError(f"--{flag}: 'single' has no spacer; use twin, triple or quad")
    return tuple(bundles)


def plan_from_args(args: argparse.Namespace) -> FramePlan:
    """The study's plan from the command line (bad input: ArgumentError, exit 2)."""
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise ArgumentError(f"--t-end = {args.t_end!r}: must be a number > 0 [s]")
    if not (math.isfinite(args.sweep_ice_mm) and 0 < args.sweep_ice_mm <= 200):
        raise ArgumentError(f"--sweep-ice-mm = {args.sweep_ice_mm!r}: must be a number in "
                            "(0, 200] mm")
    formulations = choice_list(args.formulations, "formulations", FORMULATIONS)
    if args.span_segments is not None:
        try:
            scene_of("twin", 10.0, "bars", formulation="span", span_segments=args.span_segments)
        except SceneError as exc:
            raise ArgumentError(f"--span-segments = {args.span_segments}: {exc}") from None
    return FramePlan(
        bundles=_spacer_bundles(args.bundles, "bundles"),
        thicknesses_mm=tuple(thickness_list(args.thicknesses)),
        sweep_bundles=_spacer_bundles(args.sweep_bundles, "sweep-bundles"),
        sweep_ice_mm=args.sweep_ice_mm,
        hinge_stiffnesses=number_list(args.hinge_stiffnesses, "hinge-stiffnesses", 1.0, 1e6),
        block_angles_deg=number_list(args.block_angles, "block-angles", 0.05, 60.0),
        t_end=args.t_end, formulations=formulations, span_segments=args.span_segments)


def main(args: argparse.Namespace) -> int:
    """Run the study, write its files, print the verdicts; exit 0 or 3."""
    from comparison.output.frame_report import write_frame
    from comparison.studies.frame_adequacy import grid_spike_rows, run_frame_study, spike_verdict

    plan = plan_from_args(args)
    check_workers(args)
    out: Path = args.out
    store = study_store(args)
    with sweep_executor(args):
        result = run_frame_study(plan, store, workers=args.workers,
                                 progress=False if args.no_progress else None)
    written = write_frame(result, out)
    print(f"{len(result.points)} points ({result.n_run} runs computed, {result.n_cached} from "
          f"the store) in {result.wall_time_s:.1f} s; wrote " + ", ".join(p.name for p in written))
    for formulation in plan.formulations:
        print(f" {formulation}:")
        for s in result.suffices[formulation]:
            bar = f"{s.tolerance:g} deg" if "rotation" in s.metric else f"{100 * s.tolerance:g} %"
            print(f"  {s.metric}: the bars within {bar} of the frame at {len(s.within)} of "
                  f"{s.total} scenes")
        grid = grid_spike_rows(result.points, formulation)
        for b in plan.bundles:
            if any(r.bundle == b for r in grid):
                print(f"  {b}, clamp force on the grid: {spike_verdict(grid, b, 'thicknesses')}")
        claims = result.claims[formulation]
        for number, judged in claims["frame"].items():
            bars = claims["bars"].get(number)
            print(f"  claim {number}: bars {bars.verdict if bars else '—'}, frame "
                  f"{judged.verdict}")
    for b in plan.sweep_bundles:
        print(f"  {b} {plan.sweep_ice_mm:g} mm (lumped), impact spike over the hinges: "
              f"{spike_verdict(result.spike, b)}")
    for p in result.failed:
        first = p.record.message.splitlines()[0] if p.record.message else ""
        sys.stderr.write(f"spacer-xcheck frame: {p.formulation} {p.model} {p.bundle} "
                         f"{p.ice_mm:g} mm {p.record.status}: {first}\n")
    return EXIT_SOLVER_FAILURE if result.failed else EXIT_OK
