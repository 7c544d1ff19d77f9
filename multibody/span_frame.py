"""The span with a spacer-damper frame at every station, in Exudyn (docs/model.md §13, §15).

The chains are the span model's (:mod:`multibody.span_build`: 3-D mass points, link
spring-dampers, node dampers, strings), with the clamped nodes' masses of
:class:`reference.span_frame_system.SpanFrameSystem` (no spacer share) and no bars; at every
station the frame of :mod:`multibody.frame_build` (a 2-D rigid frame and one 2-D rigid arm per
chain, revolute joints and the hinge law) is added in the station's cross-section, Exudyn's XY
plane, and the station's node of each chain is pinned to its arm by an
``ObjectJointRevolute2D``: it ties the node's X and Y (the project's x and z) and leaves its Z
(along the span) free, the reading of :mod:`reference.span_frame_system`.

1. **All-iced statics** (:func:`iced_state`): the model with every chain iced, solved by
   Exudyn's static solver from the chains' iced statics of the bars model and the frames at
   rest.
2. **Release**: the model with the node values of t = 0 (the shedding chain bare), started
   from that static state at rest; a propagating shed (docs/model.md §16) changes node values
   between phases as the span model's does.
3. **Integration** (:func:`solve_span_frame`) with Exudyn's implicit integrators, which alone
   solve the joints (:data:`multibody.methods.JOINT_METHODS`): fixed steps, a fine one over
   the frame's impact phase and a coarser one after, full Newton with its tolerance in newtons
   (:data:`NEWTON_TOLERANCE_N`); in the impact phase every contact of an arm with its stop
   is redone in a strike window at the finer ``strike_step`` (:func:`_integrate`,
   :mod:`multibody.strike_watch`), on the same sample instants.

Outputs in the span's layout (:mod:`multibody.span_solve`): the chains' node displacements
from the iced statics, the clamp joints' own constraint forces as the member forces
(station-major, one per chain), link tensions and support reactions from the connectors, and
the frames' hinge rotations and torques.  Graphics: none (the span's chains have none either).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np
import exudyn as exu

from reference.common import check_choice, check_positive
from reference.frame_system import IMPACT_PHASE_S
from reference.sampling import COARSE_SAMPLE_S, IMPACT_WINDOW_S
from reference.result import MethodError, StaticResult, StaticSolveError, Trajectory, solver_stats
from reference.span_frame_system import CONTACT_SAMPLE_S, SpanFrameSystem

from multibody.frame_build import FrameItems, add_frame, frame_sensors, pin_frame
from multibody.frame_solve import DEFAULT_FINE_STEP, DEFAULT_STEP, run_piece, solve_static_twice
from multibody.methods import JOINT_METHODS, USER_FUNCTIONS
from multibody.settings import quiet
from multibody.solve import apply_options, final_status
from multibody.span_build import SpanModel, build_span
from multibody.span_solve import sensor_histories, span_dynamic_settings, span_static_settings
from multibody.strike_watch import (STRIKE_MARGIN_STEPS, STRIKE_SETTLE_S, ContactWatch,
                                    StrikeWatch, hinge_coordinates, strike_window)

NEWTON_TOLERANCE_N = 1e-5
"""Newton's absolute residual tolerance of the dynamic solve [N]: above the round-off of the
chains' link forces (~1e4 N), below anything a history shows."""

DEFAULT_STRIKE_STEP = 5e-6
"""Step of the strike windows [s] (:mod:`multibody.strike_watch`): an arm's contact with its
stop, from just before it meets it until all arms have settled off.  Triple 60 mm, 0-0.5 s,
against the reference: worst clamp-force difference 414 N at 5e-6 s, 412 N at 2e-6 s (the
tube is 100 N wide in time and value: both inside), 1934 N with the windows at 2e-5 s.
After the impact phase nothing is watched: where the triple's arms hover across their stops'
kink at 3.54-3.61 s (60 mm) the run is 1.16 kN off the reference at its 1e-3 s step, and a
strike step would have to be 1e-6 s, with 2e-5 s steps before it (docs/frame.md: 59 N against
rtol 1e-9 over 3.5-3.8 s; 2e-6 s: 173 N; 2e-6 s after 1e-3 s steps: 550 N)."""

