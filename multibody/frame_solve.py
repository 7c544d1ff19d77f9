"""Static state, release and time integration of the Exudyn frame model (docs/model.md §15).

1. **All-iced statics** (:func:`iced_state`): the model built with every cable iced, solved by
   Exudyn's static solver from the spacer at rest; the frame's and the arms' weight end up on
   the hinges, the clamps and the cables.
2. **Release**: the model built with the cables after the release (the shedding one bare: its
   mass, law, damping and its equilibrium Delta f higher), started from that static state at
   rest.  Every body keeps its place; the bare conductor's displacement is re-measured from its
   own new reference.
3. **Integration** (:func:`solve_frame`) with one of the implicit methods, which alone solve
   the joints' constraints (:data:`multibody.methods.JOINT_METHODS`), at fixed steps: a fine
   phase from the release through the impact phase and on, in one solve, until the stops have
   been quiet for :data:`QUIET_SPAN_S`, then coarse pieces, any of them in which an arm strikes
   its stop undone and run finely again (:func:`_integrate`; the rule of
   :mod:`reference.frame_rings`, applied to this engine's own hinge sensors).  Newton's
   absolute tolerance is set in newtons relative to the largest cable weight: Exudyn's
   default 1e-10 lies below the round-off of forces of 1e3-1e4 N.

Outputs in the bars model's convention: subconductor (x..., z...) from each cable's own
equilibrium, the clamp forces as the magnitudes of the clamp joints' own constraint forces
(``Force`` output, never a recomputation), the hinge torques as the hinge connectors' outputs.
"""

from __future__ import annotations

import time
from typing import Any, Mapping

import numpy as np
import exudyn as exu
from exudyn.solver import SolverSuccess

from reference.common import check_choice, check_positive, runaway_reason
from reference.frame_rings import ringing, strikes
from reference.frame_system import IMPACT_PHASE_S, FrameSystem
from reference.result import (MethodError, StaticResult, StaticSolveError, Status, Trajectory,
                              solver_stats)

from multibody.frame_build import FrameModel, build_frame
from multibody.methods import JOINT_METHODS, USER_FUNCTIONS
from multibody.settings import quiet
from multibody.solve import apply_options, dynamic_settings, final_status
from multibody.statics import static_settings

DEFAULT_STEP = 1e-3
"""Step of the coarse pieces [s]: the swing (0.1-2 Hz) and an arm resting on its stop."""
DEFAULT_FINE_STEP = 2e-5
"""Step of the fine phases [s]: the arms strike their stops on a lightly damped ~1 kHz mode
(docs/model.md §15; 0.3 % of critical with the default hinge damping), some 50 steps per
period.  Quad 30 mm against the reference at rtol 1e-9: 2e-5 leaves at most 41 N of clamp
force between 0.2 and 1 s, 5e-5 235 N (the engine bar's tube is 118 N there), 1e-3 4.3 kN."""
IMPACT_PHASE_END = IMPACT_PHASE_S
"""End of the impact phase [s] (:data:`reference.frame_system.IMPACT_PHASE_S`): the first fine
phase lasts at least this long."""
QUIET_CHECK_S = 0.1
"""Simulated time between two quiet checks of a fine phase past the impact phase [s]."""
QUIET_SPAN_S = 1.0
"""How long a fine phase must have been quiet to end [s]: the bounce trains of the triple and
quad at 60 mm come up to 0.8 s apart (triple: 2.19-2.48, 3.27-3.75, 4.58-4.93 s)."""
COARSE_PIECE_S = 0.1
"""Simulated time per coarse piece [s] (100 steps): the span a strike inside it makes the run
redo finely."""
APPROACH_MARGIN = 0.01
"""An arm within this fraction of its block angle from its stop, moving outwards, may bounce on
it between two coarse step ends [-]."""
APPROACH_RATE = 1e-3
"""Outward hinge rate above which such an arm counts as striking [rad/s]."""
NEWTON_ABSOLUTE_TOLERANCE = 1e-8
"""Newton's absolute residual tolerance of the dynamic solve, relative to the largest cable
weight m_i g [-]."""


