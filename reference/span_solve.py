"""Solving the reference span ODE with scipy's integrators, and its static solve (docs/model.md §13).

The stepping loop is the lumped formulation's (:func:`reference.solve.step_loop`: scipy's
``OdeSolver.step`` with a wall-clock limit, a blow-up check and solver statistics).  Output is
sampled from each step's dense interpolant on the grid of :func:`reference.sampling.sample_times`
(fine over the impact window, coarse after); the largest member force is then located on the
dense output and inserted as one more sample (:func:`reference.solve.finish_history`).

The implicit methods get the sparse analytic Jacobian (``jac="analytic"``) or scipy's finite
differences restricted to its sparsity pattern (``jac="fd"``); LSODA takes only a dense
Jacobian, so it gets the analytic one densified (or its own finite differences).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import sparse
from scipy.integrate import BDF, DOP853, LSODA, RK45, OdeSolution, Radau
from scipy.sparse.linalg import spsolve
from threadpoolctl import threadpool_limits

from reference.grouped_differences import GroupedDifferences
from reference.kernels import COMPILED_AVAILABLE, DEFAULT_KERNEL, KERNELS
from reference.result import MethodError, Status, Trajectory
from reference.sampling import sample_times
from reference.span_banded import BandedRadau
from reference.solve import finish_history, step_loop
from reference.span_ode import (SpanEquations, energy, force_jacobians, jacobian,
                                jacobian_sparsity, link_histories, member_forces, nodal_forces,
                                rhs)
from reference.span_system import SpanSystem

BLAS_THREADS = 1
"""BLAS threads during a span run [-].  scipy's Radau multiplies its (3, 3) transformation
into the n-by-3 stage matrix with ``ndarray.dot`` every Newton iteration; from a few hundred
coordinates on OpenBLAS spreads that over its threads and spends more on waking them than on the
product: the 3-span quad section (10 s) took 22.9 s CPU with two threads on this 2-core machine
and 5.8 s with one (medians of 3, paired, same numbers).  The span's own linear algebra is
banded LAPACK and sparse matrices, single-threaded either way."""

METHODS: dict[str, tuple[type, bool]] = {
    "Radau": (Radau, True), "BDF": (BDF, True), "LSODA": (LSODA, True),
    "RK45": (RK45, False), "DOP853": (DOP853, False),
}
"""Method name -> (scipy solver class, implicit)."""

JACOBIANS = ("analytic", "fd")
DEFAULT_METHOD = "Radau"
DEFAULT_RTOL = 1e-5
DEFAULT_ATOL = 1e-7
"""Default integrator and tolerances (atol in m and m/s), chosen by measurement on quad 30 mm,
N = 20, t_end 20 s: Radau took 826 steps (about 2-3 s), BDF ~9000 steps and LSODA ~12000 (its
dense LU) for the same answer, since only the L-stable Radau steps over the lightly damped
axial link modes; against rtol 1e-6 the default is off by 2e-6 deg in max rotation and 1.2e-6
in peak member force (``tests/test_span_convergence.py``)."""

STATIC_FORCE_TOLERANCE_N = 1e-3
"""Largest nodal force residual of an accepted static state [N] (docs/model.md §13: newtons)."""


class SpanStaticSolveError(RuntimeError):
    """The sparse Newton solve found no equilibrium."""


def check_method(method: str, jac: str = "analytic") -> tuple[type, bool]:
    """(solver class, implicit) of a method, or MethodError naming the valid choices."""
    if method not in METHODS:
        raise MethodError(f"reference span method {method!r}: must be one of {', '.join(METHODS)}")
    if jac not in JACOBIANS:
        raise MethodError(f"jacobian {jac!r}: must be one of {', '.join(JACOBIANS)}")
    return METHODS[method]


def _solver(eq: SpanEquations, method: str, jac: str, kernel: str, f, atol: float
            ) -> tuple[type, dict]:
    """The solver class and its Jacobian options: Radau with the analytic Jacobian solves its
    linear systems banded (:class:`reference.span_banded.BandedRadau`, the same steps); with
    the compiled right-hand side, its solves and Newton iteration are compiled too
    (:class:`reference.span_radau.CompiledRadau`).  Finite differences of ``f`` are scipy's
    on the structural pattern (:class:`reference.grouped_differences.GroupedDifferences`, the
    same Jacobians)."""
    if method == "Radau" and jac == "analytic":
        if kernel == "numpy":
            return BandedRadau, {"equations": eq}
        from reference.span_radau import CompiledRadau  # imports numba, as the kernel does
        return CompiledRadau, {"equations": eq}
    return METHODS[method][0], _jacobian_option(eq, method, jac, f, atol)


def _jacobian_option(eq: SpanEquations, method: str, jac: str, f, atol: float) -> dict:
    if jac == "fd":
        return ({} if method == "LSODA"
                else {"jac": GroupedDifferences(f, jacobian_sparsity(eq), atol)})
    if method == "LSODA":
        return {"jac": lambda t, y: jacobian(t, y, eq).toarray()}
    return {"jac": lambda t, y: jacobian(t, y, eq)}


def solve_span(system: SpanSystem, method: str = DEFAULT_METHOD, *, rtol: float | None = None,
               atol: float | None = None, t_end: float = 60.0, timeout: float | None = None,
               jac: str = "analytic", max_step: float = np.inf,
               kernel: str = DEFAULT_KERNEL) -> Trajectory:
    """Integrate the span ODE from the ice-shedding state (docs/model.md §13: rest in the iced statics).

    Parameters
    ----------
    system : SpanSystem
    method : {"Radau", "BDF", "LSODA", "RK45", "DOP853"}
    rtol, atol : float, optional
        Tolerances (atol in m and m/s); default :data:`DEFAULT_RTOL`, :data:`DEFAULT_ATOL`.
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit [s]; the run then ends with ``Status.TIMEOUT``.
    jac : {"analytic", "fd"}
        Jacobian of the implicit methods (ignored by the explicit ones).
    max_step : float
        Largest step [s].
    kernel : {"compiled", "numpy"}
        The right-hand side and, for Radau with the analytic Jacobian, its Jacobian entries,
        banded solves and Newton iteration: :mod:`reference.span_kernel` and
        :mod:`reference.span_radau` (need numba), or :func:`reference.span_ode.rhs` and
        :mod:`reference.span_banded`'s own under scipy's Radau; default
        :data:`reference.kernels.DEFAULT_KERNEL`.

    Returns
    -------
    Trajectory
        Coordinates and velocities (n_t, 3n(N-1)); member forces (n_t, S*m) station-major;
        extras ``"max_link_tension_N"``, ``"min_link_tension_N"`` (n_t,) and
        ``"support_reactions_N"`` (n_t, n, 2, 3) [N].
    """
    solver_class, implicit = check_method(method, jac)
    rtol, atol = check_tolerances(rtol, atol, t_end, DEFAULT_RTOL)
    right_hand_side = _right_hand_side(kernel)
    dof = system.n_dof

    def phase(t0: float):
        eq = SpanEquations(system.at(t0))
        f = right_hand_side(eq)
        cls, options = (_solver(eq, method, jac, kernel, f, atol) if implicit
                        else (solver_class, {}))
        return cls, f, options

    # At rest in the iced statics; the shedding is in the weights.
    times, y, dense, status, message, stats, wall = integrate_phases(
        system, method, phase, np.zeros(2 * dof), sample_times(t_end), t_end, n_dof=dof,
        rtol=rtol, atol=atol, max_step=max_step, timeout=timeout)
    eq = SpanEquations(system)  # member forces do not depend on the node values
    times, y, forces, status, message = finish_history(
        times, y, dense, dof, lambda q, v: member_forces(eq, q, v), status, message)
    coords, vels = y[:, :dof], y[:, dof:]
    settings = {"rtol": rtol, "atol": atol, "t_end": t_end, "jacobian": jac if implicit else None,
                "max_step": None if np.isinf(max_step) else max_step,
                "segments": system.segments, "kernel": kernel}
    releases = system.release_instants(t_end)
    if releases:
        settings["release_instants"] = len(releases)
    max_tension, min_tension, reactions = link_histories(eq, coords, vels)
    extras = {"max_link_tension_N": max_tension, "min_link_tension_N": min_tension,
              "support_reactions_N": reactions}
    return Trajectory(
        engine="reference", method=method, settings=settings, times=times, coordinates=coords,
        velocities=vels, member_forces=forces, status=status,
        message=message, stats=stats, wall_time_s=wall, extras=extras,
    )


def _right_hand_side(kernel: str):
    """``eq -> f(t, y)`` of the chosen right-hand side (module docstring of
    :mod:`reference.span_kernel`); a kernel that cannot run here is refused."""
    check_kernel(kernel)
    if kernel == "numpy":
        return lambda eq: (lambda t, y, eq=eq: rhs(t, y, eq))
    from reference.span_kernel import span_rhs  # imports numba: only a span run pays for it
    return span_rhs


def check_kernel(kernel: str) -> None:
    """MethodError unless ``kernel`` is one of :data:`reference.kernels.KERNELS` that can run
    here (the compiled one needs numba)."""
    if kernel not in KERNELS:
        raise MethodError(f"kernel = {kernel!r}: must be one of {', '.join(KERNELS)}")
    if kernel == "compiled" and not COMPILED_AVAILABLE:
        raise MethodError("kernel = 'compiled': needs numba (pip install \"spacer-xcheck[fast]\")")


def check_tolerances(rtol: float | None, atol: float | None, t_end: float,
                     default_rtol: float) -> tuple[float, float]:
    """rtol (default ``default_rtol``) and atol (default :data:`DEFAULT_ATOL`) of a span run,
    or MethodError naming the one that is not a finite number > 0 (t_end too)."""
    rtol = default_rtol if rtol is None else rtol
    atol = DEFAULT_ATOL if atol is None else atol
    if not (np.isfinite(t_end) and t_end > 0):
        raise MethodError(f"t_end = {t_end!r}: must be a finite number > 0 [s]")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(tol) and tol > 0):
            raise MethodError(f"{name} = {tol!r}: must be a finite number > 0")
    return rtol, atol


@threadpool_limits.wrap(limits=BLAS_THREADS, user_api="blas")
def integrate_phases(system, method: str, phase, y_start: np.ndarray, grid: np.ndarray,
                     t_end: float, *, n_dof: int, rtol: float, atol: float, max_step: float,
                     timeout: float | None):
    """A span run through scipy's stepping loop, phase by phase between the release times.

    docs/model.md §16: no step across a release; the run stops at every t_j and restarts with
    the new node values from the state there (velocity unchanged).  BLAS runs on
    :data:`BLAS_THREADS` thread(s) meanwhile, whatever the caller had set.

    Parameters
    ----------
    system
        A span system (bars or frames): its ``release_instants``.
    phase : callable
        ``phase(t0) -> (solver class, f(t, y), options)`` for the phase that starts at t0.
    y_start : numpy.ndarray
        First-order state at t = 0.
    grid : numpy.ndarray
        Sample times of the whole run [s].

    Returns
    -------
    tuple
        (times, states, dense output or None, status, message, solver stats, wall [s]).
    """
    bounds = (0.0, *system.release_instants(t_end), t_end)
    times_parts, y_parts, ts, interpolants = [], [], [0.0], []
    stats: dict = {}
    wall = 0.0
    status, message = None, ""
    for k, (t0, t1) in enumerate(zip(bounds[:-1], bounds[1:])):
        solver_class, f, options = phase(t0)
        inner = grid[(grid > t0) & (grid < t1)]
        phase_grid = np.concatenate([[t0], inner, [t1]])
        left = None if timeout is None else timeout - wall
        if left is not None and left <= 0.0:
            status, message = Status.TIMEOUT, (f"wall-clock limit {timeout:g} s reached at "
                                               f"t = {t0:g} s")
            break
        p_times, p_y, dense, status, message, p_stats, p_wall = step_loop(
            solver_class, method, f, y_start, phase_grid, rtol=rtol, atol=atol,
            max_step=max_step, timeout=left, n_dof=n_dof, options=options)
        first = 0 if k == 0 else 1  # a restart's first sample is the last one of the phase before
        times_parts.append(p_times[first:])
        y_parts.append(p_y[first:])
        if dense is not None:
            ts.extend(dense.ts[1:])
            interpolants.extend(dense.interpolants)
        stats = add_phase_stats(stats, p_stats)
        wall += p_wall
        if not status.ok or len(p_times) < len(phase_grid):
            break
        y_start = p_y[-1]
    dense = OdeSolution(ts, interpolants) if interpolants else None
    return (np.concatenate(times_parts), np.concatenate(y_parts), dense, status, message,
            stats, wall)


def add_phase_stats(total: dict, part: dict) -> dict:
    """Solver counts of two phases added (None, unknown, stays None)."""
    if not total:
        return dict(part)
    return {key: None if total[key] is None or part[key] is None else total[key] + part[key]
            for key in total}


def static_span(system: SpanSystem, q_start: np.ndarray, *,
                tol: float = STATIC_FORCE_TOLERANCE_N,
                max_iterations: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Static equilibrium F(q, v = 0) = 0 by a sparse Newton solve with a line search.

    At v = 0 the forces are conservative, F = -grad(potential) (:func:`energy`), so a step is
    accepted when it lowers the potential enough (Armijo) or the residual norm: far from
    equilibrium the potential keeps the cubic spacer law from throwing the bundle into a
    hugely stretched member (a residual-only merit crawls there), near it the residual decides
    (the potential's change drowns in round-off).

    Parameters
    ----------
    system : SpanSystem
    q_start : numpy.ndarray, shape (3n(N-1),)
        Start coordinates [m], normally the state at t_end (docs/model.md §13).
    tol : float
        Largest accepted nodal force residual [N].
    max_iterations : int

    Returns
    -------
    q : numpy.ndarray, shape (3n(N-1),)
        Equilibrium coordinates [m].
    forces : numpy.ndarray, shape (S*m,)
        Member forces there, station-major [N].

    Raises
    ------
    SpanStaticSolveError
        If the residual does not fall below ``tol``.
    """
    if system.tension_only:
        # A hanging chain at rest has every link taut, where the two laws agree; the smooth
        # linear law keeps Newton off the zero stiffness of links a start state slackens.
        # The end state is checked with the tension-only forces themselves.
        q, _ = static_span(replace(system, tension_only=False), q_start, tol=tol,
                           max_iterations=max_iterations)
        q_start = q
    eq = SpanEquations(system)
    zero = np.zeros(system.n_dof)
    q = np.array(q_start, dtype=float)
    residual = nodal_forces(eq, q, zero)
    potential = float(energy(eq, q, zero))
    for _ in range(max_iterations):
        if float(np.max(np.abs(residual))) <= tol:
            return q, member_forces(eq, q, zero)
        stiffness = sparse.csc_matrix(force_jacobians(eq, q, zero)[0])
        step = _descent_step(stiffness, residual)
        if step is None:
            break
        slope = -float(residual @ step)  # d(potential)/d(alpha) at alpha = 0, negative
        norm = np.linalg.norm(residual)
        alpha = 1.0
        for _ in range(40):
            trial = q + alpha * step
            trial_residual = nodal_forces(eq, trial, zero)
            trial_potential = float(energy(eq, trial, zero))
            if (trial_potential <= potential + 1e-4 * alpha * slope
                    or np.linalg.norm(trial_residual) < (1.0 - 1e-4 * alpha) * norm):
                break
            alpha *= 0.5
        else:
            break
        q, residual, potential = trial, trial_residual, trial_potential
    worst = float(np.max(np.abs(residual)))
    if worst <= tol:
        return q, member_forces(eq, q, zero)
    raise SpanStaticSolveError(f"span static solve did not converge: residual {worst:.3g} N "
                               f"> {tol:.3g} N")


def _descent_step(stiffness: sparse.csc_matrix, residual: np.ndarray) -> np.ndarray | None:
    """Newton step -K^-1 F, regularised (K - mu diag|K|) until it lowers the potential.

    K = dF/dq is negative definite at a stable state; where it is not (a compressed link, a
    member at its zero-stiffness rest length), the shift towards -diag|K| makes the step a
    scaled descent along the force.
    """
    scale = sparse.diags(np.abs(stiffness.diagonal()) + 1e-12)
    shift = 0.0
    for _ in range(20):
        matrix = stiffness - shift * scale if shift else stiffness
        step = -spsolve(sparse.csc_matrix(matrix), residual)
        if np.all(np.isfinite(step)) and float(residual @ step) > 0.0:
            return step
        shift = 1e-3 if shift == 0.0 else 10.0 * shift
    return None
