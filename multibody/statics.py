"""Static equilibrium and linearisation of the Exudyn spacer model.

* :func:`static_equilibrium`: Exudyn's own static solver (``mbs.SolveStatic``, Newton on the
  force balance) started from a given state with zero velocities.  The damping terms see the
  stored initial velocities, so they are set to zero explicitly.  A failed solve leaves the
  starting state in place, so failure is detected from the exception, never from the numbers;
  and since Newton's test is relative to the start residual, a "converged" result's own
  residual (Exudyn's right-hand side, :func:`static_residual`) is checked as well, with up to
  :data:`MAX_RESTARTS` Newton restarts from the result.
* :func:`eigenvalues`: eigenvalues of the first-order system matrix

      A = [[0, I], [-M^-1 K, -M^-1 D]],   K = -d(f)/dq,  D = -d(f)/dv,

  the Jacobian of ``(q, v)' = (v, M^-1 f(q, v))`` at the state (q, v = 0).  M, K and D come
  from Exudyn (``mbs.ComputeLinearizedSystem``: the static solver's mass matrix and its ODE2
  right-hand-side Jacobians, which for user-function connectors are forward differences, so
  K is good to ~1e-6 of max |K|, see :func:`static_settings`).
  This is the same quantity as the eigenvalues of the reference side's first-order Jacobian
  ``[[0, I], [M^-1 dF/dq, M^-1 dF/dv]]``; the Exudyn y = -z flip is a similarity transform and
  leaves them unchanged.  Complex, in rad/s; an undamped mode of frequency f Hz gives
  +-2 pi f i.
"""

from __future__ import annotations

import numpy as np
import exudyn as exu

from reference.common import runaway_reason
from reference.lumping import LumpedSystem
from reference.result import StaticSolveError

from multibody.build import Model, build, from_exudyn
from multibody.settings import quiet, silent_settings

__all__ = ["StaticSolveError", "eigenvalues", "linearized_system", "static_equilibrium",
           "static_residual"]


def _model_at(system: LumpedSystem, q: np.ndarray, uf: str, model: Model | None = None) -> Model:
    q = np.asarray(q, dtype=float)
    if q.shape != (system.n_dof,):
        raise ValueError(f"q has shape {q.shape}: must be ({system.n_dof},), order (x..., z...)")
    if not np.all(np.isfinite(q)):
        raise ValueError("q must be finite")
    if model is None:
        model = build(system, uf=uf)
    else:
        if model.system is not system:
            raise ValueError("model: is not built from this system (model.system)")
        # A prebuilt (possibly changed) model: take in added items, restart from its own
        # initial values, then overwrite the project's coordinates.
        model.mbs.Assemble()
    # After Assemble (done by build): Assemble would re-read the nodes' initial values.
    model.set_initial_state(q, np.zeros(system.n_dof))
    return model


NEWTON_ABSOLUTE_TOLERANCE = 1e-10
"""Exudyn Newton's absolute residual tolerance, relative to the largest weight m_i g.

Exudyn's default 1e-10 N is below the round-off of forces of order 1e4 N: started at an
equilibrium (the settled end of a run, residual ~1e-5 N at 60 mm of ice) Newton could never
meet it and the solver gave up ("reduction of step size reached minimum step size")."""


def static_settings(weight_scale: float = 1.0) -> exu.SimulationSettings:
    """Silent ``SolveStatic`` settings: full load at once, Newton's absolute tolerance
    :data:`NEWTON_ABSOLUTE_TOLERANCE` times ``weight_scale`` (the largest weight [N])."""
    ss = silent_settings()                  # no time history in a static solve
    st = ss.staticSolver
    st.numberOfLoadSteps = 1                # full load at once: started near the equilibrium
    st.newton.relativeTolerance = 1e-12
    st.newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE * weight_scale
    st.newton.maxIterations = 50
    # Forward-difference step of the UF connectors' Jacobians, relative to max(|q|, 0.01 m).
    # Exudyn's 1e-7 leaves K off by ~4e-5 (relative to max |K|, checked against a central
    # difference of the closed-form forces, quad 30 mm at its static equilibrium); 1e-9 gives
    # ~1e-6, the forward-difference optimum (1e-10 is worse again: round-off).
    st.newton.numericalDifferentiation.relativeEpsilon = 1e-9
    return ss