def _ode2_index(model: FrameModel) -> dict[str, list[int]]:
    mbs = model.mbs
    return {"frame": [int(mbs.GetNodeODE2Index(model.frame_node))],
            "arm": [int(mbs.GetNodeODE2Index(nd)) for nd in model.arm_nodes],
            "conductor": [int(mbs.GetNodeODE2Index(nd)) for nd in model.conductor_nodes]}


def _node_reference(model: FrameModel) -> np.ndarray:
    # Reference positions of the conductor nodes, Exudyn frame (n, 2).
    return np.array([model.mbs.GetNodeParameter(nd, "referenceCoordinates")[:2]
                     for nd in model.conductor_nodes], dtype=float)


def _solve_static(model: FrameModel) -> None:
    solve_static_twice(model.mbs, static_settings(float(np.max(model.cables.weight))),
                       "the frame model")


def solve_static_twice(mbs, settings, label: str) -> None:
    """Exudyn's static solve of a model with joints, twice, or StaticSolveError with its reason.

    Twice: Exudyn's Newton test is relative to the start residual, so a second solve from the
    first one's result meets the absolute tolerance in 1-2 iterations.
    """
    try:
        with quiet():
            for _ in range(2):
                mbs.SolveStatic(settings, updateInitialValues=True)
    except exu.SolverError as exc:
        solver = mbs.sys.get("staticSolver")
        reason = solver.GetErrorString().strip() if solver is not None else ""
        raise StaticSolveError(f"Exudyn's static solver failed on {label}: "
                               f"{reason or exc}") from None


def iced_state(system: FrameSystem, uf: str = "symbolic") -> tuple[np.ndarray, np.ndarray]:
    """The all-iced static state by Exudyn's static solver (docs/model.md §15 release).

    Returns
    -------
    ode2 : numpy.ndarray
        The iced model's ODE2 coordinates at equilibrium (Exudyn's order).
    conductors : numpy.ndarray, shape (n, 2)
        The subconductors' absolute positions there, Exudyn frame [m].
    """
    model = build_frame(system, system.iced_cables, uf=uf, graphics=False)
    _solve_static(model)
    ode2 = np.asarray(model.mbs.systemData.GetODE2Coordinates(), dtype=float)
    index = _ode2_index(model)["conductor"]
    absolute = _node_reference(model) + np.array([ode2[k:k + 2] for k in index])
    return ode2, absolute


def released_model(system: FrameSystem, uf: str = "symbolic",
                   graphics: bool = True) -> FrameModel:
    """The model after the release, its initial state the all-iced statics at rest."""
    ode2, absolute = iced_state(system, uf)
    model = build_frame(system, system.cables, uf=uf, graphics=graphics)
    start = ode2.copy()
    for k, ref, pos in zip(_ode2_index(model)["conductor"], _node_reference(model), absolute):
        start[k:k + 2] = pos - ref          # the bare node's reference sits Delta f higher
    sd = model.mbs.systemData
    initial = exu.ConfigurationType.Initial
    sd.SetODE2Coordinates(start, configuration=initial)
    sd.SetODE2Coordinates_t(np.zeros_like(start), configuration=initial)
    return model


def _stored(model: FrameModel) -> dict[str, list[np.ndarray]]:
    """The sensor data of the last SolveDynamic call, by sensor group."""
    return {name: [np.asarray(model.mbs.GetSensorStoredData(s)) for s in sensors]
            for name, sensors in model.sensors.items()}


def _joined(pieces: list[dict[str, list[np.ndarray]]]) -> dict[str, list[np.ndarray]]:
    """The pieces' sensor data end to end; a piece's first row repeats the one before."""
    out = {}
    for name, first in pieces[0].items():
        out[name] = [np.concatenate([first[j]] + [p[name][j][1:] for p in pieces[1:]])
                     for j in range(len(first))]
    return out


