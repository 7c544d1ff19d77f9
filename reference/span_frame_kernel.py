"""The right-hand side of the span with frames, compiled by numba (docs/model.md §13, §15).

The float path (:func:`reference.span_frame_ode.accelerations` on
:class:`reference.span_frame_scalar.FrameStations`) spends about 54 µs a right-hand side on a quad
span of N = 20, most of it Python: placing each clamped node from its frame's coordinates
(19 µs), the frames' Lagrange terms and arrow solves (16 µs) and the glue between them; the
chains' forces take 9 µs compiled.  A run calls it some 130 000 times (quad 30 mm, 5 s: the
Newton iterations and the finite-difference Jacobians), so :func:`_span_frame_rhs` does all of
it in one compiled call: the same clamp positions, the chains' forces from
:func:`reference.span_kernel._span_rhs` with unit masses (its accelerations are then the
forces), and the same frame terms.  Those terms are the float code's own functions compiled
(:func:`reference.frame_scalar.hinge_torque_float`, :func:`~reference.frame_scalar.arm_terms`,
:func:`~reference.frame_scalar.solve_symmetric3`); the loops around them (placing the clamps,
summing each station's arms, the arm block of the arrow solve) are written here as the float
code writes them, operation for operation, on arrays instead of lists.  numba does not
reassociate or fuse floating-point operations (no ``fastmath``), so the result is the float
path's bit for bit (``tests/test_span_frame_kernel.py``), and a run with it takes the same
steps.

Imported only when the span with frames runs with ``kernel="compiled"``
(:class:`reference.span_frame_ode.SpanFrameEquations`), i.e. with numba installed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from reference.frame_scalar import arm_terms, hinge_torque_float, solve_symmetric3
from reference.span_kernel import _span_rhs, rhs_arguments


def chain_arguments(eq) -> tuple:
    """:func:`reference.span_kernel._span_rhs`'s arguments after the state with every inverse
    mass 1, so that its accelerations are the chains' forces [N], to the bit.

    Parameters
    ----------
    eq : reference.span_ode.SpanEquations
    """
    return rhs_arguments(eq)[:-1] + (np.ones(eq.system.n_dof),)   # inv_mass is the last


# The frames' terms are the float code's own functions, compiled: one definition for both paths.
_hinge_torque = njit(cache=True, inline="always")(hinge_torque_float)
_arm_terms = njit(cache=True, inline="always")(arm_terms)
_solve_symmetric3 = njit(cache=True, inline="always")(solve_symmetric3)


@njit(cache=True)
def _span_frame_rhs(y, n_kept, kept, inv_mass_kept, slaved_x, slaved_z, node_mass, hinge, arm,
                    nominal, constants, chain):
    """dy/dt of the span with frames for one first-order state y = (Q, U) [SI units].

    Parameters
    ----------
    y : numpy.ndarray
        (2 k,): the minimal coordinates and their rates.
    n_kept : int
    kept : numpy.ndarray
        Chain coordinates that are minimal coordinates (n_kept,), int.
    inv_mass_kept : numpy.ndarray
        Their inverse masses [1/kg].
    slaved_x, slaved_z : numpy.ndarray
        (S, n) chain coordinates of each station's clamped nodes, int.
    node_mass : numpy.ndarray
        (S, n) the clamped nodes' masses [kg].
    hinge, arm, nominal : numpy.ndarray
        (n, 2) the hinge offsets h0 [m], arm directions e0 [-] and the clamps' rest
        positions (X_i, Z_i) [m] of the frame.
    constants : numpy.ndarray
        a, g, m_arm, j_arm, m_frame, j_frame, K_theta, K_stop, psi_b, c_theta and the frame
        centre's x, z (:func:`frame_constants`).
    chain : tuple
        :func:`chain_arguments`.
    """
    a, g, m_arm, j_arm = constants[0], constants[1], constants[2], constants[3]
    m_frame, j_frame = constants[4], constants[5]
    k_hinge, k_stop, block, c_hinge = constants[6], constants[7], constants[8], constants[9]
    centre_x, centre_z = constants[10], constants[11]
    k = y.shape[0] // 2
    stations, n = slaved_x.shape
    width = n + 3
    dof = kept.shape[0] + 2 * stations * n
    nodes = np.empty(2 * dof)
    for j in range(n_kept):
        nodes[kept[j]] = y[j]
        nodes[dof + kept[j]] = y[k + j]
    # reference.span_frame_scalar.FrameStations.place: every clamp and its arm's geometry.
    geometry = np.empty((stations, n, 11))
    for s in range(stations):
        base = n_kept + s * width
        xc, zc, phi = y[base], y[base + 1], y[base + 2]
        uxc, uzc, uphi = y[k + base], y[k + base + 1], y[k + base + 2]
        cp, sp = math.cos(phi), math.sin(phi)
        for i in range(n):
            hx0, hz0 = hinge[i, 0], hinge[i, 1]
            ex0, ez0 = arm[i, 0], arm[i, 1]
            beta, ub = y[base + 3 + i], y[k + base + 3 + i]
            cb, sb = math.cos(beta), math.sin(beta)
            hx, hz = cp * hx0 + sp * hz0, -sp * hx0 + cp * hz0
            dhx, dhz = -sp * hx0 + cp * hz0, -cp * hx0 - sp * hz0
            ex, ez = cb * ex0 + sb * ez0, -sb * ex0 + cb * ez0
            dex, dez = -sb * ex0 + cb * ez0, -cb * ex0 - sb * ez0
            ix, iz = slaved_x[s, i], slaved_z[s, i]
            nodes[ix] = (centre_x + xc + hx + a * ex) - nominal[i, 0]
            nodes[iz] = (centre_z + zc + hz + a * ez) - nominal[i, 1]
            nodes[dof + ix] = uxc + uphi * dhx + a * ub * dex
            nodes[dof + iz] = uzc + uphi * dhz + a * ub * dez
            row = geometry[s, i]
            row[0], row[1], row[2], row[3] = hx, hz, dhx, dhz
            row[4], row[5], row[6], row[7] = ex, ez, dex, dez
            row[8], row[9], row[10] = beta - phi, ub - uphi, ub
    force = _span_rhs(nodes, *chain)[dof:]
    out = np.empty(2 * k)
    for j in range(k):
        out[j] = y[k + j]
    for j in range(n_kept):
        out[k + j] = force[kept[j]] * inv_mass_kept[j]
    # FrameStations.accelerations, with reference.frame_scalar's arm_terms and solve_arrow.
    columns = np.empty((n, 3))
    f_arm = np.empty(n)
    diag = np.empty(n)
    for s in range(stations):
        uphi = y[k + n_kept + s * width + 2]
        w2 = uphi * uphi
        f0, f1, f2 = 0.0, m_frame * g, 0.0
        a02 = a12 = 0.0
        a22 = j_frame
        total = m_frame + n * m_arm
        for i in range(n):
            m = node_mass[s, i]
            total += m
            fx, fz = force[slaved_x[s, i]], force[slaved_z[s, i]]
            row = geometry[s, i]
            hx, hz, dhx, dhz = row[0], row[1], row[2], row[3]
            ex, ez, dex, dez = row[4], row[5], row[6], row[7]
            torque = _hinge_torque(row[8], row[9], k_hinge, k_stop, block, c_hinge)
            onx, onz, on_phi, on_arm, on_hinge, b0, b1, b2_, arm_diag = _arm_terms(
                a, g, m_arm, j_arm, torque, fx, fz, m, w2, hx, hz, dhx, dhz, ex, ez, dex, dez,
                row[10])
            f_arm[i], diag[i] = on_arm, arm_diag
            f0 += onx
            f1 += onz
            f2 += on_phi
            a02 += on_hinge * dhx
            a12 += on_hinge * dhz
            a22 += on_hinge * (dhx * dhx + dhz * dhz)
            columns[i, 0], columns[i, 1], columns[i, 2] = b0, b1, b2_
        s00, s01, s02, s11, s12, s22 = total, 0.0, a02, total, a12, a22
        r0, r1, r2 = f0, f1, f2
        for i in range(n):
            b0, b1, b2_, fa, d = columns[i, 0], columns[i, 1], columns[i, 2], f_arm[i], diag[i]
            s00 -= b0 * b0 / d
            s01 -= b0 * b1 / d
            s02 -= b0 * b2_ / d
            s11 -= b1 * b1 / d
            s12 -= b1 * b2_ / d
            s22 -= b2_ * b2_ / d
            r0 -= b0 * fa / d
            r1 -= b1 * fa / d
            r2 -= b2_ * fa / d
        ax, az, aphi = _solve_symmetric3(s00, s01, s02, s11, s12, s22, r0, r1, r2)
        at = k + n_kept + s * width
        out[at], out[at + 1], out[at + 2] = ax, az, aphi
        for i in range(n):
            out[at + 3 + i] = (f_arm[i] - (columns[i, 0] * ax + columns[i, 1] * az
                                           + columns[i, 2] * aphi)) / diag[i]
    return out


def frame_constants(eqf) -> np.ndarray:
    """The frame's constants in :func:`_span_frame_rhs`'s order (SI units)."""
    f = eqf.system.frame
    return np.array([f.arm_length, f.gravity, f.arm_mass, f.arm_inertia, f.frame_mass,
                     f.frame_inertia, f.hinge_stiffness, f.stop_stiffness, f.block_angle,
                     f.hinge_damping, *f.centre], dtype=float)


def span_frame_rhs(eqf):
    """``f(t, y)`` of the span with frames for scipy's integrators, on :func:`_span_frame_rhs`.

    Parameters
    ----------
    eqf : reference.span_frame_ode.SpanFrameEquations
    """
    frame = eqf.system.frame
    arguments = (int(eqf.n_kept), np.ascontiguousarray(eqf.kept, dtype=np.int64),
                 np.ascontiguousarray(eqf.inv_mass_kept, dtype=float),
                 np.ascontiguousarray(eqf.slaved_x, dtype=np.int64),
                 np.ascontiguousarray(eqf.slaved_z, dtype=np.int64),
                 np.ascontiguousarray(eqf.node_mass, dtype=float),
                 np.ascontiguousarray(frame.hinge_offset, dtype=float),
                 np.ascontiguousarray(frame.arm_direction, dtype=float),
                 np.ascontiguousarray(eqf.nominal, dtype=float), frame_constants(eqf),
                 chain_arguments(eqf.chain_equations))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        # C-ordered, as span_kernel's: one layout, one compile.
        return _span_frame_rhs(np.ascontiguousarray(y), *arguments)

    return f
