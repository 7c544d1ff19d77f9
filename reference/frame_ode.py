"""The frame model of docs/model.md §15 in minimal coordinates: Lagrange's equations as an ODE.

Coordinates ``q = (x_C, z_C, phi, beta_1 .. beta_n)`` (n + 3): the frame's translation from
its rest position C, its rotation, and each arm's rotation from rest (the hinge angle is
``psi_i = beta_i - phi``).  Every body point the equations need is of one form,

    p(q) = C + (x_C, z_C) + R(phi) h + b R(beta_i) e_i0,

with h = 0, b = 0 for the frame's centre of mass, h = h_i0 and b = a/2 for arm i's midpoint,
and h = h_i0, b = a for its clamp end, where subconductor i is pinned (a point mass: the pin
only transmits a force).  With R' = R S, S = [[0, 1], [-1, 0]] (so R'' = -R), its velocity
and acceleration are

    p' = J_p u,                 J_p = [I_2 | R'(phi) h | b R'(beta_i) e_i0 in column 3 + i],
    p'' = J_p u' + kappa_p,     kappa_p = -phi'^2 R(phi) h - beta_i'^2 b R(beta_i) e_i0.

The kinetic energy T = 1/2 sum_p m_p |p'|^2 + 1/2 J_f phi'^2 + 1/2 J_a sum_i beta_i'^2 gives
the mass matrix ``M = sum_p m_p J_p^T J_p + diag(0, 0, J_f, J_a, ..., J_a)`` and Lagrange's
equations ``M u' = Q - sum_p m_p J_p^T kappa_p`` with the generalised forces
``Q = sum_p J_p^T F_p`` plus the hinge torques (M_i on beta_i, -M_i on phi).  The forces F_p:
the frame's and the arms' weights (+m g, z down) and, at the clamps, the cable ties of §3, §4
and §6 measured from each cable's own equilibrium, without their own weight (it cancels against
the cable's preload exactly as in the bars ODE, :mod:`reference.ode`).

docs/model.md §15 (and the project's docs/model.md) derive these line by line.  Every function
here broadcasts over leading axes (a time stack of states), so the integrators' single states
and the histories' clamp forces and energies are the same arithmetic.
"""

from __future__ import annotations

import numpy as np

from reference.frame_system import CableSet, FrameSystem, rotation
from reference.ode import cable_transverse_law, cable_vertical_law, transverse_potential

_S = np.array([[0.0, 1.0], [-1.0, 0.0]])
"""R'(a) = R(a) S in (x, z-down) components."""