def _hinges(data: dict[str, list[np.ndarray]]):
    """Times [s], hinge rotations psi [rad] and torques on the arms [N m] of one piece's
    sensor data."""
    phi = data["frame"][0][:, -1]
    psi = np.column_stack([a[:, -1] for a in data["arm"]]) - phi[:, None]
    torque = -np.column_stack([a[:, 1] for a in data["hinge"]])
    return data["frame"][0][:, 0], psi, torque


def _histories(data: dict[str, list[np.ndarray]]):
    """Sensor data -> times, reported coordinates/velocities, clamp forces and extras."""
    u, v = data["u"], data["v"]
    clamp, hinge = data["clamp"], data["hinge"]
    arm, frame = data["arm"], data["frame"]
    rows = min(len(a) for a in u + v + clamp + hinge + arm + frame)
    times = u[0][:rows, 0]
    keep = np.concatenate([[True], np.diff(times) > 0.0]) if rows else np.zeros(0, bool)

    def xz(arrays):
        # Exudyn (x, y up) -> project (x..., z...) with z down.
        return np.concatenate([np.column_stack([a[:rows, 1] for a in arrays]),
                               -np.column_stack([a[:rows, 2] for a in arrays])], axis=1)[keep]
    forces = np.column_stack([np.linalg.norm(a[:rows, 1:3], axis=1) for a in clamp])[keep]
    phi = frame[0][:rows, -1][keep]
    beta = np.column_stack([a[:rows, -1] for a in arm])[keep]
    extras = {"hinge_rotation_deg": np.degrees(beta - phi[:, None]),
              "hinge_torque_Nm": -np.column_stack([a[:rows, 1] for a in hinge])[keep],
              "frame_rotation_deg": np.degrees(phi)[:, None]}
    return times[keep], xz(u), xz(v), forces, extras


class _QuietStop:
    """Post-step function that ends a fine piece once its stops have gone quiet.

    Every :data:`QUIET_CHECK_S` of simulated time past ``not_before`` it reads the piece's
    hinge sensors and stops the solve (returns False) when nothing rang or struck
    (:func:`reference.frame_rings.ringing`) in the last :data:`QUIET_SPAN_S` of the piece (all
    of it, if shorter).  Between checks it returns at once (~1 us a step).
    """

    def __init__(self, model: FrameModel, block_angle: float, peak: float,
                 not_before: float) -> None:
        self.model, self.block_angle, self.peak = model, block_angle, peak
        self.next_check = not_before + QUIET_CHECK_S

    def __call__(self, mbs, t: float) -> bool:
        if t < self.next_check:
            return True
        data = {name: [np.asarray(mbs.GetSensorStoredData(s)) for s in self.model.sensors[name]]
                for name in ("arm", "frame", "hinge")}
        times, psi, torque = _hinges(data)
        self.peak = max(self.peak, float(np.max(np.abs(torque), initial=0.0)))
        recent = times >= t - QUIET_SPAN_S
        quiet = not np.any(ringing(times[recent], psi[recent], torque[recent],
                                   self.block_angle, self.peak))
        self.next_check = t + QUIET_CHECK_S
        return not quiet


def _run_piece(model: FrameModel, ss, t0: float, t1: float, h: float, timeout: float | None,
               stop: _QuietStop | None = None):
    """:func:`run_piece` on the frame model, with the piece's sensor data."""
    return (*run_piece(model.mbs, ss, t0, t1, h, timeout, stop), _stored(model))


