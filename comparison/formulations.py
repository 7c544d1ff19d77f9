"""Formulations: how a scene becomes a system, and how a run of that system is measured.

A *formulation* is one model of the physics (docs/model.md): ``"lumped"`` is the lumped spacer
model of §3-§7 (:func:`reference.lumping.lump`, metrics of §8), ``"span"`` the chains of
§13 (:func:`reference.span_system.build_span`, the §8 metrics at the reporting station plus
the §13 extras of :mod:`comparison.span_metrics` and the clamp force of
:mod:`comparison.span_bars_metrics`).  Each engine implements the
formulations it supports with its own code (:mod:`comparison.engines`); the harness, store,
sweep and commands see only the names and the functions registered here, so a further
formulation is one :func:`register_formulation` call plus one implementation per engine.

A scene names its formulation through the scene keys a formulation *selects*
(:func:`formulation_of`): by default its name as ``model.formulation``; the spacer-damper frame
of §15 (``"lumped-frame"``, :mod:`comparison.frame_metrics`) selects
``model.formulation = "lumped"`` and ``spacer.model = "frame"``.  The most specific match wins,
so a formulation that refines another (the frame refines the bars) is one registration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from comparison.errors import EngineError
from comparison.frame_metrics import (BARS_KEYS, FRAME_KEYS, bars_metrics,
                                      compact_frame_histories, frame_histories, frame_metrics)
from comparison.histories import Histories, compact_histories, lumped_histories
from comparison.span_frame_metrics import SPAN_FRAME_KEYS, span_frame_histories, span_frame_metrics
from comparison.span_bars_metrics import SPAN_BARS_KEYS, span_bars_metrics
from comparison.span_metrics import span_histories, span_static_member_forces
from reference.frame_system import build_frame
from reference.lumping import lump
from reference.result import StaticResult, Trajectory
from reference.sampling import IMPACT_WINDOW_S
from reference.scene import Scene
from reference.span_frame_system import SPAN_FRAME_FINE_WINDOW_S, build_span_frame
from reference.span_system import build_span

DEFAULT_FORMULATION = "lumped"
"""The formulation of a scene that names none."""


def _lumped_section(system, q):
    return system.positions(q)


def _same_order(system, forces):
    return forces


def _compact_window(system, histories: Histories) -> Histories:
    return compact_histories(histories, IMPACT_WINDOW_S)


def _compact_span_frame(system, histories: Histories) -> Histories:
    # The span with frames samples its whole impact phase on one grid in both engines
    # (reference.span_frame_system): the store keeps it, the shared late grid after.
    return compact_histories(histories, SPAN_FRAME_FINE_WINDOW_S)


@dataclass(frozen=True)
class Formulation:
    """One formulation of the model.

    Attributes
    ----------
    name : str
        Its value of the scene key ``model.formulation``.
    build : callable
        ``build(scene) -> system``: the system every engine integrates (shared inputs).
    metrics : callable
        ``metrics(system, trajectory, static) -> dict`` with the keys ``metric_keys``.
    metric_keys : tuple of str
        Every metric, in the order tables print them (list-valued ones included).
    histories : callable
        ``histories(system, trajectory) -> Histories`` (default: a lumped-like system's,
        :func:`comparison.histories.lumped_histories`): what the store keeps of a run and
        what agreement compares (rotation, the reported subconductor displacements, member
        forces, and any further histories as ``Histories.extras``).
    static_section : callable
        ``static_section(system, q) -> (x, z)``: the static positions of the reported
        cross-section for equilibrium coordinates q, (n,) each [m], z down, in the frame of the
        nominal bundle (default: ``system.positions(q)``, a lumped-like system's; the span's:
        nominal plus the displacement from the iced statics).
    measured_from : mapping of str to str
        For the metrics whose value depends on what they are measured from, that reference in
        words.  Two formulations whose references differ for a key do not compare it
        (:func:`comparable_keys`).
    static_member_forces : callable
        ``static_member_forces(system, forces) -> forces``: the static solver's member forces
        in the column order of ``histories`` (default: the same order).
    selects : mapping of str to str
        The scene values that select it (default ``{"model.formulation": name}``).
    compact : callable
        ``compact(system, histories) -> Histories``: what the store keeps of a run (default
        every sample of the impact window of :mod:`reference.sampling`, the shared late grid
        after it; the frame's: its impact phase and every sample where its stops ring,
        :func:`comparison.frame_metrics.compact_frame_histories`).
    """

    name: str
    build: Callable[[Scene], Any]
    metrics: Callable[[Any, Trajectory, StaticResult], dict[str, float]]
    metric_keys: tuple[str, ...]
    histories: Callable[[Any, Trajectory], Histories] = lumped_histories
    static_section: Callable[[Any, Any], tuple[Any, Any]] = _lumped_section
    measured_from: Mapping[str, str] = field(default_factory=dict)
    static_member_forces: Callable[[Any, Any], Any] = _same_order
    selects: Mapping[str, str] = field(default_factory=dict)
    compact: Callable[[Any, Histories], Histories] = _compact_window

    @property
    def scene_values(self) -> dict[str, str]:
        """The scene keys and values that select this formulation."""
        return dict(self.selects) or {"model.formulation": self.name}


def _span_section(system, q):
    # In the lumped model's frame: the nominal bundle plus the displacement from the iced
    # statics, so the span's 10-20 m of sag does not push the section off the nominal picture.
    node = system.stations[system.reporting_station] - 1
    moved = (system.positions(q) - system.free_static_positions)[:, node, :]
    return system.nominal_x + moved[:, 0], system.nominal_z + moved[:, 2]


_LUMPED_MEASURED_FROM = {
    "max_vertical_amplitude_m": "each mass's own cable equilibrium (before shedding for the "
                                "iced cables, after it for the shed one)",
    "max_transverse_amplitude_m": "each mass's own cable equilibrium"}

FORMULATIONS: dict[str, Formulation] = {
    "lumped": Formulation(
        "lumped", lump, bars_metrics, BARS_KEYS, lumped_histories, _lumped_section,
        _LUMPED_MEASURED_FROM),
    "span": Formulation(
        "span", build_span, span_bars_metrics, SPAN_BARS_KEYS, span_histories, _span_section,
        {"max_vertical_amplitude_m": "the iced statics of the clamped nodes (the shed chain "
                                     "rises from there towards its bare sag)",
         "max_transverse_amplitude_m": "the iced statics of the clamped nodes"},
        span_static_member_forces),
}
"""Registered formulations by name."""


def register_formulation(formulation: Formulation) -> None:
    """Add a formulation (its name must be new)."""
    if formulation.name in FORMULATIONS:
        raise EngineError(f"formulation {formulation.name!r}: already registered")
    FORMULATIONS[formulation.name] = formulation


register_formulation(Formulation(
    "lumped-frame", build_frame, frame_metrics, FRAME_KEYS, frame_histories, _lumped_section,
    _LUMPED_MEASURED_FROM, selects={"model.formulation": "lumped", "spacer.model": "frame"},
    compact=compact_frame_histories))


register_formulation(Formulation(
    "span-frame", build_span_frame, span_frame_metrics, SPAN_FRAME_KEYS, span_frame_histories,
    _span_section, FORMULATIONS["span"].measured_from, span_static_member_forces,
    selects={"model.formulation": "span", "spacer.model": "frame"},
    compact=_compact_span_frame))


def formulation_of(scene: Scene | Mapping[str, Any]) -> str:
    """The name of the scene's formulation: the registered one whose selecting values the scene
    has, every other selecting key at its default (so a scene that names no formulation is
    ``"lumped"``, and a spacer model no formulation of its ``model.formulation`` takes is an
    EngineError, never a silent fall-back)."""
    from reference.parameters import BY_KEY  # the keys' defaults

    values = dict(scene) if isinstance(scene, Mapping) else scene.to_dict()
    values.setdefault("model.formulation", DEFAULT_FORMULATION)
    selecting = {k for f in FORMULATIONS.values() for k in f.scene_values}

    def selected(f: Formulation) -> bool:
        wanted = {k: BY_KEY[k].default for k in selecting} | f.scene_values
        return all(values.get(k) == v for k, v in wanted.items())

    for f in FORMULATIONS.values():
        if selected(f):
            return f.name
    given = ", ".join(f"{k} = {values.get(k)!r}" for k in sorted(selecting))
    offered = "; ".join(f"{f.name} ({', '.join(f'{k} = {v!r}' for k, v in f.scene_values.items())})"
                        for f in FORMULATIONS.values())
    raise EngineError(f"no formulation takes {given}: the registered ones are {offered}")


def get_formulation(name: str) -> Formulation:
    """The registered formulation ``name``, or EngineError naming the registered ones."""
    if name not in FORMULATIONS:
        raise EngineError(f"model.formulation = {name!r}: must be one of {', '.join(FORMULATIONS)}")
    return FORMULATIONS[name]


def comparable_keys(a: Formulation, b: Formulation) -> tuple[tuple[str, ...], dict[str, str]]:
    """The scalar metrics two formulations both define and measure alike, and why the others
    of their shared keys are not comparable.

    Returns
    -------
    keys : tuple of str
        In ``a.metric_keys`` order.
    excluded : dict
        Shared key -> reason (the two references), for keys measured from different things.
    """
    shared = [k for k in a.metric_keys if k in b.metric_keys]
    excluded = {k: f"{a.name}: from {a.measured_from[k]}; {b.name}: from {b.measured_from[k]}"
                for k in shared if a.name != b.name
                and a.measured_from.get(k) != b.measured_from.get(k)}
    return tuple(k for k in shared if k not in excluded), excluded


def compact_outcome_histories(outcome) -> Histories:
    """:func:`outcome_histories` thinned for the store as the formulation says."""
    formulation = get_formulation(formulation_of(outcome.scene))
    return formulation.compact(outcome.system,
                               formulation.histories(outcome.system, outcome.trajectory))


def outcome_histories(outcome) -> Histories:
    """The histories of a run (a :class:`comparison.engines.RunOutcome`) at the engine's own
    sample times, as its formulation defines them (here, not on :class:`Histories`, so the
    history type does not depend on the registry that builds it)."""
    return get_formulation(formulation_of(outcome.scene)).histories(outcome.system,
                                                                     outcome.trajectory)


def outcome_static_member_forces(outcome):
    """The static member forces of a run [N] in the column order of :func:`outcome_histories`
    (None if its static solve failed)."""
    return get_formulation(formulation_of(outcome.scene)).static_member_forces(
        outcome.system, outcome.static_forces)
