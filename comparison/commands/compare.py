"""``spacer-xcheck compare``: run one scene with several engine:method specs and judge agreement.

The first ``--method`` is the baseline; each other one is compared with it (docs/model.md §8 metrics
and time histories, see :mod:`comparison.agreement`).  A spec may name its own formulation,
``--method reference:Radau,formulation=span`` (default: the scene's, ``model.formulation``):
runs of one formulation are judged against the engine tolerance (0.05 deg / 0.5 %, the
``--tol-*`` flags), runs of two formulations are *different models* and are judged against the
adequacy tolerance (2 deg / 5 %) on the metrics both measure alike
(:mod:`comparison.formulation_agreement`).  Exit 0 agree, 1 disagree, 2 bad input, 3 a run or
its static solve failed.
"""

from __future__ import annotations

import argparse
import sys

from comparison.formulations import outcome_histories
from comparison.agreement import ADEQUACY_TOLERANCES, compare_outcomes
from comparison.bounds import check_output_size, check_run_bounds, check_same_end
from comparison.commands.common import (add_scene_arguments, add_tolerance_arguments,
                                        parse_spec, scene_from_args, tolerances_from_args)
from comparison.engines import (ENGINES, MethodSpec, check_formulation, check_spec,
                                default_specs, parse_method, run)
from comparison.errors import EXIT_DISAGREE, EXIT_OK, EXIT_SOLVER_FAILURE, ArgumentError
from comparison.formulation_agreement import compare_formulations
from comparison.formulations import FORMULATIONS, formulation_of, get_formulation
from comparison.output.console import format_formulation_pair, format_pair


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("compare", help="run one scene with several methods (or formulations) "
                                       "and judge agreement",
                       description=__doc__.splitlines()[0])
    add_scene_arguments(p)
    p.add_argument("--method", action="append", default=[],
                   metavar="ENGINE:METHOD[,K=V...][,formulation=F]",
                   help="a run to compare, e.g. reference:LSODA or multibody:RK44,step=1e-5 "
                        "(repeat; the first is the baseline; default reference:LSODA and "
                        "multibody:DOPRI5, or the engines' span defaults for a span scene). "
                        f"formulation={'|'.join(FORMULATIONS)} runs that spec in another "
                        "formulation than the scene's: e.g. --method reference:LSODA --method "
                        "reference:Radau,formulation=span compares the lumped and the span "
                        "model (different models: judged against the adequacy tolerance, "
                        f"{ADEQUACY_TOLERANCES.rotation_deg:g} deg / "
                        f"{100 * ADEQUACY_TOLERANCES.force_rel:g} %%, not the --tol-* flags)")
    # argparse %-formats help texts: a literal percent sign is written %%.
    p.add_argument("--t-end", type=float, default=60.0,
                   help="end time of every run without its own t_end [s] (default 60)")
    add_tolerance_arguments(p)
    p.set_defaults(func=main)


def _spec_and_formulation(text: str, scene_formulation: str) -> tuple[MethodSpec, str]:
    """Parse ``engine:method[,K=V...][,formulation=F]``: the spec (method defaulting to the
    engine's in F) and F."""
    items = text.split(",")
    formulation = scene_formulation
    rest = []
    for item in items:
        key, sep, value = item.partition("=")
        if sep and key.strip() == "formulation":
            formulation = value.strip()
        else:
            rest.append(item)
    try:
        get_formulation(formulation)
    except ValueError as exc:
        raise ArgumentError(f"--method {text!r}: {exc}") from None
    spec = parse_spec(",".join(rest))
    if parse_method(rest[0])[1] is None:
        spec = MethodSpec(spec.engine, ENGINES[spec.engine].default_for(formulation), spec.settings)
    check_formulation(spec, formulation)
    return spec, formulation


def main(args: argparse.Namespace) -> int:
    """Run every spec, print the agreement tables; exit 1 on disagreement, 3 on a failed run."""
    scene = scene_from_args(args)
    tolerances = tolerances_from_args(args)
    base_formulation = formulation_of(scene)
    texts = args.method or [s.engine for s in default_specs()]
    runs = [_spec_and_formulation(t, base_formulation) for t in texts]
    if len(runs) < 2:
        raise ArgumentError(f"--method given {len(runs)} time(s): compare needs at least two runs")
    scenes = [scene.with_({"model.formulation": f}) if f != base_formulation else scene
              for _, f in runs]
    specs = [MethodSpec(s.engine, s.method, {"t_end": args.t_end, **s.settings}) for s, _ in runs]
    for spec in specs:
        check_spec(spec)
    check_same_end(specs)
    for spec in specs:
        check_run_bounds(spec)
    for sc, spec in zip(scenes, specs):
        check_output_size([sc], [spec])
    outcomes = [run(sc, spec) for sc, spec in zip(scenes, specs)]
    print(f"{scene.bundle} bundle, ice {scene['ice.thickness'] * 1000:g} mm")
    for o, (_, f) in zip(outcomes, runs):
        print(f"  {o.spec.label:<28} {f:<7} {o.trajectory.status.value}: {o.trajectory.message}; "
              f"static: {o.static_message}; {o.wall_time_s:.2f} s")
    failed = [o for o in outcomes if not o.ok]
    if failed:
        for o in failed:
            sys.stderr.write(f"spacer-xcheck compare: {o.spec.label} failed: "
                             f"{o.trajectory.message}; static: {o.static_message}\n")
        return EXIT_SOLVER_FAILURE
    base, (_, base_form) = outcomes[0], runs[0]
    passed = []
    for o, (_, form) in zip(outcomes[1:], runs[1:]):
        print()
        if form == base_form:
            (pair,) = compare_outcomes([base, o], tolerances)
            print(format_pair(pair))
            passed.append(pair.passed)
            continue
        judged = compare_formulations(
            (base.spec.label, base_form, base.metrics, outcome_histories(base)),
            (o.spec.label, form, o.metrics, outcome_histories(o)))
        print(format_formulation_pair(judged))
        passed.append(judged.passed)
    return EXIT_OK if all(passed) else EXIT_DISAGREE
