"""``spacer-xcheck compare``: run one scene with several engine:method specs and judge agreement.

The first ``--method`` is the baseline; each other one is compared with it (MODEL.md §8 metrics
and time histories, see :mod:`comparison.agreement`).  Exit 0 agree, 1 disagree, 2 bad input,
3 a run or its static solve failed.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import fields

from comparison.agreement import Tolerances, compare_outcomes, format_pair
from comparison.commands.common import add_scene_arguments, check_positive_flags, scene_from_args
from comparison.engines import DEFAULT_METHODS, MethodSpec, check_spec, parse_method, run
from comparison.errors import EXIT_DISAGREE, EXIT_OK, EXIT_SOLVER_FAILURE, ArgumentError

SETTING_KINDS = {
    "reference": {"rtol": float, "atol": float, "t_end": float, "timeout": float,
                  "max_step": float, "jac": str, "step": float},
    "multibody": {"rtol": float, "atol": float, "t_end": float, "timeout": float,
                  "step": float, "uf": str},
}
"""Settings a spec may carry per engine (the keywords of the engine's ``solve``)."""

_TOLERANCE_HELP = {
    "rotation_deg": "max |difference| of max and static rotation [deg]",
    "force_rel": "max relative difference of peak and static spacer force [-]",
    "amplitude_rel": "max relative difference of the vertical and transverse amplitudes [-]",
    "tube_dt_s": "tube half width in time [s]",
    "tube_rotation_deg": "tube widening of the rotation history [deg]",
    "tube_position_m": "tube widening of the x and z histories [m]",
    "tube_force_rel": "tube widening of member forces, relative to the peak force [-]",
}


def parse_spec(text: str) -> MethodSpec:
    """``engine:method[,key=value...]`` -> a checked MethodSpec.

    Examples: ``reference:LSODA``, ``reference:Radau,rtol=1e-9``, ``multibody:RK44,step=1e-5``,
    ``multibody`` (the engine's default method).
    """
    head, *items = text.split(",")
    engine, method = parse_method(head)
    kinds = SETTING_KINDS[engine]
    settings = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in kinds:
            raise ArgumentError(f"--method {text!r}: setting {item!r} must be KEY=VALUE with KEY "
                                f"one of {', '.join(kinds)}")
        if kinds[key] is float:
            try:
                number = float(value)
            except ValueError:
                raise ArgumentError(f"--method {text!r}: {key} = {value!r} must be a number") from None
            if not (math.isfinite(number) and number > 0):
                raise ArgumentError(f"--method {text!r}: {key} = {value!r} must be a finite number > 0")
            settings[key] = number
        else:
            settings[key] = value.strip()
    spec = MethodSpec(engine, method or DEFAULT_METHODS[engine], settings)
    check_spec(spec)
    return spec


def _flag(name: str) -> str:
    return "--" + (name if name.startswith("tube_") else f"tol_{name}").replace("_", "-")


def add_tolerance_arguments(parser: argparse.ArgumentParser) -> None:
    """One flag per :class:`Tolerances` field, defaulting to the declared value."""
    g = parser.add_argument_group("agreement tolerances")
    for f in fields(Tolerances):
        g.add_argument(_flag(f.name), dest=f"tol_{f.name}", type=float, default=f.default,
                       metavar="X", help=f"{_TOLERANCE_HELP[f.name]} (default {f.default:g})")


def tolerances_from_args(args: argparse.Namespace) -> Tolerances:
    """The Tolerances the flags ask for; a negative or non-finite value is bad input."""
    values = {f.name: getattr(args, f"tol_{f.name}") for f in fields(Tolerances)}
    for name, value in values.items():
        if not (math.isfinite(value) and value >= 0):
            raise ArgumentError(f"{_flag(name)} = {value!r}: must be a finite number >= 0")
    return Tolerances(**values)


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("compare", help="run one scene with several methods and judge agreement",
                       description=__doc__.splitlines()[0])
    add_scene_arguments(p)
    p.add_argument("--method", action="append", default=[], metavar="ENGINE:METHOD[,K=V...]",
                   help="a run to compare, e.g. reference:LSODA or multibody:RK44,step=1e-5 "
                        "(repeat; the first is the baseline; default reference:LSODA and "
                        "multibody:DOPRI5)")
    p.add_argument("--t-end", type=float, default=60.0,
                   help="end time of every run without its own t_end [s] (default 60)")
    add_tolerance_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Run every spec, print the agreement tables; exit 1 on disagreement, 3 on a failed run."""
    scene = scene_from_args(args)
    tolerances = tolerances_from_args(args)
    check_positive_flags(args, ("t_end",))
    texts = args.method or [f"{e}:{m}" for e, m in DEFAULT_METHODS.items()]
    specs = [parse_spec(t) for t in texts]
    if len(specs) < 2:
        raise ArgumentError(f"--method given {len(specs)} time(s): compare needs at least two runs")
    specs = [MethodSpec(s.engine, s.method, {"t_end": args.t_end, **s.settings}) for s in specs]
    outcomes = [run(scene, spec) for spec in specs]
    print(f"{scene.bundle} bundle, ice {scene['ice.thickness'] * 1000:g} mm")
    for o in outcomes:
        print(f"  {o.spec.label:<28} {o.trajectory.status.value}: {o.trajectory.message}; "
              f"static: {o.static_message}; {o.wall_time_s:.2f} s")
    failed = [o for o in outcomes if not o.ok]
    if failed:
        for o in failed:
            sys.stderr.write(f"spacer-xcheck compare: {o.spec.label} failed: "
                             f"{o.trajectory.message}; static: {o.static_message}\n")
        return EXIT_SOLVER_FAILURE
    pairs = compare_outcomes(outcomes, tolerances)
    for pair in pairs:
        print()
        print(format_pair(pair))
    return EXIT_OK if all(p.passed for p in pairs) else EXIT_DISAGREE
