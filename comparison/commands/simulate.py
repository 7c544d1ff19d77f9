"""``spacer-xcheck simulate``: one scene, one engine, the docs/model.md §8 metrics."""

from __future__ import annotations

import argparse
import json
import sys

from comparison.bounds import check_output_size
from comparison.commands.common import (add_method_arguments, add_scene_arguments,
                                        nonempty_path, prepare_outputs, scene_from_args,
                                        spec_from_args)
from comparison.engines import MethodSpec, RunOutcome, run
from comparison.files import probe_target
from comparison.errors import EXIT_OK, EXIT_SOLVER_FAILURE, ArgumentError
from comparison.output.run_files import strict_json, write_run_files
from comparison.run_summary import design_lines, run_sections, run_title
from comparison.formulations import formulation_of


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("simulate", help="run one scene and print its metrics",
                       description=__doc__.splitlines()[0])
    add_scene_arguments(p)
    add_method_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", type=nonempty_path, metavar="DIR",
                   help="also write history.csv, members.csv, history.png, "
                        "static_positions.png and run.json into DIR")
    p.add_argument("--animate", action="store_true",
                   help="write an animation of the cross-section into --out (GIF; MP4 when "
                        "ffmpeg is on PATH)")
    p.add_argument("--solution-file", metavar="PATH", type=nonempty_path,
                   help="multibody engine: write Exudyn's coordinates solution file there "
                        "(for exudyn.interactive.SolutionViewer)")
    p.set_defaults(func=main)


def outcome_record(outcome: RunOutcome) -> dict:
    """The JSON object of a run: metrics, scene keys, engine, method, settings, status."""
    traj = outcome.trajectory
    return {
        **outcome.metrics,
        **outcome.scene.to_dict(),
        "engine": outcome.spec.engine,
        "method": outcome.spec.method,
        "settings": traj.settings,
        "status": traj.status.value,
        "message": traj.message,
        "static_message": outcome.static_message,
        "solver_stats": traj.stats,
        "wall_time_s": outcome.wall_time_s,
        **run_sections(outcome),
    }


def _table(record: dict) -> str:
    lines = [f"{record['bundle']} bundle, ice {record['ice.thickness'] * 1000:g} mm, "
             f"{record['engine']}:{record['method']}  ({record['status']}: {record['message']})"]
    for key in record["metric_keys"]:
        value = record[key]
        if isinstance(value, list):  # a span extra along the span or per spacer
            lines.append(f"  {key:<28} " + " ".join(f"{v:.4g}" for v in value))
        else:
            lines.append(f"  {key:<28} {value:>14.6g}")
    lines.append(f"  {'wall_time_s':<28} {record['wall_time_s']:>14.3f}")
    if record["static_message"] != "converged":
        lines.append(f"  static solve: {record['static_message']}")
    lines += design_lines(record)
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Run the command; exit 3 if the run or its static solve failed."""
    scene = scene_from_args(args)
    spec = spec_from_args(args, formulation_of(scene))
    if args.animate and args.out is None:
        raise ArgumentError("--animate: needs --out DIR, where the animation is written")
    if args.solution_file:
        if spec.engine != "multibody":
            raise ArgumentError(f"--solution-file {args.solution_file}: only the multibody "
                                f"engine writes one (--engine multibody), not {spec.engine}")
        spec = MethodSpec(spec.engine, spec.method,
                          {**spec.settings, "solution_file": str(args.solution_file)})
    if args.solution_file:
        try:
            probe_target(args.solution_file)
        except OSError as exc:
            raise ArgumentError(f"--solution-file {str(args.solution_file)!r}: "
                                f"{exc.strerror}") from None
    if args.out is not None:
        prepare_outputs(args.out)
        if args.animate:
            from comparison.output.animation import animation_name
            try:
                probe_target(args.out / animation_name(scene, spec.engine))
            except OSError as exc:
                raise ArgumentError(f"--animate: {exc.filename}: {exc.strerror}") from None
    check_output_size([scene], [spec])
    outcome = run(scene, spec)
    if args.animate:
        from comparison.output.animation import write_run_animation   # imports matplotlib
        path = write_run_animation(outcome, args.out)
        sys.stderr.write(f"spacer-xcheck simulate: animation {path}\n")
    record = outcome_record(outcome)
    if args.json:
        print(json.dumps(strict_json(record), allow_nan=False))
    else:
        print(_table({**record, "metric_keys": list(outcome.metrics)}))
    if args.out is not None:
        written = write_run_files(outcome, strict_json(record), args.out, title=run_title(scene))
        (sys.stderr if args.json else sys.stdout).write(
            f"wrote into {args.out}/: {', '.join(written)}\n")
    if not outcome.ok:
        sys.stderr.write(f"spacer-xcheck simulate: solver failure: {outcome.trajectory.message}; "
                         f"static: {outcome.static_message}\n")
        return EXIT_SOLVER_FAILURE
    return EXIT_OK
