"""Time integration of the Exudyn spacer model with any of Exudyn's dynamic solvers.

:func:`solve` builds the model (:mod:`multibody.build`), runs ``mbs.SolveDynamic`` silently
and turns the stored sensor data into a :class:`reference.result.Trajectory` in the project
convention (``q = (x..., z...)``, z down, measured from each cable's own equilibrium).
Member forces are the spacer connectors' ``ForceLocal`` sensor outputs, never recomputed.

Methods (:data:`multibody.methods.METHODS`) keep Exudyn's spellings.  Fixed-step methods take ``step``; the two
adaptive ones (DOPRI5, ODE23) take ``rtol``/``atol``.  The default, DOPRI5 at
rtol = atol = 1e-10 with a 0.1 s maximum step, is reference grade.  Because sensors sample at
step ends only and the impact force peak comes 15-55 ms after release, adaptive runs start
with a short fine phase (the first 0.1 s at a maximum step of 1e-4 s) and then continue from
where it ended (``updateInitialValues=True``, ``startTime`` set, sensor data appended); the
phase boundary, recorded twice, is kept once.

A prebuilt model.  ``solve(system, method, model=model)`` integrates a model that was built
with :func:`multibody.build.build` and then changed (an extra connector, another spacer law, a
sensor): the solver does not rebuild it.  It calls ``mbs.Assemble()`` first, which takes in
the items added since and resets the initial state to the nodes' own initial values (a
previous solve's phase boundary or a static solve leaves another state behind), so repeated
solves of one model start from the same release state.

Solution files.  ``solution_file=PATH`` makes Exudyn write its coordinates solution file there
(``solution.file``: one row per ``solution_period``, coordinates and velocities), which
``exudyn.utilities.LoadSolutionFile`` reads and ``exudyn.interactive.SolutionViewer`` plays
back on a machine with a display.

Failure is data, not an exception: a non-finite or runaway state (explicit solvers do not
notice) gives :attr:`Status.DIVERGED`, an ``exu.SolverError`` (implicit Newton failure, step
size below the minimum) gives :attr:`Status.SOLVER_STOPPED` with Exudyn's reason and the
histories up to the stop, and the wall-clock limit (``exu.special.solver.timeout``) gives
:attr:`Status.TIMEOUT`.
"""

from __future__ import annotations

import time
import warnings
from typing import Any, Mapping

import numpy as np
import exudyn as exu
from exudyn.solver import SolverSuccess

from reference.common import (RUNAWAY_DISPLACEMENT_M, check_choice, check_positive,
                              runaway_reason)
from reference.lumping import LumpedSystem
from reference.result import MethodError, Status, Trajectory, solver_stats
from reference.sampling import IMPACT_PEAK_END_S

from multibody.build import Model, build, from_exudyn
from multibody.methods import DEFAULT_METHOD, METHODS, USER_FUNCTIONS
from multibody.settings import quiet, silent_settings

__all__ = ["METHODS", "MethodError", "solve"]

DEFAULT_STEP = 1e-4
"""Step of fixed-step methods [s] when none is given."""
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-10
MAX_STEP = 0.1
"""Maximum step of adaptive methods after the fine phase [s]."""
FINE_PHASE_END = IMPACT_PEAK_END_S
"""Default end of the fine first phase of adaptive runs [s]: covers the impact peak (15-55 ms,
docs/model.md §8).  Against 0.2 s on the 18 paper scenes: peak force unchanged (worst 4.4e-5 from
the reference either way), max rotation 5.8e-4 deg instead of 2.8e-4 deg, quad 30 mm 89 ms
instead of 107 ms.  A scene whose peak comes later (a very soft spacer) sets
``fine_phase_end``."""
FINE_MAX_STEP = 1e-4
"""Maximum step in the fine phase [s].  Measured on the 18 paper scenes (twin/triple/quad,
10-60 mm) against a 1e-5 fine phase: 1e-4 moves the peak member force by at most 4.4e-5
(relative) and the max rotation by 3e-5 deg; 5e-5 costs 1.4x more time for 1.8e-5; 2e-4
gives 2e-4 and 5e-4 about 1e-3 of the peak."""


