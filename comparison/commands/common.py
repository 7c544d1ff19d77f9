"""Arguments shared by several commands: the scene, the engine/method specs, the agreement
tolerances, the output and store directories, and how a sweep executes.

Per-engine flags (``--jac``, ``--uf``) and the settings a ``--method engine:method,K=V`` spec
may carry come from the engines' declarations (:mod:`comparison.engines`), never from a list
kept here."""

from __future__ import annotations

import argparse
import contextlib
import math
from concurrent.futures import Executor
from dataclasses import fields
from pathlib import Path
from typing import Iterator

from comparison import bounds
from comparison.agreement import Tolerances
from comparison.bounds import check_run_bounds
from comparison.engines import (COMPARED_ENGINES, ENGINES, MethodSpec, check_formulation,
                                check_spec, default_specs, parse_method)
from comparison.errors import ArgumentError
from comparison.files import (OUTPUT_TARGETS, probe_outputs, probe_writable,
                              remove_abandoned_temporaries)
from reference.common import check_positive
from reference.conductors import CATALOGUE_KEYS
from reference.parameters import BARE_STATE_KEYS
from reference.scene import (BUNDLES, Scene, from_mapping, ice_thickness_from_mm, parse_value,
                             preset, read_toml)

def nonempty_path(text: str) -> Path:
    """argparse type of a path flag: an empty string is an error, never the current directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty (give a path)")
    return Path(text)


def nonempty(text: str) -> str:
    """argparse type of an address or selection flag: an empty string is an error, never the
    default it would otherwise fall back to."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty")
    return text


def add_scene_arguments(parser: argparse.ArgumentParser, *, ice_required: bool = False) -> None:
    """--bundle, --ice-mm, --scenario, --set KEY=VALUE."""
    g = parser.add_argument_group("scene")
    g.add_argument("--bundle", choices=tuple(BUNDLES), help="bundle preset (docs/model.md §9)")
    g.add_argument("--ice-mm", type=float, metavar="B", help="radial ice thickness [mm]")
    g.add_argument("--scenario", metavar="FILE.toml", type=nonempty_path,
                   help="scenario file; flags override it")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set spacer.damping_ratio=0.1 (repeatable)")


def explicit_keys(args: argparse.Namespace) -> dict[str, str]:
    """Scene keys the user gave explicitly -> where (``--set``, ``--ice-mm`` or the scenario
    file): a later change that would silently drop one of them (another conductor, bundle or
    bare-state key) is a contradiction to report, naming both."""
    where: dict[str, str] = {}
    if args.scenario:
        for table, entries in read_toml(args.scenario).items():
            if isinstance(entries, dict):
                for key in entries:
                    where[f"{table}.{key}"] = f"the scenario {str(args.scenario)!r}"
    for item in args.set:
        where[item.partition("=")[0].strip()] = "--set"
    if getattr(args, "ice_mm", None) is not None:
        where["ice.thickness"] = "--ice-mm"
    return where


def check_no_dropped_keys(change: str, key: str, explicit: dict[str, str]) -> None:
    """Raise ArgumentError if changing ``key`` (by ``change``, e.g. ``--vary bundle``) would
    replace a key the user gave explicitly: the bundle resets the shedding subconductor, the
    conductor name its catalogue values, one bare-state key the others."""
    dropped = {"bundle": ("ice.shedding_subconductor",),
               "conductor.name": CATALOGUE_KEYS}.get(key, ())
    if key in BARE_STATE_KEYS:
        dropped = tuple(k for k in BARE_STATE_KEYS if k != key)
    clash = [k for k in dropped if k in explicit and explicit.get(key) != explicit[k]]
    if clash:
        raise ArgumentError(f"{change}: {clash[0]} is given by {explicit[clash[0]]}, and "
                            f"changing {key} would silently replace it; drop one of them")