SAME_INSTANT_S = 1e-9
"""Sample times closer than this are one instant [s] (far below any step)."""

SETTINGS = ("step", "fine_step", "strike_step", "t_end", "timeout", "uf", "options")
"""What :func:`solve_span_frame` takes beyond the method."""


@dataclass(frozen=True)
class SpanFrameModel:
    """An assembled Exudyn span with frames.

    Attributes
    ----------
    system : SpanFrameSystem
    chains : SpanModel
        The chains' model; ``chains.spacer_items`` are the frames.
    frames : list of FrameItems
        One per station, ``system.stations`` order.
    sensors : list of dict
        Per station, :func:`multibody.frame_build.frame_sensors`.
    keep_alive : list
        The hinge laws' symbolic user functions (they must outlive every solve).
    """

    system: SpanFrameSystem
    chains: SpanModel
    frames: list
    sensors: list
    keep_alive: list

    @property
    def mbs(self):
        return self.chains.mbs

    @property
    def n_ode2(self) -> int:
        return self.chains.n_ode2


def build_span_frame(system: SpanFrameSystem, *, iced: bool = False,
                     uf: str = "symbolic") -> SpanFrameModel:
    """Build and assemble the chains and the frames.

    Parameters
    ----------
    iced : bool
        Every chain iced (the static state before the release), else the node values of t = 0.
    uf : {"symbolic", "python"}
    """
    chains = system.chains
    if iced:
        chains = replace(chains, mass=chains.mass_iced, weight=chains.mass_iced * chains.gravity,
                         dashpot=chains.dashpot_iced, drag=chains.drag_iced)
    else:
        chains = chains.at(0.0)
    frame = system.frame
    keep_alive: list = []
    made: dict[str, Any] = {}

    def add_frames(mbs, nodes, ops) -> list[FrameItems]:
        items = []
        for s, column in enumerate(np.array(chains.stations) - 1):
            spacer = add_frame(mbs, frame, shift=system.station_centres[s] - frame.centre,
                               graphics=False)
            items.append(pin_frame(mbs, frame, spacer, list(nodes[:, column]), ops, keep_alive))
        made["sensors"] = [frame_sensors(mbs, spacer) for spacer in items]
        return items

    model = build_span(chains, uf=uf, spacers=add_frames)
    return SpanFrameModel(system=system, chains=model, frames=model.spacer_items,
                          sensors=made["sensors"], keep_alive=keep_alive)


def _solve_static(model: SpanFrameModel) -> None:
    solve_static_twice(model.mbs, span_static_settings(), "the span with frames")


def iced_state(system: SpanFrameSystem, uf: str = "symbolic") -> np.ndarray:
    """The all-iced static state's ODE2 coordinates (Exudyn's order) by Exudyn's static solver."""
    model = build_span_frame(system, iced=True, uf=uf)
    _solve_static(model)
    return np.asarray(model.mbs.systemData.GetODE2Coordinates(), dtype=float)


def _start_from(model: SpanFrameModel, ode2: np.ndarray) -> None:
    sd = model.mbs.systemData
    initial = exu.ConfigurationType.Initial
    sd.SetODE2Coordinates(ode2, configuration=initial)
    sd.SetODE2Coordinates_t(np.zeros_like(ode2), configuration=initial)


