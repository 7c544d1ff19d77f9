"""Time integration and statics of the Exudyn span chain (docs/model.md §13).

:func:`solve_span` builds the chain (:mod:`multibody.span_build`), runs ``mbs.SolveDynamic``
silently from the iced statics (at rest; the shedding chain carries its bare weight from t = 0)
and turns the stored sensor data into a :class:`reference.result.Trajectory` in the span
contract's layout: ``q`` = displacement of every free node from its iced static position,
chain by chain, node by node, (x, y, z) per node, z down.  Member forces, link tensions and
support reactions are the Exudyn connectors' own outputs (``ForceLocal``, ``Force``).

Sampling.  Sensors sample at step ends only, and the impact reaches the spacer within the
first tenths of a second, so adaptive runs take two phases: the first :data:`FINE_WINDOW_S`
at a maximum step of :data:`FINE_MAX_STEP`, then up to :data:`MAX_STEP` (continued with
``updateInitialValues=True``, ``startTime`` set, sensor data appended; the phase boundary,
recorded twice, is kept once).  After it the axial link modes (~100-150 Hz at N = 20) hold
an explicit step at its stability limit, ~2.5e-3 s (quad 30 mm, N = 20: 7941 steps in 20 s).

Cost (quad 30 mm, N = 20, 20 s, ``benchmarks/bench_span.py``): ~3 s on the 2-vCPU test VM, of
which ~84 % is Exudyn's right-hand side (~32 us per evaluation: node dampers 13 us, of that
their user functions 7 us; links 11 us; bodies and loads 5.5 us; members 1 us) and ~13 % the
sensors; the Exudyn build, the histories and the static solve take < 0.2 s together.

Speed settings (EXUDYN.md §9): the mass matrix is inverted per body (it is diagonal: no
global factorisation), no end-of-step accelerations (no output uses them), and the sparse
linear solver.

Failure is data: a non-finite or runaway state gives :attr:`Status.DIVERGED`, an
``exu.SolverError`` gives :attr:`Status.SOLVER_STOPPED` with Exudyn's reason, the wall-clock
limit gives :attr:`Status.TIMEOUT`; the histories up to the stop are returned.  The phases run
in the lumped formulation's loop (:func:`multibody.solve.run_phases`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import replace
from typing import Any, Mapping

import numpy as np
import exudyn as exu

from reference.common import check_positive
from reference.result import MethodError, Trajectory
from reference.sampling import IMPACT_WINDOW_S

from multibody.methods import METHODS
from multibody.solve import final_status, positive_setting, run_phases
from multibody.span_build import SpanModel, build_span, from_exudyn
from multibody.statics import ode2_residual

FINE_WINDOW_S = IMPACT_WINDOW_S
"""End of the fine first phase [s] (docs/model.md §13 numerics: the impact window)."""
FINE_MAX_STEP = 2e-4
"""Maximum step in the fine phase [s] (docs/model.md §13: ~2e-4 s for the first 0.2 s)."""
MAX_STEP = 0.01
"""Maximum step of adaptive methods after the fine phase [s]."""
DEFAULT_METHOD = "DOPRI5"
DEFAULT_RTOL = 1e-7
DEFAULT_ATOL = 1e-7
"""Default tolerances of the adaptive methods, chosen by measurement (quad 30 mm, DOPRI5,
against rtol = atol = 1e-10).  N = 10, 5 s: max rotation within 1.4e-4 deg, peak member force
within 8e-6 (1e-6: 1e-4, 1e-5: 5e-4).  N = 20, 20 s: 6e-6 deg and 7e-6, in 7941 steps against
10 931.  After the impact window the step is held by the stability of the axial link modes,
not by the tolerance, so a looser one saves little: 1e-6 took as many steps."""
DEFAULT_STEP = 2e-4
"""Step of fixed-step methods [s] when none is given."""
STEP_SIZE_SAFETY = 0.8
STEP_SIZE_MAX_INCREASE = 1.2
"""Step-size controller of the adaptive methods (Exudyn's defaults 0.9 and 2.0).  After the
impact window the step sits at the stability limit of the axial link modes, where a controller
that may double the step keeps overshooting it: quad 30 mm, N = 20, 20 s, DOPRI5 1e-7 rejected
2161 of 10 037 steps with the defaults and 77 of 8019 with these (same results to 1e-8 m)."""

NEWTON_RELATIVE_OFF = 1e-14
"""Exudyn's relative Newton tolerance when ``newton_tol`` is given: small enough that the
absolute one in newtons decides."""

STATIC_FORCE_TOLERANCE = 1e-3
"""Accepted max |net force| on any node of a static solution [N] (docs/model.md §13: link
stiffnesses are ~1e7 N/m at coordinates of ~100 m, so 1e-10 is below round-off)."""


class StaticSolveError(RuntimeError):
    """Exudyn's static solver did not reach :data:`STATIC_FORCE_TOLERANCE` (with its reason)."""


def _phases(kind: str, t_end: float, step: float,
            releases: tuple[float, ...] = (), late_step: float | None = None
            ) -> list[tuple[float, float, float]]:
    """``(start, end, step)`` per SolveDynamic call; ``step`` is the maximum step if adaptive.

    A fixed-step run with ``late_step`` takes ``step`` through the impact window
    (:data:`FINE_WINDOW_S`) and ``late_step`` after it.  ``releases`` (docs/model.md §16, times
    in (0, t_end)) split the phases further: no step crosses a release, each release starts a
    new SolveDynamic call.
    """
    if kind == "fixed" and late_step is not None and t_end > FINE_WINDOW_S:
        phases = [(0.0, FINE_WINDOW_S, step), (FINE_WINDOW_S, t_end, late_step)]
    elif kind == "fixed":
        phases = [(0.0, t_end, step)]
    elif t_end <= FINE_WINDOW_S:
        phases = [(0.0, t_end, FINE_MAX_STEP)]
    else:
        phases = [(0.0, FINE_WINDOW_S, FINE_MAX_STEP), (FINE_WINDOW_S, t_end, MAX_STEP)]
    for t in releases:
        k = next((k for k, (t0, t1, _) in enumerate(phases) if t0 < t < t1), None)
        if k is None:  # already a phase boundary
            continue
        t0, t1, h = phases[k]
        phases[k:k + 1] = [(t0, t, h), (t, t1, h)]
    return phases


def _common_settings(ss: exu.SimulationSettings) -> None:
    ss.solution.file.write = False          # otherwise solution/coordinatesSolution.txt in CWD
    ss.show.globalTimers = False
    # Hundreds of coordinates coupled only along the chains: a sparse factorisation (static
    # solve, implicit methods); with the dense default SolveStatic failed at N = 40.
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse


def span_dynamic_settings(method: str, kind: str, rtol: float, atol: float,
                      options: Mapping[str, Any],
                      newton_tol: float | None = None) -> exu.SimulationSettings:
    ss = exu.SimulationSettings()
    _common_settings(ss)
    ss.solution.sensors.writePeriod = 0.0   # every step: the impact lasts milliseconds
    ti = ss.timeIntegration
    ti.verboseMode = 0
    ti.solverType = getattr(exu.DynamicSolverType, method)
    # Explicit solvers: the mass matrix is diagonal (point masses), inverted body by body;
    # the end-of-step accelerations would cost one more right-hand side per step, unused.
    ti.explicit.computeMassMatrixInversePerBody = True
    ti.explicit.computeEndOfStepAccelerations = False
    if kind == "adaptive":
        ti.automaticStepSize = True
        ti.relativeTolerance = rtol
        ti.absoluteTolerance = atol
        ti.stepSizeSafety = STEP_SIZE_SAFETY
        ti.stepSizeMaxIncrease = STEP_SIZE_MAX_INCREASE
    if newton_tol is not None:
        # A residual in newtons: Exudyn's default 1e-10 lies below the round-off of link
        # forces of ~1e4 N, so Newton never meets it and crawls on numerical Jacobians
        # (EXUDYN.md §10).  The relative test is turned off so that this one decides.
        ti.newton.absoluteTolerance = newton_tol
        ti.newton.relativeTolerance = NEWTON_RELATIVE_OFF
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
    return ss


def sensor_histories(model: SpanModel, stored=None):
    """Sensor data -> times, q, v, member forces, extras (boundary duplicates removed).

    ``stored(sensor)`` gives a sensor's data (default Exudyn's stored data of the last solve):
    a run pieced together from several solves passes its own joined record.
    """
    read = stored if stored is not None else model.mbs.GetSensorStoredData

    def data(sensors: np.ndarray) -> list[np.ndarray]:
        return [np.asarray(read(s)) for s in sensors.reshape(-1)]
    disp = data(model.displacement_sensors)
    vel = data(model.velocity_sensors)
    member = data(model.member_sensors)
    link = data(model.link_sensors)
    support = data(model.support_sensors)
    rows = min(len(a) for a in disp + vel + member + link + support)
    times = disp[0][:rows, 0] if rows else np.zeros(0)
    # A continued solve records its start time again: keep strictly increasing times only.
    keep = np.concatenate([[True], np.diff(times) > 0.0]) if rows else np.zeros(0, bool)

    def vectors(data):                       # (n_t, items, 3), project frame
        return from_exudyn(np.stack([a[:rows, 1:4] for a in data], axis=1))[keep]

    def scalars(data):                       # (n_t, items)
        return np.column_stack([a[:rows, 1] for a in data])[keep] if data else \
            np.zeros((int(keep.sum()), 0))

    n_t, dof = int(keep.sum()), 3 * model.nodes.size
    coords = vectors(disp).reshape(n_t, dof)
    vels = vectors(vel).reshape(n_t, dof)
    forces = scalars(member)                 # station-major: members is (stations, m)
    link_forces = scalars(link)
    extras = {"max_link_tension_N": link_forces.max(axis=1),
              "min_link_tension_N": link_forces.min(axis=1),
              "support_reactions_N": vectors(support).reshape(n_t, model.system.n, -1, 3)}
    return times[keep], coords, vels, forces, extras


def solve_span(system, method: str = DEFAULT_METHOD, *, rtol: float | None = None,
               atol: float | None = None, step: float | None = None, t_end: float = 60.0,
               timeout: float | None = None, uf: str = "symbolic",
               options: Mapping[str, Any] | None = None, newton_tol: float | None = None,
               late_step: float | None = None) -> Trajectory:
    """Integrate the Exudyn span chain from the iced statics after shedding.

    Parameters
    ----------
    system : SpanSystem
        From :func:`reference.span_system.build_span`.
    method : str
        One of :data:`multibody.solve.METHODS` (Exudyn's spellings).
    rtol, atol : float, optional
        Tolerances of an adaptive method (default :data:`DEFAULT_RTOL`, :data:`DEFAULT_ATOL`);
        ignored (with a warning) by fixed-step methods.
    step : float, optional
        Step of a fixed-step method [s] (default :data:`DEFAULT_STEP`); ignored (with a
        warning) by adaptive methods.
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit of the integration [s]; hitting it gives ``Status.TIMEOUT``.
    uf : {"symbolic", "python"}
        User-function mode of :func:`multibody.span_build.build_span`.
    options : mapping, optional
        Extra Exudyn settings below ``timeIntegration`` by dotted path.
    newton_tol : float, optional
        Implicit methods: Newton's absolute residual tolerance [N] (Exudyn's default otherwise,
        1e-10, which the chain's forces cannot meet); ignored (with a warning) by explicit ones.
    late_step : float, optional
        Fixed-step methods: the step after the impact window :data:`FINE_WINDOW_S` [s]
        (``step`` throughout otherwise); an implicit method is not held to the axial modes'
        stability limit there.  Ignored (with a warning) by adaptive methods.

    Returns
    -------
    Trajectory
        ``engine="multibody"``; ``coordinates``/``velocities`` (n_t, 3n(N-1)) in the span
        layout, ``member_forces`` (n_t, n_stations * m) station-major, ``extras`` with
        ``"max_link_tension_N"``, ``"min_link_tension_N"`` (n_t,) and
        ``"support_reactions_N"`` (n_t, n, 2 + S-1, 3) [N] (dead ends, then strings);
        on failure the histories up to where it stopped.

    Raises
    ------
    MethodError
        Unknown method or invalid option (a solver failure is a status, not an exception).
    """
    if method not in METHODS:
        raise MethodError(f"method = {method!r}: unknown multibody method; valid: "
                          f"{', '.join(METHODS)}")
    kind = METHODS[method].kind
    t_end = positive_setting("t_end", t_end, 60.0)
    if timeout is not None:
        timeout = check_positive("timeout", timeout, unit="s", error=MethodError)
    options = dict(options or {})
    if newton_tol is not None:
        if METHODS[method].implicit:
            newton_tol = positive_setting("newton_tol", newton_tol, 0.0)
        else:
            warnings.warn(f"{method} is explicit: newton_tol is ignored", stacklevel=2)
            newton_tol = None
    if kind == "fixed":
        if rtol is not None or atol is not None:
            warnings.warn(f"{method} is a fixed-step method: rtol/atol are ignored", stacklevel=2)
        h = positive_setting("step", step, DEFAULT_STEP)
        rtol_v = atol_v = float("nan")
        settings: dict[str, Any] = {"uf": uf, "t_end": t_end, "step": h}
        if late_step is not None:
            settings["late_step"] = late_step = positive_setting("late_step", late_step, h)
            settings["fine_window"] = FINE_WINDOW_S
    else:
        if step is not None or late_step is not None:
            warnings.warn(f"{method} is adaptive: step and late_step are ignored (use "
                          f"rtol/atol)", stacklevel=2)
            late_step = None
        rtol_v = positive_setting("rtol", rtol, DEFAULT_RTOL)
        atol_v = positive_setting("atol", atol, DEFAULT_ATOL)
        h = MAX_STEP
        settings = {"uf": uf, "t_end": t_end, "rtol": rtol_v, "atol": atol_v,
                    "max_step": MAX_STEP, "fine_window": FINE_WINDOW_S,
                    "fine_max_step": FINE_MAX_STEP, "step_size_safety": STEP_SIZE_SAFETY,
                    "step_size_max_increase": STEP_SIZE_MAX_INCREASE}
    if options:
        settings["options"] = options
    if newton_tol is not None:
        settings["newton_tol"] = newton_tol
    if timeout is not None:
        settings["timeout"] = timeout

    releases = system.release_instants(t_end)
    if releases:
        settings["release_instants"] = len(releases)
    started = time.perf_counter()
    # docs/model.md §16: built with the node values of t = 0; each release changes them
    # between two SolveDynamic calls (the phases end at every release).
    model = build_span(system.at(0.0), uf=uf)
    built = time.perf_counter()
    ss = span_dynamic_settings(method, kind, rtol_v, atol_v, options, newton_tol)
    status, message, stats, _ = run_phases(
        model, ss, _phases(kind, t_end, h, releases, late_step), timeout,
        guard=kind == "adaptive",
        before_phase=lambda t: model.set_node_values(*system.node_values_at(t)))
    integrated = time.perf_counter()
    times, coords, vels, forces, extras = sensor_histories(model)
    stats.update(build_s=built - started, integrate_s=integrated - built,
                 histories_s=time.perf_counter() - integrated, samples=int(len(times)))

    status, message = final_status(status, message, times, coords, forces, t_end)
    return Trajectory(engine="multibody", method=method, settings=settings, times=times,
                      coordinates=coords, velocities=vels, member_forces=forces, status=status,
                      message=message, stats=stats, wall_time_s=time.perf_counter() - started,
                      extras=extras)


# --------------------------------------------------------------------------------------------
# Statics
# --------------------------------------------------------------------------------------------

def span_static_settings() -> exu.SimulationSettings:
    ss = exu.SimulationSettings()
    _common_settings(ss)
    ss.solution.sensors.active = False      # no time history in a static solve
    st = ss.staticSolver
    st.verboseMode = 0                      # the static solver's default is 1 (prints)
    st.numberOfLoadSteps = 1                # full load at once: started near the equilibrium
    st.newton.relativeTolerance = 1e-12     # so that the absolute force tolerance decides
    st.newton.absoluteTolerance = STATIC_FORCE_TOLERANCE
    st.newton.maxIterations = 50
    return ss


def static_residual(model: SpanModel) -> np.ndarray:
    """Net force on every node at the model's initial state [N], project order of q.

    Exudyn's own ODE2 right-hand side (connector forces + loads), z down; zero at an
    equilibrium (with zero initial velocities).
    """
    rhs = ode2_residual(model, span_static_settings())
    slots = (model.ode2_index[..., None] + np.arange(3)).reshape(-1)
    return from_exudyn(rhs[slots].reshape(-1, 3)).reshape(-1)


def _member_forces_now(model: SpanModel) -> np.ndarray:
    out = exu.OutputVariableType.ForceLocal
    return np.array([float(model.mbs.GetObjectOutput(o, out)) for o in model.members.reshape(-1)])


def _slack_links(model: SpanModel) -> int:
    """Links whose current length is not above l_0 (Exudyn's own ``Distance`` output)."""
    out, l0 = exu.OutputVariableType.Distance, model.system.link_length
    return sum(float(model.mbs.GetObjectOutput(o, out)) <= l0 for o in model.links.reshape(-1))


def static_span(system, q_start: np.ndarray, *, uf: str = "symbolic"
                ) -> tuple[np.ndarray, np.ndarray]:
    """Static equilibrium of the chain after shedding, by Exudyn's ``SolveStatic``.

    Parameters
    ----------
    system : SpanSystem
    q_start : numpy.ndarray, shape (3n(N-1),)
        Start of Newton's iteration (e.g. the end of a run) [m], span layout.
    uf : {"symbolic", "python"}

    Returns
    -------
    q : numpy.ndarray, shape (3n(N-1),)
        The equilibrium [m].
    member_forces : numpy.ndarray, shape (n_stations * m,)
        Member forces there, station-major [N], from the connectors' ``ForceLocal``.

    Raises
    ------
    StaticSolveError
        If Exudyn's Newton fails or its result's max |net force| exceeds
        :data:`STATIC_FORCE_TOLERANCE`.
    ValueError
        If ``q_start`` has the wrong shape or is not finite.
    """
    q_start = np.asarray(q_start, dtype=float)
    dof = 3 * system.n * (system.segments - 1)
    if q_start.shape != (dof,):
        raise ValueError(f"q_start has shape {q_start.shape}: must be ({dof},)")
    if not np.all(np.isfinite(q_start)):
        raise ValueError("q_start must be finite")
    # A hanging chain at rest has every link taut, where the two link laws agree (docs/model.md
    # §16): Newton runs on the smooth linear law, and a slack link at the result is an error.
    model = build_span(replace(system, tension_only=False), uf=uf)
    # After Assemble (done by build_span): Assemble would re-read the nodes' initial values.
    # Zero velocities: SolveStatic evaluates the damping terms with the stored ones.
    model.set_initial_state(q_start, np.zeros(dof))
    print_old = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        model.mbs.SolveStatic(span_static_settings())
    except exu.SolverError as exc:
        solver = model.mbs.sys.get("staticSolver")
        reason = solver.GetErrorString().strip() if solver is not None else ""
        raise StaticSolveError(f"Exudyn SolveStatic failed: {reason or exc}") from None
    finally:
        exu.config.printToConsole = print_old
    q = model.current_coordinates()
    forces = _member_forces_now(model)
    model.set_initial_state(q, np.zeros(dof))
    worst = float(np.max(np.abs(static_residual(model))))
    slack = _slack_links(model)
    if system.tension_only and slack:
        raise StaticSolveError(f"SolveStatic result has {slack} slack links: not an "
                               f"equilibrium of tension-only links")
    if not worst <= STATIC_FORCE_TOLERANCE:
        raise StaticSolveError(f"SolveStatic result has max |net force| {worst:.3g} N "
                               f"> {STATIC_FORCE_TOLERANCE:g} N")
    return q, forces
