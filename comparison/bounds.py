"""The run bounds: one set of checks for the library entry points and the CLI alike.

A run whose end time, step count, recorded history or process count is beyond these bounds
would not end in any reasonable time or would not fit in memory (a MemoryError for a 3.6 TiB
grid, or a run killed by the OOM killer), so it is refused before it starts.
:func:`comparison.engines.run` (hence :func:`comparison.simulate`, :func:`comparison.compare`)
and :func:`comparison.sweep.run_sweep` (hence every study) call these checks themselves, and
the CLI calls the same functions: a library caller and a CLI user get the same message text,
as a :class:`comparison.errors.ArgumentError` (a ValueError) naming the argument and its flag,
e.g. ``reference:LSODA setting t_end (--t-end) = 1e+09: must be in [0.001, 600] s``.
"""

from __future__ import annotations

import operator
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from comparison.errors import ArgumentError
from reference.common import short_repr
from reference.parameters import BUNDLES
from reference.sampling import COARSE_SAMPLE_S, FINE_SAMPLE_S, IMPACT_WINDOW_S

T_END_RANGE_S = (1e-3, 600.0)
"""Accepted end times [s]: from a millisecond (the impact itself takes 15-55 ms) to ten minutes
(the cable modes, 0.1-0.4 Hz, have decayed long before; longer is a typo for a smaller number)."""
DEFAULT_T_END_S = 60.0
"""End time of a run whose spec gives none [s] (both engines' default)."""
MAX_FIXED_STEPS = 1e8
"""Most steps a fixed-step run may take (t_end / step): about a minute per 10^6 steps of the
slower engine, so beyond this a run would not end in any reasonable time."""
MAX_OUTPUT_VALUES = 5e7
"""Largest history a run may produce [samples x channels]: 400 MB of float64 per run, held in
memory by the engine and again by the comparison."""
MAX_WORKERS = 1024
"""Most local worker processes: each is a Python with numpy and scipy loaded (~100 MB), so more
than this is a typo, never a machine."""


def flag(name: str) -> str:
    """The CLI flag of a keyword argument or setting: ``t_end`` -> ``--t-end``."""
    return "--" + name.replace("_", "-")


def named(name: str) -> str:
    """An argument as messages name it, for the library caller and the CLI user both:
    ``t_end (--t-end)``."""
    return f"{name} ({flag(name)})"


def check_t_end(t_end: Any, where: str = "", name: str = "t_end") -> None:
    """Raise ArgumentError unless ``t_end`` is a number in :data:`T_END_RANGE_S` [s].

    Parameters
    ----------
    t_end : object
        The end time [s].
    where : str
        What the end time belongs to (``reference:LSODA setting``), put before its name.
    name : str
        The argument's name (``span_t_end``: the flag ``--span-t-end``).
    """
    low, high = T_END_RANGE_S
    prefix = f"{where} " if where else ""
    if not (_is_real(t_end) and low <= t_end <= high):
        raise ArgumentError(f"{prefix}{named(name)} = {short_repr(t_end)}: must be in "
                            f"[{low:g}, {high:g}] s")


def _is_real(value: Any) -> bool:
    try:
        float(value)
    except (TypeError, ValueError, OverflowError):
        return False
    return not isinstance(value, (bool, str))


def check_run_bounds(spec, where: str = "") -> None:
    """Raise ArgumentError for a setting the method cannot use or a run beyond the bounds.

    A ``step`` for an adaptive method (one engine refuses it mid-sweep, the other ignores it),
    a ``t_end`` outside :data:`T_END_RANGE_S`, more than :data:`MAX_FIXED_STEPS` fixed steps.
    The settings' types are :func:`comparison.engines.check_spec`'s to check first.

    Parameters
    ----------
    spec : comparison.engines.MethodSpec
    where : str
        How the spec is named (default its label; the CLI: ``--method '...'``).
    """
    from comparison.engines import ENGINES   # engines imports this module

    label = where or spec.label
    engine = ENGINES[spec.engine]
    info = engine.methods[spec.method]
    step, t_end = spec.settings.get("step"), spec.settings.get("t_end")
    if step is not None and not info.fixed_step:
        fixed = [m for m, i in engine.methods.items() if i.fixed_step]
        raise ArgumentError(f"{label}: {named('step')} = {step!r}: {spec.method} is adaptive "
                            f"(use rtol/atol); step is for the fixed-step methods "
                            f"{', '.join(fixed)}")
    if t_end is not None:
        check_t_end(t_end, f"{label} setting")
    steps = (DEFAULT_T_END_S if t_end is None else t_end) / step if step is not None else 0.0
    if steps > MAX_FIXED_STEPS:
        raise ArgumentError(f"{label}: {named('step')} = {step!r} s: the run would take "
                            f"{steps:.3g} steps, more than {MAX_FIXED_STEPS:.0e}; use a larger "
                            f"step or a shorter {named('t_end')}")