def ode2_residual(model, ss: exu.SimulationSettings) -> np.ndarray:
    """Exudyn's own force residual of the model's ODE2 coordinates at their current state [N],
    Exudyn's order; ``model`` is any built model with ``mbs`` and ``n_ode2`` (lumped or span)."""
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(model.mbs, ss)
    try:
        solver.ComputeODE2RHS(model.mbs)
        return np.asarray(solver.GetSystemResidual())[:model.n_ode2]
    finally:
        solver.FinalizeSolver(model.mbs, ss)


def _residual(model: Model, q: np.ndarray) -> np.ndarray:
    # Exudyn's own ODE2 right-hand side (connector forces + loads) at (q, v = 0).
    system = model.system
    model.set_initial_state(q, np.zeros(system.n_dof))
    rhs = ode2_residual(model, static_settings())
    xy = np.array([rhs[i:i + 2] for i in model.ode2_index])
    return from_exudyn(system, xy)


def static_residual(system: LumpedSystem, q: np.ndarray, *, uf: str = "symbolic") -> np.ndarray:
    """Net static force on every mass at (q, v = 0), from Exudyn's right-hand side.

    Returns
    -------
    numpy.ndarray, shape (2n,)
        ``(F_x..., F_z...)`` [N], z down; zero at an equilibrium.
    """
    return _residual(_model_at(system, q, uf), np.asarray(q, dtype=float))


RESIDUAL_TOLERANCE = 1e-8
"""Accepted max |residual| of a static solution, relative to the largest weight m_i g."""


MAX_RESTARTS = 2
"""Newton restarts from the static solver's own result when its residual is too large."""


def _solve_static(model: Model) -> None:
    try:
        with quiet():
            model.mbs.SolveStatic(static_settings(float(np.max(model.system.weight))))
    except exu.SolverError as exc:
        solver = model.mbs.sys.get("staticSolver")
        reason = solver.GetErrorString().strip() if solver is not None else ""
        raise StaticSolveError(f"Exudyn's static solver failed from the given start: "
                               f"{reason or exc}") from None