def run_piece(mbs, ss, t0: float, t1: float, h: float, timeout: float | None, stop=None):
    """One SolveDynamic call over [t0, t1] at step h (ended early when the post-step function
    ``stop`` returns False), its end state made the next start; the sensors record this piece
    only (``solution.sensors.append`` off), so a caller can keep or drop it.

    Returns
    -------
    tuple
        (status or None, message, stats, wall [s]).
    """
    ti = ss.timeIntegration
    mbs.SetPostStepUserFunction(stop if stop is not None else 0)
    ti.startTime, ti.endTime = t0, t1
    ti.numberOfSteps = max(1, int(round((t1 - t0) / h)))
    ss.solution.sensors.append = False
    status, message = None, ""
    start = time.perf_counter()
    with quiet():
        try:
            if timeout is not None:
                exu.special.solver.timeout = max(timeout, 1e-9)
            try:
                mbs.SolveDynamic(ss, updateInitialValues=False)
            except exu.SolverError:
                _, reason = SolverSuccess(mbs.sys["dynamicSolver"])
                status = Status.SOLVER_STOPPED
                message = (f"Exudyn stopped at t = {mbs.sys['dynamicSolver'].it.currentTime:.6g}"
                           f" s: {reason.strip() or 'SolveDynamic terminated'}")
        finally:
            wall = time.perf_counter() - start
            exu.special.solver.timeout = -1.0   # global: never leak into the next run
    solver = mbs.sys["dynamicSolver"]
    if status is None and solver.output.simulationTimeout:
        status = Status.TIMEOUT
        message = f"wall-clock limit {timeout:g} s reached at t = {solver.it.currentTime:.6g} s"
    it = solver.it
    stats = {"steps": int(it.currentStepIndex),
             "rejected_steps": int(it.rejectedAutomaticStepSizeSteps),
             "newton_iterations": int(it.newtonStepsCount),
             "jacobians": int(it.newtonJacobiCount)}
    mbs.SetPostStepUserFunction(0)
    sd = mbs.systemData
    sd.SetSystemState(sd.GetSystemState(exu.ConfigurationType.Current),
                      configuration=exu.ConfigurationType.Initial)
    return status, message, stats, wall


def _integrate(model: FrameModel, ss, system: FrameSystem, fine_end: float, t_end: float,
               h: float, h_fine: float, timeout: float | None):
    """A fine phase until the stops are quiet, then coarse pieces, fine again where an arm
    strikes.

    The fine phase runs at ``h_fine`` from the release through the impact phase
    (``fine_end``) and on, in one solve, until a span of :data:`QUIET_SPAN_S` in which
    nothing rang or struck (:class:`_QuietStop`): one solve, and a long quiet span, because
    the arms bounce on their stops in trains whose timing any perturbation shifts: triple
    60 mm, 2e-5 s steps restarted every 0.1 s from 2.5 s, or made coarse after a 0.1 s quiet
    span at 3.1 s, 0.16 s before the next train: 2.4-2.6 kN off the reference at 3.4-3.5 s;
    one fine solve through it: 46 N.  The run then goes on in coarse pieces of
    :data:`COARSE_PIECE_S` at ``h``; one in which an arm struck its stop, or came within
    :data:`APPROACH_MARGIN` of it moving outwards faster than :data:`APPROACH_RATE`, is undone
    (the state before it restored) and run again as a fine phase until quiet.

    Returns
    -------
    tuple
        (status or None, message, stats, wall [s], joined sensor data, fine steps [-]).
    """
    initial = exu.ConfigurationType.Initial
    sd = model.mbs.systemData
    totals: dict[str, int] = {}
    pieces, wall, peak, fine_steps = [], 0.0, 0.0, 0
    t, fine, not_before = 0.0, True, fine_end
    while t < t_end - 0.5 * h_fine:
        left = None if timeout is None else max(timeout - wall, 1e-9)
        if fine:
            stop = _QuietStop(model, system.block_angle, peak, max(not_before, t))
            status, message, stats, piece_wall, data = _run_piece(model, ss, t, t_end, h_fine,
                                                                  left, stop)
            peak = stop.peak
        else:
            saved = sd.GetSystemState(configuration=initial)
            # No sliver of a piece at the end: a step far below h makes the joints' forces
            # (Lagrange multipliers of an index-3 solve) blow up.
            t1 = t + COARSE_PIECE_S if t + COARSE_PIECE_S < t_end - 0.5 * h else t_end
            status, message, stats, piece_wall, data = _run_piece(model, ss, t, t1, h, left)
        wall += piece_wall
        for key, value in stats.items():
            totals[key] = totals.get(key, 0) + value
        fine_steps += stats["steps"] if fine else 0
        times, psi, torque = _hinges(data)
        if status is None and not fine and _struck(times, psi, system.block_angle):
            sd.SetSystemState(saved, configuration=initial)     # undo it: run it finely
            fine = True
            continue
        pieces.append(data)
        if status is not None or len(times) == 0:
            break
        peak = max(peak, float(np.max(np.abs(torque), initial=0.0)))
        t, fine = float(times[-1]), False
    return status, message, totals, wall, _joined(pieces), fine_steps


