"""Solving the reference ODE with scipy's integrators.

The stepping loop is scipy's own ``OdeSolver.step`` (as in ``solve_ivp``), run
here so that a wall-clock limit, a blow-up check and solver statistics sit in
one place.  Output is sampled from each step's dense interpolant on a fine
grid during the impact (first :data:`FINE_WINDOW_S`) and a coarser one after.
The largest member force is then located on the dense output itself (a bounded
scalar maximisation between the samples around the sampled peak) and inserted
as an extra sample, so no peak is lost between output samples.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau, OdeSolution
from scipy.optimize import minimize_scalar

from reference import fixed_step
from reference.lumping import LumpedSystem
from reference.ode import Equations, jacobian, member_forces, rhs
from reference.result import (RUNAWAY_DISPLACEMENT_M, MethodError, Status, Trajectory,
                              check_plausible)

FINE_WINDOW_S = 0.2
"""Length of the impact window sampled finely [s] (force peak at 15-55 ms, MODEL.md §8)."""
FINE_SAMPLE_S = 5e-5
"""Sample spacing inside the impact window [s]."""
COARSE_SAMPLE_S = 2e-3
"""Sample spacing after the impact window [s]."""


@dataclass(frozen=True)
class MethodInfo:
    """One integrator: its scipy class (None for a hand-written fixed-step one) and whether it
    uses a Jacobian."""

    solver: type | None
    implicit: bool
    fixed_step: bool = False


METHODS: dict[str, MethodInfo] = {
    "RK45": MethodInfo(RK45, False),
    "DOP853": MethodInfo(DOP853, False),
    "Radau": MethodInfo(Radau, True),
    "BDF": MethodInfo(BDF, True),
    "LSODA": MethodInfo(LSODA, True),
    **{name: MethodInfo(None, False, fixed_step=True) for name in fixed_step.FIXED_STEP_METHODS},
}
"""Reference integrators: scipy's by their scipy names, then the fixed-step ones of
:mod:`reference.fixed_step` (these take ``step`` instead of tolerances)."""

JACOBIANS = ("analytic", "fd")

DEFAULT_METHOD = "LSODA"
DEFAULT_RTOL = 1e-7
DEFAULT_ATOL = 1e-9
"""Reference-grade default: converged to 0.01 deg / 0.1 % against a 10x tighter run (tests)."""


def check_method(method: str, jac: str = "analytic") -> MethodInfo:
    """Return the method's info, or raise MethodError naming the valid choices."""
    if method not in METHODS:
        raise MethodError(f"reference method {method!r}: must be one of {', '.join(METHODS)}")
    if jac not in JACOBIANS:
        raise MethodError(f"jacobian {jac!r}: must be one of {', '.join(JACOBIANS)}")
    return METHODS[method]


def sample_times(t_end: float) -> np.ndarray:
    """Output grid: fine over the impact window, coarse after, always ending at t_end [s]."""
    fine_end = min(FINE_WINDOW_S, t_end)
    fine = np.arange(0.0, fine_end, FINE_SAMPLE_S)
    coarse = np.arange(fine_end, t_end, COARSE_SAMPLE_S)
    return np.concatenate([fine, coarse, [t_end]])


def solve(system: LumpedSystem, method: str = DEFAULT_METHOD, *, rtol: float | None = None,
          atol: float | None = None, t_end: float = 60.0, jac: str = "analytic",
          max_step: float = np.inf, timeout: float | None = None,
          step: float | None = None) -> Trajectory:
    """Integrate the reference ODE from the ice-shedding state (MODEL.md §7).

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
    if not (np.isfinite(t_end) and t_end > 0):
        raise MethodError(f"t_end = {t_end!r}: must be a finite number > 0 [s]")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(tol) and tol > 0):
            raise MethodError(f"{name} = {tol!r}: must be a finite number > 0")
    eq = Equations(system)
    options = {}
    if info.implicit and jac == "analytic":
        options["jac"] = lambda t, y: jacobian(t, y, eq)
    y0 = np.concatenate([system.q0, system.v0])
    grid = sample_times(t_end)

    start = time.perf_counter()
    solver = info.solver(lambda t, y: rhs(t, y, eq), 0.0, y0, t_end, rtol=rtol, atol=atol,
                         max_step=max_step, **options)
    ts, interpolants, chunks = [0.0], [], [y0[None, :]]
    next_sample = 1  # grid[0] = 0 is y0 itself
    status, message = Status.SUCCESS, "reached t_end"
    steps = 0
    while solver.status == "running":
        outcome = solver.step()
        if solver.status == "failed":
            status, message = Status.SOLVER_STOPPED, f"{method} stopped at t = {solver.t:.6g} s: {outcome}"
            break
        steps += 1
        if not np.all(np.isfinite(solver.y)):
            status, message = Status.DIVERGED, f"non-finite state at t = {solver.t:.6g} s"
            break
        # A runaway state is stopped at once: left alone, a stiff blow-up can grind for minutes.
        peak = float(np.max(np.abs(solver.y[:system.n_dof])))
        if peak > RUNAWAY_DISPLACEMENT_M:
            status, message = Status.DIVERGED, (f"runaway state at t = {solver.t:.6g} s: |q| "
                                                f"reached {peak:.3g} m (> {RUNAWAY_DISPLACEMENT_M:g} m)")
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
    times = grid[: len(y)]
    n2 = system.n_dof
    if status.ok:
        reason = check_plausible(y[:, :n2])
        if reason:
            status, message = Status.DIVERGED, reason
    if status.ok:
        times, y = _insert_force_peak(eq, times, y, OdeSolution(ts, interpolants))
    coords, vels = y[:, :n2], y[:, n2:]
    stats = {"steps": steps, "rhs_calls": int(solver.nfev), "jacobians": int(solver.njev),
             "lu_decompositions": int(solver.nlu)}
    settings = {"rtol": rtol, "atol": atol, "t_end": t_end, "jacobian": jac if info.implicit else None,
                "max_step": None if np.isinf(max_step) else max_step}
    return Trajectory(
        engine="reference", method=method, settings=settings, times=times, coordinates=coords,
        velocities=vels, member_forces=member_forces(eq, coords, vels), status=status,
        message=message, stats=stats, wall_time_s=wall,
    )


def _insert_force_peak(eq: Equations, times: np.ndarray, y: np.ndarray,
                       dense: OdeSolution) -> tuple[np.ndarray, np.ndarray]:
    """Add the true maximum of |member force| between samples as one more sample."""
    n2 = eq.system.n_dof

    def force_at(t: float) -> np.ndarray:
        state = dense(t)
        return member_forces(eq, state[:n2], state[n2:])

    forces = np.abs(member_forces(eq, y[:, :n2], y[:, n2:]))
    k, member = np.unravel_index(np.argmax(forces), forces.shape)
    lo, hi = times[max(k - 1, 0)], times[min(k + 1, len(times) - 1)]
    if hi <= lo:
        return times, y
    best = minimize_scalar(lambda t: -abs(force_at(t)[member]), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-9})
    if -best.fun <= forces[k, member] or best.x in times:
        return times, y
    at = np.searchsorted(times, best.x)
    return np.insert(times, at, best.x), np.insert(y, at, dense(best.x), axis=0)
