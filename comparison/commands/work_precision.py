"""``spacer-xcheck work-precision``: error against wall time for every method of both engines.

``--bundle`` and ``--ice-mm`` take several values: one study per scene (every combination),
each with its chart and summary, and a summary over all of them (the cheapest method per
accuracy level on each scene and on every scene together).  ``--scheduler ADDRESS`` runs the
points on a Dask cluster; the timings are then the workers'.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

from reference.scene import BUNDLES

from comparison.bounds import check_t_end
from comparison.commands.common import (add_execution_arguments, check_positive_flags,
                                        check_workers, nonempty_path, prepare_outputs,
                                        scene_from_args, sweep_executor)
from comparison.errors import EXIT_OK, ArgumentError
from comparison.formulations import DEFAULT_FORMULATION, formulation_of
from comparison.store import Store

DEFAULT_TIMEOUT_S = 20.0
"""Wall-clock limit per run [s] (a point that hits it is re-run once on its own)."""


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("work-precision", help="work-precision study of one or more scenes",
                       description=__doc__.splitlines()[0])
    g = p.add_argument_group("scene (several values: one study per combination)")
    g.add_argument("--bundle", choices=tuple(BUNDLES), nargs="+", help="bundle preset(s)")
    g.add_argument("--ice-mm", type=float, nargs="+", metavar="B",
                   help="radial ice thickness(es) [mm]")
    g.add_argument("--scenario", metavar="FILE.toml", type=nonempty_path,
                   help="scenario file; flags override it")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key (repeatable)")
    p.add_argument("--out", default="out", type=nonempty_path,
                   help="output directory (default: out)")
    p.add_argument("--t-end", type=float, default=60.0, help="end time of every run [s] (default 60)")
    p.add_argument("--timings", type=int, default=3, help="N of 'min of N timed runs' (default 3)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                   help=f"wall-clock limit per run [s] (default {DEFAULT_TIMEOUT_S:g}); a point "
                        "that hits it while it had under 80%% of a CPU is re-run once on its "
                        "own; a timeout is reported as such")
    add_execution_arguments(p)
    p.add_argument("--quick", action="store_true",
                   help="2 points per method, t_end 1 s, 1 timing (for tests)")
    p.set_defaults(func=main)


def _scenes(args: argparse.Namespace) -> list:
    for flag, values in (("--bundle", args.bundle), ("--ice-mm", args.ice_mm)):
        for i, value in enumerate(values or []):
            if value in values[:i]:   # 10 and 10.0 too: one scene, studied twice
                raise ArgumentError(f"{flag} {' '.join(map(str, values))}: {value!r} is "
                                    "given twice; each value once")
    bundles = args.bundle or [None]
    ices = args.ice_mm or [None]
    scenes = []
    for bundle, ice in itertools.product(bundles, ices):
        one = argparse.Namespace(**{**vars(args), "bundle": bundle, "ice_mm": ice})
        scenes.append(scene_from_args(one))
    return scenes


def main(args: argparse.Namespace) -> int:
    """Run the studies, write work_precision.csv, the charts and the summaries."""
    from comparison.output.document import render_markdown, write_document
    from comparison.output.plots.studies import (plot_convergence, plot_implementations,
                                                 plot_work_precision)
    from comparison.output.summaries import work_precision_blocks, work_precision_overall_blocks
    from comparison.output.tables import write_work_precision_csv
    from comparison.studies.work_precision import run_work_precision

    scenes = _scenes(args)
    for scene in scenes:
        # Its converged reference and peak refinement are the lumped bars model's ODE.
        if formulation_of(scene) != DEFAULT_FORMULATION:
            raise ArgumentError(f"work-precision: the {formulation_of(scene)} formulation is not "
                                f"studied yet; the study takes the lumped bars model "
                                "(model.formulation = lumped, spacer.model = bars)")
    check_positive_flags(args, ("t_end", "timeout"))
    if args.timings < 1:
        raise ArgumentError(f"--timings = {args.timings}: must be >= 1")
    check_workers(args)
    t_end, timings = (min(args.t_end, 1.0), 1) if args.quick else (args.t_end, args.timings)
    check_t_end(t_end)
    out = Path(args.out)
    prepare_outputs(out, out / "store")
    results, written = [], []
    with sweep_executor(args):
        for scene in scenes:
            result = run_work_precision(scene, t_end=t_end, quick=args.quick, n_timings=timings,
                                        timeout=args.timeout, store=Store(out / "store"),
                                        workers=args.workers,
                                        progress=False if args.no_progress else None)
            results.append(result)
            stem = f"{scene.bundle}_{scene['ice.thickness'] * 1000:g}mm"
            csv_name = ("work_precision.csv" if len(scenes) == 1
                        else f"work_precision_{stem}.csv")
            write_work_precision_csv(result, out / csv_name)
            plot_work_precision(result, out / f"work_precision_{stem}.png")
            plot_convergence(result, out / f"convergence_{stem}.png")
            plot_implementations(result, out / f"implementations_{stem}.png")
            blocks = work_precision_blocks(result)
            written += [out / csv_name, *write_document(out, f"work_precision_{stem}", blocks,
                                                        f"Work-precision, {stem}")]
            print(render_markdown(blocks))
    if len(results) > 1:
        blocks = work_precision_overall_blocks(results)
        written += write_document(out, "work_precision_scenes", blocks,
                                  "Work-precision across scenes")
        print(render_markdown(blocks))
    print("wrote " + ", ".join(str(w) for w in written) + " and the charts")
    return EXIT_OK
