"""Static state, release and time integration of the Exudyn frame model (docs/model.md §15).

1. **All-iced statics** (:func:`iced_state`): the model built with every cable iced, solved by
   Exudyn's static solver from the spacer at rest; the frame's and the arms' weight end up on
   the hinges, the clamps and the cables.
2. **Release**: the model built with the cables after the release (the shedding one bare: its
   mass, law, damping and its equilibrium Delta f higher), started from that static state at
   rest.  Every body keeps its place; the bare conductor's displacement is re-measured from its
   own new reference.
3. **Integration** (:func:`solve_frame`) with one of the implicit methods, which alone solve
   the joints' constraints (:data:`multibody.methods.JOINT_METHODS`), fixed steps in two phases
   (a fine one over the impact window, a coarser one after), through the same phase loop as
   the bars model (:func:`multibody.solve.run_phases`).  Newton's absolute tolerance is set in
   newtons relative to the largest cable weight: Exudyn's default 1e-10 lies below the
   round-off of forces of 1e3-1e4 N.

Outputs in the bars model's convention: subconductor (x..., z...) from each cable's own
equilibrium, the clamp forces as the magnitudes of the clamp joints' own constraint forces
(``Force`` output, never a recomputation), the hinge torques as the hinge connectors' outputs.
"""

from __future__ import annotations

import time
from typing import Any, Mapping

import numpy as np
import exudyn as exu

from reference.common import check_choice, check_positive, runaway_reason
from reference.frame_system import IMPACT_PHASE_S, FrameSystem
from reference.result import MethodError, StaticResult, StaticSolveError, Trajectory, solver_stats

from multibody.frame_build import FrameModel, build_frame
from multibody.methods import JOINT_METHODS, USER_FUNCTIONS
from multibody.settings import quiet
from multibody.solve import apply_options, dynamic_settings, final_status, run_phases
from multibody.statics import static_settings

DEFAULT_STEP = 1e-3
"""Step after the impact phase [s]: the swing (0.1-2 Hz) and an arm resting on its stop."""
DEFAULT_FINE_STEP = 2e-5
"""Step of the impact phase [s]: the arms strike their stops on a lightly damped ~1 kHz mode
(docs/model.md §15; 0.3 % of critical with the default hinge damping), some 50 steps per
period.  Quad 30 mm against the reference at rtol 1e-9: 2e-5 leaves at most 41 N of clamp
force between 0.2 and 1 s, 5e-5 235 N (the engine bar's tube is 118 N there), 1e-3 4.3 kN."""
IMPACT_PHASE_END = IMPACT_PHASE_S
"""End of the impact phase [s] (:data:`reference.frame_system.IMPACT_PHASE_S`)."""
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
    scale = float(np.max(model.cables.weight))
    try:
        with quiet():
            # Twice: Exudyn's Newton test is relative to the start residual, so a second solve
            # from the first one's result meets the absolute tolerance in 1-2 iterations.
            for _ in range(2):
                model.mbs.SolveStatic(static_settings(scale), updateInitialValues=True)
    except exu.SolverError as exc:
        solver = model.mbs.sys.get("staticSolver")
        reason = solver.GetErrorString().strip() if solver is not None else ""
        raise StaticSolveError(f"Exudyn's static solver failed on the frame model: "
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


def _stored(model: FrameModel, name: str) -> list[np.ndarray]:
    return [np.asarray(model.mbs.GetSensorStoredData(s)) for s in model.sensors[name]]


def _histories(model: FrameModel):
    """Sensor data -> times, reported coordinates/velocities, clamp forces and extras."""
    u, v = _stored(model, "u"), _stored(model, "v")
    clamp, hinge = _stored(model, "clamp"), _stored(model, "hinge")
    arm, frame = _stored(model, "arm"), _stored(model, "frame")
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
        Step after the impact phase [s] (default :data:`DEFAULT_STEP`).
    fine_step : float, optional
        Step inside it [s] (default :data:`DEFAULT_FINE_STEP`).
    impact_phase_end : float
        End of the impact phase [s] (default :data:`IMPACT_PHASE_END`).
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
        ``hinge_torque_Nm`` (n_t, n) and ``frame_rotation_deg`` (n_t, 1).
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
    phases = [(0.0, fine_end, h_fine)] + ([(fine_end, t_end, h)] if t_end > fine_end else [])
    status, message, stats, wall = run_phases(model, ss, phases, timeout, guard=False)
    times, coords, vels, forces, extras = _histories(model)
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
    stats = {**solver_stats(**stats), "build_s": build_s, "samples": int(len(times))}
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