def _frame_histories(model: SpanFrameModel, n_t: int, read) -> tuple[np.ndarray, dict]:
    """Clamp forces (n_t, S n) and the frame extras from the frames' sensors (``read(sensor)``:
    its data)."""
    def stored(name):
        return [[np.asarray(read(x)) for x in station[name]] for station in model.sensors]
    clamp, hinge, arm, frame = stored("clamp"), stored("hinge"), stored("arm"), stored("frame")
    times = frame[0][0][:, 0]
    keep = np.concatenate([[True], np.diff(times) > 0.0]) if len(times) else np.zeros(0, bool)

    def columns(per_station, value):
        return np.column_stack([value(a)[keep] for station in per_station for a in station])
    forces = columns(clamp, lambda a: np.linalg.norm(a[:, 1:3], axis=1))
    phi = columns(frame, lambda a: a[:, -1])
    beta = columns(arm, lambda a: a[:, -1]).reshape(-1, len(model.frames), model.system.n)
    psi = np.degrees(beta - phi[:, :, None]).reshape(len(phi), -1)
    torque = -columns(hinge, lambda a: a[:, 1])
    if len(forces) != n_t:
        raise RuntimeError(f"frame sensors hold {len(forces)} samples, the chains' {n_t}")
    return forces, {"hinge_rotation_deg": psi, "hinge_torque_Nm": torque,
                    "frame_rotation_deg": np.degrees(phi)}


def _phases(system: SpanFrameSystem, t_end: float, fine_step: float, step: float):
    """(start, end, step) per SolveDynamic call and the sensors' write period per start [s].

    The sensors record what the reference samples (:func:`reference.span_frame_system.span_frame_sample_times`):
    every step in the impact window (its fine step is finer than the reference's grid, so the
    peak is not missed), every :data:`reference.span_frame_system.CONTACT_SAMPLE_S` to the end
    of the impact phase, every :data:`reference.sampling.COARSE_SAMPLE_S` after; a release
    (docs/model.md §16) splits a phase.
    """
    window, phase = min(IMPACT_WINDOW_S, t_end), min(IMPACT_PHASE_S, t_end)
    spans = [(0.0, window, fine_step, 0.0), (window, phase, fine_step, CONTACT_SAMPLE_S),
             (phase, t_end, step, COARSE_SAMPLE_S)]
    spans = [p for p in spans if p[1] > p[0]]
    for t in system.release_instants(t_end):
        k = next(k for k, p in enumerate(spans) if p[0] <= t < p[1])
        t0, t1, hk, period = spans[k]
        if t > t0:
            spans[k:k + 1] = [(t0, t, hk, period), (t, t1, hk, period)]
    return [p[:3] for p in spans], {p[0]: p[3] for p in spans}


def check_strike_step(strike_step: float, fine_step: float) -> float:
    """``strike_step`` [s] if positive, at most ``fine_step`` and dividing it into a whole
    number of steps (so a strike window keeps the sensors' grid), else MethodError."""
    value = check_positive("strike_step", strike_step, unit="s", error=MethodError)
    ratio = fine_step / value
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise MethodError(f"strike_step = {value:g} s: must divide fine_step = {fine_step:g} s "
                          f"into a whole number of steps (fine_step / strike_step = {ratio:.6g})")
    return value


class _Record:
    """The sensor data of the accepted solves, joined per sensor.

    A solve records its start again, at a time Exudyn sums differently from the previous
    solve's end (1e-15 s apart): rows within :data:`SAME_INSTANT_S` of the last kept row are
    that row again and are dropped.
    """

    def __init__(self, mbs) -> None:
        self.mbs = mbs
        self.parts: list[list[np.ndarray]] = [[] for _ in range(mbs.systemData.NumberOfSensors())]
        self.last = -np.inf

    def add(self, until: float = np.inf) -> None:
        """Keep the last solve's rows after the last kept one, up to ``until`` [s]."""
        for k, part in enumerate(self.parts):
            data = np.asarray(self.mbs.GetSensorStoredData(k))
            if len(data):
                data = data[(data[:, 0] > self.last + SAME_INSTANT_S) & (data[:, 0] <= until)]
            part.append(data)
        kept = self.parts[0][-1] if self.parts else np.zeros((0, 1))
        if len(kept):
            self.last = float(kept[-1, 0])

    def read(self, sensor) -> np.ndarray:
        part = self.parts[int(sensor)]
        return np.concatenate(part) if part else np.zeros((0, 1))


