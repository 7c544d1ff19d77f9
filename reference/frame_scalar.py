"""The frame model's right-hand side for one state on plain Python floats (the integrators' path).

The array form of :mod:`reference.frame_ode` is the definition; it broadcasts over time stacks
and costs about 0.6 ms per single state (some 80 numpy calls on 2 x 2 blocks and a 7 x 7
solve).  Integrators call the right-hand side tens of thousands of times per run, so this
module repeats the same terms on floats and solves M u' = f by its structure instead: the arms
do not couple with each other, so M is an "arrow",

    M = [[A, B], [B^T, D]],   A (3 x 3, frame), B (3 x n), D = diag(D_i) (arms),

and ``(A - B D^-1 B^T) u'_frame = f_frame - B D^-1 f_arms`` (3 x 3, Cramer's rule), then
``u'_arm i = (f_arm i - B_i . u'_frame) / D_i``.  The tests hold it equal to the array form
on random states of every bundle, both hinge branches, both cable laws and both transverse
laws.
"""

from __future__ import annotations

import math

import numpy as np

from reference import cable
from reference.frame_system import CableSet, FrameSystem
from reference.scalar_rhs import cable_load, transverse_floats


class FrameRhs:
    """dy/dt of the frame model for one state y = (q, u), q = (x_C, z_C, phi, beta...).

    Parameters
    ----------
    system : FrameSystem
    cables : CableSet
        The cable ties in force (after the release, or all iced for the statics).
    """

    def __init__(self, system: FrameSystem, cables: CableSet) -> None:
        s = system
        self.n = s.n
        self.a, self.g = float(s.arm_length), float(s.gravity)
        self.cx0, self.cz0 = (float(c) for c in s.centre)
        self.hinge = s.hinge_offset.tolist()
        self.arm = s.arm_direction.tolist()
        self.anchor_x = s.nominal_x.tolist()
        self.anchor_z = (s.nominal_z + cables.z_shift).tolist()
        self.mass = cables.mass.tolist()
        self.cx = cables.transverse_stiffness.tolist()
        self.transverse = transverse_floats(cables)
        self.d1 = cables.structural_damping.tolist()
        self.d2 = cables.aero_damping.tolist()
        self.poly = cables.cable_poly.tolist()
        self.tables = None if cables.cable_tables is None else [
            (t.knots.tolist(), t.coefficients.tolist()) for t in cables.cable_tables]
        self.m_arm, self.j_arm = float(s.arm_mass), float(s.arm_inertia)
        self.m_frame, self.j_frame = float(s.frame_mass), float(s.frame_inertia)
        self.k_hinge, self.k_stop = float(s.hinge_stiffness), float(s.stop_stiffness)
        self.block, self.c_hinge = float(s.block_angle), float(s.hinge_damping)
        self.total = self.m_frame + self.n * self.m_arm + sum(self.mass)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """(u, u') at state y [m, rad, m/s, rad/s]; t [s] is unused (autonomous)."""
        n, a, g = self.n, self.a, self.g
        k = n + 3
        state = y.tolist()
        xc, zc, phi = state[0], state[1], state[2]
        uxc, uzc, uphi = state[k], state[k + 1], state[k + 2]
        cp, sp = math.cos(phi), math.sin(phi)
        w2 = uphi * uphi
        f0, f1, f2 = 0.0, self.m_frame * g, 0.0
        a02 = a12 = 0.0
        a22 = self.j_frame
        columns, f_arm, diag = [], [], []
        for i in range(n):
            hx0, hz0 = self.hinge[i]
            ex0, ez0 = self.arm[i]
            beta, ub = state[3 + i], state[k + 3 + i]
            cb, sb = math.cos(beta), math.sin(beta)
            hx, hz = cp * hx0 + sp * hz0, -sp * hx0 + cp * hz0          # R(phi) h0
            dhx, dhz = -sp * hx0 + cp * hz0, -cp * hx0 - sp * hz0        # R'(phi) h0
            ex, ez = cb * ex0 + sb * ez0, -sb * ex0 + cb * ez0          # R(beta) e0
            dex, dez = -sb * ex0 + cb * ez0, -cb * ex0 - sb * ez0        # R'(beta) e0
            rx = self.cx0 + xc + hx + a * ex
            rz = self.cz0 + zc + hz + a * ez
            vx = uxc + uphi * dhx + a * ub * dex
            vz = uzc + uphi * dhz + a * ub * dez
            load, _ = cable_load(self.poly, self.tables, i, rz - self.anchor_z[i])
            d1, d2, m = self.d1[i], self.d2[i], self.mass[i]
            wx = rx - self.anchor_x[i]
            px = (self.cx[i] * wx if self.transverse is None
                  else cable.transverse_load_and_slope_float(wx, *self.transverse[i])[0])
            fx = -px - d1 * vx - d2 * vx * abs(vx)
            fz = -load - d1 * vz - d2 * vz * abs(vz)
            torque = hinge_torque_float(beta - phi, ub - uphi, self.k_hinge, self.k_stop,
                                        self.block, self.c_hinge)
            onx, onz, on_phi, on_arm, on_hinge, b0, b1, b2, arm_diag = arm_terms(
                a, g, self.m_arm, self.j_arm, torque, fx, fz, m, w2, hx, hz, dhx, dhz, ex, ez,
                dex, dez, ub)
            f0 += onx
            f1 += onz
            f2 += on_phi
            f_arm.append(on_arm)
            a02 += on_hinge * dhx
            a12 += on_hinge * dhz
            a22 += on_hinge * (hx0 * hx0 + hz0 * hz0)
            columns.append((b0, b1, b2))
            diag.append(arm_diag)
        return np.array(state[k:] + solve_arrow(self.total, a02, a12, a22, (f0, f1, f2),
                                                columns, f_arm, diag))