def positive_setting(name: str, value: float | None, default: float) -> float:
    """``value`` (``default`` if None) as a float, or MethodError unless finite and > 0."""
    return check_positive(name, default if value is None else value, error=MethodError)


def _phases(kind: str, t_end: float, step: float, fine_end: float) -> list[tuple[float, float, float]]:
    """``(start, end, step)`` per SolveDynamic call; ``step`` is the maximum step if adaptive."""
    if kind == "fixed":
        return [(0.0, t_end, step)]
    if t_end <= fine_end:
        return [(0.0, t_end, FINE_MAX_STEP)]
    return [(0.0, fine_end, FINE_MAX_STEP), (fine_end, t_end, MAX_STEP)]


def apply_options(ti, options: Mapping[str, Any]) -> None:
    """Set Exudyn ``timeIntegration`` settings by dotted path (the ``options`` setting).

    Parameters
    ----------
    ti : exudyn timeIntegration settings
    options : mapping
        Dotted path below timeIntegration -> value, e.g. ``{"generalizedAlpha.spectralRadius":
        0.6}``.

    Raises
    ------
    MethodError
        A path that is not a settable setting, or a value of the wrong type.
    """
    for key, value in options.items():
        *path, leaf = key.split(".")
        target = ti
        try:
            for part in path:
                target = getattr(target, part)
            getattr(target, leaf)
            setattr(target, leaf, value)
        except (AttributeError, TypeError) as exc:
            raise MethodError(f"options[{key!r}] = {value!r}: not a settable "
                              f"timeIntegration setting ({exc})") from None


def dynamic_settings(method: str, kind: str, rtol: float, atol: float,
                     options: Mapping[str, Any]) -> exu.SimulationSettings:
    """Silent settings of a ``SolveDynamic`` run with sensors: the method, its tolerances if
    ``kind`` is "adaptive" (rtol [-], atol [m, m/s]) and the ``options`` (:func:`apply_options`)."""
    ss = silent_settings(sensors=True)
    # The quiet default: no solution file (see _solution_file_settings for the opt-in).
    ti = ss.timeIntegration
    ti.solverType = getattr(exu.DynamicSolverType, method)
    # Explicit solvers would evaluate the right-hand side once more per step only to store
    # accelerations, which no output here uses: off (checked bit-identical, ~12 % faster).
    ti.explicit.computeEndOfStepAccelerations = False
    if kind == "adaptive":
        ti.automaticStepSize = True
        ti.relativeTolerance = rtol
        ti.absoluteTolerance = atol
    apply_options(ti, options)
    return ss


SOLUTION_PERIOD = 0.01
"""Default interval of solution-file rows [s] (Exudyn's own default)."""


def _solution_file_settings(ss, path: str, period: float) -> None:
    # Coordinates and velocities only: accelerations are not computed at step ends here
    # (computeEndOfStepAccelerations is off), so exporting them would write zeros.
    sf = ss.solution.file
    sf.write = True
    sf.name = str(path)
    sf.writePeriod = period
    sf.export.accelerations = False
    sf.export.velocities = True


_COUNTED = ("steps", "rejected_steps", "newton_iterations", "jacobians")
"""Statistics Exudyn's dynamic solver counts; rhs calls and LU decompositions it does not."""


def _solver_stats(solver) -> dict[str, int]:
    it = solver.it
    return {"steps": int(it.currentStepIndex),
            "rejected_steps": int(it.rejectedAutomaticStepSizeSteps),
            "newton_iterations": int(it.newtonStepsCount),
            "jacobians": int(it.newtonJacobiCount)}


def blow_up_guard(model):
    """Post-step function stopping an adaptive run at its first runaway step end; ``model`` is
    any built model with ``mbs`` and ``n_ode2`` (the lumped and the span ones)."""
    # An adaptive explicit solver (DOPRI5, ODE23) carries on through a runaway state; once its
    # error estimate stays above the tolerance even at minimumStepSize it rejects that step
    # forever: no step finishes, so neither this post-step function nor the wall-clock limit
    # is ever reached again, and the process hangs (seen with ODE23 at rtol = atol = 100).
    # So it is stopped (return False) at the first step end whose state is non-finite or
    # runaway; the histories then show why (reference.common.runaway_reason).  The check
    # costs ~1-2 us per step, so it is installed for the adaptive methods only: fixed-step
    # methods always finish their steps, even through NaN.
    # One dot product: |q|^2 <= 2n * limit^2 holds whenever every |q_i| <= limit (so it never
    # stops a plausible run) and is False for NaN; runaway_reason judges the history after.
    coordinates = model.mbs.systemData.GetODE2Coordinates
    bound = model.n_ode2 * RUNAWAY_DISPLACEMENT_M**2

    def post_step(mbs, t):
        q = coordinates()
        return bool(q.dot(q) <= bound)
    return post_step