def _integrate(model: SpanFrameModel, ss, phases, periods: dict, h_watched: float,
               h_strike: float, timeout: float | None, before_phase):
    """Each phase in one solve at its step, but in the phases at the fine step (``h_watched``:
    the impact phase) every contact of an arm with its stop redone at ``h_strike``
    (:mod:`multibody.strike_watch`).

    A :class:`multibody.strike_watch.StrikeWatch` stops the solve at the first step onto or
    off a stop; the rows up to the window's start (the latest kept grid state at least
    :data:`multibody.strike_watch.STRIKE_MARGIN_STEPS` steps before it) are kept, that state
    restored, and the window run at ``h_strike`` with the phase's sample grid (every step of
    the phase where it samples every step) until a
    :class:`multibody.strike_watch.ContactWatch` ends it, every arm settled off its stop for
    :data:`multibody.strike_watch.STRIKE_SETTLE_S`; the phase goes on from there, watched.

    Returns
    -------
    tuple
        (status or None, message, stats, wall [s], the :class:`_Record`, the windows
        (start, end) [s]).
    """
    mbs, sensors = model.mbs, ss.solution.sensors
    sd, initial = mbs.systemData, exu.ConfigurationType.Initial
    where = hinge_coordinates(mbs, model.frames)
    block = model.system.block_angle
    record, windows = _Record(mbs), []
    totals = {"steps": 0, "rejected_steps": 0, "newton_iterations": 0, "jacobians": 0,
              "strike_steps": 0}
    status, message, wall = None, "", 0.0

    def run(t0, t1, h, stop=None):
        nonlocal wall
        left = None if timeout is None else max(timeout - wall, 1e-9)
        result = run_piece(mbs, ss, t0, t1, h, left, stop)
        wall += result[3]
        for key, value in result[2].items():
            totals[key] += value
        return result[:2]

    for k, (t0, t1, h) in enumerate(phases):
        if k > 0:
            before_phase(t0)
        grid = periods[t0] if periods[t0] > 0.0 else h
        t = t0
        while status is None and t < t1 - 0.5 * h:
            sensors.writePeriod = periods[t0]
            margin = STRIKE_MARGIN_STEPS * h
            # Only the fine phases (the impact phase) are watched: after it the arms rest on
            # their stops or swing clear of them, at the coarse step.
            watch = (StrikeWatch(mbs, where, block, t, h, grid, keep_s=margin)
                     if h <= h_watched else None)
            status, message = run(t, t1, h, watch)
            if status is not None or watch is None or watch.crossing is None:
                record.add()
                t = t1
                continue
            w0, w1 = strike_window(*watch.crossing, [s for s, _ in watch.states], grid, t, t1,
                                   margin)
            record.add(until=w0 + 0.5 * h)
            sd.SetSystemState(dict(watch.states)[w0], configuration=initial)
            sensors.writePeriod = grid
            steps_before = totals["steps"]
            contact = ContactWatch(mbs, where, block, w0, h_strike, grid, w1, STRIKE_SETTLE_S)
            status, message = run(w0, t1, h_strike, contact)
            t = t1 if contact.end is None else contact.end
            windows.append((w0, t))
            totals["strike_steps"] += totals["steps"] - steps_before
            record.add()
        if status is not None:
            break
    return status, message, totals, wall, record, windows


