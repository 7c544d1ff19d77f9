"""Solving the frame model (docs/model.md §15) with the reference engine's integrators.

The minimal-coordinate ODE of :mod:`reference.frame_ode` runs through the same loops as the
bars model (:mod:`reference.solve`): LSODA through ``odeint``, scipy's RK45, DOP853, Radau and
BDF stepped one by one, the fixed-step methods of :mod:`reference.fixed_step`, with the same
wall-clock limit, runaway stop and force-peak refinement (here on the clamp forces).

Sampling.  Every sample at the fine spacing over the impact phase (:data:`IMPACT_PHASE_S`);
after it the run goes on in :data:`PIECE_S` pieces, each sampled finely and thinned at once
to its coarse grid plus the samples where an arm strikes its stop or rings
(:func:`reference.frame_rings.ringing`), so a late bounce is resolved as the first ones.

Jacobian.  The implicit methods take scipy's (or ODEPACK's) finite-difference Jacobian of the
right-hand side; no analytic one is written.  The Jacobian only steers Newton's iteration, the
error control judges the result: the tests hold an implicit run (Radau, finite differences)
against an explicit one (DOP853, no Jacobian at all) at tight tolerances.

Release (§15): the all-iced static equilibrium (the frame's and the arms' weight carried by
the hinges and the cables) is solved first (:func:`iced_equilibrium`); at t = 0 the shedding
cable becomes bare, with every coordinate and velocity unchanged.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.optimize import root

from reference import fixed_step
from reference.common import check_positive
from reference.frame_ode import (accelerations, clamp_forces, generalized_forces, hinge_torque,
                                 reported_coordinates)
from reference.frame_rings import ringing
from reference.frame_scalar import FrameRhs
from reference.frame_system import IMPACT_PHASE_S, CableSet, FrameSystem
from reference.odeint_run import HermiteDense
from reference.result import (MethodError, StaticResult, StaticSolveError, Status, Trajectory,
                              solver_stats)
from reference.sampling import COARSE_SAMPLE_S, FINE_SAMPLE_S, sample_times
from reference.solve import (DEFAULT_ATOL, DEFAULT_RTOL, check_method, finish_history,
                             integrate_adaptive)

STATIC_TOLERANCE = 1e-10
"""Accepted max |generalised force| of a static solution, relative to the largest cable
weight m_i g (as the bars model's static solve)."""


def damped_newton(residual, q: np.ndarray, tolerance: float, *, iterations: int = 80,
            step: float = 1e-8) -> np.ndarray:
    """Damped Newton on a central-difference Jacobian, halving the step until |r| falls.

    The hinge law has a kink at the block angle (stiffness K_theta, then K_theta + K_stop); a
    spacer whose weight the elastomer cannot hold comes to rest on its stops (a soft hinge,
    K_theta = 100 N m/rad), right past the kink, where scipy's hybrid and Levenberg-Marquardt
    methods stall (their Broyden and finite-difference models straddle it).  A Newton step on
    the tangent of the branch the state is on, with backtracking, gets there in a few steps.
    """
    r = residual(q)
    for _ in range(iterations):
        if np.max(np.abs(r)) <= tolerance:
            break
        jac = np.empty((len(q), len(q)))
        for j in range(len(q)):
            dq = np.zeros(len(q))
            dq[j] = step
            jac[:, j] = (residual(q + dq) - residual(q - dq)) / (2 * step)
        try:
            direction = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            break
        norm, alpha = np.linalg.norm(r), 1.0
        while alpha > 1e-6:
            trial = q + alpha * direction
            r_trial = residual(trial)
            if np.linalg.norm(r_trial) < (1 - 1e-4 * alpha) * norm:
                q, r = trial, r_trial
                break
            alpha *= 0.5
        else:
            break
    return q


def _static(system: FrameSystem, cables: CableSet, q_start: np.ndarray) -> np.ndarray:
    """Root of the generalised forces at rest, Q(q, u = 0) = 0, from ``q_start``."""
    zero = np.zeros(system.n_minimal)

    def residual(q):
        return generalized_forces(system, q, zero, cables)

    scale = float(np.max(cables.mass)) * system.gravity
    tolerance = STATIC_TOLERANCE * scale
    q = damped_newton(residual, np.asarray(q_start, dtype=float), tolerance)
    worst = float(np.max(np.abs(residual(q)))) if np.all(np.isfinite(q)) else float("nan")
    message = "damped Newton"
    # From a state still swinging (a short t_end) Newton can stop short: Powell's hybrid
    # method, then Levenberg-Marquardt (the bars model's static solve) from where it stopped.
    for method, options in (("hybr", {"xtol": 1e-14}), ("lm", {"xtol": 1e-14, "ftol": 1e-14})):
        if worst <= tolerance:
            break
        sol = root(residual, q, method=method, options=options)
        if np.all(np.isfinite(sol.x)) and np.max(np.abs(residual(sol.x))) < worst:
            q = sol.x
            worst = float(np.max(np.abs(residual(q))))
        message = sol.message
    if not worst <= tolerance:
        raise StaticSolveError(f"frame static solve did not converge: residual {worst:.3g} > "
                               f"{tolerance:.3g} ({message})")
    return q


def iced_equilibrium(system: FrameSystem) -> np.ndarray:
    """Minimal coordinates of the all-iced bundle at rest with the frame's weight (§15) [m, rad]."""
    return _static(system, system.iced_cables, np.zeros(system.n_minimal))


def _histories(system: FrameSystem, y: np.ndarray) -> dict[str, np.ndarray]:
    k = system.n_minimal
    q, u = y[:, :k], y[:, k:]
    psi = q[:, 3:] - q[:, 2:3]
    return {"minimal_coordinates": q, "minimal_velocities": u,
            "hinge_rotation_deg": np.degrees(psi),
            "hinge_torque_Nm": hinge_torque(system, q, u),
            "frame_rotation_deg": np.degrees(q[:, 2:3])}


def _clamp_magnitudes(system: FrameSystem):
    def forces_of(q, u):
        return np.linalg.norm(clamp_forces(system, q, u), axis=-1)
    return forces_of


PIECE_S = 10.0
"""Simulated time per integration piece after the impact phase [s]: each piece is sampled at
the fine spacing and thinned at once, so a 60 s run never holds more than one piece's fine
samples (2e5 states)."""


class _PieceDense:
    """The state between samples over a run in pieces: each piece's own dense output."""

    def __init__(self) -> None:
        self.starts: list[float] = []
        self.denses: list = []

    def add(self, start: float, dense) -> None:
        self.starts.append(start)
        self.denses.append(dense)

    def __call__(self, t: float) -> np.ndarray:
        k = max(0, int(np.searchsorted(self.starts, t, side="right")) - 1)
        return self.denses[k](t)


def _piece_edges(t_end: float) -> np.ndarray:
    """Start and end times of the pieces: the impact phase, then :data:`PIECE_S` ones [s]."""
    first = min(IMPACT_PHASE_S, t_end)
    inner = np.arange(first + PIECE_S, t_end - 1e-9, PIECE_S)
    return np.unique(np.concatenate([[0.0, first], inner, [t_end]]))


def _fine_grid(t0: float, t1: float) -> np.ndarray:
    """Every :data:`FINE_SAMPLE_S` from t0, then t1 [s]; every COARSE/FINE-th one is a coarse
    sample of :func:`reference.sampling.sample_times`."""
    count = max(1, math.ceil((t1 - t0) / FINE_SAMPLE_S - 1e-9))
    return np.append(t0 + FINE_SAMPLE_S * np.arange(count), t1)


def _integrate_pieces(system: FrameSystem, f, integrate, y0: np.ndarray, t_end: float,
                      timeout: float | None):
    """The run in pieces, each sampled finely and thinned where its arms do not ring.

    The impact phase (:data:`IMPACT_PHASE_S`) keeps every fine sample; each later
    piece keeps its coarse samples (every :data:`COARSE_SAMPLE_S`) plus the fine ones that
    :func:`reference.frame_rings.ringing` marks: where an arm strikes its stop and while the
    ring lasts.  ``integrate(y_start, grid, timeout)`` runs one piece of ``y' = f(t, y)``.

    Returns
    -------
    tuple
        (times [s], states, dense output or None, status, message, solver statistics,
        wall time [s]) of the whole run, as :func:`reference.solve.integrate_adaptive`.
    """
    k = system.n_minimal
    stride = int(round(COARSE_SAMPLE_S / FINE_SAMPLE_S))
    edges = _piece_edges(t_end)
    times, states = [np.zeros(1)], [y0[None, :]]
    dense, has_dense = _PieceDense(), True
    totals: dict[str, int | None] = {}
    status, message, wall, peak = Status.SUCCESS, "reached t_end", 0.0, 0.0
    y = y0
    for index, (t0, t1) in enumerate(zip(edges[:-1], edges[1:])):
        left = None if timeout is None else max(timeout - wall, 1e-9)
        grid = sample_times(t1, t1) if index == 0 else _fine_grid(t0, t1)
        t, piece, piece_dense, status, message, stats, piece_wall = integrate(y, grid, left)
        wall += piece_wall
        for key, value in stats.items():
            totals[key] = None if value is None or totals.get(key, 0) is None else (
                totals.get(key, 0) + value)
        q, u = piece[:, :k], piece[:, k:]
        torque = hinge_torque(system, q, u)
        peak = max(peak, float(np.max(np.abs(torque), initial=0.0)))
        if index == 0:
            keep = np.ones(len(t), dtype=bool)
        else:
            psi = q[:, 3:] - q[:, 2:3]
            keep = ringing(t, psi, torque, system.block_angle, peak)
            keep[::stride] = True
            keep[-1] = True
        keep[0] = True
        has_dense = has_dense and piece_dense is not None
        if has_dense:
            # Past the impact phase, a cubic Hermite of the kept samples: the piece's own
            # dense output would hold every fine state of it.
            dense.add(t0, piece_dense if index == 0 else HermiteDense(t[keep], piece[keep], f))
        keep[0] = False           # the previous piece's last sample (or y0)
        times.append(t[keep])
        states.append(piece[keep])
        if not status.ok:
            break
        y = piece[-1]
    return (np.concatenate(times), np.concatenate(states), dense if has_dense else None,
            status, message, totals, wall)


def solve_frame(system: FrameSystem, method: str = "LSODA", *, rtol: float | None = None,
                atol: float | None = None, t_end: float = 60.0, max_step: float = np.inf,
                timeout: float | None = None, step: float | None = None,
                jac: str = "fd") -> Trajectory:
    """Integrate the frame model from its release (docs/model.md §15).

    Parameters
    ----------
    system : FrameSystem
    method : str
        A reference method (:data:`reference.solve.METHODS`).
    rtol, atol : float, optional
        Tolerances of an adaptive method (atol in m, rad and their rates); default those of
        the bars model, :data:`reference.solve.DEFAULT_RTOL` / ``DEFAULT_ATOL``.
    t_end : float
        End time [s].
    max_step : float
        Largest step of an adaptive method [s].
    timeout : float, optional
        Wall-clock limit [s].
    step : float, optional
        Step of a fixed-step method [s] (default :data:`reference.fixed_step.DEFAULT_STEP`).
    jac : {"fd"}
        The implicit methods' Jacobian: finite differences (the only one of the frame model).

    Returns
    -------
    Trajectory
        ``coordinates``/``velocities``: the subconductors' (x..., z...) as in the bars model;
        ``member_forces``: the clamp force |F_pin| per subconductor [N]; extras
        ``minimal_coordinates``/``minimal_velocities`` (n_t, n + 3), ``hinge_rotation_deg``,
        ``hinge_torque_Nm`` (n_t, n) and ``frame_rotation_deg`` (n_t, 1).
    """
    if jac != "fd":
        raise MethodError(f"jac = {jac!r}: the frame model's implicit methods take 'fd' "
                          "(finite differences); it has no analytic Jacobian")
    info = check_method(method)
    t_end = check_positive("t_end", t_end, unit="s", error=MethodError)
    cables = system.cables
    k = system.n_minimal
    y0 = np.concatenate([iced_equilibrium(system), np.zeros(k)])

    # The plain-float form of reference.frame_ode's equations (40x cheaper per state).
    f = FrameRhs(system, cables)
    forces_of = _clamp_magnitudes(system)
    if info.fixed_step:
        if rtol is not None or atol is not None:
            warnings.warn(f"{method} is a fixed-step method: rtol/atol are ignored", stacklevel=2)
        h = check_positive("step", fixed_step.DEFAULT_STEP if step is None else step, unit="s",
                           error=MethodError)
        settings = {"step": h, "t_end": t_end}
    else:
        if step is not None:
            raise MethodError(f"step = {step!r}: only for the fixed-step methods; {method} is "
                              "adaptive (use rtol/atol)")
        rtol = check_positive("rtol", DEFAULT_RTOL if rtol is None else rtol, error=MethodError)
        atol = check_positive("atol", DEFAULT_ATOL if atol is None else atol, error=MethodError)
        settings = {"rtol": rtol, "atol": atol, "t_end": t_end,
                    "jacobian": "fd" if info.implicit else None,
                    "max_step": None if np.isinf(max_step) else max_step}

    def integrate(y_start, grid, left):
        """One piece: (times, states, dense or None, status, message, stats, wall [s])."""
        if info.fixed_step:
            # The frame's equations do not depend on t: a piece runs on its own clock.
            t0 = float(grid[0])
            run = fixed_step.integrate(f, y_start, float(grid[-1]) - t0, h, method,
                                       sample_at=grid - t0, timeout=left)
            stats = solver_stats(steps=run.steps, rhs_calls=run.rhs_calls, rejected_steps=0,
                                 jacobians=0, lu_decompositions=0, newton_iterations=0)
            return (run.times + t0, run.states, None, run.status, run.message, stats,
                    run.wall_time_s)
        return integrate_adaptive(method, f, None, y_start, grid, rtol=rtol, atol=atol,
                                  max_step=max_step, timeout=left, n_dof=k)

    times, y, dense, status, message, stats, wall = _integrate_pieces(system, f, integrate,
                                                                      y0, t_end, timeout)
    times, y, forces, status, message = finish_history(times, y, dense, k, forces_of,
                                                       status, message)
    coords, vels = reported_coordinates(system, y[:, :k], y[:, k:])
    return Trajectory(engine="reference", method=method, settings=settings, times=times,
                      coordinates=coords, velocities=vels, member_forces=forces, status=status,
                      message=message, stats=stats, wall_time_s=wall,
                      extras=_histories(system, y))


def static_frame(system: FrameSystem, trajectory: Trajectory) -> StaticResult:
    """The static equilibrium after the run (§8), started from its final state.

    Returns
    -------
    StaticResult
        ``coordinates``: the subconductors' (x..., z...) [m]; ``forces``: the clamp forces
        |F_pin| there [N]; or the reason the solve failed.
    """
    q_end = trajectory.extras["minimal_coordinates"][-1]
    try:
        q = _static(system, system.cables, q_end)
    except StaticSolveError as exc:
        return StaticResult(None, None, str(exc))
    zero = np.zeros(system.n_minimal)
    coords, _ = reported_coordinates(system, q, zero)
    forces = np.linalg.norm(clamp_forces(system, q, zero), axis=-1)
    return StaticResult(coords, forces, "converged")


__all__ = ["accelerations", "iced_equilibrium", "solve_frame", "static_frame"]


def rest_frequencies_hz(system: FrameSystem, *, step: float = 1e-7) -> np.ndarray:
    """Undamped natural frequencies of the whole frame model at the all-iced rest state [Hz].

    The eigenvalues of M^-1 K with K = -dQ/dq (central differences of the generalised forces
    at zero velocity, step ``step`` in m and rad) and M the mass matrix there; n + 3 values,
    ascending.  The hinges sit below their stops at rest, so these are the elastomer's modes
    beside the cable swings; :attr:`FrameSystem.rest_frequencies_hz` gives the closed-form arm
    frequencies, soft and blocked.
    """
    from reference.frame_ode import mass_matrix  # the kinetic energy's matrix

    cables = system.iced_cables
    q0 = iced_equilibrium(system)
    zero = np.zeros(system.n_minimal)
    k = np.empty((system.n_minimal, system.n_minimal))
    for j in range(system.n_minimal):
        dq = np.zeros(system.n_minimal)
        dq[j] = step
        k[:, j] = -(generalized_forces(system, q0 + dq, zero, cables)
                    - generalized_forces(system, q0 - dq, zero, cables)) / (2 * step)
    omega2 = np.linalg.eigvals(np.linalg.solve(mass_matrix(system, q0, cables), k))
    return np.sort(np.sqrt(np.abs(omega2.real))) / (2 * np.pi)