def _struck(times: np.ndarray, psi: np.ndarray, block_angle: float) -> bool:
    """Did an arm meet its stop in a coarse piece: a strike between two step ends, or an arm
    within :data:`APPROACH_MARGIN` of its stop moving outwards faster than
    :data:`APPROACH_RATE` (a bounce can begin and end between two coarse step ends)?"""
    if np.any(strikes(psi, block_angle)):
        return True
    reach = np.abs(psi)
    rate = np.diff(reach, axis=0) / np.diff(times)[:, None]
    close = (reach[1:] > (1.0 - APPROACH_MARGIN) * block_angle) & (reach[1:] <= block_angle)
    return bool(np.any(close & (rate > APPROACH_RATE)))


def solve_frame(system: FrameSystem, method: str = "GeneralizedAlpha", *,
                step: float | None = None, fine_step: float | None = None,
                impact_phase_end: float = IMPACT_PHASE_END, t_end: float = 60.0, timeout: float | None = None, uf: str = "symbolic",
                options: Mapping[str, Any] | None = None) -> Trajectory:
    """Integrate the Exudyn frame model from its release.

    Parameters
    ----------
    system : FrameSystem
    method : {"GeneralizedAlpha", "TrapezoidalIndex2"}
        Exudyn's implicit integrators (the explicit ones refuse joints).
    step : float, optional
        Step of the coarse pieces [s] (default :data:`DEFAULT_STEP`).
    fine_step : float, optional
        Step of the fine phases [s] (default :data:`DEFAULT_FINE_STEP`): the impact phase and
        on while an arm strikes or rings, and after any later strike.
    impact_phase_end : float
        Shortest first fine phase [s] (default :data:`IMPACT_PHASE_END`).
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit [s].
    uf : {"symbolic", "python"}
    options : mapping, optional
        Exudyn timeIntegration settings by dotted path (``generalizedAlpha.spectralRadius``).

    Returns
    -------
    Trajectory
        As :func:`reference.frame_solve.solve_frame`'s; extras ``hinge_rotation_deg``,
        ``hinge_torque_Nm`` (n_t, n) and ``frame_rotation_deg`` (n_t, 1); ``stats`` also
        ``fine_steps``, the steps taken at ``fine_step`` (undone coarse pieces counted in
        ``steps``).
    """
    check_choice("multibody method in the frame model", method, JOINT_METHODS, error=MethodError)
    uf = check_choice("uf", uf, USER_FUNCTIONS, error=MethodError)
    t_end = check_positive("t_end", t_end, unit="s", error=MethodError)
    h = check_positive("step", DEFAULT_STEP if step is None else step, unit="s", error=MethodError)
    h_fine = check_positive("fine_step", DEFAULT_FINE_STEP if fine_step is None else fine_step,
                            unit="s", error=MethodError)
    impact_end = check_positive("impact_phase_end", impact_phase_end, unit="s",
                                error=MethodError)
    if timeout is not None:
        timeout = check_positive("timeout", timeout, unit="s", error=MethodError)
    options = dict(options or {})
    started = time.perf_counter()
    model = released_model(system, uf)
    build_s = time.perf_counter() - started
    ss = dynamic_settings(method, "fixed", float("nan"), float("nan"), {})
    newton = ss.timeIntegration.newton
    newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE * float(np.max(system.cables.weight))
    # Full Newton, not Exudyn's default modified Newton: with one Jacobian for the whole run the
    # joints' Lagrange multipliers (the clamp forces) come out noisy, 3 N spikes on the twin's
    # 17 N at 10 mm (5.2 N off the reference, the tube is 0.3 N); with a Jacobian every step
    # they are off by 0.011 N, and it is no dearer (quad 30 mm, 0.5 s: 1.93 s CPU at 1.0
    # Newton iterations a step, against 2.23 s at 4.8).
    newton.useModifiedNewton = False
    apply_options(ss.timeIntegration, options)
    fine_end = min(impact_end, t_end)
    status, message, stats, wall, data, fine_steps = _integrate(model, ss, system, fine_end,
                                                                t_end, h, h_fine, timeout)
    times, coords, vels, forces, extras = _histories(data)
    # The whole end state (bodies included) for the static solve after the run.
    extras["final_ode2"] = np.asarray(model.mbs.systemData.GetODE2Coordinates(), dtype=float)
    status, message = final_status(status, message, times, coords, forces, t_end,
                                   "clamp force")
    settings: dict[str, Any] = {"uf": uf, "t_end": t_end, "step": h, "fine_step": h_fine,
                                "impact_phase_end": fine_end}
    if options:
        settings["options"] = options
    if timeout is not None:
        settings["timeout"] = timeout
    stats = {**solver_stats(**stats), "build_s": build_s, "samples": int(len(times)),
             "fine_steps": int(fine_steps)}
    return Trajectory(engine="multibody", method=method, settings=settings, times=times,
                      coordinates=coords, velocities=vels, member_forces=forces, status=status,
                      message=message, stats=stats, wall_time_s=wall, extras=extras)


