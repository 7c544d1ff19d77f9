"""The engine contract, written once, and the one entry point that runs a scene in an engine.

An *engine* is one implementation of the model's formulations with its own solvers
(``"reference"``: numpy/scipy; ``"multibody"``: Exudyn).  It declares, in an :class:`Engine`:

* its methods (:class:`reference.result.MethodInfo`: fixed-step or adaptive, implicit or not)
  and its default method;
* the settings its ``solve`` accepts (:class:`reference.result.Setting`: name, type, choices);
* per formulation it supports (:mod:`comparison.formulations`), a loader of an
  :class:`Implementation` with ``run(system, method, settings) -> Trajectory`` and
  ``static(system, trajectory) -> StaticResult``; statistics use
  :data:`reference.result.STATS_KEYS`, None where unknown.

Everything that checks a spec, builds a command-line flag, draws a work-precision line or
styles a plot reads these declarations, so adding a method or a setting to an engine touches
its own declaration only, and a further engine is one :func:`register_engine` call.

``run(scene, MethodSpec("reference", "LSODA", {"rtol": 1e-7}))``: build the scene's system,
integrate with the engine's own solver, find the static equilibrium with the engine's own
static solver, measure with the formulation's metrics.  Exudyn is imported only when the
multibody engine runs.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from comparison.bounds import check_run, named
from comparison.errors import EngineError
from comparison.files import probe_target, written_privately
from comparison.formulations import formulation_of, get_formulation
from reference.common import check_choice, check_positive
from reference.result import STATS_KEYS, MethodInfo, Setting, StaticResult, StaticSolveError, Trajectory
from reference.scene import Scene

__all__ = ["STATS_KEYS", "Engine", "EngineError", "Implementation", "MethodSpec", "RunOutcome",
           "Support", "check_formulation", "check_spec", "engine_of", "from_functions",
           "from_run_and_static", "parse_method", "register_engine", "run"]


class Implementation(Protocol):
    """What an engine runs for one formulation."""

    def run(self, system: Any, method: str, settings: Mapping[str, Any]) -> Trajectory:
        """Integrate ``system`` from its release state; a failure is a status, not an exception."""

    def static(self, system: Any, trajectory: Trajectory) -> StaticResult:
        """The static equilibrium after a successful run, by the engine's own static solver."""


@dataclass(frozen=True)
class _Functions:
    solve: Callable[..., Trajectory]
    static_equilibrium: Callable[[Any, np.ndarray], tuple[np.ndarray, np.ndarray]]
    static_errors: tuple[type[Exception], ...] = (StaticSolveError,)

    def run(self, system: Any, method: str, settings: Mapping[str, Any]) -> Trajectory:
        return self.solve(system, method, **settings)

    def static(self, system: Any, trajectory: Trajectory, **model: Any) -> StaticResult:
        try:
            q, forces = self.static_equilibrium(system, trajectory.final_coordinates, **model)
        except self.static_errors as exc:
            return StaticResult(None, None, str(exc))
        return StaticResult(q, forces, "converged")


def from_functions(solve: Callable[..., Trajectory],
                   static_equilibrium: Callable[[Any, np.ndarray], tuple[np.ndarray, np.ndarray]],
                   static_errors: tuple[type[Exception], ...] = (StaticSolveError,)
                   ) -> Implementation:
    """An :class:`Implementation` from ``solve(system, method, **settings)`` and
    ``static_equilibrium(system, q_start) -> (q, forces)`` (raising one of ``static_errors``
    when it finds no equilibrium)."""
    return _Functions(solve, static_equilibrium, tuple(static_errors))


@dataclass(frozen=True)
class _RunAndStatic:
    solve: Callable[..., Trajectory]
    static_after: Callable[[Any, Trajectory], StaticResult]

    def run(self, system: Any, method: str, settings: Mapping[str, Any]) -> Trajectory:
        return self.solve(system, method, **settings)

    def static(self, system: Any, trajectory: Trajectory, **model: Any) -> StaticResult:
        return self.static_after(system, trajectory)


