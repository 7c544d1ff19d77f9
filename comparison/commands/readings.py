"""``spacer-xcheck readings``: the paper's claims under every reading the paper leaves open.

Runs the paper's sweep (twin, triple, quad at 10-60 mm) once per reading, each changing one
scene key from docs/model.md's default (cable law exact / catenary, modal cable damping, the
first-mode mass fraction 4/pi^2, spacer damping with E_s, the cubic fit on +-Delta f), on the
reference engine, and judges every docs/model.md §11 claim under each one.  Writes readings.csv
(claim x reading -> verdict and the deciding numbers), readings_runs.csv, readings.png,
readings.md and readings.html into ``--out``; ``reproduce`` into the same directory adds the
table and figure to its report.  Runs are stored under ``--store`` as they finish, so a rerun
only does missing work; ``--scheduler ADDRESS`` runs them on a Dask cluster.
Exit 0 ok, 3 a run failed or timed out, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from comparison.commands.common import (add_execution_arguments, add_output_arguments,
                                        bundle_list, check_workers, specs_from_args, study_store,
                                        sweep_executor, thickness_list)
from comparison.errors import EXIT_OK, EXIT_SOLVER_FAILURE
from comparison.studies.reproduction import PAPER_BUNDLES, PAPER_THICKNESSES_MM, paper_grid


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("readings", help="the paper's claims under every reading (docs/model.md §14)",
                       description=__doc__.splitlines()[0])
    add_output_arguments(p)
    p.add_argument("--bundles", default=",".join(PAPER_BUNDLES), help="comma-separated (default all)")
    p.add_argument("--thicknesses", default=",".join(map(str, PAPER_THICKNESSES_MM)),
                   help="radial ice thicknesses [mm], comma-separated (default 10,...,60)")
    p.add_argument("--method", metavar="ENGINE:METHOD[,K=V...]",
                   help="the one method every reading runs with (default: the reference "
                        "engine's default method and settings)")
    p.add_argument("--t-end", type=float,
                   help="end time of every run [s] (default: the engine's default, 60 s)")
    p.add_argument("--timeout", type=float, help="wall-clock limit per run [s] (default: none)")
    add_execution_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Sweep every reading, judge, write the table, figure and summary; exit 0 or 3."""
    from comparison.output.document import render_markdown
    from comparison.output.readings import readings_blocks, write_readings
    from comparison.studies.readings import default_spec, run_readings

    grid = paper_grid(bundle_list(args.bundles), thickness_list(args.thicknesses))
    (spec,) = specs_from_args(argparse.Namespace(method=[args.method or default_spec().label],
                                                 t_end=args.t_end, timeout=args.timeout))
    check_workers(args)

    out: Path = args.out
    store = study_store(args)
    with sweep_executor(args):
        result = run_readings(grid, spec, store, workers=args.workers,
                              progress=False if args.no_progress else None)
    written = write_readings(result, out)

    print(f"{len(result.records)} runs ({result.n_run} computed, {result.n_cached} from the "
          f"store) of {len(result.readings)} readings x {len(grid)} scenes in "
          f"{result.wall_time_s:.1f} s; wrote " + ", ".join(p.name for p in written))
    print(render_markdown(readings_blocks(result, runs_table=False)))
    for reading in result.readings:
        for r in result.records_of(reading):
            if not r.ok:
                first_line = r.message.splitlines()[0] if r.message else ""
                sys.stderr.write(f"spacer-xcheck readings: {reading.name}, {r.bundle} "
                                 f"{r.ice_mm:g} mm {r.status}: {first_line}; "
                                 f"static: {r.static_message}\n")
    return EXIT_SOLVER_FAILURE if result.failed else EXIT_OK
