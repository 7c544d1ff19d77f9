"""``spacer-xcheck sweep``: your own parameter study over any scene keys of docs/model.md §9.

Start from ``--scenario FILE.toml`` (or ``--bundle``, with ``--set`` / ``--ice-mm``), vary keys
with ``--vary KEY=START:STOP:N`` (N values, both ends included) or ``--vary KEY=V1,V2,...``
(also for names, e.g. ``model.cable_law=polynomial,exact``); several ``--vary`` make a full grid.
Every grid point runs with every ``--method`` (default reference:LSODA and multibody:DOPRI5).
Runs are stored under ``--store`` as they finish, so a rerun only does missing work.
``--vary bundle=twin,triple,quad`` varies the bundle (one colour per bundle in the figure).
A range's START and STOP are in the key's SI unit or carry a unit: ``ice.thickness=10mm:40mm:4``
(``10:40:4`` means 10-40 m and is refused by the key's rule, with a mm hint).
Writes results.csv, agreement.csv (two or more methods), report.md, report.html,
sweep_metrics.png, static_positions.png and the history of one grid point (``--history-at``,
default the first): history_point.csv and history_point.png.
Exit 0 ok, 1 the methods disagree somewhere, 2 bad input (nothing solved), 3 a run failed or
timed out (listed on stderr and in the report).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from comparison.bounds import check_output_size
from comparison.commands.common import (add_execution_arguments, add_output_arguments,
                                        add_scene_arguments, add_spec_arguments,
                                        add_tolerance_arguments, check_no_dropped_keys,
                                        check_workers, explicit_keys, nonempty,
                                        prepare_outputs, scene_from_args, specs_from_args,
                                        sweep_executor, tolerances_from_args)
from comparison.engines import check_formulation
from comparison.errors import EXIT_DISAGREE, EXIT_OK, EXIT_SOLVER_FAILURE, ArgumentError
from comparison.formulations import formulation_of
from comparison.output.study_files import where_text, write_study_figures
from comparison.output.summaries import write_study_outputs
from comparison.studies.parameter_study import Axis, grid_scenes, run_study
from comparison.store import Store
from reference import conductors
from reference.scene import BUNDLES, PARAMETERS, SceneError, parse_value

FIGURE = "sweep_metrics.png"
MAX_GRID_POINTS = 100_000
"""Largest grid accepted [scenes]: beyond it a typo (N=1e6) is likelier than a plan."""
_SIGNIFICANT_DIGITS = 12
"""linspace values are rounded to this many digits: 0.01:0.03:3 must give 0.02, not
0.019999999999999997 (a different store key than a typed 0.02, and an unreadable column)."""
_KINDS = {p.key: p.kind for p in PARAMETERS}
"""Key -> float, int or str (names; model.fit_half_range is a float that also takes 'auto')."""

_FORM = ("must be KEY=START:STOP:N or KEY=V1,V2,... (e.g. ice.thickness=10mm:60mm:6, "
         "ice.thickness=0.01:0.06:6 in the key's SI unit, or bundle=twin,quad)")


def parse_vary(text: str) -> Axis:
    """``KEY=START:STOP:N`` or ``KEY=V1,V2,...`` -> an :class:`Axis`, checked but not yet applied.

    Raises
    ------
    ArgumentError
        Malformed text, unknown key (with a "did you mean"), N not an integer >= 1, a range of
        a key whose values are names, an empty or repeated value.  The key's own rule (ranges,
        relations to other keys) is checked when the scenes are built.
    """
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise ArgumentError(f"--vary {text!r}: {_FORM}")
    if key == "bundle":
        return _bundle_axis(text, spec)
    if key not in _KINDS:
        try:
            parse_value(key, spec)  # raises the scene's own "unknown key ...; did you mean"
        except SceneError as exc:
            raise ArgumentError(f"--vary {text!r}: {exc}") from None
    if ":" in spec:
        values = _range(text, key, spec)
    else:
        items = [item.strip() for item in spec.split(",")]
        if any(not item for item in items):
            raise ArgumentError(f"--vary {text!r}: empty value in the list; {_FORM}")
        try:
            values = tuple(parse_value(key, item) for item in items)
        except SceneError as exc:
            raise ArgumentError(f"--vary {text!r}: {exc}") from None
    seen: dict = {}
    for value in values:
        same = _identity(key, value)
        if same in seen:   # Drake and drake are one catalogue conductor
            raise ArgumentError(f"--vary {text!r}: values repeat ({seen[same]!r} and {value!r} "
                                "are the same value); each grid point must be a different scene")
        seen[same] = value
    return Axis(key, values)


def _identity(key: str, value):
    """What makes two values of ``key`` the same scene: names compare without case (the
    catalogue and the choices are case-insensitive or lower-case), numbers by value."""
    if key == "conductor.name" and isinstance(value, str):
        row = conductors.find(value)
        return row.name if row is not None else value.strip().casefold()
    return value.casefold() if isinstance(value, str) else value


def _bundle_axis(text: str, spec: str) -> Axis:
    """``bundle=twin,quad``: a list of bundle names (no range)."""
    items = [item.strip() for item in spec.split(",")]
    for item in items:
        if item not in BUNDLES:
            raise ArgumentError(f"--vary {text!r}: bundle {item!r} must be one of "
                                f"{', '.join(BUNDLES)} (a list, e.g. bundle=twin,quad)")
    if len(set(items)) != len(items):
        raise ArgumentError(f"--vary {text!r}: values repeat; each grid point must be a "
                            "different scene")
    return Axis("bundle", tuple(items))


def _number(text: str, key: str, part: str) -> float:
    """START or STOP of a range: a number in the key's SI unit, or a number with a unit
    (``10mm``, ``0.4 km``) converted to it."""
    try:
        return float(part)
    except ValueError:
        pass
    try:
        value = parse_value(key, part)
    except SceneError as exc:
        raise ArgumentError(f"--vary {text!r}: START and STOP must be numbers, with or without "
                            f"a unit ({exc})") from None
    if not isinstance(value, float):
        raise ArgumentError(f"--vary {text!r}: START and STOP must be numbers")
    return value


def _range(text: str, key: str, spec: str) -> tuple:
    """The N linspace values of START:STOP:N, in the key's type."""
    if _KINDS[key] is str:
        raise ArgumentError(f"--vary {text!r}: {key} takes names, not a range; list them, "
                            f"e.g. {key}=V1,V2")
    parts = spec.split(":")
    if len(parts) != 3:
        raise ArgumentError(f"--vary {text!r}: a range is START:STOP:N (three parts); {_FORM}")
    start, stop = _number(text, key, parts[0]), _number(text, key, parts[1])
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ArgumentError(f"--vary {text!r}: START and STOP must be finite")
    try:
        count = int(parts[2])
    except ValueError:
        raise ArgumentError(f"--vary {text!r}: N = {parts[2]!r} must be an integer >= 1") from None
    if count < 1:
        raise ArgumentError(f"--vary {text!r}: N = {count} must be an integer >= 1")
    if count > MAX_GRID_POINTS:
        raise ArgumentError(f"--vary {text!r}: N = {count} is more than {MAX_GRID_POINTS} points")
    values = [float(f"{v:.{_SIGNIFICANT_DIGITS}g}") for v in np.linspace(start, stop, count)]
    if _KINDS[key] is int:
        # An integer key keeps integer points; a fractional one is the scene's to reject.
        values = [int(v) if v.is_integer() else v for v in values]
    return tuple(values)