def from_run_and_static(solve: Callable[..., Trajectory],
                        static: Callable[[Any, Trajectory], StaticResult]) -> Implementation:
    """An :class:`Implementation` from ``solve(system, method, **settings)`` and
    ``static(system, trajectory) -> StaticResult``, for a formulation whose static solve needs
    more of the run than its reported coordinates (the frame's bodies, docs/model.md §15)."""
    return _RunAndStatic(solve, static)


@dataclass(frozen=True)
class Support:
    """What an engine offers in one formulation, when it is less than all it declares.

    Attributes
    ----------
    methods : tuple of str
        The engine's methods that formulation's implementation takes.
    default_method : str
    settings : tuple of str
        The engine's settings it takes.
    """

    methods: tuple[str, ...]
    default_method: str
    settings: tuple[str, ...]
    note: str = ""
    """Why the other methods are not taken, for the error that refuses one."""


@dataclass(frozen=True)
class Engine:
    """One engine's declaration.

    Attributes
    ----------
    name : str
        As typed before the colon of ``engine:method``.
    methods : mapping of str to MethodInfo
    default_method : str
    settings : tuple of Setting
        Keywords its ``solve`` accepts.
    implementations : mapping of str to callable
        Formulation name -> loader returning the :class:`Implementation` (imported lazily).
    support : mapping of str to Support
        Formulation name -> the methods, default method and settings its implementation
        takes, for a formulation that takes fewer than the engine declares (absent: all).
    """

    name: str
    methods: Mapping[str, MethodInfo]
    default_method: str
    settings: tuple[Setting, ...]
    implementations: Mapping[str, Callable[[], Implementation]]
    support: Mapping[str, Support] = field(default_factory=dict)

    def methods_for(self, formulation: str) -> tuple[str, ...]:
        """The methods the engine runs ``formulation`` with."""
        if formulation in self.support:
            return self.support[formulation].methods
        return tuple(self.methods)

    def default_for(self, formulation: str) -> str:
        """The engine's default method in ``formulation``."""
        if formulation in self.support:
            return self.support[formulation].default_method
        return self.default_method

    def note_for(self, formulation: str) -> str:
        """Why the engine takes only some of its methods in ``formulation`` ("" if it takes all)."""
        return self.support[formulation].note if formulation in self.support else ""

    def settings_for(self, formulation: str) -> tuple[str, ...]:
        """Names of the settings the engine takes in ``formulation``."""
        if formulation in self.support:
            return self.support[formulation].settings
        return tuple(s.name for s in self.settings)

    def setting(self, name: str) -> Setting:
        """The declared setting ``name``, or EngineError naming the accepted ones."""
        for s in self.settings:
            if s.name == name:
                return s
        raise EngineError(f"{self.name} setting {name!r}: must be one of "
                          f"{', '.join(s.name for s in self.settings)}")

    def implementation(self, formulation: str) -> Implementation:
        """The engine's implementation of ``formulation`` (loaded once)."""
        if formulation not in self.implementations:
            raise EngineError(f"engine {self.name!r} does not implement the {formulation!r} "
                              f"formulation (it implements {', '.join(self.implementations)})")
        return _load(self.implementations[formulation])


@functools.cache
def _load(loader: Callable[[], Implementation]) -> Implementation:
    return loader()


def _reference_lumped() -> Implementation:
    from reference import solve, statics
    return from_functions(solve.solve, statics.static_equilibrium)


def _multibody(module: str):
    """``multibody.<module>``, or EngineError when Exudyn is missing or broken."""
    try:
        return importlib.import_module(f"multibody.{module}")
    except ImportError as exc:  # exudyn missing or broken
        raise EngineError(f"engine 'multibody' needs exudyn, which cannot be imported ({exc}); "
                          "install it with pip install exudyn") from None


def _multibody_lumped() -> Implementation:
    solve, statics = _multibody("solve"), _multibody("statics")
    return from_functions(solve.solve, statics.static_equilibrium)


