"""What both engines share: the trajectory they return, its status, their errors, and the
types in which each engine declares its methods, settings, statistics and static result."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class MethodError(ValueError):
    """An unknown integrator name, or a setting it cannot take (names the valid choices)."""


class StaticSolveError(RuntimeError):
    """An engine's static solver found no equilibrium (the message says why)."""


class Status(enum.Enum):
    """How a run ended.  Only SUCCESS carries trustworthy histories."""

    SUCCESS = "success"
    DIVERGED = "diverged"          # non-finite or runaway state (explicit blow-up)
    SOLVER_STOPPED = "solver_stopped"  # the integrator gave up (step size, Newton failure)
    TIMEOUT = "timeout"            # the wall-clock limit stopped the run

    @property
    def ok(self) -> bool:
        """True only for SUCCESS."""
        return self is Status.SUCCESS



@dataclass(frozen=True)
class MethodInfo:
    """What an engine declares about one of its integrators.

    Attributes
    ----------
    kind : {"fixed", "adaptive"}
        Fixed-step methods take ``step``; adaptive ones ``rtol``/``atol``.
    implicit : bool
        Whether it solves a nonlinear system per step (Newton, Jacobians, LU).
    """

    kind: str
    implicit: bool

    def __post_init__(self) -> None:
        if self.kind not in ("fixed", "adaptive"):
            raise ValueError(f"kind = {self.kind!r}: must be one of fixed, adaptive")

    @property
    def fixed_step(self) -> bool:
        """True for a fixed-step method."""
        return self.kind == "fixed"


@dataclass(frozen=True)
class Setting:
    """One keyword an engine's ``solve`` accepts.

    Attributes
    ----------
    name : str
        The keyword, e.g. ``"rtol"``.
    type : type
        ``float`` (a finite number > 0), ``str`` (one of ``choices``) or ``dict`` (a mapping,
        not settable from the command line).
    help : str
        One line, with the unit in brackets.
    choices : tuple of str
        The values a ``str`` setting takes; the first is its default.
    implicit_only : bool
        The setting matters for implicit methods only (e.g. the reference Jacobian).
    """

    name: str
    type: type
    help: str
    choices: tuple[str, ...] = ()
    implicit_only: bool = False


STATS_KEYS = ("steps", "rejected_steps", "rhs_calls", "jacobians", "lu_decompositions",
              "newton_iterations")
"""Solver statistics every engine reports under these names, None where it does not know."""


@dataclass(frozen=True)
class IntegratorRun:
    """Raw result of one of the reference engine's own integration loops, before it becomes a
    :class:`Trajectory` (:func:`reference.fixed_step.integrate`,
    :func:`reference.odeint_run.integrate_lsoda`).

    Attributes
    ----------
    times : numpy.ndarray, shape (n_t,)
        Sample times actually reached [s].
    states : numpy.ndarray, shape (n_t, d)
        States at those times.
    status : Status
    message : str
    steps : int
        Completed steps.
    rhs_calls : int
    wall_time_s : float
        Wall time of the integration [s].
    jacobians : int
        Jacobian evaluations (0 for the explicit fixed-step methods).
    """

    times: np.ndarray
    states: np.ndarray
    status: Status
    message: str
    steps: int
    rhs_calls: int
    wall_time_s: float
    jacobians: int = 0


def solver_stats(**known: int) -> dict[str, int | None]:
    """:data:`STATS_KEYS` filled with the given counts, None for the others."""
    unknown = set(known) - set(STATS_KEYS)
    if unknown:
        raise ValueError(f"stats {', '.join(sorted(unknown))}: must be among {', '.join(STATS_KEYS)}")
    return {key: (None if known.get(key) is None else int(known[key])) for key in STATS_KEYS}


@dataclass(frozen=True)
class StaticResult:
    """The static equilibrium an engine's own static solver found after a run (docs/model.md §8).

    Attributes
    ----------
    coordinates : numpy.ndarray, shape (2n,) or None
        Equilibrium coordinates [m]; None if the solve failed or was not attempted.
    forces : numpy.ndarray, shape (n_members,) or None
        Member forces there [N].
    message : str
        ``"converged"`` or why there is no equilibrium.
    """

    coordinates: np.ndarray | None
    forces: np.ndarray | None
    message: str

    @property
    def converged(self) -> bool:
        """True if an equilibrium was found."""
        return self.coordinates is not None


@dataclass(frozen=True)
class Trajectory:
    """Time histories of one run, time-major.

    Attributes
    ----------
    engine : str
        "reference" or "multibody".
    method : str
        Integrator name in its upstream spelling.
    settings : dict
        The integrator settings that made it (tolerances, step, ...).
    times : numpy.ndarray, shape (n_t,)
        [s]
    coordinates : numpy.ndarray, shape (n_t, 2n)
        q = (x_1..x_n, z_1..z_n) [m], see :mod:`reference.lumping`.
    velocities : numpy.ndarray, shape (n_t, 2n)
        [m/s]
    member_forces : numpy.ndarray, shape (n_t, n_members)
        Axial F_s + F_ds per spacer member, tension positive [N], from the engine's own force
        elements.
    status : Status
    message : str
        Why it ended (solver text or the detected failure).
    stats : dict
        Solver statistics: every key of :data:`STATS_KEYS` (None where the engine does not
        know it), then engine-specific ones (e.g. ``build_s``).
    wall_time_s : float
        Wall time of the integration [s].
    extras : dict of str to numpy.ndarray
        Further named time histories of the engine's own force elements, time-major with
        first axis n_t (e.g. the span formulation's link tensions and support reactions).
    final_coordinates : numpy.ndarray, shape (2n,)
        State at the end of the run (start of the static solve).
    """

    engine: str
    method: str
    settings: dict[str, Any]
    times: np.ndarray
    coordinates: np.ndarray
    velocities: np.ndarray
    member_forces: np.ndarray
    status: Status
    message: str
    stats: dict[str, Any] = field(default_factory=dict)
    wall_time_s: float = float("nan")
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def final_coordinates(self) -> np.ndarray:
        """Coordinates at the last sample, shape (2n,) [m]: where the static solve starts."""
        return self.coordinates[-1]