def output_values(scene: Mapping[str, Any], t_end: float) -> float:
    """Samples x channels of one run's histories (positions, velocities, member forces).

    Parameters
    ----------
    scene : Scene or mapping
        A :class:`reference.scene.Scene` or its ``to_dict()`` (a sweep task's scene).
    t_end : float
        End time [s].
    """
    scene = scene.to_dict() if hasattr(scene, "to_dict") else scene
    samples = min(t_end, IMPACT_WINDOW_S) / FINE_SAMPLE_S
    samples += max(t_end - IMPACT_WINDOW_S, 0.0) / COARSE_SAMPLE_S + 1
    n = BUNDLES[scene["bundle"]]
    nodes, stations = 1, 1
    if scene["model.formulation"] == "span":
        nodes, stations = scene["span.segments"] - 1, len(scene["spacer.positions"])
    return samples * (4 * n * nodes + stations * n * (n - 1) // 2 + 1)


def check_output_size(scenes: Iterable[Mapping[str, Any]], specs: Iterable,
                      name: str = "t_end") -> None:
    """Raise ArgumentError if a run of these scenes and specs would exceed
    :data:`MAX_OUTPUT_VALUES` (a time history too large for memory); ``name`` is the end
    time's argument in the message (``span_t_end`` of the adequacy study)."""
    scenes = list(scenes)
    for spec in specs:
        t_end = spec.settings.get("t_end", DEFAULT_T_END_S)
        for scene in scenes:
            size = output_values(scene, t_end)
            if size > MAX_OUTPUT_VALUES:
                formulation = scene["model.formulation"]
                bundle = scene.bundle if hasattr(scene, "bundle") else scene["bundle"]
                raise ArgumentError(
                    f"{spec.label} setting {named(name)} = {t_end:g} s: a {bundle} "
                    f"run of the {formulation} formulation would record "
                    f"{size:.3g} values (samples x channels), more than "
                    f"{MAX_OUTPUT_VALUES:.0e}; shorten {name} or use fewer span.segments")


def check_run(scene: Mapping[str, Any], spec) -> None:
    """Every bound of one run: :func:`check_run_bounds` and :func:`check_output_size`."""
    check_run_bounds(spec)
    check_output_size([scene], [spec])


def check_runs(pairs: Iterable[tuple[Mapping[str, Any], Any]]) -> None:
    """:func:`check_run` of every (scene, spec) pair: a batch refused before its first run."""
    for scene, spec in pairs:
        check_run(scene, spec)


def check_same_end(specs: Sequence) -> None:
    """Raise ArgumentError unless every spec ends at one time (runs to different end times
    differ by construction: that is no disagreement)."""
    ends = [s.settings.get("t_end", DEFAULT_T_END_S) for s in specs]
    if len(set(ends)) > 1:
        raise ArgumentError("the runs end at different times (" + ", ".join(
            f"{s.label} t_end={t:g}" for s, t in zip(specs, ends)) + "); a comparison needs "
            f"one {named('t_end')}: give it once, or the same t_end in every method")


def check_workers(workers: Any, scheduler: str | None = None) -> None:
    """Raise ArgumentError unless ``workers`` is None or an integer in [1, MAX_WORKERS], and
    not given beside a ``scheduler`` (whose workers are the cluster's own)."""
    if workers is None:
        return
    try:
        count = operator.index(workers)
    except TypeError:
        raise ArgumentError(f"{named('workers')} = {short_repr(workers)}: must be an "
                            "integer") from None
    if isinstance(workers, bool) or not 1 <= count <= MAX_WORKERS:
        raise ArgumentError(f"{named('workers')} = {short_repr(workers)}: must be in "
                            f"[1, {MAX_WORKERS}]")
    if scheduler:
        raise ArgumentError(f"{named('workers')} = {workers}: not used with --scheduler (the "
                            "cluster's workers run the sweep); drop one of them")
