"""Formulations: how a scene becomes a system, and how a run of that system is measured.

A *formulation* is one model of the physics (docs/model.md): ``"lumped"`` is the lumped spacer
model of §3-§7 (:func:`reference.lumping.lump`, metrics of §8), ``"span"`` the chains of
§13 (:func:`reference.span_system.build_span`, the §8 metrics at the reporting station plus
the §13 extras of :mod:`comparison.span_metrics`).  Each engine implements the
formulations it supports with its own code (:mod:`comparison.engines`); the harness, store,
sweep and commands see only the names and the functions registered here, so a further
formulation is one :func:`register_formulation` call plus one implementation per engine.

A scene names its formulation through :func:`formulation_of` (the ``model.formulation`` key,
``"lumped"`` while scenes have no such key).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from comparison.errors import EngineError
from comparison.histories import Histories, lumped_histories
from comparison.jump_metrics import JUMP_KEYS, SPAN_LINK_KEYS, span_jump_metrics
from comparison.metrics import METRIC_KEYS, compute_metrics
from comparison.span_metrics import SPAN_EXTRA_KEYS, compute_span_metrics, span_histories
from reference.lumping import lump
from reference.result import StaticResult, Trajectory
from reference.scene import Scene
from reference.span_system import build_span

DEFAULT_FORMULATION = "lumped"
"""The formulation of a scene that names none."""


def _lumped_section(system, q):
    return system.positions(q)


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
        ``static_section(system, q) -> (x, z)``: the physical static positions of the
        reported cross-section for equilibrium coordinates q, (n,) each [m], z down (default:
        ``system.positions(q)``, a lumped-like system's).
    measured_from : mapping of str to str
        For the metrics whose value depends on what they are measured from, that reference in
        words.  Two formulations whose references differ for a key do not compare it
        (:func:`comparable_keys`).
    """

    name: str
    build: Callable[[Scene], Any]
    metrics: Callable[[Any, Trajectory, StaticResult], dict[str, float]]
    metric_keys: tuple[str, ...]
    histories: Callable[[Any, Trajectory], Histories] = lumped_histories
    static_section: Callable[[Any, Any], tuple[Any, Any]] = _lumped_section
    measured_from: Mapping[str, str] = field(default_factory=dict)


def _lumped_metrics(system, trajectory: Trajectory, static: StaticResult) -> dict[str, float]:
    # The §16 jumps of a lumped run (comparison.jump_metrics.lumped_jump_metrics) are not added
    # here yet: results.csv takes its columns from the metrics, and its lumped columns before
    # wall_time_s and status are a contract (tests/test_design_checks.py).
    return compute_metrics(system, trajectory, static.coordinates, static.forces)


def _span_metrics(system, trajectory: Trajectory, static: StaticResult) -> dict:
    return {**compute_span_metrics(system, trajectory, static.coordinates, static.forces),
            **span_jump_metrics(system, trajectory)}


def _span_section(system, q):
    clamped = system.positions(q)[:, system.stations[system.reporting_station] - 1, :]
    return clamped[:, 0], clamped[:, 2]


FORMULATIONS: dict[str, Formulation] = {
    "lumped": Formulation(
        "lumped", lump, _lumped_metrics, METRIC_KEYS, lumped_histories, _lumped_section,
        {"max_vertical_amplitude_m": "each mass's own cable equilibrium (before shedding for "
                                     "the iced cables, after it for the shed one)",
         "max_transverse_amplitude_m": "each mass's own cable equilibrium"}),
    "span": Formulation(
        "span", build_span, _span_metrics,
        METRIC_KEYS + SPAN_EXTRA_KEYS + JUMP_KEYS + SPAN_LINK_KEYS, span_histories, _span_section,
        {"max_vertical_amplitude_m": "the iced statics of the clamped nodes (the shed chain "
                                     "rises from there towards its bare sag)",
         "max_transverse_amplitude_m": "the iced statics of the clamped nodes"}),
}
"""Registered formulations by name."""


def register_formulation(formulation: Formulation) -> None:
    """Add a formulation (its name must be new)."""
    if formulation.name in FORMULATIONS:
        raise EngineError(f"formulation {formulation.name!r}: already registered")
    FORMULATIONS[formulation.name] = formulation


def formulation_of(scene: Scene) -> str:
    """The name of the scene's formulation (``model.formulation``, default ``"lumped"``)."""
    return scene.to_dict().get("model.formulation", DEFAULT_FORMULATION)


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


def outcome_histories(outcome) -> Histories:
    """The histories of a run (a :class:`comparison.engines.RunOutcome`) at the engine's own
    sample times, as its formulation defines them (here, not on :class:`Histories`, so the
    history type does not depend on the registry that builds it)."""
    return get_formulation(formulation_of(outcome.scene)).histories(outcome.system,
                                                                     outcome.trajectory)