def _reference_span() -> Implementation:
    from reference import span_solve
    return from_functions(span_solve.solve_span, span_solve.static_span,
                          (span_solve.SpanStaticSolveError,))


def _multibody_span() -> Implementation:
    span_solve = _multibody("span_solve")
    return from_functions(span_solve.solve_span, span_solve.static_span,
                          (span_solve.StaticSolveError,))


def _reference_frame() -> Implementation:
    from reference import frame_solve
    return from_run_and_static(frame_solve.solve_frame, frame_solve.static_frame)


def _multibody_frame() -> Implementation:
    frame_solve = _multibody("frame_solve")
    return from_run_and_static(frame_solve.solve_frame, frame_solve.static_frame)


def _reference_span_frame() -> Implementation:
    from reference import span_frame_solve
    return from_run_and_static(span_frame_solve.solve_span_frame,
                               span_frame_solve.static_span_frame)


def _multibody_span_frame() -> Implementation:
    span_frame = _multibody("span_frame")
    return from_run_and_static(span_frame.solve_span_frame, span_frame.static_span_frame)


# The spacer-damper frame (docs/model.md §15): the reference takes every method (its minimal
# coordinates are an ODE; the implicit ones on finite-difference Jacobians), the multibody
# engine its implicit ones only, which alone solve the joints' constraints.
_REFERENCE_FRAME_SETTINGS = ("rtol", "atol", "step", "t_end", "timeout", "max_step")
_MULTIBODY_FRAME_SETTINGS = ("step", "fine_step", "t_end", "timeout", "uf", "options")
# The span with frames (docs/model.md §13, §15): the span's methods on finite-difference
# Jacobians in the reference (no "jac": no analytic one is written), the frame's in Exudyn.
_REFERENCE_SPAN_FRAME_SETTINGS = ("rtol", "atol", "t_end", "timeout", "max_step")
_MULTIBODY_SPAN_FRAME_SETTINGS = ("step", "fine_step", "strike_step", "t_end", "timeout", "uf",
                                  "options")
_JOINTS_NOTE = ("Exudyn's explicit integrators cannot solve the frame's joint constraints "
                "(docs/model.md §15)")


# The span solvers (docs/model.md §13) take what their signatures take: the reference one scipy's
# five adaptive methods (no fixed step: the axial link modes hold an explicit step below
# 1e-3 s), Radau by default (L-stable: 826 steps where BDF takes ~9000, reference/span_solve.py);
# the Exudyn one every Exudyn method, without the lumped model's fine_phase_end.
_REFERENCE_SPAN = Support(("Radau", "BDF", "LSODA", "RK45", "DOP853"), "Radau",
                          ("rtol", "atol", "t_end", "timeout", "max_step", "jac"))
_MULTIBODY_SPAN_SETTINGS = ("rtol", "atol", "step", "t_end", "timeout", "uf", "options",
                            "newton_tol", "late_step")
# The lumped Exudyn solver: every method, every setting but the span solver's newton_tol and
# late_step (which the lumped solver does not take).
_MULTIBODY_LUMPED_SETTINGS = ("rtol", "atol", "step", "t_end", "timeout", "fine_phase_end", "uf",
                              "options", "solution_file", "solution_period")