def axes_from_args(args: argparse.Namespace) -> list[Axis]:
    """Every --vary parsed, no key twice, none also fixed by --set/--ice-mm, grid not too large."""
    axes = [parse_vary(text) for text in args.vary]
    seen: set[str] = set()
    for axis in axes:
        if axis.key in seen:
            raise ArgumentError(f"--vary {axis.key}: given twice; put every value in one --vary")
        seen.add(axis.key)
    fixed = {item.partition("=")[0].strip() for item in args.set}
    if args.ice_mm is not None:
        fixed.add("ice.thickness")
    for axis in axes:
        if axis.key in fixed:
            by_ice_mm = axis.key == "ice.thickness" and args.ice_mm is not None
            flag = "--ice-mm" if by_ice_mm else "--set"
            raise ArgumentError(f"--vary {axis.key}: also fixed by {flag}; drop one of them")
    explicit = explicit_keys(args)
    for axis in axes:
        check_no_dropped_keys(f"--vary {axis.key}", axis.key,
                              {k: v for k, v in explicit.items() if k not in seen})
    size = math.prod(len(a.values) for a in axes)
    if size > MAX_GRID_POINTS:
        raise ArgumentError(f"--vary: the grid has {size} scenes, more than {MAX_GRID_POINTS}")
    return axes