def _rotate_all(matrix: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """One matrix (..., 2, 2) applied to each of n vectors (n, 2) -> (..., n, 2)."""
    return np.einsum("...ab,nb->...na", matrix, vectors)


def _rotate_each(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Matrix k (..., n, 2, 2) applied to vector k (n, 2) -> (..., n, 2)."""
    return np.einsum("...nab,nb->...na", matrices, vectors)


def kinematics(system: FrameSystem, q: np.ndarray):
    """Rotated hinge offsets and arm directions and their derivatives.

    Parameters
    ----------
    q : numpy.ndarray, shape (..., n + 3)

    Returns
    -------
    h, dh, e, de : numpy.ndarray, shape (..., n, 2)
        R(phi) h_i0, R'(phi) h_i0, R(beta_i) e_i0 and R'(beta_i) e_i0 [m, m, -, -].
    """
    r_phi = rotation(q[..., 2])
    r_beta = rotation(q[..., 3:])
    h = _rotate_all(r_phi, system.hinge_offset)
    dh = _rotate_all(r_phi @ _S, system.hinge_offset)
    e = _rotate_each(r_beta, system.arm_direction)
    de = _rotate_each(r_beta @ _S, system.arm_direction)
    return h, dh, e, de


def clamp_points(system: FrameSystem, q: np.ndarray, u: np.ndarray, moved=None):
    """Positions [m] and velocities [m/s] of the clamp ends (the subconductors), (..., n, 2).

    ``moved``: :func:`kinematics` of q, when the caller has it already."""
    h, dh, e, de = kinematics(system, q) if moved is None else moved
    a = system.arm_length
    centre = system.centre + q[..., None, :2]
    r = centre + h + a * e
    v = u[..., None, :2] + u[..., 2, None, None] * dh + a * u[..., 3:, None] * de
    return r, v


def reported_coordinates(system: FrameSystem, q: np.ndarray, u: np.ndarray,
                         cables: CableSet | None = None):
    """Subconductor displacements and velocities in the lumped convention, (..., 2n) each.

    ``x_i = r_x - X_i``, ``z_i = r_z - (Z_i + z_shift_i)``: from each cable's own equilibrium of
    ``cables`` (default: after the release, as :meth:`FrameSystem.positions` reads them).
    """
    cables = system.cables if cables is None else cables
    r, v = clamp_points(system, q, u)
    x = r[..., 0] - system.nominal_x
    z = r[..., 1] - (system.nominal_z + cables.z_shift)
    return (np.concatenate([x, z], axis=-1),
            np.concatenate([v[..., 0], v[..., 1]], axis=-1))


def hinge_torque(system: FrameSystem, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Torque M_i of every hinge on its arm [N m], damping included (§15); (..., n).

    M = -K_theta psi - K_stop sign(psi) max(|psi| - psi_b, 0) - c_theta psi'.
    """
    psi = q[..., 3:] - q[..., 2, None]
    rate = u[..., 3:] - u[..., 2, None]
    past = np.maximum(np.abs(psi) - system.block_angle, 0.0)
    return (-system.hinge_stiffness * psi - system.stop_stiffness * np.sign(psi) * past
            - system.hinge_damping * rate)


def cable_forces(system: FrameSystem, cables: CableSet, r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cable tie forces on the subconductors [N], without their own weight; (..., n, 2).

    F_x = -P_x(w_x) - d_1 v_x - d_2 v_x |v_x|,  F_z = -P_z(w_z) - d_1 v_z - d_2 v_z |v_z|, with
    w the displacement from the cable's own equilibrium and P_x = c_x w_x or the exact law
    (docs/model.md §3, §4, §6).
    """
    wx = r[..., 0] - system.nominal_x
    wz = r[..., 1] - (system.nominal_z + cables.z_shift)
    load, _ = cable_vertical_law(cables, wz)
    d1, d2 = cables.structural_damping, cables.aero_damping
    fx = -cable_transverse_law(cables, wx)[0] - d1 * v[..., 0] - d2 * v[..., 0] * np.abs(v[..., 0])
    fz = -load - d1 * v[..., 1] - d2 * v[..., 1] * np.abs(v[..., 1])
    return np.stack([fx, fz], axis=-1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def mass_matrix(system: FrameSystem, q: np.ndarray, cables: CableSet) -> np.ndarray:
    """M(q) = sum_p m_p J_p^T J_p + diag(0, 0, J_f, J_a...) [kg, kg m, kg m^2]; (..., n+3, n+3)."""
    return body_mass_matrix(system, q, cables.mass)


def body_mass_matrix(system: FrameSystem, q: np.ndarray, clamp_mass: np.ndarray,
                     moved=None) -> np.ndarray:
    """:func:`mass_matrix` with the masses pinned to the clamps given: (..., n) [kg].

    The span formulation (:mod:`reference.span_frame_ode`) pins a chain's node to each clamp,
    whose mass changes node by node as the ice falls, so the clamp masses carry leading axes
    like q.  ``moved``: :func:`kinematics` of q, when the caller has it already.
    """
    n, a = system.n, system.arm_length
    _, dh, _, de = kinematics(system, q) if moved is None else moved
    m_arm, m_sub = system.arm_mass, np.asarray(clamp_mass)
    on_hinge = m_arm + m_sub                     # both arm points and the clamp sit on h_i0
    arm_moment = m_arm * a / 2 + m_sub * a       # sum of m_p b_p along arm i
    shape = np.broadcast_shapes(q.shape[:-1], m_sub.shape[:-1]) + (n + 3, n + 3)
    mass = np.zeros(shape)
    total = system.frame_mass + n * m_arm + m_sub.sum(axis=-1)
    mass[..., 0, 0] = mass[..., 1, 1] = total
    coupling = np.sum(on_hinge[..., None] * dh, axis=-2)           # (..., 2)
    mass[..., 0:2, 2] = mass[..., 2, 0:2] = coupling
    mass[..., 2, 2] = system.frame_inertia + np.sum(on_hinge * _dot(dh, dh), axis=-1)
    translation = arm_moment[..., None] * de                        # (..., n, 2)
    idx = np.arange(3, n + 3)
    mass[..., 0, idx] = mass[..., idx, 0] = translation[..., 0]
    mass[..., 1, idx] = mass[..., idx, 1] = translation[..., 1]
    mass[..., 2, idx] = mass[..., idx, 2] = arm_moment * _dot(dh, de)
    mass[..., idx, idx] = system.arm_inertia + m_arm * a * a / 4 + m_sub * a * a
    return mass


def generalized_forces(system: FrameSystem, q: np.ndarray, u: np.ndarray,
                       cables: CableSet) -> np.ndarray:
    """Q - sum_p m_p J_p^T kappa_p: every force and velocity term of M u' = ... [N, N m]."""
    r, v = clamp_points(system, q, u)
    return body_forces(system, q, u, cables.mass, cable_forces(system, cables, r, v))


def body_forces(system: FrameSystem, q: np.ndarray, u: np.ndarray, clamp_mass: np.ndarray,
                clamp_force: np.ndarray, moved=None) -> np.ndarray:
    """:func:`generalized_forces` with the masses pinned to the clamps, (..., n) [kg], and the
    forces on them, (..., n, 2) [N], given: the frame's and arms' weights, the hinge torques,
    the velocity terms, and whatever acts on the pinned masses (the lumped model's cable ties,
    or a chain's links, weight and damping in the span formulation).  ``moved``:
    :func:`kinematics` of q, when the caller has it already."""
    n, a, g = system.n, system.arm_length, system.gravity
    h, dh, e, de = kinematics(system, q) if moved is None else moved
    phi_rate2 = (u[..., 2] ** 2)[..., None, None]
    beta_rate2 = (u[..., 3:] ** 2)[..., None]
    m_arm, m_sub = system.arm_mass, np.asarray(clamp_mass)[..., None]
    # Per arm, the net of each point's force and minus its m kappa (a d'Alembert force): the
    # arm midpoint (b = a/2) and the clamp (b = a).
    weight = np.array([0.0, g])
    arm_point = m_arm * (weight + phi_rate2 * h + beta_rate2 * (a / 2) * e)
    clamp = clamp_force + m_sub * (phi_rate2 * h + beta_rate2 * a * e)
    on_hinge = arm_point + clamp                                   # both act through h_i0
    out = np.zeros(on_hinge.shape[:-2] + (n + 3,))
    out[..., 0:2] = np.sum(on_hinge, axis=-2)
    out[..., 1] += system.frame_mass * g                           # the frame's weight at C
    torque = hinge_torque(system, q, u)
    out[..., 2] = np.sum(_dot(dh, on_hinge), axis=-1) - np.sum(torque, axis=-1)
    out[..., 3:] = _dot(de, (a / 2) * arm_point + a * clamp) + torque
    return out


def accelerations(system: FrameSystem, q: np.ndarray, u: np.ndarray,
                  cables: CableSet | None = None) -> np.ndarray:
    """u' = M(q)^-1 (Q - velocity terms) [m/s^2, rad/s^2]; (..., n + 3)."""
    cables = system.cables if cables is None else cables
    forces = generalized_forces(system, q, u, cables)
    return np.linalg.solve(mass_matrix(system, q, cables), forces[..., None])[..., 0]


def rhs(t: float, y: np.ndarray, system: FrameSystem, cables: CableSet) -> np.ndarray:
    """dy/dt of the first-order state y = (q, u), shape (2(n + 3),)."""
    k = system.n_minimal
    q, u = y[:k], y[k:]
    return np.concatenate([u, accelerations(system, q, u, cables)])


def clamp_forces(system: FrameSystem, q: np.ndarray, u: np.ndarray,
                 cables: CableSet | None = None) -> np.ndarray:
    """Pin force on every subconductor from Newton's law of its mass [N]; (..., n, 2).

    F_pin = m_i r_i'' - F_cable_i (its own weight and the cable's preload cancel): the clamp's
    share of the spacer weight, the cable damping and the inertia of the moving mass included.
    """
    cables = system.cables if cables is None else cables
    a = system.arm_length
    acc = accelerations(system, q, u, cables)
    h, dh, e, de = kinematics(system, q)
    r = system.centre + q[..., None, :2] + h + a * e
    v = u[..., None, :2] + u[..., 2, None, None] * dh + a * u[..., 3:, None] * de
    r_dd = (acc[..., None, :2] + acc[..., 2, None, None] * dh + a * acc[..., 3:, None] * de
            - (u[..., 2] ** 2)[..., None, None] * h - (u[..., 3:] ** 2)[..., None] * a * e)
    return cables.mass[:, None] * r_dd - cable_forces(system, cables, r, v)


def mechanical_energy(system: FrameSystem, q: np.ndarray, u: np.ndarray,
                      cables: CableSet | None = None) -> np.ndarray:
    """Kinetic plus potential energy [J] (cubic cable law); conserved with every damping zero.

    The potential of the cable ties is 1/2 c_x w_x^2 (or the exact transverse law's,
    :func:`reference.ode.transverse_potential`) + a1 w^2/2 + a2 w^3/3 + a3 w^4/4 (their own
    weight dropped, as in the forces), the weights of frame and arms -m g z (z down), the
    hinges 1/2 K_theta psi^2 + 1/2 K_stop max(|psi| - psi_b, 0)^2.
    """
    cables = system.cables if cables is None else cables
    a, g = system.arm_length, system.gravity
    mass = mass_matrix(system, q, cables)
    kinetic = 0.5 * np.einsum("...i,...ij,...j->...", u, mass, u)
    r, _ = clamp_points(system, q, u)
    h, _, e, _ = kinematics(system, q)
    wx = r[..., 0] - system.nominal_x
    wz = r[..., 1] - (system.nominal_z + cables.z_shift)
    a1, a2, a3 = cables.cable_poly.T
    cable = np.sum(transverse_potential(cables, wx)
                   + a1 * wz**2 / 2 + a2 * wz**3 / 3 + a3 * wz**4 / 4, axis=-1)
    arm_z = system.centre[1] + q[..., None, 1] + h[..., 1] + (a / 2) * e[..., 1]
    gravity = -g * (system.frame_mass * (system.centre[1] + q[..., 1])
                    + system.arm_mass * np.sum(arm_z, axis=-1))
    psi = q[..., 3:] - q[..., 2, None]
    past = np.maximum(np.abs(psi) - system.block_angle, 0.0)
    hinge = np.sum(0.5 * system.hinge_stiffness * psi**2 + 0.5 * system.stop_stiffness * past**2,
                   axis=-1)
    return kinetic + cable + gravity + hinge