def _builtin_engines() -> dict[str, Engine]:
    from multibody import methods as mb
    from reference import solve as ref
    return {
        "reference": Engine("reference", ref.METHODS, ref.DEFAULT_METHOD, ref.SETTINGS,
                            {"lumped": _reference_lumped, "span": _reference_span,
                             "lumped-frame": _reference_frame,
                             "span-frame": _reference_span_frame},
                            {"span": _REFERENCE_SPAN,
                             "lumped-frame": Support(tuple(ref.METHODS), ref.DEFAULT_METHOD,
                                                     _REFERENCE_FRAME_SETTINGS),
                             "span-frame": Support(_REFERENCE_SPAN.methods, "Radau",
                                                   _REFERENCE_SPAN_FRAME_SETTINGS)}),
        "multibody": Engine("multibody", mb.METHODS, mb.DEFAULT_METHOD, mb.SETTINGS,
                            {"lumped": _multibody_lumped, "span": _multibody_span,
                             "lumped-frame": _multibody_frame,
                             "span-frame": _multibody_span_frame},
                            {"lumped": Support(tuple(mb.METHODS), mb.DEFAULT_METHOD,
                                               _MULTIBODY_LUMPED_SETTINGS),
                             "span": Support(tuple(mb.METHODS), mb.DEFAULT_METHOD,
                                             _MULTIBODY_SPAN_SETTINGS),
                             "lumped-frame": Support(mb.JOINT_METHODS, mb.JOINT_METHODS[0],
                                                     _MULTIBODY_FRAME_SETTINGS, _JOINTS_NOTE),
                             "span-frame": Support(mb.JOINT_METHODS, mb.JOINT_METHODS[0],
                                                   _MULTIBODY_SPAN_FRAME_SETTINGS,
                                                   _JOINTS_NOTE)}),
    }


ENGINES: dict[str, Engine] = _builtin_engines()
"""Registered engines by name."""

COMPARED_ENGINES = ("reference", "multibody")
"""The engines a comparison runs when no method is given, each at its default method."""

DEFAULT_METHODS = {name: ENGINES[name].default_method for name in COMPARED_ENGINES}


def register_engine(engine: Engine) -> None:
    """Add an engine (its name must be new): every command and study can then run it."""
    if engine.name in ENGINES:
        raise EngineError(f"engine {engine.name!r}: already registered")
    ENGINES[engine.name] = engine


def engine_of(name: str) -> Engine:
    """The registered engine ``name``, or EngineError naming the registered ones."""
    if name not in ENGINES:
        raise EngineError(f"engine {name!r}: must be one of {', '.join(ENGINES)}")
    return ENGINES[name]