def history_point(text: str | None, axes: list[Axis], points: list) -> int:
    """Index of the grid point ``--history-at KEY=VALUE,...`` names (first match; 0 if None).

    Raises
    ------
    ArgumentError
        A key that is not varied, a malformed item, or no grid point with those values.
    """
    if not text:
        return 0
    wanted = {}
    keys = [a.key for a in axes]
    for item in text.split(","):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or key not in keys:
            raise ArgumentError(f"--history-at {text!r}: {item!r} must be KEY=VALUE with KEY "
                                f"one of the varied keys ({', '.join(keys)})")
        try:
            wanted[keys.index(key)] = value if key == "bundle" else parse_value(key, value)
        except SceneError as exc:
            raise ArgumentError(f"--history-at {text!r}: {exc}") from None
    for n, point in enumerate(points):
        if all(_same(point.values[i], v) for i, v in wanted.items()):
            return n
    raise ArgumentError(f"--history-at {text!r}: no grid point has these values")


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("sweep", help="your own parameter study over any scene keys",
                       description=__doc__.splitlines()[0])
    add_scene_arguments(p)
    p.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:N|KEY=V1,V2",
                   help="a scene key and its values (repeat for a full grid; the first is the "
                        "figures' x axis)")
    add_spec_arguments(p, t_end_help="end time of every run [s] (default: the engines' default, 60 s)")
    add_output_arguments(p)
    p.add_argument("--history-at", metavar="KEY=VALUE,...", type=nonempty,
                   help="grid point whose history is written (history_point.csv/.png), by "
                        "values of the varied keys, e.g. bundle=quad,ice.thickness=25mm "
                        "(default: the first grid point)")
    add_execution_arguments(p)
    add_tolerance_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Validate everything, build every scene, sweep, write the outputs; exit 0/1/3."""
    from comparison.output.plots.sweep import plot_study_metrics

    axes = axes_from_args(args)
    base = scene_from_args(args)
    specs = specs_from_args(args)
    tolerances = tolerances_from_args(args)
    check_workers(args)
    points = grid_scenes(base, axes)    # every SceneError before the first solve
    for formulation in dict.fromkeys(formulation_of(p.scene) for p in points):
        for spec in specs:   # a method a varied formulation does not take: exit 2, not 3 per run
            check_formulation(spec, formulation)
    check_output_size([p.scene for p in points], specs)
    chosen = history_point(args.history_at, axes, points)

    out: Path = args.out
    store = Store(args.store if args.store is not None else out / "store")
    prepare_outputs(out, store.root)   # before the first solve, not after the last
    with sweep_executor(args):
        study = run_study(axes, points, specs, store, tolerances, workers=args.workers,
                          progress=False if args.no_progress else None, base=base)
    plot_study_metrics(study, out / FIGURE)
    figures = write_study_figures(study, out, chosen)
    info = {"option vary": " ".join(args.vary),
            "option methods": " ".join(s.label for s in specs),
            "option history-at": args.history_at or "first grid point",
            "option store": str(store.root),
            "option scheduler": args.scheduler or "none (local processes)"}
    write_study_outputs(study, out, FIGURE, info, figures)

    print(f"{len(study.records)} runs ({study.n_run} computed, {study.n_cached} from the store) "
          f"of {len(points)} scenes in {study.wall_time_s:.1f} s; outputs in {out}/")
    keys = [a.key for a in axes]
    for point, s in zip(points, study.scene_agreements):
        where = where_text(keys, point.values)
        print(f"  {where}: {s.verdict}")
    for i, r in enumerate(study.records):
        if not r.ok:
            where = where_text(keys, study.point_of(i).values)
            first_line = r.message.splitlines()[0] if r.message else ""
            sys.stderr.write(f"spacer-xcheck sweep: {r.label} at {where} {r.status}: "
                             f"{first_line}; static: {r.static_message}\n")
    if study.failed:
        return EXIT_SOLVER_FAILURE
    return EXIT_DISAGREE if study.disagree else EXIT_OK
