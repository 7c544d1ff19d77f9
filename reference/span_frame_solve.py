"""Solving the span with frames (docs/model.md §13, §15) with scipy's integrators.

The ODE of :mod:`reference.span_frame_ode` runs through the span's phase loop
(:func:`reference.span_solve.integrate_phases`), phase by phase between the release times of docs/model.md
§16, like :func:`reference.span_solve.solve_span`.  The implicit methods take scipy's
finite-difference Jacobian on the structural pattern of
:func:`reference.span_frame_ode.jacobian_sparsity`, computed on index arrays fixed per phase
(:class:`reference.grouped_differences.GroupedDifferences`: scipy's Jacobian bit for bit,
without its sparse bookkeeping); LSODA, which takes no pattern, its own dense one.  Radau
solves its linear systems through the Schur complement of the coordinates' block, half the
size (:class:`reference.schur_radau.SchurRadau`).

Release (§15): the all-iced static equilibrium with the frames' weight is solved first
(:func:`iced_equilibrium`, a damped Newton on central differences: the hinge law's kink at
the block angle is where a quasi-Newton model stalls, :func:`reference.frame_solve.damped_newton`);
at t = 0 the shedding chain's nodes take their bare values, every coordinate and velocity
unchanged.

Output in the span's layout, so every span metric reads it: ``coordinates``/``velocities``
the chains' node displacements from the iced statics of the bars model (n_t, 3n(N-1)),
``member_forces`` the clamp force |F_pin| on every clamped node (n_t, S n), station-major;
extras as the span's (link tensions, support reactions) and the frame's (hinge rotation and
torque per station and chain, the frames' rotation, their minimal coordinates and velocities
(n_t, S(n+3)), and the last minimal state for the static solve after the run).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from reference.frame_solve import damped_newton
from reference.grouped_differences import GroupedDifferences
from reference.result import StaticResult, StaticSolveError, Trajectory
from reference.schur_radau import SchurRadau
from reference.solve import finish_history
from reference.span_frame_ode import (SpanFrameEquations, chain_state, clamp_forces,
                                      hinge_histories, jacobian_sparsity, rhs, static_residual)
from reference.span_frame_system import SpanFrameSystem, span_frame_sample_times
from reference.span_ode import SpanEquations, link_histories
from reference.kernels import DEFAULT_KERNEL
from reference.span_solve import (DEFAULT_METHOD, STATIC_FORCE_TOLERANCE_N, check_kernel,
                                  check_method, check_tolerances, integrate_phases)

DEFAULT_RTOL = 1e-7
"""Default relative tolerance [-], the lumped frame's: the span's 1e-5 (chosen for the bars)
does not resolve the arms' strikes on their stops.  Triple 60 mm, the clamp forces over
0-0.5 s against rtol 1e-9: 1 337 N off at 1e-5, 4.2 N at 1e-7; a 10 s run at 1e-7 took 64.7 s
CPU (16 653 steps).  Not converged where the arms hover across their stops' kink after the
impact phase (triple 60 mm, 3.54-3.61 s, 0-4 s runs against rtol 1e-9, atol 1e-11): 152 N
off at 1e-7 (49 N outside the engine bar's tube; 61 s CPU), 6.5 N at rtol 1e-8 with this
atol (inside; 77 s CPU; atol 1e-10: 15 N, 161 s; the yardstick 588 s); over 10 s rtol 1e-8
costs 4 % more CPU than 1e-7 (triple and quad 60 mm).  Left at 1e-7 (the numbers of docs/frame.md's study
were made with it); a run there takes ``rtol`` (``--method reference:Radau,rtol=1e-8,...``)."""

SETTINGS = ("rtol", "atol", "t_end", "timeout", "max_step")
"""What :func:`solve_span_frame` takes beyond the method (no ``jac``: finite differences only)."""


def _static(system: SpanFrameSystem, q_start: np.ndarray) -> np.ndarray:
    eqf = SpanFrameEquations(system)
    q = damped_newton(lambda q: static_residual(eqf, q), np.asarray(q_start, dtype=float),
                      STATIC_FORCE_TOLERANCE_N)
    worst = float(np.max(np.abs(static_residual(eqf, q)))) if np.all(np.isfinite(q)) else np.nan
    if not worst <= STATIC_FORCE_TOLERANCE_N:
        raise StaticSolveError(f"span frame static solve did not converge: residual "
                               f"{worst:.3g} > {STATIC_FORCE_TOLERANCE_N:g} N (N and N m)")
    return q


def iced_equilibrium(system: SpanFrameSystem) -> np.ndarray:
    """Minimal coordinates of the all-iced span at rest with its frames [m, rad], from the
    frames unrotated at the bars model's iced statics."""
    chains = system.chains
    iced = replace(system, chains=replace(chains, mass=chains.mass_iced,
                                          weight=chains.mass_iced * chains.gravity))
    return _static(iced, np.zeros(SpanFrameEquations(system).n_minimal))


def _forces_of(eqf: SpanFrameEquations):
    """Clamp-force magnitudes (n_t, S n) of minimal states, one or a time-major stack."""
    def forces(q, u):
        one = np.ndim(q) == 1
        q2, u2 = (q[None], u[None]) if one else (q, u)
        magnitude = np.linalg.norm(clamp_forces(eqf, q2, u2), axis=-1)
        magnitude = magnitude.reshape(len(q2), -1)
        return magnitude[0] if one else magnitude
    return forces


def solve_span_frame(system: SpanFrameSystem, method: str = DEFAULT_METHOD, *,
                     rtol: float | None = None, atol: float | None = None,
                     t_end: float = 60.0, timeout: float | None = None,
                     max_step: float = np.inf, kernel: str = DEFAULT_KERNEL) -> Trajectory:
    """Integrate the span with frames from its release (docs/model.md §13, §15, §16).

    Parameters
    ----------
    system : SpanFrameSystem
    method : {"Radau", "BDF", "LSODA", "RK45", "DOP853"}
    rtol, atol : float, optional
        Tolerances (atol in m, rad and their rates); default :data:`DEFAULT_RTOL` and the
        span's :data:`reference.span_solve.DEFAULT_ATOL`.
    t_end : float
        End time [s].
    timeout : float, optional
        Wall-clock limit [s].
    max_step : float
        Largest step [s].
    kernel : {"compiled", "numpy"}
        The right-hand side: compiled whole, or numpy's chain forces with the frames on floats
        (:class:`SpanFrameEquations`); default :data:`reference.kernels.DEFAULT_KERNEL`, as the
        span's.

    Returns
    -------
    Trajectory
        Module docstring: the span's layout, clamp forces as member forces.
    """
    solver_class, implicit = check_method(method, "fd")
    rtol, atol = check_tolerances(rtol, atol, t_end, DEFAULT_RTOL)
    check_kernel(kernel)
    k = SpanFrameEquations(system).n_minimal

    def phase(t0: float):
        eqf = SpanFrameEquations(system.at(t0), kernel)
        f = lambda t, y, eqf=eqf: rhs(t, y, eqf)  # noqa: E731
        if not implicit or method == "LSODA":        # LSODA takes no pattern
            return solver_class, f, {}
        return ((SchurRadau if method == "Radau" else solver_class), f,
                {"jac": GroupedDifferences(f, jacobian_sparsity(eqf), atol)})

    y_start = np.concatenate([iced_equilibrium(system), np.zeros(k)])
    times, y, dense, status, message, stats, wall = integrate_phases(
        system, method, phase, y_start, span_frame_sample_times(t_end), t_end, n_dof=k,
        rtol=rtol, atol=atol, max_step=max_step, timeout=timeout)
    # The clamp forces after the last release (the node masses of t_end); a propagating shed
    # ends long before the impact phase does (docs/model.md §16).
    eqf = SpanFrameEquations(system.at(t_end))
    times, y, forces, status, message = finish_history(times, y, dense, k, _forces_of(eqf),
                                                       status, message)
    q_min, u_min = y[:, :k], y[:, k:]
    coords, vels = chain_state(eqf, q_min, u_min)
    max_tension, min_tension, reactions = link_histories(SpanEquations(system.chains), coords,
                                                         vels)
    psi, torque, phi = hinge_histories(eqf, q_min, u_min)
    settings = {"rtol": rtol, "atol": atol, "t_end": t_end,
                "jacobian": "fd" if implicit else None,
                "max_step": None if np.isinf(max_step) else max_step,
                "segments": system.segments, "kernel": kernel}
    releases = system.release_instants(t_end)
    if releases:
        settings["release_instants"] = len(releases)
    extras = {"max_link_tension_N": max_tension, "min_link_tension_N": min_tension,
              "support_reactions_N": reactions, "hinge_rotation_deg": psi,
              "hinge_torque_Nm": torque, "frame_rotation_deg": phi,
              "frame_coordinates": q_min[:, eqf.n_kept:], "frame_velocities": u_min[:, eqf.n_kept:],
              "final_minimal": y[-1].copy()}
    return Trajectory(engine="reference", method=method, settings=settings, times=times,
                      coordinates=coords, velocities=vels, member_forces=forces, status=status,
                      message=message, stats=stats, wall_time_s=wall, extras=extras)


def static_span_frame(system: SpanFrameSystem, trajectory: Trajectory) -> StaticResult:
    """The static equilibrium after the run (§8), from its final state.

    Returns
    -------
    StaticResult
        ``coordinates``: the chains' node displacements (3n(N-1),) [m]; ``forces``: the clamp
        forces |F_pin| there (S n,) [N]; or the reason the solve failed.
    """
    eqf = SpanFrameEquations(system)
    k = eqf.n_minimal
    try:
        q = _static(system, trajectory.extras["final_minimal"][:k])
    except StaticSolveError as exc:
        return StaticResult(None, None, str(exc))
    zero = np.zeros(k)
    coords, _ = chain_state(eqf, q, zero)
    return StaticResult(coords, _forces_of(eqf)(q, zero), "converged")
