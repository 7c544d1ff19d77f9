"""The span frames' terms of one state on plain Python floats (the integrators' numpy path;
:mod:`reference.span_frame_kernel` compiles the same operations, and is held to them bit for bit).

The array form (:mod:`reference.span_frame_ode` on :mod:`reference.frame_ode`) is the definition;
on a single state it is some 60 numpy calls on 2 x 2 blocks per right-hand side, 260 of its
300 us (the chains' forces take 37 us).  This module repeats the frames' terms on floats, as
:mod:`reference.frame_scalar` does for the lumped frame, and solves each station's M u' = f by
its arrow structure (the arms do not couple with each other): the Schur complement of the arm
block, a symmetric 3 x 3 solved by Cramer's rule, then each arm.  The tests hold it equal to
the array form on random states of every bundle and both hinge branches.
"""

from __future__ import annotations

import math

import numpy as np

from reference.frame_scalar import arm_terms, hinge_torque_float, solve_arrow


class FrameStations:
    """Every station's frame for one state: clamp positions first, accelerations after.

    Parameters
    ----------
    eqf : reference.span_frame_ode.SpanFrameEquations
    """

    def __init__(self, eqf) -> None:
        frame = eqf.system.frame
        self.n, self.n_kept, self.k = frame.n, eqf.n_kept, frame.n + 3
        self.stations = eqf.system.n_stations
        self.a, self.g = float(frame.arm_length), float(frame.gravity)
        self.hinge = frame.hinge_offset.tolist()
        self.arm = frame.arm_direction.tolist()
        self.nominal = eqf.nominal.tolist()
        self.slaved_x, self.slaved_z = eqf.slaved_x.tolist(), eqf.slaved_z.tolist()
        self.mass = eqf.node_mass.tolist()
        self.m_arm, self.j_arm = float(frame.arm_mass), float(frame.arm_inertia)
        self.m_frame, self.j_frame = float(frame.frame_mass), float(frame.frame_inertia)
        self.k_hinge, self.k_stop = float(frame.hinge_stiffness), float(frame.stop_stiffness)
        self.block, self.c_hinge = float(frame.block_angle), float(frame.hinge_damping)
        # The lumped frame's centre: its clamps rest at the nominal X_i, Z_i.
        self._centre_x, self._centre_z = (float(c) for c in frame.centre)
        self._arms: list = []

    def place(self, q: list, u: list, q_full: np.ndarray, v_full: np.ndarray) -> None:
        """Write every clamped node's x, z displacement and velocity into the chains' arrays
        for minimal state (q, u) as lists, and keep each arm's kinematics for
        :meth:`accelerations`."""
        n, a = self.n, self.a
        arms = []
        for s in range(self.stations):
            base = self.n_kept + s * self.k
            xc, zc, phi = q[base], q[base + 1], q[base + 2]
            uxc, uzc, uphi = u[base], u[base + 1], u[base + 2]
            cp, sp = math.cos(phi), math.sin(phi)
            station = []
            for i in range(n):
                hx0, hz0 = self.hinge[i]
                ex0, ez0 = self.arm[i]
                beta, ub = q[base + 3 + i], u[base + 3 + i]
                cb, sb = math.cos(beta), math.sin(beta)
                hx, hz = cp * hx0 + sp * hz0, -sp * hx0 + cp * hz0          # R(phi) h0
                dhx, dhz = -sp * hx0 + cp * hz0, -cp * hx0 - sp * hz0        # R'(phi) h0
                ex, ez = cb * ex0 + sb * ez0, -sb * ex0 + cb * ez0          # R(beta) e0
                dex, dez = -sb * ex0 + cb * ez0, -cb * ex0 - sb * ez0        # R'(beta) e0
                # The clamp's displacement from rest: (x_C, z_C) + R(phi) h0 + a R(beta) e0
                # - (h0 + a e0), as reference.span_frame_ode.chain_state (r - nominal).
                ix, iz = self.slaved_x[s][i], self.slaved_z[s][i]
                cx0, cz0 = self.nominal[i]
                q_full[ix] = (self._centre_x + xc + hx + a * ex) - cx0
                q_full[iz] = (self._centre_z + zc + hz + a * ez) - cz0
                v_full[ix] = uxc + uphi * dhx + a * ub * dex
                v_full[iz] = uzc + uphi * dhz + a * ub * dez
                station.append((hx, hz, dhx, dhz, ex, ez, dex, dez, beta - phi, ub - uphi, ub))
            arms.append((uphi, station))
        self._arms = arms

    def accelerations(self, force: np.ndarray) -> list:
        """Every station's frame accelerations (S (n+3) floats) from the chains' nodal forces
        at the state of the last :meth:`place` [m/s^2, rad/s^2]."""
        n, g, m_arm = self.n, self.g, self.m_arm
        out = []
        for s, (uphi, station) in enumerate(self._arms):
            w2 = uphi * uphi
            f0, f1, f2 = 0.0, self.m_frame * g, 0.0
            a02 = a12 = 0.0
            a22 = self.j_frame
            total = self.m_frame + n * m_arm
            columns, f_arm, diag = [], [], []
            for i, geometry in enumerate(station):
                m = self.mass[s][i]
                total += m
                fx, fz = float(force[self.slaved_x[s][i]]), float(force[self.slaved_z[s][i]])
                hx, hz, dhx, dhz, ex, ez, dex, dez, psi, rate, ub = geometry
                torque = hinge_torque_float(psi, rate, self.k_hinge, self.k_stop, self.block,
                                            self.c_hinge)
                onx, onz, on_phi, on_arm, on_hinge, b0, b1, b2, arm_diag = arm_terms(
                    self.a, g, m_arm, self.j_arm, torque, fx, fz, m, w2, hx, hz, dhx, dhz, ex,
                    ez, dex, dez, ub)
                f0 += onx
                f1 += onz
                f2 += on_phi
                f_arm.append(on_arm)
                a02 += on_hinge * dhx
                a12 += on_hinge * dhz
                a22 += on_hinge * (dhx * dhx + dhz * dhz)
                columns.append((b0, b1, b2))
                diag.append(arm_diag)
            out.extend(solve_arrow(total, a02, a12, a22, (f0, f1, f2), columns, f_arm, diag))
        return out