def arm_terms(a: float, g: float, m_arm: float, j_arm: float, torque: float, fx: float,
              fz: float, m: float, w2: float, hx: float, hz: float, dhx: float, dhz: float,
              ex: float, ez: float, dex: float, dez: float, ub: float) -> tuple:
    """One arm and the point pinned to it in the frame's Lagrange equations (docs/model.md
    §15.1, :mod:`reference.frame_ode`), on floats: the lumped frame's cable tie and every span
    station's clamped chain node alike (:mod:`reference.span_frame_kernel` compiles this same
    function with numba, so it takes floats only and calls nothing).

    Parameters
    ----------
    a, g, m_arm, j_arm : float
        Arm length [m], gravity [m/s^2], the arm's mass [kg] and inertia about its hinge's
        axis through its centre [kg m^2].
    torque : float
        The hinge's torque on the arm [N m] (:func:`hinge_torque_float`).
    fx, fz : float
        Force on the pinned point besides its weight's share of the arm's [N].
    m : float
        Mass of the pinned point [kg].
    w2 : float
        phi'^2 [rad^2/s^2].
    hx, hz, dhx, dhz, ex, ez, dex, dez, ub : float
        The hinge offset R(phi) h0 and its phi-derivative [m], the arm direction R(beta) e0
        and its beta-derivative [-], the arm's rate beta' [rad/s].

    Returns
    -------
    tuple of 9 floats
        The force on the frame in x and z [N], its moment about the frame's phi [N m], the
        generalised force on the arm's beta [N m], the translating mass at the hinge [kg], the
        arm's mass-matrix column against (x_C, z_C, phi) (three entries) and its diagonal entry
        [kg m^2]. The frame's phi-phi entry is the caller's: it is |h0|^2 (the mass at the
        hinge) in either form.
    """
    b2 = ub * ub
    # Each point's force plus its d'Alembert share -m kappa (reference.frame_ode).
    apx = m_arm * (w2 * hx + b2 * (a / 2) * ex)
    apz = m_arm * (g + w2 * hz + b2 * (a / 2) * ez)
    clx = fx + m * (w2 * hx + b2 * a * ex)
    clz = fz + m * (w2 * hz + b2 * a * ez)
    onx, onz = apx + clx, apz + clz
    moment = m_arm * a / 2 + m * a
    return (onx, onz, dhx * onx + dhz * onz - torque,
            dex * ((a / 2) * apx + a * clx) + dez * ((a / 2) * apz + a * clz) + torque,
            m_arm + m, moment * dex, moment * dez, moment * (dhx * dex + dhz * dez),
            j_arm + m_arm * a * a / 4 + m * a * a)


