"""Solving the reference ODE with scipy's integrators.

LSODA, the default, runs through ``scipy.integrate.odeint`` (:mod:`reference.odeint_run`):
ODEPACK's loop in Fortran, about twice as fast as driving it from Python was.  The other methods
(RK45, DOP853, Radau, BDF) are stepped here with scipy's own ``OdeSolver.step`` (as in
``solve_ivp``).  Either way a wall-clock limit, a blow-up check and solver statistics sit in
one place, and output is sampled on a fine grid during the impact and a coarser one after
(:mod:`reference.sampling`): from each step's dense interpolant, or by ODEPACK's own.
The largest member force is then located between samples (a bounded scalar maximisation
on the dense output, or on a cubic Hermite of the samples for odeint) and inserted as an
extra sample, so no peak is lost between output samples.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.integrate import BDF, DOP853, RK45, OdeSolution, Radau
from scipy.optimize import minimize_scalar

from reference import fixed_step
from reference.lumping import LumpedSystem
from reference.ode import Equations, jacobian, member_forces, rhs
from reference.common import check_choice, check_positive, runaway_reason
from reference.result import MethodError, MethodInfo, Setting, Status, Trajectory, solver_stats
from reference.odeint_run import HermiteDense, integrate_lsoda
from reference.sampling import sample_times

METHODS: dict[str, MethodInfo] = {
    "RK45": MethodInfo("adaptive", implicit=False),
    "DOP853": MethodInfo("adaptive", implicit=False),
    "Radau": MethodInfo("adaptive", implicit=True),
    "BDF": MethodInfo("adaptive", implicit=True),
    "LSODA": MethodInfo("adaptive", implicit=True),
    **{name: MethodInfo("fixed", implicit=False) for name in fixed_step.FIXED_STEP_METHODS},
}
"""Reference integrators: scipy's by their scipy names, then the fixed-step ones of
:mod:`reference.fixed_step` (these take ``step`` instead of tolerances)."""

_SCIPY_SOLVERS = {"RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF}
"""The methods driven step by step through scipy's ``OdeSolver`` interface."""

ODEINT_METHOD = "LSODA"
"""Run through ``scipy.integrate.odeint`` (:mod:`reference.odeint_run`): the same ODEPACK
LSODA as scipy's ``LSODA`` class, with its loop in Fortran: the default run (quad 40 mm, 60 s)
took 0.063-0.078 s against 0.135-0.175 s for the former Python step loop over that class, and
0.093 s through ``solve_ivp`` (``benchmarks/bench_lsoda.py``)."""

JACOBIANS = ("analytic", "fd")
"""Jacobians of the implicit methods: the analytic one, or scipy's finite differences."""

SETTINGS = (
    Setting("rtol", float, "relative tolerance (adaptive methods)"),
    Setting("atol", float, "absolute tolerance [m, m/s]"),
    Setting("step", float, "fixed step size [s] (fixed-step methods)"),
    Setting("t_end", float, "end time [s]"),
    Setting("timeout", float, "wall-clock limit per run [s]"),
    Setting("max_step", float, "largest step of an adaptive method [s]"),
    Setting("jac", str, "reference implicit Jacobian", JACOBIANS, implicit_only=True),
)
"""The keywords :func:`solve` accepts besides the method: the reference engine's settings."""

DEFAULT_METHOD = "LSODA"
DEFAULT_RTOL = 1e-7
DEFAULT_ATOL = 1e-9
"""Reference-grade default: converged to 0.01 deg / 0.1 % against a 10x tighter run (tests)."""


def check_method(method: str, jac: str = "analytic") -> MethodInfo:
    """Return the method's info, or raise MethodError naming the valid choices."""
    check_choice("reference method", method, tuple(METHODS), error=MethodError)
    check_choice("jac", jac, JACOBIANS, error=MethodError)
    return METHODS[method]


