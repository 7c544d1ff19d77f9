"""Arguments shared by several commands: the scene and the engine/method."""

from __future__ import annotations

import argparse
import contextlib
import math
from concurrent.futures import Executor
from typing import Iterator

from comparison.engines import DEFAULT_METHODS, ENGINES, MethodSpec, check_spec
from comparison.errors import ArgumentError
from comparison.sweep import use_executor
from reference.scene import BUNDLES, Scene, from_toml, parse_value, preset


def add_scene_arguments(parser: argparse.ArgumentParser, *, ice_required: bool = False) -> None:
    """--bundle, --ice-mm, --scenario, --set KEY=VALUE."""
    g = parser.add_argument_group("scene")
    g.add_argument("--bundle", choices=tuple(BUNDLES), help="bundle preset (MODEL.md §9)")
    g.add_argument("--ice-mm", type=float, metavar="B", help="radial ice thickness [mm]")
    g.add_argument("--scenario", metavar="FILE.toml", help="scenario file; flags override it")
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set spacer.damping_ratio=0.1 (repeatable)")


def scene_from_args(args: argparse.Namespace) -> Scene:
    """Scenario file (or bundle preset), then --bundle, --ice-mm and --set, validated."""
    if args.scenario:
        scene = from_toml(args.scenario)
        if args.bundle and args.bundle != scene.bundle:
            scene = scene.with_(bundle=args.bundle)
    elif args.bundle:
        scene = preset(args.bundle)
    else:
        raise ArgumentError("--bundle: missing; give --bundle {twin,triple,quad} or --scenario FILE")
    changes = {}
    if args.ice_mm is not None:
        if not math.isfinite(args.ice_mm):
            raise ArgumentError(f"--ice-mm = {args.ice_mm!r}: must be a finite number [mm]")
        changes["ice.thickness"] = args.ice_mm / 1000.0
    for item in args.set:
        key, sep, text = item.partition("=")
        if not sep:
            raise ArgumentError(f"--set {item!r}: must be KEY=VALUE, e.g. ice.density=917")
        changes[key.strip()] = parse_value(key.strip(), text)
    return scene.with_(changes)


def add_method_arguments(parser: argparse.ArgumentParser) -> None:
    """--engine, --method, tolerances/step, --uf, --jac, --t-end, --timeout."""
    g = parser.add_argument_group("integration")
    g.add_argument("--engine", choices=ENGINES, default="reference")
    g.add_argument("--method", help="integrator (default: reference LSODA, multibody DOPRI5)")
    g.add_argument("--rtol", type=float, help="relative tolerance (adaptive methods)")
    g.add_argument("--atol", type=float, help="absolute tolerance [m, m/s]")
    g.add_argument("--step", type=float, help="fixed step size [s] (fixed-step methods)")
    g.add_argument("--uf", choices=("symbolic", "python"), help="multibody user functions")
    g.add_argument("--jac", choices=("analytic", "fd"), help="reference implicit Jacobian")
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
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ArgumentError(f"--{name.replace('_', '-')} = {value!r}: must be a finite number > 0")


def spec_from_args(args: argparse.Namespace) -> MethodSpec:
    """The engine, method and only the settings the user gave, checked before any solve."""
    engine = args.engine
    settings = {"t_end": args.t_end}
    for name in ("rtol", "atol", "timeout"):
        value = getattr(args, name)
        if value is not None:
            settings[name] = value
    per_engine = {"reference": ("jac", "step"), "multibody": ("step", "uf")}
    for name in ("jac", "step", "uf"):
        value = getattr(args, name)
        if value is None:
            continue
        if name not in per_engine[engine]:
            raise ArgumentError(f"--{name} = {value!r}: not an option of the {engine} engine")
        settings[name] = value
    check_positive_flags(settings, ("rtol", "atol", "step", "t_end", "timeout"))
    spec = MethodSpec(engine, args.method or DEFAULT_METHODS[engine], settings)
    check_spec(spec)
    return spec


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """How a sweep runs: --workers N local processes, --no-progress, or --scheduler ADDRESS for a
    Dask cluster instead of local processes (checked by :func:`check_workers`)."""
    parser.add_argument("--workers", type=int, help="worker processes (default: CPU count)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask scheduler, e.g. tcp://10.0.0.5:8786: runs go to its workers, "
                             "the store stays here (needs the cluster extra)")


def check_workers(args: argparse.Namespace) -> None:
    """--workers must be >= 1, and means nothing on a cluster (its workers are its own)."""
    if args.workers is not None and args.workers < 1:
        raise ArgumentError(f"--workers = {args.workers}: must be >= 1")
    if args.workers is not None and args.scheduler:
        raise ArgumentError(f"--workers = {args.workers}: not used with --scheduler (the "
                            "cluster's workers run the sweep); drop one of them")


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

    with dask_executor(args.scheduler) as executor, use_executor(executor):
        yield executor