def run_phases(model, ss, phases, timeout: float | None, guard: bool, before_phase=None):
    """Run the phases of a built model; return (status or None, message, stats, wall time [s]).

    The one phase loop of both formulations' Exudyn runs (lumped here, span in
    :mod:`multibody.span_solve`): ``model`` is any built model with ``mbs`` and ``n_ode2``;
    ``phases`` are (start [s], end [s], step [s]); ``guard`` installs :func:`blow_up_guard`;
    ``before_phase(t0)``, if given, changes the model's parameters between two SolveDynamic
    calls, before every phase after the first (a mass changed there is not cached away, as it
    is inside a step while ``reuseConstantMassMatrix`` is on: EXUDYN.md §10).
    """
    mbs, ti = model.mbs, ss.timeIntegration
    stats = dict.fromkeys(_COUNTED, 0)
    status, message = None, ""
    # A prebuilt model may carry the guard of an earlier adaptive run: install or clear it.
    mbs.SetPostStepUserFunction(blow_up_guard(model) if guard else 0)
    start = time.perf_counter()
    with quiet():
        try:
            for k, (t0, t1, h) in enumerate(phases):
                if timeout is not None:
                    left = timeout - (time.perf_counter() - start)
                    if left <= 0.0 and k > 0:
                        status, message = Status.TIMEOUT, f"wall-clock limit {timeout:g} s reached at t = {t0:g} s"
                        break
                    # The first phase always starts, so even a limit spent before it records
                    # the initial state (Exudyn then stops at its first timeout check).
                    exu.special.solver.timeout = max(left, 1e-9)
                if before_phase is not None and k > 0:
                    before_phase(t0)
                ti.startTime, ti.endTime = t0, t1
                ti.numberOfSteps = max(1, int(round((t1 - t0) / h)))
                ss.solution.sensors.append = k > 0
                if ss.solution.file.write:
                    # One file across the phases: later phases append, without a second
                    # header or the repeated boundary row.
                    ss.solution.file.append = k > 0
                    ss.solution.file.writeHeader = k == 0
                    ss.solution.file.writeInitialValues = k == 0
                    ss.solution.file.writeFooter = k + 1 == len(phases)
                try:
                    mbs.SolveDynamic(ss, updateInitialValues=k + 1 < len(phases))
                except exu.SolverError:
                    solver = mbs.sys["dynamicSolver"]
                    _, reason = SolverSuccess(solver)
                    status = Status.SOLVER_STOPPED
                    message = (f"Exudyn stopped at t = {solver.it.currentTime:.6g} s: "
                               f"{reason.strip() or 'SolveDynamic terminated'}")
                solver = mbs.sys["dynamicSolver"]
                for key, value in _solver_stats(solver).items():
                    stats[key] += value
                if status is not None:
                    break
                if solver.output.simulationStoppedByUserFunction:
                    status = Status.DIVERGED
                    message = f"blow-up detected at t = {solver.it.currentTime:.6g} s"
                    break
                if solver.output.simulationTimeout:
                    status = Status.TIMEOUT
                    message = (f"wall-clock limit {timeout:g} s reached at "
                               f"t = {solver.it.currentTime:.6g} s")
                    break
        finally:
            wall = time.perf_counter() - start
            exu.special.solver.timeout = -1.0   # global: never leak into the next run
    return status, message, stats, wall