@dataclass(frozen=True)
class MethodSpec:
    """An engine, one of its methods and the settings passed to it."""

    engine: str
    method: str
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``engine:method`` as typed on the command line."""
        return f"{self.engine}:{self.method}"


def default_specs() -> list[MethodSpec]:
    """One spec per :data:`COMPARED_ENGINES`, at its default method and settings."""
    return [MethodSpec(name, ENGINES[name].default_method, {}) for name in COMPARED_ENGINES]


@dataclass(frozen=True)
class RunOutcome:
    """Everything one run produced.

    Attributes
    ----------
    scene : Scene
    spec : MethodSpec
    system : object
        The scene's system in its formulation (a LumpedSystem for ``"lumped"``).
    trajectory : Trajectory
    static_coordinates, static_forces : numpy.ndarray or None
        Equilibrium from the engine's own static solver (None if it failed or the run did).
    static_message : str
        "converged" or why the static solve failed.
    metrics : dict
        The formulation's metrics (docs/model.md §8 for ``"lumped"``).
    wall_time_s : float
        System build + integration + static solve [s].
    """

    scene: Scene
    spec: MethodSpec
    system: Any
    trajectory: Trajectory
    static_coordinates: np.ndarray | None
    static_forces: np.ndarray | None
    static_message: str
    metrics: dict[str, float]
    wall_time_s: float

    @property
    def ok(self) -> bool:
        """The run succeeded and its static solve converged."""
        return self.trajectory.status.ok and self.static_coordinates is not None


def parse_method(text: str) -> tuple[str, str | None]:
    """Split ``"engine:method"`` (or a bare engine name) into its parts."""
    engine, _, method = text.partition(":")
    if engine not in ENGINES:
        raise EngineError(f"engine {engine!r} in {text!r}: must be one of {', '.join(ENGINES)}")
    return engine, (method or None)


def check_formulation(spec: MethodSpec, formulation: str) -> None:
    """Raise EngineError unless the spec's engine runs ``formulation`` with its method and
    settings (naming the valid ones)."""
    eng = engine_of(spec.engine)
    eng.implementation(formulation)
    methods = eng.methods_for(formulation)
    if spec.method not in methods and eng.note_for(formulation):
        raise EngineError(f"{spec.engine} method in the {formulation} formulation = "
                          f"{spec.method!r}: must be one of {', '.join(methods)} "
                          f"({eng.note_for(formulation)})")
    check_choice(f"{spec.engine} method in the {formulation} formulation", spec.method,
                 methods, error=EngineError)
    allowed = eng.settings_for(formulation)
    for name in spec.settings:
        if name not in allowed:
            raise EngineError(f"{spec.label} setting {name}: not taken in the {formulation} "
                              f"formulation (it takes {', '.join(allowed)})")


def check_spec(spec: MethodSpec) -> None:
    """Raise EngineError on an unknown method or setting, before any solve starts.

    Setting names must be declared by the engine, numbers finite and > 0, named choices one of
    theirs, and the engine's code importable, so a sweep never fails halfway on an option it
    could have refused at once.
    """
    eng = engine_of(spec.engine)
    check_choice(f"{spec.engine} method", spec.method, tuple(eng.methods), error=EngineError)
    for name, value in spec.settings.items():
        setting = eng.setting(name)
        where = f"{spec.label} setting {named(name)}"
        if setting.type is float:
            check_positive(where, value, error=EngineError)
        elif setting.choices:
            check_choice(where, value, setting.choices, error=EngineError)
        elif setting.type is dict and not isinstance(value, Mapping):
            raise EngineError(f"{where} = {value!r}: must be a mapping")
    for formulation in eng.implementations:
        eng.implementation(formulation)


def run(scene: Scene, spec: MethodSpec, *, system: Any | None = None,
        model: Any | None = None) -> RunOutcome:
    """Run one scene with one engine/method and measure it.

    Parameters
    ----------
    scene : Scene
    spec : MethodSpec
        Settings are keywords the engine declares (rtol, atol, t_end, step, uf, jac, timeout).
    system : object, optional
        The scene's system in its formulation, if already built.
    model : object, optional
        A prebuilt, possibly changed, engine model of the scene (multibody:
        :class:`multibody.build.Model`): its run and its static solve use that model, never
        a fresh build, and ``system`` is ``model.system``.  Not for the run store (its key
        knows only the scene and spec).

    Returns
    -------
    RunOutcome
        A failed run is an outcome with a non-success status, not an exception.
    """
    start = time.perf_counter()
    check_spec(spec)
    formulation = get_formulation(formulation_of(scene))
    check_formulation(spec, formulation.name)
    check_run(scene, spec)
    implementation = engine_of(spec.engine).implementation(formulation.name)
    extra = {}
    if model is not None:
        if spec.engine != "multibody":
            raise EngineError(f"model= with engine {spec.engine!r}: a prebuilt model is an "
                              "Exudyn model, run it with engine 'multibody'")
        system, extra = model.system, {"model": model}
    system = system if system is not None else formulation.build(scene)
    target = spec.settings.get("solution_file")
    if target is None:
        trajectory = implementation.run(system, spec.method, {**spec.settings, **extra})
    else:
        probe_target(target)   # a directory or an unwritable place: before the run
        # Exudyn writes privately, the file then replaces the target (never through a link).
        with written_privately(target) as scratch:
            trajectory = implementation.run(system, spec.method,
                                            {**spec.settings, **extra, "solution_file": scratch})
        trajectory = dataclasses.replace(
            trajectory, settings={**trajectory.settings, "solution_file": str(target)})
    if trajectory.status.ok:
        static = implementation.static(system, trajectory, **extra)
    else:
        static = StaticResult(None, None, f"not attempted: run {trajectory.status.value}")
    metrics = formulation.metrics(system, trajectory, static)
    return RunOutcome(scene, spec, system, trajectory, static.coordinates, static.forces,
                      static.message, metrics, time.perf_counter() - start)