def solve_span_frame(system: SpanFrameSystem, method: str = "GeneralizedAlpha", *,
                     step: float | None = None, fine_step: float | None = None,
                     strike_step: float | None = None, t_end: float = 60.0,
                     timeout: float | None = None, uf: str = "symbolic",
                     options: Mapping[str, Any] | None = None) -> Trajectory:
    """Integrate the Exudyn span with frames from its release.

    Parameters
    ----------
    system : SpanFrameSystem
    method : {"GeneralizedAlpha", "TrapezoidalIndex2"}
    step, fine_step : float, optional
        Steps after and inside the impact phase (:data:`reference.frame_system.IMPACT_PHASE_S`)
        [s]; defaults the lumped frame's (:data:`multibody.frame_solve.DEFAULT_STEP`,
        ``DEFAULT_FINE_STEP``).
    strike_step : float, optional
        Step of the strike windows, the few steps around an arm meeting or leaving its stop
        (:func:`_integrate`) [s] (default :data:`DEFAULT_STRIKE_STEP`); at most ``fine_step``,
        which it must divide into a whole number of steps (the windows keep the sample grid).
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit [s].
    uf : {"symbolic", "python"}
    options : mapping, optional
        Exudyn timeIntegration settings by dotted path.

    Returns
    -------
    Trajectory
        The span's layout (module docstring); extras ``hinge_rotation_deg``,
        ``hinge_torque_Nm`` (n_t, S n), ``frame_rotation_deg`` (n_t, S), the span's link and
        support histories, ``final_ode2`` for the static solve after the run and
        ``strike_windows_s`` (k, 2), the strike windows' (start, end) [s]; ``stats`` also
        ``strike_windows`` (k) and ``strike_steps`` (the steps taken in them).
    """
    check_choice("multibody method in the frame model", method, JOINT_METHODS, error=MethodError)
    uf = check_choice("uf", uf, USER_FUNCTIONS, error=MethodError)
    t_end = check_positive("t_end", t_end, unit="s", error=MethodError)
    h = check_positive("step", DEFAULT_STEP if step is None else step, unit="s", error=MethodError)
    h_fine = check_positive("fine_step", DEFAULT_FINE_STEP if fine_step is None else fine_step,
                            unit="s", error=MethodError)
    h_strike = check_strike_step(DEFAULT_STRIKE_STEP if strike_step is None else strike_step,
                                 h_fine)
    if timeout is not None:
        timeout = check_positive("timeout", timeout, unit="s", error=MethodError)
    options = dict(options or {})
    started = time.perf_counter()
    start = iced_state(system, uf)
    model = build_span_frame(system, uf=uf)
    _start_from(model, start)
    build_s = time.perf_counter() - started
    ss = span_dynamic_settings(method, "fixed", float("nan"), float("nan"), {},
                               NEWTON_TOLERANCE_N)
    # Full Newton, as the lumped frame's (multibody.frame_solve): a Jacobian per step keeps
    # the joints' Lagrange multipliers, the clamp forces, clean.
    ss.timeIntegration.newton.useModifiedNewton = False
    apply_options(ss.timeIntegration, options)
    phases, periods = _phases(system, t_end, h_fine, h)

    def before_phase(t: float) -> None:
        model.chains.set_node_values(*system.chains.node_values_at(t))
    status, message, stats, wall, record, windows = _integrate(
        model, ss, phases, periods, h_fine, h_strike, timeout, before_phase)
    read = record.read
    times, coords, vels, _, extras = sensor_histories(model.chains, read)
    forces, frame_extras = _frame_histories(model, len(times), read)
    extras.update(frame_extras)
    extras["final_ode2"] = np.asarray(model.mbs.systemData.GetODE2Coordinates(), dtype=float)
    extras["strike_windows_s"] = np.array(windows, dtype=float).reshape(-1, 2)
    status, message = final_status(status, message, times, coords, forces, t_end,
                                   "clamp force")
    settings: dict[str, Any] = {"uf": uf, "t_end": t_end, "step": h, "fine_step": h_fine,
                                "strike_step": h_strike,
                                "impact_phase_end": min(IMPACT_PHASE_S, t_end)}
    if options:
        settings["options"] = options
    if timeout is not None:
        settings["timeout"] = timeout
    strikes = {"strike_windows": len(windows), "strike_steps": stats.pop("strike_steps")}
    stats = {**solver_stats(**stats), **strikes, "build_s": build_s, "samples": int(len(times))}
    return Trajectory(engine="multibody", method=method, settings=settings, times=times,
                      coordinates=coords, velocities=vels, member_forces=forces, status=status,
                      message=message, stats=stats, wall_time_s=wall, extras=extras)