def hinge_torque_float(psi: float, rate: float, k_hinge: float, k_stop: float, block: float,
                       c_hinge: float) -> float:
    """M of one hinge on its arm [N m] (docs/model.md §15), on floats:
    -K_theta psi - K_stop sign(psi) max(|psi| - psi_b, 0) - c_theta psi'."""
    past = abs(psi) - block
    torque = -k_hinge * psi - c_hinge * rate
    if past > 0.0:
        torque -= k_stop * past if psi > 0.0 else -k_stop * past
    return torque


def solve_arrow(total: float, a02: float, a12: float, a22: float, frame_forces, columns,
                f_arm, diag) -> list:
    """u' of M u' = f for the frame's arrow-shaped mass matrix, on floats (module docstring).

    Parameters
    ----------
    total : float
        M[0, 0] = M[1, 1], every mass of the frame model [kg].
    a02, a12, a22 : float
        M[0, 2], M[1, 2], M[2, 2] [kg m, kg m, kg m^2].
    frame_forces : tuple of 3 floats
        f on (x_C, z_C, phi) [N, N, N m].
    columns : list of (float, float, float)
        Per arm, B's column (M[0, 3+i], M[1, 3+i], M[2, 3+i]).
    f_arm, diag : list of float
        Per arm, f on beta_i [N m] and M[3+i, 3+i] [kg m^2].

    Returns
    -------
    list of float
        (x_C'', z_C'', phi'', beta_1'' ... beta_n'').
    """
    # Schur complement of the arm block: S = A - B D^-1 B^T, r = f_A - B D^-1 f_arm.
    s00, s01, s02, s11, s12, s22 = total, 0.0, a02, total, a12, a22
    r0, r1, r2 = frame_forces
    for (b0, b1, b2_), fa, d in zip(columns, f_arm, diag):
        s00 -= b0 * b0 / d
        s01 -= b0 * b1 / d
        s02 -= b0 * b2_ / d
        s11 -= b1 * b1 / d
        s12 -= b1 * b2_ / d
        s22 -= b2_ * b2_ / d
        r0 -= b0 * fa / d
        r1 -= b1 * fa / d
        r2 -= b2_ * fa / d
    ax, az, aphi = solve_symmetric3(s00, s01, s02, s11, s12, s22, r0, r1, r2)
    return [ax, az, aphi] + [(fa - (b0 * ax + b1 * az + b2_ * aphi)) / d
                             for (b0, b1, b2_), fa, d in zip(columns, f_arm, diag)]


def solve_symmetric3(s00: float, s01: float, s02: float, s11: float, s12: float, s22: float,
                     r0: float, r1: float, r2: float) -> tuple:
    """x of S x = r for a symmetric 3 x 3 S (its upper triangle given), by Cramer's rule, on
    floats (:mod:`reference.span_frame_kernel` compiles this same function)."""
    c00 = s11 * s22 - s12 * s12
    c01 = s02 * s12 - s01 * s22
    c02 = s01 * s12 - s02 * s11
    det = s00 * c00 + s01 * c01 + s02 * c02
    return ((c00 * r0 + c01 * r1 + c02 * r2) / det,
            (c01 * r0 + (s00 * s22 - s02 * s02) * r1 + (s01 * s02 - s00 * s12) * r2) / det,
            (c02 * r0 + (s01 * s02 - s00 * s12) * r1 + (s00 * s11 - s01 * s01) * r2) / det)
