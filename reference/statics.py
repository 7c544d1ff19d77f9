"""Static equilibrium of the reference formulation: a root solve of the force balance."""

from __future__ import annotations

import numpy as np
from scipy.optimize import root

from reference.lumping import LumpedSystem
from reference.ode import Equations, member_forces, nodal_forces
from reference.result import StaticSolveError


def static_equilibrium(system: LumpedSystem, q_start: np.ndarray, *,
                       tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Solve F(q, v=0) = 0 from a start state (docs/model.md §8: the state at t_end).

    Parameters
    ----------
    system : LumpedSystem
    q_start : numpy.ndarray, shape (2n,)
        Start coordinates [m], normally the end of a long run.
    tol : float
        Required residual, relative to the largest cable weight m_i g.

    Returns
    -------
    q : numpy.ndarray, shape (2n,)
        Equilibrium coordinates [m].
    forces : numpy.ndarray, shape (m,)
        Member forces there [N].

    Raises
    ------
    StaticSolveError
        If the solve does not converge to the tolerance.
    """
    eq = Equations(system)
    zero = np.zeros(system.n_dof)

    def residual(q):
        return nodal_forces(eq, q, zero)

    def stiffness(q):
        # The plain-float Jacobian (reference.scalar_rhs): the array form's 4x cost is most of
        # a static solve that starts from a state still swinging (hundreds of LM iterations).
        return eq.one_state.force_jacobians(np.concatenate([q, zero]))[0]

    # Levenberg-Marquardt: Powell's hybrid method stalls from states still swinging (t_end of
    # a few seconds), LM reached the same equilibrium from every start tried.
    sol = root(residual, np.asarray(q_start, dtype=float), jac=stiffness, method="lm",
               options={"xtol": 1e-14, "ftol": 1e-14})
    q = sol.x
    for _ in range(3):  # Newton polish: quadratic convergence once LM is close
        if not np.all(np.isfinite(q)):
            break
        q = q - np.linalg.lstsq(stiffness(q), residual(q), rcond=None)[0]
    worst = float(np.max(np.abs(residual(q)))) if np.all(np.isfinite(q)) else float("nan")
    scale = float(np.max(system.weight))
    if not worst <= tol * scale:
        raise StaticSolveError(
            f"static solve did not converge: residual {worst:.3g} N > {tol * scale:.3g} N "
            f"({sol.message})")
    return q, member_forces(eq, q, zero)