def solve(system: LumpedSystem, method: str = DEFAULT_METHOD, *, rtol: float | None = None,
          atol: float | None = None, t_end: float = 60.0, jac: str = "analytic",
          max_step: float = np.inf, timeout: float | None = None,
          step: float | None = None) -> Trajectory:
    """Integrate the reference ODE from the ice-shedding state (docs/model.md §7).

    Parameters
    ----------
    system : LumpedSystem
    method : {"RK45", "DOP853", "Radau", "BDF", "LSODA"}
        scipy integrator.
    rtol, atol : float, optional
        Relative and absolute tolerances (atol in m and m/s); default :data:`DEFAULT_RTOL`,
        :data:`DEFAULT_ATOL`.  Ignored, with a warning, by the fixed-step methods.
    t_end : float
        End time [s].
    jac : {"analytic", "fd"}
        Jacobian for the implicit methods: the analytic one, or scipy's finite differences.
    max_step : float
        Largest step [s].
    timeout : float, optional
        Wall-clock limit [s]; the run then ends with ``Status.TIMEOUT``.
    step : float, optional
        Step size of a fixed-step method [s] (:func:`reference.fixed_step.solve`); an error
        for the adaptive ones.  Fixed-step methods ignore the tolerances and ``max_step``.

    Returns
    -------
    Trajectory
        ``status`` says how it ended; histories up to the last completed step.
    """
    info = check_method(method, jac)
    if info.fixed_step:
        if rtol is not None or atol is not None:
            warnings.warn(f"{method} is a fixed-step method: rtol/atol are ignored", stacklevel=2)
        return fixed_step.solve(system, method, step=step, t_end=t_end, timeout=timeout)
    rtol = DEFAULT_RTOL if rtol is None else rtol
    atol = DEFAULT_ATOL if atol is None else atol
    if step is not None:
        raise MethodError(f"step = {step!r}: only for the fixed-step methods "
                          f"{', '.join(fixed_step.FIXED_STEP_METHODS)}; {method} is adaptive "
                          "(use rtol/atol)")
    t_end = check_positive("t_end", t_end, unit="s", error=MethodError)
    rtol = check_positive("rtol", rtol, error=MethodError)
    atol = check_positive("atol", atol, error=MethodError)
    eq = Equations(system)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        return rhs(t, y, eq)

    jac_fn = (lambda t, y: jacobian(t, y, eq)) if info.implicit and jac == "analytic" else None
    y0 = np.concatenate([system.q0, system.v0])
    grid = sample_times(t_end)
    n2 = system.n_dof
    times, y, dense, status, message, stats, wall = integrate_adaptive(
        method, f, jac_fn, y0, grid, rtol=rtol, atol=atol, max_step=max_step, timeout=timeout,
        n_dof=n2)
    times, y, forces, status, message = finish_history(
        times, y, dense, n2, lambda q, v: member_forces(eq, q, v), status, message)
    coords, vels = y[:, :n2], y[:, n2:]
    settings = {"rtol": rtol, "atol": atol, "t_end": t_end, "jacobian": jac if info.implicit else None,
                "max_step": None if np.isinf(max_step) else max_step}
    return Trajectory(
        engine="reference", method=method, settings=settings, times=times, coordinates=coords,
        velocities=vels, member_forces=forces, status=status, message=message, stats=stats,
        wall_time_s=wall,
    )


def integrate_adaptive(method: str, f, jac_fn, y0: np.ndarray, grid: np.ndarray, *,
                       rtol: float, atol: float, max_step: float, timeout: float | None,
                       n_dof: int):
    """One adaptive run of any formulation: LSODA through ``odeint``, the others stepped by
    :func:`step_loop`; ``jac_fn`` None means the integrator's own finite differences.

    Returns
    -------
    tuple
        (times [s], states, dense output, status, message, solver statistics, wall time [s]).
    """
    if method == ODEINT_METHOD:
        run = integrate_lsoda(f, jac_fn, y0, grid, rtol=rtol, atol=atol, max_step=max_step,
                              timeout=timeout)
        # ODEPACK counts no rejections, LU decompositions or Newton iterations for odeint.
        stats = solver_stats(steps=run.steps, rhs_calls=run.rhs_calls, jacobians=run.jacobians)
        return (run.times, run.states, HermiteDense(run.times, run.states, f), run.status,
                run.message, stats, run.wall_time_s)
    return step_loop(_SCIPY_SOLVERS[method], method, f, y0, grid, rtol=rtol, atol=atol,
                     max_step=max_step, timeout=timeout, n_dof=n_dof,
                     options={} if jac_fn is None else {"jac": jac_fn})