def final_status(status: Status | None, message: str, times: np.ndarray, coords: np.ndarray,
                 forces: np.ndarray, t_end: float, forces_name: str = "member force"
                 ) -> tuple[Status, str]:
    """How a run ended, from the phase loop's status (None: no stop) and its histories.

    The one end-of-run rule of every Exudyn run (lumped, span, frame): a runaway or non-finite
    state, or non-finite forces (``forces_name`` in the message), is DIVERGED unless Exudyn
    itself stopped; a loop that ended early without a reason is SOLVER_STOPPED.
    """
    blown = runaway_reason(coords)
    if blown is None and not np.all(np.isfinite(forces)):
        blown = f"non-finite {forces_name}"
    if blown is not None and status is not Status.SOLVER_STOPPED:
        status, message = Status.DIVERGED, blown
    if status is None:
        if len(times) == 0 or times[-1] < t_end * (1.0 - 1e-9):
            status = Status.SOLVER_STOPPED
            message = f"stopped at t = {times[-1] if len(times) else 0.0:g} s without an error"
        else:
            status, message = Status.SUCCESS, f"reached t_end = {t_end:g} s"
    return status, message


def _histories(model: Model):
    """Sensor data -> (times, coordinates, velocities, member forces), boundary duplicates removed."""
    mbs, system = model.mbs, model.system
    disp = [np.asarray(mbs.GetSensorStoredData(s)) for s in model.displacement_sensors]
    vel = [np.asarray(mbs.GetSensorStoredData(s)) for s in model.velocity_sensors]
    force = [np.asarray(mbs.GetSensorStoredData(s)) for s in model.force_sensors]
    rows = min(len(a) for a in disp + vel + force)
    times = disp[0][:rows, 0] if rows else np.zeros(0)
    # A continued solve records its start time again: keep strictly increasing times only.
    keep = np.concatenate([[True], np.diff(times) > 0.0]) if rows else np.zeros(0, bool)
    xy = np.stack([a[:rows, 1:3] for a in disp], axis=1)       # (n_t, n, 2), Exudyn frame
    vxy = np.stack([a[:rows, 1:3] for a in vel], axis=1)
    forces = np.column_stack([a[:rows, 1] for a in force]) if force else np.zeros((rows, 0))
    return (times[keep], from_exudyn(system, xy)[keep], from_exudyn(system, vxy)[keep],
            forces[keep])


def _system_and_mode(system: LumpedSystem | None, model: Model | None,
                     uf: str) -> tuple[LumpedSystem, str]:
    # With a prebuilt model its system and user-function mode are the run's.
    if model is None:
        if system is None:
            raise MethodError("system = None: give a LumpedSystem, or a prebuilt model=")
        return system, check_choice("uf", uf, USER_FUNCTIONS, error=MethodError)
    if not isinstance(model, Model):
        raise MethodError(f"model = {type(model).__name__}: must be a multibody.build.Model "
                          "(from multibody.build.build)")
    if system is not None and system is not model.system:
        raise MethodError("system: is not the prebuilt model's system (model.system); "
                          "pass system=None or model.system")
    return model.system, model.uf