RELAXATION_PHASES = ((20.0, 0.05), (100.0, 1.0), (1000.0, 10.0))
"""(duration [s], step [s]) of the dynamic relaxation that finds the static state after a run
when Exudyn's static solver does not (:func:`static_span_frame`): the last phase empties the
slowest swing (twin 60 mm, 85° from rest, still moved at 1.2e-7 m/s after the first two)."""
RELAXED_VELOCITY = 1e-6
"""Largest |velocity| of an accepted relaxed state [m/s, rad/s].  The slowest swing of a span
(~0.1 Hz, 0.6 rad/s) moving at 1e-6 m/s is at most ~2e-6 m from its rest: three orders below
the engine bar's 1e-3 m and 0.05°.  (1e-8 refused twin 30 mm after 1120 s of relaxation at
5.2e-8 m/s: Newton's force tolerance leaves a residual drift at that level.)"""


def _relax(model: SpanFrameModel) -> None:
    """Bring the model to rest with GeneralizedAlpha at full numerical damping (rho_inf = 0) and
    long steps: each step is a Newton solve on the stiffness plus a mass term M/(beta h^2),
    which keeps it well posed where the static Newton diverges, and the damping empties every
    mode; the rest state is the static one."""
    ss = span_dynamic_settings("GeneralizedAlpha", "fixed", float("nan"), float("nan"), {},
                               NEWTON_TOLERANCE_N)
    ss.timeIntegration.generalizedAlpha.spectralRadius = 0.0
    ss.solution.sensors.active = False
    ti = ss.timeIntegration
    start = 0.0
    with quiet():
        for duration, step in RELAXATION_PHASES:
            ti.startTime, ti.endTime = start, start + duration
            ti.numberOfSteps = int(round(duration / step))
            model.mbs.SolveDynamic(ss, updateInitialValues=True)
            start += duration
    fastest = float(np.max(np.abs(model.mbs.systemData.GetODE2Coordinates_t())))
    if not fastest <= RELAXED_VELOCITY:
        raise StaticSolveError(f"dynamic relaxation did not come to rest: |velocity| {fastest:.3g} "
                               f"> {RELAXED_VELOCITY:g}")


def static_span_frame(system: SpanFrameSystem, trajectory: Trajectory, *,
                      uf: str = "symbolic") -> StaticResult:
    """The static equilibrium after the run (§8) by Exudyn, from the run's end state.

    Exudyn's static solver first; where its Newton diverges (twin 30 mm after 10 s: the residual
    falls from 563 N to 0.035 N in one step and then grows 2.2 times a step, with full or
    modified Newton, load steps, the ODE2 stabiliser or a system-wide numerical Jacobian), a
    dynamic relaxation by Exudyn's own GeneralizedAlpha (:func:`_relax`), accepted when every
    velocity is below :data:`RELAXED_VELOCITY`.

    Returns
    -------
    StaticResult
        ``coordinates``: the chains' node displacements (3n(N-1),) [m]; ``forces``: the clamp
        joints' force magnitudes there (S n,) [N].
    """
    model = build_span_frame(system, uf=uf)
    chains = system.chains
    model.chains.set_node_values(chains.mass, chains.weight, chains.dashpot, chains.drag)
    end = np.asarray(trajectory.extras["final_ode2"], dtype=float)
    _start_from(model, end)
    try:
        _solve_static(model)
    except StaticSolveError:
        _start_from(model, end)
        try:
            _relax(model)
        except (StaticSolveError, exu.SolverError) as exc:
            return StaticResult(None, None, f"Exudyn's static solver and a dynamic relaxation "
                                            f"failed: {exc}")
    q = model.chains.current_coordinates()
    forces = np.array([np.linalg.norm(np.ravel(model.mbs.GetObjectOutput(
        j, exu.OutputVariableType.Force))[:2]) for spacer in model.frames
        for j in spacer.clamp_joints])
    if not np.all(np.isfinite(q)):
        return StaticResult(None, None, "Exudyn's static solver returned a non-finite state")
    return StaticResult(q, forces, "converged")
