"""``spacer-xcheck simulate``: one scene, one engine, the docs/model.md §8 metrics.

With ``--check-formulation`` the scene's twin in the other formulation runs too (the span model
of a lumped scene): both are printed side by side with the adequacy verdict, and the design
checks are judged on the span run (:mod:`comparison.formulation_check`).  Without it a lumped
run prints one caveat line: the study's covered range and where this scene lies outside it.
"""

from __future__ import annotations

import argparse
import json
import sys

from comparison.bounds import check_output_size, check_run_bounds
from comparison.commands.common import (add_method_arguments, add_scene_arguments,
                                        nonempty_path, prepare_outputs, scene_from_args,
                                        spec_from_args)
from comparison.design import design_checks
from comparison.engines import MethodSpec, RunOutcome, check_formulation, run
from comparison.files import probe_target
from comparison.errors import EXIT_OK, EXIT_SOLVER_FAILURE, ArgumentError
from comparison.formulation_check import caveat, judge_twin, twin_of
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
    p.add_argument("--check-formulation", action="store_true",
                   help="also run the scene in the other formulation (the span model of a "
                        "lumped scene, docs/model.md §13 defaults; same engine, its default "
                        "method there), print both with the adequacy verdict (2 deg / 5 %%) "
                        "and judge the design checks on the span run; --out writes the twin's "
                        "files into DIR/<formulation>/")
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
             f"{record['model.formulation']} formulation, {record['engine']}:{record['method']}  "
             f"({record['status']}: {record['message']})"]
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
    twin_scene, twin_spec = twin_of(scene, spec) if args.check_formulation else (None, None)
    if twin_spec is not None:   # the twin's spec is refused before any solve, like the run's
        check_formulation(twin_spec, formulation_of(twin_scene))
        check_run_bounds(twin_spec, f"--check-formulation ({twin_spec.label})")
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
    twin = run(twin_scene, twin_spec) if twin_spec is not None else None
    if args.animate:
        from comparison.output.animation import write_run_animation   # imports matplotlib
        path = write_run_animation(outcome, args.out)
        sys.stderr.write(f"spacer-xcheck simulate: animation {path}\n")
    record = outcome_record(outcome)
    if twin is not None:
        check = judge_twin(outcome, twin)
        record["formulation_check"] = check.record()
        # The design checks are judged on the span run, the better model of the two.
        record.update(design_checks(check.span.scene.to_dict(), check.span.metrics))
    else:
        record["formulation_note"] = caveat(scene, "run this command again with "
                                                   "--check-formulation")
    if args.json:
        print(json.dumps(strict_json(record), allow_nan=False))
    else:
        print(_table({**record, "metric_keys": list(outcome.metrics)}))
    if args.out is not None:
        written = write_run_files(outcome, strict_json(record), args.out, title=run_title(scene))
        if twin is not None:
            where = args.out / formulation_of(twin.scene)
            where.mkdir(exist_ok=True)
            twin_files = write_run_files(twin, strict_json(outcome_record(twin)), where,
                                         title=run_title(twin.scene))
            written += [f"{where.name}/{name}" for name in twin_files]
        (sys.stderr if args.json else sys.stdout).write(
            f"wrote into {args.out}/: {', '.join(written)}\n")
    failed = [o for o in (outcome, twin) if o is not None and not o.ok]
    for o in failed:
        sys.stderr.write(f"spacer-xcheck simulate: solver failure "
                         f"({o.scene['model.formulation']}): {o.trajectory.message}; "
                         f"static: {o.static_message}\n")
    return EXIT_SOLVER_FAILURE if failed else EXIT_OK

