"""Static equilibrium of the reference formulation: a root solve of the force balance."""

from __future__ import annotations

import numpy as np
from scipy.optimize import root

from reference.lumping import LumpedSystem
from reference.ode import Equations, force_jacobians, member_forces, nodal_forces


class StaticSolveError(RuntimeError):
    """The Newton/root solve found no equilibrium."""


def static_equilibrium(system: LumpedSystem, q_start: np.ndarray, *,
                       tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Solve F(q, v=0) = 0 from a start state (MODEL.md §8: the state at t_end).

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
    sol = root(lambda q: nodal_forces(eq, q, zero), np.asarray(q_start, dtype=float),
               jac=lambda q: force_jacobians(eq, q, zero)[0], method="hybr",
               options={"xtol": 1e-13})
    residual = float(np.max(np.abs(nodal_forces(eq, sol.x, zero))))
    scale = float(np.max(system.weight))
    if not np.all(np.isfinite(sol.x)) or residual > tol * scale:
        raise StaticSolveError(
            f"static solve did not converge: residual {residual:.3g} N > {tol * scale:.3g} N "
            f"({sol.message})")
    return sol.x, member_forces(eq, sol.x, zero)
