"""One entry point that runs a scene in either formulation and measures it.

``run(scene, "reference", "LSODA", rtol=1e-7)`` or ``run(scene, "multibody", "DOPRI5")``:
lump the scene, integrate with the engine's own solver, find the static
equilibrium with the engine's own static solver, compute the MODEL.md §8 metrics.
The multibody engine (and with it exudyn) is imported only when asked for.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from comparison.metrics import compute_metrics
from reference.lumping import LumpedSystem, lump
from reference.result import Trajectory
from reference.scene import Scene

ENGINES = ("reference", "multibody")
DEFAULT_METHODS = {"reference": "LSODA", "multibody": "DOPRI5"}


class EngineError(ValueError):
    """An unknown engine or method, an option the engine does not take, or a missing package."""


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


@dataclass(frozen=True)
class RunOutcome:
    """Everything one run produced.

    Attributes
    ----------
    scene : Scene
    spec : MethodSpec
    system : LumpedSystem
    trajectory : Trajectory
    static_coordinates, static_forces : numpy.ndarray or None
        Equilibrium from the engine's own static solver (None if it failed or the run did).
    static_message : str
        "converged" or why the static solve failed.
    metrics : dict
        MODEL.md §8 outputs.
    wall_time_s : float
        Lumping + integration + static solve [s].
    """

    scene: Scene
    spec: MethodSpec
    system: LumpedSystem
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


def _engine_module(engine: str):
    if engine == "reference":
        from reference import solve, statics
        return solve, statics
    if engine == "multibody":
        try:
            from multibody import solve, statics
        except ImportError as exc:  # exudyn missing or broken
            raise EngineError(f"engine 'multibody' needs exudyn, which cannot be imported ({exc}); "
                              "install it with pip install exudyn") from None
        return solve, statics
    raise EngineError(f"engine {engine!r}: must be one of {', '.join(ENGINES)}")


CHOICES = {"jac": ("analytic", "fd"), "uf": ("symbolic", "python")}
"""Settings with a fixed set of values (the reference Jacobian, the multibody user functions)."""


def check_spec(spec: MethodSpec) -> None:
    """Raise EngineError on an unknown method or setting, before any solve starts.

    Setting names must be keywords of the engine's ``solve``; enumerated ones must take one of
    their values, so a sweep never fails halfway on an option it could have refused at once.
    """
    solve_mod, _ = _engine_module(spec.engine)
    if spec.method not in solve_mod.METHODS:
        raise EngineError(f"{spec.engine} method {spec.method!r}: must be one of "
                          f"{', '.join(solve_mod.METHODS)}")
    accepted = [name for name, p in inspect.signature(solve_mod.solve).parameters.items()
                if p.kind is inspect.Parameter.KEYWORD_ONLY]
    for name, value in spec.settings.items():
        if name not in accepted:
            raise EngineError(f"{spec.label} setting {name!r}: must be one of {', '.join(accepted)}")
        if name in CHOICES and value not in CHOICES[name]:
            raise EngineError(f"{spec.label} setting {name} = {value!r}: must be one of "
                              f"{', '.join(CHOICES[name])}")


def run(scene: Scene, spec: MethodSpec, *, system: LumpedSystem | None = None) -> RunOutcome:
    """Run one scene with one engine/method and measure it.

    Parameters
    ----------
    scene : Scene
    spec : MethodSpec
        Settings are the engine's ``solve`` keywords (rtol, atol, t_end, step, uf, jac, timeout).
    system : LumpedSystem, optional
        The lumped scene, if already built.

    Returns
    -------
    RunOutcome
        A failed run is an outcome with a non-success status, not an exception.
    """
    start = time.perf_counter()
    solve_mod, statics_mod = _engine_module(spec.engine)
    check_spec(spec)
    system = system if system is not None else lump(scene)
    trajectory = solve_mod.solve(system, spec.method, **spec.settings)
    static_q = static_f = None
    if trajectory.status.ok:
        try:
            static_q, static_f = statics_mod.static_equilibrium(system, trajectory.final_coordinates)
            static_message = "converged"
        except statics_mod.StaticSolveError as exc:
            static_message = str(exc)
    else:
        static_message = f"not attempted: run {trajectory.status.value}"
    metrics = compute_metrics(system, trajectory, static_q, static_f)
    return RunOutcome(scene, spec, system, trajectory, static_q, static_f, static_message,
                      metrics, time.perf_counter() - start)