def static_equilibrium(system: LumpedSystem, q_start: np.ndarray, *,
                       uf: str = "symbolic", model: Model | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Static equilibrium by Exudyn's static solver, started from ``q_start`` at rest.

    Parameters
    ----------
    system : LumpedSystem
    q_start : numpy.ndarray, shape (2n,)
        Start coordinates ``(x..., z...)`` [m], e.g. the final state of a dynamic run.
    uf : {"symbolic", "python"}
        Ignored with a ``model``.
    model : Model, optional
        A prebuilt (possibly changed) model of ``system`` to solve instead of a fresh build,
        so that the equilibrium is the changed model's.  Its initial state is restored to the
        release state afterwards (``mbs.Assemble()``).

    Returns
    -------
    q : numpy.ndarray, shape (2n,)
        Equilibrium coordinates [m] (project convention).
    forces : numpy.ndarray, shape (m,)
        Axial member forces there [N], tension positive: the spacer connectors' own
        ``ForceLocal`` output, never a recomputation.

    Raises
    ------
    StaticSolveError
        If Exudyn's static solver stops without converging, returns a runaway state, or
        leaves a residual above :data:`RESIDUAL_TOLERANCE` times the largest weight.
    """
    if model is None:
        return _equilibrium(_model_at(system, q_start, uf), system)
    try:
        return _equilibrium(_model_at(system, q_start, uf, model), system)
    finally:
        model.mbs.Assemble()        # back to the release state for the next solve


def _equilibrium(model: Model, system: LumpedSystem) -> tuple[np.ndarray, np.ndarray]:
    scale = float(np.max(system.weight))
    residual = float("inf")
    # Exudyn's Newton test is relative to the start residual, so from a far start it can stop
    # at a state that is close to, but not at, the equilibrium: check the result itself and
    # restart Newton from it (then the start residual is small and it converges in 1-3 steps).
    for _ in range(MAX_RESTARTS + 1):
        _solve_static(model)
        q = model.current_coordinates()
        # Read the connectors now: the residual check below re-sets the model's state.
        forces = np.array([float(np.ravel(model.mbs.GetObjectOutput(
            c, exu.OutputVariableType.ForceLocal))[0]) for c in model.spacer_connectors])
        blown = runaway_reason(q[None, :])
        if blown is not None:
            raise StaticSolveError(f"Exudyn's static solver returned an implausible state: {blown}")
        residual = float(np.max(np.abs(_residual(model, q))))   # also sets q as the new start
        if residual <= RESIDUAL_TOLERANCE * scale:
            return q, forces
    raise StaticSolveError(f"Exudyn's static solver stopped at a residual of {residual:.3g} N "
                           f"(> {RESIDUAL_TOLERANCE:g} x max weight {scale:.4g} N) after "
                           f"{MAX_RESTARTS} restarts")


def linearized_system(system: LumpedSystem, q: np.ndarray, *,
                      uf: str = "symbolic") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exudyn's M, K = -df/dq, D = -df/dv at (q, v = 0), in the project's coordinate order.

    Returns
    -------
    (M, K, D) : numpy.ndarray, each (2n, 2n)
        Rows/columns ordered ``(x..., z...)``, z down (the y-flip applied to K and D: a
        diagonal sign change S K S with S = diag(1..1, -1..-1), M unchanged).
    """
    model = _model_at(system, q, uf)
    with quiet():
        mass, stiff, damp = model.mbs.ComputeLinearizedSystem(static_settings())
    n = system.n
    # Exudyn index of each project coordinate: x_i -> node i's first, z_i -> its second.
    index = np.array([model.ode2_index[i] for i in range(n)]
                     + [model.ode2_index[i] + 1 for i in range(n)])
    sign = np.concatenate([np.ones(n), -np.ones(n)])
    flip = np.outer(sign, sign)

    def reorder(a):
        return np.asarray(a)[np.ix_(index, index)] * flip
    return reorder(mass), reorder(stiff), reorder(damp)


def eigenvalues(system: LumpedSystem, q: np.ndarray, *, uf: str = "symbolic",
                damped: bool = True) -> np.ndarray:
    """Eigenvalues of the linearised first-order system at (q, v = 0).

    Parameters
    ----------
    system : LumpedSystem
    q : numpy.ndarray, shape (2n,)
        Linearisation point [m].
    uf : {"symbolic", "python"}
    damped : bool
        If False, D is set to zero (the undamped system: purely imaginary pairs +-i omega).

    Returns
    -------
    numpy.ndarray of complex, shape (4n,)
        Eigenvalues of ``[[0, I], [-M^-1 K, -M^-1 D]]`` [rad/s], sorted by |imaginary part|,
        then imaginary part, then real part (conjugate pairs adjacent, slow modes first).
    """
    mass, stiff, damp = linearized_system(system, q, uf=uf)
    size = mass.shape[0]
    inv_m = np.linalg.inv(mass)
    a = np.block([[np.zeros((size, size)), np.eye(size)],
                  [-inv_m @ stiff, -inv_m @ damp if damped else np.zeros((size, size))]])
    lam = np.linalg.eigvals(a).astype(complex)
    order = np.lexsort((lam.real, lam.imag, np.abs(lam.imag)))
    return lam[order]