def scene_from_args(args: argparse.Namespace) -> Scene:
    """Scenario file (or bundle preset), then --bundle, --ice-mm and --set, validated.

    A scenario's explicit ``ice.shedding_subconductor`` belongs to its own bundle: with another
    ``--bundle`` and no ``--set ice.shedding_subconductor=K`` it is a contradiction (exit 2),
    never silently replaced by the new bundle's default.
    """
    if args.scenario:
        data = read_toml(args.scenario)
        scene = from_mapping(data, source=str(args.scenario))
        if args.bundle and args.bundle != scene.bundle:
            ice = data.get("ice")
            explicit = isinstance(ice, dict) and "shedding_subconductor" in ice
            overridden = any(item.partition("=")[0].strip() == "ice.shedding_subconductor"
                             for item in args.set)
            if explicit and not overridden:
                raise ArgumentError(
                    f"--bundle {args.bundle}: the scenario {str(args.scenario)!r} sets "
                    f"ice.shedding_subconductor = {ice['shedding_subconductor']!r} for its "
                    f"{scene.bundle}; say which cable sheds in the {args.bundle} with "
                    "--set ice.shedding_subconductor=K, or drop --bundle")
            scene = scene.with_(bundle=args.bundle)
    elif args.bundle:
        scene = preset(args.bundle)
    else:
        raise ArgumentError("--bundle: missing; give --bundle {twin,triple,quad} or --scenario FILE")
    if any(item.partition("=")[0].strip() == "conductor.name" for item in args.set):
        scenario = {k: v for k, v in explicit_keys(args).items() if v != "--set"}
        check_no_dropped_keys("--set conductor.name", "conductor.name", scenario)
    changes = {}
    if args.ice_mm is not None:
        changes["ice.thickness"] = ice_thickness_from_mm(args.ice_mm)
    for item in args.set:
        key, sep, text = item.partition("=")
        if not sep:
            raise ArgumentError(f"--set {item!r}: must be KEY=VALUE, e.g. ice.density=917")
        changes[key.strip()] = parse_value(key.strip(), text)
    return scene.with_(changes)


def _engine_flags() -> dict[str, tuple[str, ...]]:
    """Named-choice settings (``jac``, ``uf``) -> the engines that declare them."""
    owners: dict[str, list[str]] = {}
    for engine in ENGINES.values():
        for s in engine.settings:
            if s.type is str and s.choices:
                owners.setdefault(s.name, []).append(engine.name)
    return {name: tuple(names) for name, names in owners.items()}


def add_method_arguments(parser: argparse.ArgumentParser) -> None:
    """--engine, --method, tolerances/step, --t-end, --timeout, one flag per named-choice setting."""
    g = parser.add_argument_group("integration")
    g.add_argument("--engine", choices=tuple(ENGINES), default="reference")
    g.add_argument("--method", help="integrator (default: " + ", ".join(
        f"{e} {ENGINES[e].default_method}" for e in COMPARED_ENGINES) + ")")
    g.add_argument("--rtol", type=float, help="relative tolerance (adaptive methods)")
    g.add_argument("--atol", type=float, help="absolute tolerance [m, m/s]")
    g.add_argument("--step", type=float, help="fixed step size [s] (fixed-step methods)")
    for name, owners in _engine_flags().items():
        setting = ENGINES[owners[0]].setting(name)
        g.add_argument(f"--{name.replace('_', '-')}", dest=name, choices=setting.choices,
                       help=setting.help)
    g.add_argument("--t-end", type=float, default=60.0, help="end time [s] (default 60)")
    g.add_argument("--timeout", type=float, help="wall-clock limit per run [s]")


def check_positive_flags(values, names) -> None:
    """Raise ArgumentError unless each given (not None) value is a finite number > 0.

    Parameters
    ----------
    values : argparse.Namespace or mapping
        Where to look the names up.
    names : iterable of str
        Attribute names, reported as flags (``t_end`` -> ``--t-end``).
    """
    get = values.get if isinstance(values, dict) else lambda n: getattr(values, n, None)
    for name in names:
        value = get(name)
        if value is not None:
            check_positive(f"--{name.replace('_', '-')}", value, error=ArgumentError)


def spec_from_args(args: argparse.Namespace, formulation: str = "lumped") -> MethodSpec:
    """The engine, method (default: the engine's in ``formulation``) and only the settings the
    user gave, checked before any solve (also against what ``formulation`` takes)."""
    engine = ENGINES[args.engine]
    settings = {"t_end": args.t_end}
    for name in ("rtol", "atol", "timeout"):
        value = getattr(args, name)
        if value is not None:
            settings[name] = value
    declared = {s.name for s in engine.settings}
    for name in ("step", *_engine_flags()):
        value = getattr(args, name, None)
        if value is None:
            continue
        if name not in declared:
            raise ArgumentError(f"--{name.replace('_', '-')} = {value!r}: not an option of the "
                                f"{engine.name} engine")
        settings[name] = value
    spec = MethodSpec(engine.name, args.method or engine.default_for(formulation), settings)
    check_spec(spec)
    # The formulation first: its refusal names the methods that formulation takes.
    check_formulation(spec, formulation)
    check_run_bounds(spec)
    return spec