def static_frame(system: FrameSystem, trajectory: Trajectory, *,
                 uf: str = "symbolic") -> StaticResult:
    """The static equilibrium after the run (§8) by Exudyn's static solver, from its end state.

    Returns
    -------
    StaticResult
        ``coordinates``: the subconductors' (x..., z...) [m]; ``forces``: the clamp joints'
        force magnitudes there [N].
    """
    model = build_frame(system, system.cables, uf=uf, graphics=False)
    sd = model.mbs.systemData
    initial = exu.ConfigurationType.Initial
    end = np.asarray(trajectory.extras["final_ode2"], dtype=float)
    sd.SetODE2Coordinates(end, configuration=initial)
    # SolveStatic's damping terms see the stored velocities: zero them (EXUDYN.md §8).
    sd.SetODE2Coordinates_t(np.zeros_like(end), configuration=initial)
    try:
        _solve_static(model)
    except StaticSolveError as exc:
        return StaticResult(None, None, str(exc))
    ode2 = np.asarray(sd.GetODE2Coordinates(), dtype=float)
    index = _ode2_index(model)["conductor"]
    xy = np.array([ode2[k:k + 2] for k in index])
    coords = np.concatenate([xy[:, 0], -xy[:, 1]])
    blown = runaway_reason(coords[None, :])
    if blown is not None:
        return StaticResult(None, None, f"Exudyn's static solver returned an implausible "
                                        f"state: {blown}")
    forces = np.array([np.linalg.norm(np.ravel(model.mbs.GetObjectOutput(
        j, exu.OutputVariableType.Force))[:2]) for j in model.clamp_joints])
    return StaticResult(coords, forces, "converged")
