"""``spacer-xcheck reproduce``: the paper's sweep in both engines, figures, agreement and report.

Twin, triple and quad at 10, 20, ..., 60 mm ice, each with every ``--method`` (default
reference:LSODA and multibody:DOPRI5 at their default settings).  Runs are stored under
``--store`` as they finish, so a rerun only does missing work.  Writes Fig. 5-7, a time-history
overlay, results.csv, agreement.csv, report.md and report.html into ``--out``.
``--scheduler ADDRESS`` runs the sweep on a Dask cluster (same store, same resume).
Exit 0 if the engines agree on every scene, 1 if not, 3 if a run failed or timed out, 2 on bad
input.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from comparison.bounds import check_output_size
from comparison.commands.common import (add_execution_arguments, add_output_arguments,
                                        add_spec_arguments, add_tolerance_arguments, bundle_list,
                                        check_workers, nonempty, prepare_outputs,
                                        specs_from_args, sweep_executor, thickness_list,
                                        tolerances_from_args)
from comparison.errors import EXIT_DISAGREE, EXIT_OK, EXIT_SOLVER_FAILURE, ArgumentError
from comparison.output.console import format_summary
from comparison.store import Store
from comparison.studies.reproduction import (PAPER_BUNDLES, PAPER_THICKNESSES_MM, paper_grid,
                                             run_reproduction)
from reference.scene import BUNDLES, preset

def _history_scene(text: str) -> tuple[str, float]:
    bundle, sep, mm = text.partition(":")
    try:
        value = float(mm)
    except ValueError:
        value = math.nan
    if not sep or bundle not in BUNDLES or not math.isfinite(value):
        raise ArgumentError(f"--history-scene {text!r}: must be BUNDLE:MM, e.g. quad:40")
    return bundle, value


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("reproduce", help="the paper's sweep in both engines, figures and report",
                       description=__doc__.splitlines()[0])
    add_output_arguments(p)
    p.add_argument("--bundles", default=",".join(PAPER_BUNDLES), help="comma-separated (default all)")
    p.add_argument("--thicknesses", default=",".join(map(str, PAPER_THICKNESSES_MM)),
                   help="radial ice thicknesses [mm], comma-separated (default 10,...,60)")
    add_spec_arguments(p, t_end_help="end time of every run [s] (default: the engines' default, 60 s)")
    add_execution_arguments(p)
    p.add_argument("--history-scene", metavar="BUNDLE:MM", type=nonempty,
                   help="scene of the time-history overlay (default quad:40, else the last scene)")
    add_tolerance_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Sweep, compare, plot, report; exit 1 on disagreement, 3 if a run failed."""
    bundles, thicknesses = bundle_list(args.bundles), thickness_list(args.thicknesses)
    specs = specs_from_args(args)
    tolerances = tolerances_from_args(args)
    check_workers(args)
    grid = paper_grid(bundles, thicknesses)
    history = None
    if args.history_scene:
        history = _history_scene(args.history_scene)
        if history not in grid:
            raise ArgumentError(f"--history-scene {args.history_scene!r}: not in the sweep "
                                f"(bundles {args.bundles}, thicknesses {args.thicknesses} mm)")

    check_output_size([preset(b) for b in bundles], specs)
    out: Path = args.out
    store = Store(args.store if args.store is not None else out / "store")
    prepare_outputs(out, store.root)
    start = time.perf_counter()
    with sweep_executor(args):
        result = run_reproduction(grid, specs, store, tolerances, history_scene=history,
                                  workers=args.workers,
                                  progress=False if args.no_progress else None)
    options = {"option bundles": ",".join(bundles),
               "option thicknesses [mm]": ",".join(f"{t:g}" for t in thicknesses),
               "option methods": " ".join(s.label for s in specs)}
    from comparison.output.report import write_reproduction  # matplotlib: only when writing
    claim_list = write_reproduction(result, out, tolerances, options)

    sweep = result.sweep
    print(f"{len(sweep.records)} runs ({sweep.n_run} computed, {sweep.n_cached} from the store): "
          f"sweep {sweep.wall_time_s:.1f} s, with agreement, figures and report "
          f"{time.perf_counter() - start:.1f} s; outputs in {out}/")
    print(format_summary(result, claim_list))
    if sweep.failed:
        for r in sweep.failed:
            sys.stderr.write(f"spacer-xcheck reproduce: {r.label} {r.bundle} {r.ice_mm:g} mm "
                             f"failed: {r.message.splitlines()[0]}; static: {r.static_message}\n")
        return EXIT_SOLVER_FAILURE
    return EXIT_DISAGREE if result.disagree else EXIT_OK
