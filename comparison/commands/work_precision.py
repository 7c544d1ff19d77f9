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

LINE_STUDIES = {"lumped-frame": "comparison.studies.frame_work_precision:FRAME",
                "span": "comparison.studies.span_work_precision:SPAN"}
"""Formulation -> the design of its study by method lines (:mod:`comparison.studies.line_study`),
as module:name, imported only when a scene of that formulation is studied.  The lumped bars
model has the study of :mod:`comparison.studies.work_precision` (repeated timings, the RMS state
error, implementation lines)."""

LINE_STUDY_T_END_S = 5.0
"""Default end time of the line studies' runs [s] (the designs' ``t_end``, checked by a test)."""

DEFAULT_TIMEOUT_S = 20.0
"""Wall-clock limit per run [s] of the bars study (a point that hits it is re-run once on its
own).  The line studies have none by default: their finest points take minutes by design."""
BARS_T_END_S = 60.0
"""End time of the bars study's runs [s]."""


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
    p.add_argument("--t-end", type=float, default=None,
                   help=f"end time of every run [s] (default {BARS_T_END_S:g}; the frame and the "
                        f"span model: {LINE_STUDY_T_END_S:g})")
    p.add_argument("--timings", type=int, default=3, help="N of 'min of N timed runs' (default 3)")
    p.add_argument("--timeout", type=float, default=None,
                   help=f"wall-clock limit per run [s] (default {DEFAULT_TIMEOUT_S:g}; the frame "
                        "and the span model: none); a point that hits it while it had under 80%% of a CPU "
                        "is re-run once on its own; a timeout is reported as such")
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
    forms = {formulation_of(scene) for scene in scenes}
    for form in forms:
        # The bars study's converged reference and peak refinement are the lumped bars ODE's;
        # the frame and the span have studies by method lines.
        if form != DEFAULT_FORMULATION and form not in LINE_STUDIES:
            raise ArgumentError(f"work-precision: the {form} formulation is not studied yet; "
                                f"the study takes {', '.join([DEFAULT_FORMULATION, *LINE_STUDIES])}"
                                " (the lumped bars model, the lumped frame, the bars span)")
    check_positive_flags(args, ("t_end", "timeout"))
    (form,) = forms  # every scene of a call shares its --set keys, so its formulation
    if form in LINE_STUDIES:
        return _line_main(args, scenes, _design(LINE_STUDIES[form]))
    if args.timings < 1:
        raise ArgumentError(f"--timings = {args.timings}: must be >= 1")
    check_workers(args)
    t_end = BARS_T_END_S if args.t_end is None else args.t_end
    timeout = DEFAULT_TIMEOUT_S if args.timeout is None else args.timeout
    t_end, timings = (min(t_end, 1.0), 1) if args.quick else (t_end, args.timings)
    check_t_end(t_end)
    out = Path(args.out)
    prepare_outputs(out, out / "store")
    results, written = [], []
    with sweep_executor(args):
        for scene in scenes:
            result = run_work_precision(scene, t_end=t_end, quick=args.quick, n_timings=timings,
                                        timeout=timeout, store=Store(out / "store"),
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


def _design(where: str):
    import importlib

    module, name = where.split(":")
    return getattr(importlib.import_module(module), name)


def _line_main(args: argparse.Namespace, scenes: list, design) -> int:
    """A study by method lines (:mod:`comparison.studies.line_study`) per scene."""
    import dataclasses

    from comparison.output.document import render_markdown
    from comparison.output.line_study_report import blocks, write_line_study
    from comparison.studies.line_study import run_line_study

    check_workers(args)
    t_end = design.t_end if args.t_end is None else args.t_end
    if args.quick:
        t_end = min(t_end, 1.0)
    check_t_end(t_end)
    lines = design.quick_lines if args.quick else design.lines
    if args.timeout is not None:  # every point under the limit, as in the bars study
        lines = tuple(dataclasses.replace(line, timeout=args.timeout) for line in lines)
    out = Path(args.out)
    prepare_outputs(out, out / "store")
    written = []
    with sweep_executor(args):
        for scene in scenes:
            result = run_line_study(design, scene, Store(out / "store"), t_end=t_end,
                                    lines=lines, workers=args.workers,
                                    progress=False if args.no_progress else None)
            written += write_line_study(result, out)
            print(render_markdown(blocks(result)))
    print("wrote " + ", ".join(str(w) for w in written))
    return EXIT_OK