def prepare_outputs(out: Path, store: Path | None = None) -> None:
    """Create and probe ``--out`` (and ``--store``) for writing before any run starts, and
    remove the tool's own abandoned temporaries in ``--out``.

    Raises
    ------
    ArgumentError
        Naming the flag and the directory (never a temporary file).
    """
    for flag, directory in (("--out", out), ("--store", store)):
        if directory is None:
            continue
        try:
            probe_writable(directory)
        except OSError as exc:
            raise ArgumentError(f"{flag} {str(directory)!r}: cannot write there "
                                f"({exc.strerror})") from None
    try:
        probe_outputs(out, OUTPUT_TARGETS)
    except OSError as exc:
        raise ArgumentError(f"--out {str(out)!r}: {Path(exc.filename).name} {exc.strerror}"
                            ) from None
    remove_abandoned_temporaries(out, OUTPUT_TARGETS)


def parse_spec(text: str) -> MethodSpec:
    """``engine:method[,key=value...]`` -> a checked MethodSpec.

    Examples: ``reference:LSODA``, ``reference:Radau,rtol=1e-9``, ``multibody:RK44,step=1e-5``,
    ``multibody`` (the engine's default method).  Keys are the engine's declared number and
    name settings.
    """
    head, *items = text.split(",")
    name, method = parse_method(head)
    engine = ENGINES[name]
    kinds = {s.name: s.type for s in engine.settings if s.type in (float, str)}
    settings = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in kinds:
            raise ArgumentError(f"--method {text!r}: setting {item!r} must be KEY=VALUE with KEY "
                                f"one of {', '.join(kinds)}")
        if kinds[key] is float:
            settings[key] = check_positive(f"--method {text!r}: {key}", value.strip(),
                                           error=ArgumentError)
        else:
            settings[key] = value.strip()
    spec = MethodSpec(name, method or engine.default_method, settings)
    check_spec(spec)
    check_run_bounds(spec, where=f"--method {text!r}")
    return spec


def add_spec_arguments(parser: argparse.ArgumentParser, *, t_end_help: str) -> None:
    """--method ENGINE:METHOD[,K=V...] (repeatable), --t-end and --timeout of a sweep."""
    parser.add_argument("--method", action="append", default=[], metavar="ENGINE:METHOD[,K=V...]",
                        help="methods to run (repeat; first = baseline; default "
                             + " and ".join(f"{s.label}" for s in default_specs())
                             + " at default settings)")
    parser.add_argument("--t-end", type=float, help=t_end_help)
    parser.add_argument("--timeout", type=float,
                        help="wall-clock limit per run [s]; a run that hits it is stored as "
                             "'timeout' and the command exits 3 (default: none)")


def check_distinct_methods(texts: list[str]) -> None:
    """Raise ArgumentError naming both if two ``--method`` texts name one run: the same engine,
    method (in any case; a bare engine is its default method) and settings."""
    seen: dict[tuple, str] = {}
    for text in texts:
        head, *items = text.split(",")
        engine, method = parse_method(head.strip())
        method = (method or ENGINES[engine].default_method).casefold()
        key = (engine, method, tuple(sorted(i.replace(" ", "") for i in items)))
        if key in seen:
            raise ArgumentError(f"--method {seen[key]!r} and --method {text!r}: the same run "
                                "twice; give each method once")
        seen[key] = text


def specs_from_args(args) -> list[MethodSpec]:
    """Every --method (default both engines' defaults), with --t-end and --timeout applied.

    Used by every sweep-type command whose runs are ``--method`` specs.
    """
    check_distinct_methods(args.method)
    specs = [parse_spec(t) for t in args.method] or default_specs()
    for name in ("t_end", "timeout"):
        value = getattr(args, name)
        if value is None:
            continue
        specs = [MethodSpec(s.engine, s.method, {**s.settings, name: value}) for s in specs]
    for spec in specs:
        check_spec(spec)
        check_run_bounds(spec)
    return specs


_TOLERANCE_HELP = {
    "rotation_deg": "max |difference| of max and static rotation [deg]",
    "force_rel": "max relative difference of peak and static spacer force [-]",
    "amplitude_rel": "max relative difference of the vertical and transverse amplitudes [-]",
    "tube_dt_s": "tube half width in time [s]",
    "tube_rotation_deg": "tube widening of the rotation history [deg]",
    "tube_position_m": "tube widening of the x and z histories [m]",
    "tube_force_rel": "tube widening of member forces, relative to the peak force [-]",
    "force_abs_N": "absolute floor of the force tolerances [N]",
    "amplitude_abs_m": "absolute floor of the amplitude tolerance [m]",
}


def _tolerance_flag(name: str) -> str:
    return "--" + (name if name.startswith("tube_") else f"tol_{name}").replace("_", "-")


def add_tolerance_arguments(parser: argparse.ArgumentParser) -> None:
    """One flag per :class:`Tolerances` field, defaulting to the declared value."""
    g = parser.add_argument_group("agreement tolerances")
    for f in fields(Tolerances):
        g.add_argument(_tolerance_flag(f.name), dest=f"tol_{f.name}", type=float, default=f.default,
                       metavar="X", help=f"{_TOLERANCE_HELP[f.name]} (default {f.default:g})")