def step_loop(solver_class: type, label: str, f, y0: np.ndarray, grid: np.ndarray, *,
              rtol: float, atol: float, max_step: float, timeout: float | None, n_dof: int,
              options: dict):
    """Drive one of scipy's ``OdeSolver`` classes step by step over ``grid``.

    The loop of every formulation's stepped runs (lumped here, span in
    :mod:`reference.span_solve`): the wall-clock limit, the runaway stop at once (left alone,
    a stiff blow-up can grind for minutes) and the sampling from each step's dense output.

    Parameters
    ----------
    solver_class : type
        A ``scipy.integrate.OdeSolver`` subclass.
    label : str
        Method name for the messages.
    f : callable
        ``f(t, y) -> dy/dt``.
    y0 : numpy.ndarray
        State at ``grid[0]`` (q, v): 0, or the restart time of a run in phases.
    grid : numpy.ndarray
        Output times [s], ending at t_end.
    rtol, atol, max_step, timeout : float
        Tolerances, largest step [s], wall-clock limit [s] (None: none).
    n_dof : int
        Number of coordinates q (the runaway check reads them).
    options : dict
        Further keyword arguments of the solver (``jac``, ``jac_sparsity``).

    Returns
    -------
    tuple
        (times [s], states, dense output or None, status, message, solver statistics,
        wall time [s]).
    """
    t_end = float(grid[-1])
    start = time.perf_counter()
    solver = solver_class(f, float(grid[0]), y0, t_end, rtol=rtol, atol=atol,
                          max_step=max_step, **options)
    ts, interpolants, chunks = [float(grid[0])], [], [y0[None, :]]
    next_sample = 1  # grid[0] is y0 itself
    status, message = Status.SUCCESS, "reached t_end"
    steps = 0
    while solver.status == "running":
        try:
            outcome = solver.step()
        except MemoryError as exc:   # e.g. SuperLU's factorisation at a memory limit
            status = Status.SOLVER_STOPPED
            message = f"{label} stopped at t = {solver.t:.6g} s: out of memory ({exc})"
            break
        if solver.status == "failed":
            status, message = Status.SOLVER_STOPPED, f"{label} stopped at t = {solver.t:.6g} s: {outcome}"
            break
        steps += 1
        # A non-finite velocity makes the coordinates non-finite one step later.
        blown = (f"non-finite state at t = {solver.t:.6g} s" if not np.all(np.isfinite(solver.y))
                 else runaway_reason(solver.y[:n_dof], solver.t))
        if blown:
            status, message = Status.DIVERGED, blown
            break
        dense = solver.dense_output()
        ts.append(solver.t)
        interpolants.append(dense)
        stop = np.searchsorted(grid, solver.t, side="right")
        if stop > next_sample:
            chunks.append(dense(grid[next_sample:stop]).T)
            next_sample = stop
        if timeout is not None and time.perf_counter() - start > timeout:
            status, message = Status.TIMEOUT, f"wall-clock limit {timeout:g} s reached at t = {solver.t:.6g} s"
            break
    wall = time.perf_counter() - start
    y = np.concatenate(chunks)
    # scipy counts neither rejected steps nor Newton iterations: None (unknown), not 0.
    stats = solver_stats(steps=steps, rhs_calls=solver.nfev, jacobians=solver.njev,
                         lu_decompositions=solver.nlu)
    return (grid[: len(y)], y, OdeSolution(ts, interpolants) if interpolants else None, status,
            message, stats, wall)


def finish_history(times: np.ndarray, y: np.ndarray, dense, n_dof: int, forces_of,
                   status: Status, message: str):
    """The end of every reference run: the runaway rule over the whole history, then (if the
    run succeeded) the refined force peak; the member forces at all samples [N].

    Returns
    -------
    tuple
        (times [s], states, member forces [N], status, message).
    """
    if status.ok:
        reason = runaway_reason(y[:, :n_dof])
        if reason:
            status, message = Status.DIVERGED, reason
    if status.ok and dense is not None:
        times, y, forces = insert_force_peak(times, y, dense, n_dof, forces_of)
    else:
        forces = forces_of(y[:, :n_dof], y[:, n_dof:])
    return times, y, forces, status, message


def insert_force_peak(times: np.ndarray, y: np.ndarray, dense, n_dof: int,
                      forces_of) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Add the true maximum of |member force| between samples as one more sample.

    Parameters
    ----------
    times, y : numpy.ndarray
        Samples [s] and first-order states (q, v), shape (n_t,) and (n_t, 2 n_dof).
    dense : callable
        The run's dense output, ``dense(t) -> state`` (a ``scipy.integrate.OdeSolution``, or
        :class:`reference.odeint_run.HermiteDense`).
    n_dof : int
        Number of coordinates q.
    forces_of : callable
        ``forces_of(q, v) -> member forces`` [N] of the formulation (lumped or span), for one
        state or a time-major stack.

    Returns
    -------
    times, y, forces : numpy.ndarray
        The samples with the peak inserted (if it lies between samples), and the member forces
        at all of them [N] (computed once here: over a long history they cost more than the
        refinement).
    """
    def force_at(t: float) -> np.ndarray:
        state = dense(t)
        return forces_of(state[:n_dof], state[n_dof:])

    signed = forces_of(y[:, :n_dof], y[:, n_dof:])
    if signed.size == 0:  # no member (the single conductor of docs/model.md §16)
        return times, y, signed
    forces = np.abs(signed)
    k, member = np.unravel_index(np.argmax(forces), forces.shape)
    lo, hi = times[max(k - 1, 0)], times[min(k + 1, len(times) - 1)]
    if hi <= lo:
        return times, y, signed
    best = minimize_scalar(lambda t: -abs(force_at(t)[member]), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-9})
    if -best.fun <= forces[k, member] or best.x in times:
        return times, y, signed
    at = np.searchsorted(times, best.x)
    return (np.insert(times, at, best.x), np.insert(y, at, dense(best.x), axis=0),
            np.insert(signed, at, force_at(best.x), axis=0))
