"""``spacer-xcheck stability``: step size x ice thickness map of the fixed-step methods.

A coarse grid of classified runs, then each method's stable and accurate step limits located
to 2 % in h from the eigenvalue prediction (:mod:`comparison.studies.step_limits`).

``--scheduler ADDRESS`` runs the map on a Dask cluster (same store, same resume).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from reference.scene import BUNDLES

from comparison.bounds import check_t_end
from comparison.commands.common import (add_execution_arguments, check_positive_flags,
                                        check_workers, nonempty_path, prepare_outputs,
                                        sweep_executor)
from comparison.errors import EXIT_OK
from comparison.store import Store


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("stability", help="stability map of the fixed-step methods",
                       description=__doc__.splitlines()[0])
    p.add_argument("--bundle", choices=tuple(BUNDLES), required=True, help="bundle preset")
    p.add_argument("--out", default="out", type=nonempty_path,
                   help="output directory (default: out)")
    p.add_argument("--t-end", type=float, help="end time of every run [s] (default 1; quick 0.3)")
    p.add_argument("--tol", type=float, default=0.01,
                   help="relative error of an 'accurate' run (default 0.01)")
    p.add_argument("--timeout", type=float, default=60.0,
                   help="wall-clock limit per run [s] (default 60); a search whose probe hits "
                        "it stops there, with the bracket so far")
    add_execution_arguments(p)
    p.add_argument("--quick", action="store_true",
                   help="3 steps x 2 thicknesses, t_end 0.3 s (for tests)")
    p.add_argument("--spacer-model", choices=("bars", "frame"), default="bars",
                   help="bars (default): step x ice map; frame: step x stop stiffness map of the "
                        "reference's fixed-step methods on the frame (docs/model.md §15)")
    p.add_argument("--ice-mm", type=float, default=30.0,
                   help="ice of the frame map [mm] (default 30)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Run the map, write stability.csv, stability_runs.csv, the map and the summary."""
    from comparison.output.document import render_markdown, write_document
    from comparison.output.plots.studies import plot_stability
    from comparison.output.summaries import stability_blocks
    from comparison.output.tables import write_stability_csv
    from comparison.studies.stability import (DEFAULT_ICE_MM, DEFAULT_STEPS, DEFAULT_T_END,
                                              run_stability)

    check_positive_flags(args, ("t_end", "tol", "timeout", "ice_mm"))
    check_workers(args)
    if args.spacer_model == "frame":
        return _frame_main(args)
    if args.quick:
        steps, ice, t_end = (1e-4, 3e-3, 1e-1), (20.0, 60.0), args.t_end or 0.3
    else:
        steps, ice, t_end = DEFAULT_STEPS, DEFAULT_ICE_MM, args.t_end or DEFAULT_T_END
    check_t_end(t_end)
    out = Path(args.out)
    prepare_outputs(out, out / "store")
    with sweep_executor(args):
        result = run_stability(args.bundle, steps=steps, ice_mm=ice, t_end=t_end, tol=args.tol,
                               timeout=args.timeout, store=Store(out / "store"),
                               workers=args.workers,
                               progress=False if args.no_progress else None)
    write_stability_csv(result, out / "stability.csv", out / "stability_runs.csv")
    plot_stability(result, out / f"stability_{args.bundle}.png")
    blocks = stability_blocks(result)
    documents = write_document(out, f"stability_{args.bundle}", blocks,
                               f"Stability, {args.bundle} bundle")
    print(render_markdown(blocks))
    print(f"wrote {out / 'stability.csv'}, {out / 'stability_runs.csv'}, "
          f"{out / f'stability_{args.bundle}.png'}, " + ", ".join(str(d) for d in documents))
    return EXIT_OK


def _frame_main(args: argparse.Namespace) -> int:
    """The frame's map (:mod:`comparison.studies.frame_stability`): K_stop x step."""
    from comparison.errors import ArgumentError
    from comparison.output.document import render_markdown
    from comparison.output.frame_stability_report import blocks, write_frame_stability
    from comparison.studies.frame_stability import T_END_S, run_frame_stability

    if args.bundle == "single":
        raise ArgumentError("--bundle single: has no spacer, so no frame; use twin, triple or quad")
    t_end = args.t_end or (0.2 if args.quick else T_END_S)
    check_t_end(t_end)
    out = Path(args.out)
    prepare_outputs(out, out / "store")
    extra = {"stop_factors": (1.0,), "methods": ("RK4",)} if args.quick else {}
    with sweep_executor(args):
        result = run_frame_stability(args.bundle, args.ice_mm, Store(out / "store"),
                                     t_end=t_end, tol=args.tol, timeout=args.timeout,
                                     workers=args.workers,
                                     progress=False if args.no_progress else None, **extra)
    written = write_frame_stability(result, out)
    print(render_markdown(blocks(result)))
    print("wrote " + ", ".join(str(w) for w in written))
    return EXIT_OK