def solve(system: LumpedSystem | None, method: str = DEFAULT_METHOD,
          model: Model | None = None, *, uf: str = USER_FUNCTIONS[0],
          step: float | None = None, rtol: float | None = None, atol: float | None = None,
          t_end: float = 60.0, timeout: float | None = None,
          fine_phase_end: float = FINE_PHASE_END,
          options: Mapping[str, Any] | None = None,
          solution_file: str | None = None,
          solution_period: float = SOLUTION_PERIOD) -> Trajectory:
    """Integrate the Exudyn model of a lumped system from its release state.

    Parameters
    ----------
    system : LumpedSystem or None
        The lumped system; None when ``model`` is given (then ``model.system`` is used; a
        system given with a model must be that model's).
    method : str
        One of :data:`METHODS`.
    model : Model, optional
        A model from :func:`multibody.build.build`, possibly changed since (items added,
        parameters set).  It is integrated as it is, not rebuilt: ``mbs.Assemble()`` is
        called first (taking in added items and resetting the initial state to the release
        state), and its stored sensor data are replaced by this run's.  The histories read
        are the model's own sensors (``u1``..., ``v1``..., ``F1-2``...).
    uf : {"symbolic", "python"}
        User-function mode of :func:`multibody.build.build`; ignored with a ``model``, whose
        own mode is used (and recorded in ``settings``).
    step : float, optional
        Step of a fixed-step method [s] (default :data:`DEFAULT_STEP`); ignored (with a
        warning) by adaptive methods.
    rtol, atol : float, optional
        Tolerances of an adaptive method (default 1e-10 each); ignored (with a warning) by
        fixed-step methods.
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit of the integration [s]; hitting it gives ``Status.TIMEOUT``.
    fine_phase_end : float
        Adaptive methods only: until this time [s] the step is capped at
        :data:`FINE_MAX_STEP`, so that step-end samples resolve the impact peak.
    options : mapping, optional
        Extra Exudyn settings below ``timeIntegration`` by dotted path, e.g.
        ``{"generalizedAlpha.spectralRadius": 0.6}``; recorded in ``settings``.
    solution_file : str, optional
        Write Exudyn's coordinates solution file there (coordinates and velocities, one row
        per ``solution_period``), for ``exudyn.interactive.SolutionViewer`` or
        ``exudyn.utilities.LoadSolutionFile``.  Default: no file.
    solution_period : float
        Interval of the solution file's rows [s].

    Returns
    -------
    Trajectory
        ``engine="multibody"``; on failure the histories up to where it stopped.

    Raises
    ------
    MethodError
        Unknown method or invalid option (a solver failure is a status, not an exception).
    """
    kind = METHODS[check_choice("method", method, tuple(METHODS), error=MethodError)].kind
    system, uf = _system_and_mode(system, model, uf)
    t_end = positive_setting("t_end", t_end, 60.0)
    fine_phase_end = positive_setting("fine_phase_end", fine_phase_end, FINE_PHASE_END)
    if timeout is not None:
        timeout = check_positive("timeout", timeout, unit="s", error=MethodError)
    options = dict(options or {})
    if kind == "fixed":
        if rtol is not None or atol is not None:
            warnings.warn(f"{method} is a fixed-step method: rtol/atol are ignored", stacklevel=2)
        h = positive_setting("step", step, DEFAULT_STEP)
        settings: dict[str, Any] = {"uf": uf, "t_end": t_end, "step": h}
        rtol_v = atol_v = float("nan")
    else:
        if step is not None:
            warnings.warn(f"{method} is adaptive: step is ignored (use rtol/atol)", stacklevel=2)
        rtol_v = positive_setting("rtol", rtol, DEFAULT_RTOL)
        atol_v = positive_setting("atol", atol, DEFAULT_ATOL)
        h = MAX_STEP
        settings = {"uf": uf, "t_end": t_end, "rtol": rtol_v, "atol": atol_v,
                    "max_step": MAX_STEP, "fine_phase_end": fine_phase_end,
                    "fine_max_step": FINE_MAX_STEP}
    if options:
        settings["options"] = options
    if timeout is not None:
        settings["timeout"] = timeout

    if model is not None:
        settings["model"] = "prebuilt"
    if solution_file is not None:
        solution_period = positive_setting("solution_period", solution_period, SOLUTION_PERIOD)
        settings["solution_file"] = str(solution_file)
        settings["solution_period"] = solution_period

    started = time.perf_counter()
    if model is None:
        model = build(system, uf=uf)
    else:
        # Take in what was added since the build and restart from the nodes' initial values
        # (a previous run's continued phase or a static solve left another state behind).
        model.mbs.Assemble()
    build_s = time.perf_counter() - started
    ss = dynamic_settings(method, kind, rtol_v, atol_v, options)
    if solution_file is not None:
        _solution_file_settings(ss, solution_file, solution_period)
    status, message, stats, wall = run_phases(model, ss, _phases(kind, t_end, h, fine_phase_end),
                                              timeout, guard=kind == "adaptive")
    times, coords, vels, forces = _histories(model)
    stats = {**solver_stats(**stats), "build_s": build_s}
    stats["samples"] = int(len(times))
    if kind == "fixed":
        # Exudyn takes a whole number of steps: the step it really used is t_end / N.
        stats["effective_step"] = t_end / max(1, int(round(t_end / h)))

    status, message = final_status(status, message, times, coords, forces, t_end)
    return Trajectory(engine="multibody", method=method, settings=settings, times=times,
                      coordinates=coords, velocities=vels, member_forces=forces, status=status,
                      message=message, stats=stats, wall_time_s=wall)
