"""Hand-written fixed-step integrators of the reference ODE (stability and work-precision studies).

scipy has no fixed-step integrator, and the stability study needs methods whose
stability region is known exactly.  Three one-step methods, all on
:func:`reference.ode.rhs`:

``RK4``
    Classic 4-stage Runge-Kutta (order 4).  Stability function
    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: real-axis extent 2.785, imaginary-axis
    extent 2.828 (= 2 sqrt 2).
``ExplicitEuler``
    y += h f(y) (order 1).  R(z) = 1 + z: stable only in the disk |1 + z| <= 1, so an
    undamped oscillation always grows; a mode with damping ratio zeta and frequency
    omega needs h <= 2 zeta / omega.
``SymplecticEuler``
    Semi-implicit Euler: v += h a(q, v), then q += h v_new (order 1, explicit).
    Undamped oscillator stable for omega h <= 2, like Verlet/leapfrog.

Output follows :func:`reference.sampling.sample_times` (fine in the impact window,
coarse after): between step ends the state is a cubic Hermite interpolant of
the step-end states and slopes, so a step larger than the sample spacing is
sampled without inventing accuracy the method does not have.  The peak member
force is taken from those samples (no sub-sample refinement as in the adaptive
solvers; the 5e-5 s fine spacing keeps that loss below ~1e-4 relative).

A non-finite or runaway state ends the run with :attr:`Status.DIVERGED`; a
wall-clock limit with :attr:`Status.TIMEOUT`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from reference.common import RUNAWAY_DISPLACEMENT_M, check_choice, check_positive, runaway_reason
from reference.hermite import cubic_hermite
from reference.lumping import LumpedSystem
from reference.ode import Equations, member_forces, rhs
from reference.result import IntegratorRun, MethodError, Status, Trajectory, solver_stats
from reference.sampling import sample_times

Rhs = Callable[[float, np.ndarray], np.ndarray]


def _rk4_step(f: Rhs, t: float, y: np.ndarray, h: float, k1: np.ndarray) -> np.ndarray:
    k2 = f(t + h / 2, y + h / 2 * k1)
    k3 = f(t + h / 2, y + h / 2 * k2)
    k4 = f(t + h, y + h * k3)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _euler_step(f: Rhs, t: float, y: np.ndarray, h: float, k1: np.ndarray) -> np.ndarray:
    return y + h * k1


def _symplectic_euler_step(f: Rhs, t: float, y: np.ndarray, h: float, k1: np.ndarray) -> np.ndarray:
    # y = (q, v), k1 = (v, a(q, v)): kick the velocity first, then drift with the new velocity.
    half = len(y) // 2
    v_new = y[half:] + h * k1[half:]
    return np.concatenate([y[:half] + h * v_new, v_new])


@dataclass(frozen=True)
class FixedStepMethod:
    """One hand-written fixed-step method.

    Attributes
    ----------
    step : callable
        ``step(f, t, y, h, f(t, y)) -> y_next``.
    order : int
        Convergence order.
    rhs_per_step : int
        Right-hand-side evaluations per step.
    """

    step: Callable[[Rhs, float, np.ndarray, float, np.ndarray], np.ndarray]
    order: int
    rhs_per_step: int


FIXED_STEP_METHODS: dict[str, FixedStepMethod] = {
    "RK4": FixedStepMethod(_rk4_step, 4, 4),
    "ExplicitEuler": FixedStepMethod(_euler_step, 1, 1),
    "SymplecticEuler": FixedStepMethod(_symplectic_euler_step, 1, 1),
}
"""Fixed-step reference methods by name (registered in :data:`reference.solve.METHODS`)."""

DEFAULT_STEP = 1e-4
"""Step [s] when none is given: well inside every method's limit on the paper's scenes."""


def integrate(f: Rhs, y0: np.ndarray, t_end: float, step: float, method: str, *,
              sample_at: np.ndarray | None = None, runaway: float = RUNAWAY_DISPLACEMENT_M,
              timeout: float | None = None) -> IntegratorRun:
    """Integrate ``y' = f(t, y)`` with a fixed step; the generic core (also used on test systems).

    Parameters
    ----------
    f : callable
        ``f(t, y) -> dy/dt``.
    y0 : numpy.ndarray, shape (d,)
        Initial state; for :data:`FIXED_STEP_METHODS` ``"SymplecticEuler"`` it must be (q, v).
    t_end : float
        End time [s]; the last step is shortened to land on it.
    step : float
        Step size h [s].
    method : str
        A key of :data:`FIXED_STEP_METHODS`.
    sample_at : numpy.ndarray, optional
        Increasing output times in [0, t_end] starting at 0 [s]; default: every step end.
    runaway : float
        Largest plausible |y_k| over the first half of the state (the coordinates); beyond
        it the run counts as diverged.
    timeout : float, optional
        Wall-clock limit [s].

    Returns
    -------
    IntegratorRun
    """
    scheme = FIXED_STEP_METHODS[method].step
    y = np.asarray(y0, dtype=float)
    half = len(y) // 2
    t, k1 = 0.0, f(0.0, y)
    rhs_calls = 1
    n_steps = max(1, int(math.ceil(t_end / step - 1e-9)))
    every_step = sample_at is None
    grid = np.asarray(sample_at, dtype=float) if not every_step else None
    # Steps that hold output samples, as (t0, y0, f0, t1, y1, f1, samples in the step): they
    # are interpolated together after the loop, one vectorised Hermite instead of one per step.
    sampled: list[tuple] = []
    ends_t, ends_y = [0.0], [y]
    next_sample = 1
    next_time = grid[1] if grid is not None and len(grid) > 1 else math.inf
    status, message = Status.SUCCESS, f"reached t_end = {t_end:g} s"
    steps = 0
    start = time.perf_counter()
    per_step = FIXED_STEP_METHODS[method].rhs_per_step
    for k in range(n_steps):
        h = min(step, t_end - t) if k == n_steps - 1 else step
        y_new = scheme(f, t, y, h, k1)
        t_new = t_end if k == n_steps - 1 else (k + 1) * step
        # One evaluation per step is already counted in k1; the others happen inside the scheme.
        rhs_calls += per_step - 1
        # One cheap guard per step (a NaN or inf makes the sum non-finite); the reason is
        # worked out only when it trips.
        if not (math.isfinite(y_new.sum()) and np.abs(y_new[:half]).max() <= runaway):
            blown = (f"non-finite state at t = {t_new:.6g} s" if not np.all(np.isfinite(y_new))
                     else runaway_reason(y_new[:half], t_new, limit=runaway))
            if blown:
                status, message = Status.DIVERGED, blown
                break
        k1_new = f(t_new, y_new)
        rhs_calls += 1
        steps += 1
        if every_step:
            ends_t.append(t_new)
            ends_y.append(y_new)
        elif t_new >= next_time:
            stop = int(np.searchsorted(grid, t_new, side="right"))
            sampled.append((t, y, k1, t_new, y_new, k1_new, stop - next_sample))
            next_sample = stop
            next_time = grid[stop] if stop < len(grid) else math.inf
        t, y, k1 = t_new, y_new, k1_new
        if timeout is not None and time.perf_counter() - start > timeout:
            if k < n_steps - 1:
                status, message = Status.TIMEOUT, f"wall-clock limit {timeout:g} s reached at t = {t:.6g} s"
            break
    if every_step:
        times, states = np.asarray(ends_t), np.asarray(ends_y)
    else:
        times = grid[:next_sample]
        states = np.concatenate([np.asarray(y0, dtype=float)[None, :],
                                 _hermite(sampled, times[1:], len(y0))])
    return IntegratorRun(times, states, status, message, steps, rhs_calls,
                         time.perf_counter() - start)


def _hermite(steps: list[tuple], ts: np.ndarray, dim: int) -> np.ndarray:
    """Cubic Hermite interpolant of each step at its samples, all steps at once.

    ``steps`` holds (t0, y0, f0, t1, y1, f1, count) per step with ``count`` of the sample times
    ``ts`` in (t0, t1], in order; ``dim`` is the state size.  Batched on purpose: built per
    step, ``scipy.interpolate.CubicHermiteSpline`` costs 102 us and a per-step numpy Hermite
    15 us, more than the right-hand side itself; batched, 4 us a sample (33,900 samples,
    mostly gathering the stored arrays; measured).
    """
    if not steps:
        return np.empty((0, dim))
    t0, y0, f0, t1, y1, f1, count = (np.asarray(column) for column in zip(*steps))
    rows = np.repeat(np.arange(len(steps)), count)
    return cubic_hermite(np.asarray(ts)[:, None], t0[rows][:, None], t1[rows][:, None],
                         y0[rows], y1[rows], f0[rows], f1[rows])


def solve(system: LumpedSystem, method: str = "RK4", *, step: float | None = None,
          t_end: float = 60.0, timeout: float | None = None) -> Trajectory:
    """Integrate the reference ODE with a hand-written fixed-step method.

    Parameters
    ----------
    system : LumpedSystem
    method : {"RK4", "ExplicitEuler", "SymplecticEuler"}
    step : float, optional
        Step size [s] (default :data:`DEFAULT_STEP`).
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit [s]; reaching it gives ``Status.TIMEOUT``.

    Returns
    -------
    Trajectory
        ``engine="reference"``, sampled on :func:`reference.sampling.sample_times`; on
        divergence the histories up to the last finite step.
    """
    check_choice("fixed-step method", method, tuple(FIXED_STEP_METHODS), error=MethodError)
    h = check_positive("step", DEFAULT_STEP if step is None else step, unit="s", error=MethodError)
    t_end = check_positive("t_end", t_end, unit="s", error=MethodError)
    eq = Equations(system)
    y0 = np.concatenate([system.q0, system.v0])
    run = integrate(lambda t, y: rhs(t, y, eq), y0, t_end, h, method,
                    sample_at=sample_times(t_end), timeout=timeout)
    n2 = system.n_dof
    coords, vels = run.states[:, :n2], run.states[:, n2:]
    status, message = run.status, run.message
    if status.ok:
        reason = runaway_reason(coords)
        if reason:
            status, message = Status.DIVERGED, reason
    return Trajectory(
        engine="reference", method=method,
        settings={"step": h, "t_end": t_end, **({"timeout": timeout} if timeout else {})},
        times=run.times, coordinates=coords, velocities=vels,
        member_forces=member_forces(eq, coords, vels), status=status, message=message,
        # Explicit one-step methods: no rejections, Jacobians, LU or Newton, known to be zero.
        stats=solver_stats(steps=run.steps, rhs_calls=run.rhs_calls, rejected_steps=0,
                           jacobians=0, lu_decompositions=0, newton_iterations=0),
        wall_time_s=run.wall_time_s,
    )