def tolerances_from_args(args: argparse.Namespace) -> Tolerances:
    """The Tolerances the flags ask for; a negative or non-finite value is bad input."""
    values = {f.name: getattr(args, f"tol_{f.name}") for f in fields(Tolerances)}
    for name, value in values.items():
        if not (math.isfinite(value) and value >= 0):
            raise ArgumentError(f"{_tolerance_flag(name)} = {value!r}: must be a finite number >= 0")
    return Tolerances(**values)


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """--out DIR and --store DIR."""
    parser.add_argument("--out", default="out", type=nonempty_path,
                        help="output directory (default out/)")
    parser.add_argument("--store", type=nonempty_path,
                        help="run store directory (default OUT/store)")


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """How a sweep runs: --workers N local processes, --no-progress, or --scheduler ADDRESS for a
    Dask cluster instead of local processes (checked by :func:`check_workers`)."""
    parser.add_argument("--workers", type=int, help="worker processes (default: CPU count)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument("--scheduler", metavar="ADDRESS", type=nonempty,
                        help="Dask scheduler, e.g. tcp://10.0.0.5:8786: runs go to its workers, "
                             "the store stays here (needs the cluster extra)")


def study_store(args: argparse.Namespace):
    """The study's run store (``--store``, default OUT/store), OUT and the store prepared
    before the first run, not after the last (:func:`prepare_outputs`)."""
    from comparison.store import Store   # the store only for the commands that keep one

    store = Store(args.store if args.store is not None else args.out / "store")
    prepare_outputs(args.out, store.root)
    return store


def check_workers(args: argparse.Namespace) -> None:
    """--workers in [1, MAX_WORKERS], and not beside --scheduler (the library's own check,
    :func:`comparison.bounds.check_workers`)."""
    bounds.check_workers(args.workers, args.scheduler)


@contextlib.contextmanager
def sweep_executor(args: argparse.Namespace) -> Iterator[Executor | None]:
    """Every sweep inside the block runs on the ``--scheduler`` cluster, if one was given.

    Raises
    ------
    ArgumentError
        Dask missing or the scheduler unreachable (from :func:`comparison.cluster.dask_executor`).
    """
    if not args.scheduler:
        yield None
        return
    from comparison.cluster import dask_executor  # dask only when asked for
    from comparison.sweep import use_executor   # the sweep machinery only for a sweep

    with dask_executor(args.scheduler) as executor, use_executor(executor):
        yield executor


def _csv_list(text: str, what: str, convert):
    try:
        values = [convert(v.strip()) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ArgumentError(f"--{what} {text!r}: must be a comma-separated list") from None
    if not values:
        raise ArgumentError(f"--{what} {text!r}: is empty")
    seen = set()
    for v in values:
        if v in seen:  # 10 and 10.0 too: the same scene, compared with itself
            raise ArgumentError(f"--{what} {text!r}: {v!r} is given twice; each value once")
        seen.add(v)
    return values


def number_list(text: str, name: str, low: float, high: float) -> tuple[float, ...]:
    """``--speeds 10,50``: finite numbers in [low, high], at least one (``name``: the flag)."""
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ArgumentError(f"--{name} = {text!r}: must be numbers separated by commas") from None
    for v in values:
        if not (math.isfinite(v) and low <= v <= high):
            raise ArgumentError(f"--{name}: {v!r} must be a number in [{low:g}, {high:g}]")
    if not values:
        raise ArgumentError(f"--{name} = {text!r}: give at least one value")
    return values


def choice_list(text: str, what: str, choices) -> tuple[str, ...]:
    """``--formulations lumped,span``: distinct names, each one of ``choices`` (``what``: the
    flag's name in the messages)."""
    values = _csv_list(text, what, str)
    for v in values:
        if v not in choices:
            raise ArgumentError(f"--{what}: {v!r} must be one of {', '.join(choices)}")
    return tuple(values)


def bundle_list(text: str) -> list[str]:
    """``--bundles twin,quad``: distinct bundle names."""
    values = _csv_list(text, "bundles", str)
    for v in values:
        if v not in BUNDLES:
            raise ArgumentError(f"--bundles: {v!r} must be one of {', '.join(BUNDLES)}")
    return values


def thickness_list(text: str, what: str = "thicknesses") -> list[float]:
    """``--thicknesses 10,30`` [mm]: distinct numbers in [0, 200]; ``what`` is the flag's name
    in the messages (``check-thicknesses``)."""
    values = _csv_list(text, what, float)
    for v in values:
        if not (math.isfinite(v) and 0 <= v <= 200):
            raise ArgumentError(f"--{what}: {v!r} must be a number in [0, 200] mm")
    return values
