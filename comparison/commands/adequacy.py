"""``spacer-xcheck adequacy``: where does the lumped model hold?  The paper's sweep in the lumped
and in the span model (docs/model.md §13).

Every scene (twin, triple, quad at 10-60 mm) in the lumped model and in the span model with one
mid-span spacer and with three (0.25, 0.5, 0.75 L), each with both damping readings, at
N = 20 links, with an N = 40 check at 30 mm; reference engine in both formulations.  Writes
adequacy.csv, the figures, adequacy.md and adequacy.html into --out; reproduce then shows its
findings when run into the same directory.  Same store, resume, --workers and --scheduler as
the other sweeps.  Exit 0 when every run finished (the findings are the answer, not an exit
code), 3 if a run failed, 2 on bad input.

``--scenario FILE [--set KEY=VALUE ...]`` studies your own line instead of the paper's: by
default its own bundle at its own ice thickness (``--bundles``/``--thicknesses`` widen the
grid); the report says what the study covered and where it lies outside the range of the
paper's study the project's findings come from.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from types import SimpleNamespace

from comparison.commands.common import (add_execution_arguments, add_output_arguments,
                                        bundle_list, check_workers, scene_from_args, study_store,
                                        sweep_executor, thickness_list)
from comparison.errors import EXIT_OK, EXIT_SOLVER_FAILURE
from comparison.studies import adequacy as study
from comparison.studies.reproduction import PAPER_BUNDLES, PAPER_THICKNESSES_MM
from reference.scene import preset


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("adequacy", help="the paper's sweep in the lumped and the span model: "
                                        "where does the lumped model hold?",
                       description=__doc__.splitlines()[0])
    add_output_arguments(p)
    p.add_argument("--scenario", metavar="FILE.toml",
                   help="study this line (scenario file) instead of the paper's; default grid: "
                        "its bundle at its ice thickness")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key of the line (repeatable), as in simulate")
    p.add_argument("--bundles", help="comma-separated (default all three; with --scenario its "
                                     "own bundle)")
    p.add_argument("--thicknesses",
                   help="radial ice thicknesses [mm], comma-separated (default 10,...,60; with "
                        "--scenario its own)")
    p.add_argument("--segments", type=int, default=study.SEGMENTS,
                   help=f"links per chain of the span runs (default {study.SEGMENTS}; a multiple "
                        "of 4 for the three-spacer layout)")
    p.add_argument("--check-segments", type=int, default=study.CHECK_SEGMENTS,
                   help=f"links per chain of the discretisation check (default {study.CHECK_SEGMENTS})")
    p.add_argument("--check-thicknesses",
                   help="ice thicknesses [mm] of the discretisation check (default 30; with "
                        "--scenario or --set the first of the grid)")
    p.add_argument("--span-t-end", type=float, default=study.SPAN_T_END_S,
                   help=f"end time of the span runs [s] (default {study.SPAN_T_END_S:g})")
    p.add_argument("--lumped-t-end", type=float,
                   help="end time of the lumped runs [s] (default the engine's, 60)")
    p.add_argument("--timeout", type=float, help="wall-clock limit per run [s] (default none)")
    add_execution_arguments(p)
    p.set_defaults(func=main)


def _base_scene(args: argparse.Namespace):
    """The line of --scenario with --set applied (None: the paper's line, the presets).

    ``--set`` without ``--scenario`` changes the paper's line: the first bundle's preset.
    """
    if not args.scenario and not args.set:
        return None
    first = (args.bundles or PAPER_BUNDLES[0]).split(",")[0].strip()
    return scene_from_args(SimpleNamespace(scenario=args.scenario, set=args.set, ice_mm=None,
                                           bundle=None if args.scenario else first))


def main(args: argparse.Namespace) -> int:
    """Sweep, judge, plot, report; exit 3 if a run failed."""
    base = _base_scene(args)
    own_bundle = (base.bundle,) if base is not None else PAPER_BUNDLES
    own_ice = (1000.0 * base["ice.thickness"],) if base is not None else PAPER_THICKNESSES_MM
    bundles = bundle_list(args.bundles or ",".join(own_bundle))
    thicknesses = thickness_list(args.thicknesses or ",".join(f"{t:g}" for t in own_ice))
    default_checks = ((thicknesses[0],) if base is not None else study.CHECK_THICKNESS_MM)
    checks = thickness_list(args.check_thicknesses
                            or ",".join(f"{t:g}" for t in default_checks), "check-thicknesses")
    study.check_arguments(segments=args.segments, check_segments=args.check_segments,
                          span_t_end=args.span_t_end, lumped_t_end=args.lumped_t_end,
                          timeout=args.timeout)
    check_workers(args)
    for variant in study.VARIANTS:   # scene keys checked before any run starts
        for bundle in bundles:
            variant.scene(bundle, thicknesses[0], args.segments, base)
    preset(bundles[0])
    out: Path = args.out
    store = study_store(args)
    start = time.perf_counter()
    with sweep_executor(args):
        result = study.run_adequacy(
            bundles, thicknesses, store=store, segments=args.segments,
            check_segments=args.check_segments, check_thicknesses_mm=checks,
            span_t_end=args.span_t_end, lumped_t_end=args.lumped_t_end, timeout=args.timeout,
            workers=args.workers, progress=False if args.no_progress else None, base=base)
    info = {"option scenario": args.scenario or "none (the paper's line)",
            "option set": " ".join(args.set) or "none",
            "option bundles": ",".join(bundles),
            "option thicknesses [mm]": ",".join(f"{t:g}" for t in thicknesses),
            "option segments": args.segments, "option check segments": args.check_segments,
            "option check thicknesses [mm]": ",".join(f"{t:g}" for t in result.check_thicknesses),
            "option span t_end [s]": args.span_t_end,
            "option lumped t_end [s]": args.lumped_t_end or "engine default (60)",
            "option store": str(store.root)}
    from comparison.output.adequacy_report import write_adequacy  # matplotlib: only here
    words = write_adequacy(result, out, info)
    sweep = result.sweep
    print(f"{len(sweep.records)} runs ({sweep.n_run} computed, {sweep.n_cached} from the store): "
          f"sweep {sweep.wall_time_s:.1f} s, with figures and report "
          f"{time.perf_counter() - start:.1f} s; outputs in {out}/ (adequacy.md)")
    for line in words:
        print("  " + line)
    if sweep.failed:
        for r in sweep.failed:
            sys.stderr.write(f"spacer-xcheck adequacy: {r.label} {r.bundle} {r.ice_mm:g} mm "
                             f"({r.scene.get('model.formulation')}) failed: "
                             f"{r.message.splitlines()[0]}; static: {r.static_message}\n")
        return EXIT_SOLVER_FAILURE
    return EXIT_OK
