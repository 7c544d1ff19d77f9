"""The reference ODE's right-hand side and Jacobian for one state, in plain Python floats.

Every integrator of the reference engine calls the right-hand side once or more per step,
and the implicit ones the Jacobian every few steps, always for a single state of a tiny
system (4n = 8 to 16 numbers).  At that size numpy's per-call overhead is the cost: the
array form of :mod:`reference.ode` makes some 30 numpy calls per right-hand side (29-40 us
on the twin, triple and quad) and the Jacobian's block scatter with ``np.ix_`` over 1 ms.
The same arithmetic on Python floats takes 4-9 us and about 0.1 ms (measured on this
project's machines).  :mod:`reference.ode` stays the definition, in array form for time
stacks and for reading; this module repeats its arithmetic term for term, in the same order
of operations, so both give the same numbers (the tests hold them equal on random states of
every bundle, both spacer branches, both cable laws and both transverse laws).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from reference import cable
from reference.lumping import LumpedSystem, transverse_constants


def cable_load(cable_poly: list, tables, a: int, w: float) -> tuple[float, float]:
    """Vertical cable load P_z(w) [N] and slope [N/m] of subconductor a, on plain floats.

    ``cable_poly``: per subconductor (a1, a2, a3) lists; ``tables``: per subconductor (knots,
    cubic coefficients) lists of a tabulated law, or None for the cubic fit (the array form is
    :func:`reference.ode.cable_vertical_law`).
    """
    if tables is None:
        a1, a2, a3 = cable_poly[a]
        return w * (a1 + w * (a2 + w * a3)), a1 + w * (2.0 * a2 + 3.0 * a3 * w)
    knots, coefficients = tables[a]
    k = min(max(bisect.bisect_left(knots, w) - 1, 0), len(knots) - 2)
    c0, c1, c2, c3 = coefficients[k]
    u = w - knots[k]
    return c0 + u * (c1 + u * (c2 + u * c3)), c1 + u * (2.0 * c2 + 3.0 * u * c3)


def transverse_floats(system) -> list | None:
    """Per subconductor the (q, L, H, EA) floats of its exact transverse law, None for the
    linear one (:func:`reference.lumping.transverse_constants`, as the scalar paths take them).

    ``system`` is a :class:`LumpedSystem` or a frame's CableSet.
    """
    constants = transverse_constants(system)
    if constants is None:
        return None
    q, span, tension, ea = constants
    return [(float(a), span, float(h), float(e)) for a, h, e in zip(q, tension, ea)]


class ScalarRhs:
    """dy/dt and d(dy/dt)/dy of one lumped system for one state y = (x, z, v_x, v_z).

    Parameters
    ----------
    system : LumpedSystem
    reference : numpy.ndarray, shape (2, n)
        Nominal node positions plus the vertical shift [m] (``Equations.reference``).
    tables : tuple of (list, list) or None
        Tabulated cable laws as (knots [m], cubic coefficients) lists per subconductor
        (``Equations.tables``), or None for the cubic fit.
    """

    def __init__(self, system: LumpedSystem, reference: np.ndarray, tables) -> None:
        s = system
        self.n = s.n
        self.members = [(int(i), int(j)) for i, j in s.members]
        self.rest_length = s.rest_length.tolist()
        self.reference_x, self.reference_z = reference[0].tolist(), reference[1].tolist()
        self.transverse_stiffness = s.transverse_stiffness.tolist()
        self.transverse = transverse_floats(s)
        self.cable_poly = s.cable_poly.tolist()
        self.tables = tables
        # Per coordinate (x of every node, then z), as the array form tiles them.
        self.viscous = np.tile(s.structural_damping, 2).tolist()
        self.aero = np.tile(s.aero_damping, 2).tolist()
        self.inv_mass = np.tile(1.0 / s.mass, 2).tolist()
        self.stiffness, self.cubic = float(s.spacer_stiffness), float(s.spacer_cubic)
        self.offset, self.critical = float(s.spacer_offset), float(s.critical_elongation)
        self.damping = float(s.spacer_damping)
        self.member_scale = s.member_scale.tolist()

    def _members(self, x, z, vx, vz):
        """Per member: nodes, unit vector, length, relative velocity, elongation, axial force."""
        for m, (i, j) in enumerate(self.members):
            dx = (x[j] + self.reference_x[j]) - (x[i] + self.reference_x[i])
            dz = (z[j] + self.reference_z[j]) - (z[i] + self.reference_z[i])
            length = math.sqrt(dx * dx + dz * dz)
            ex, ez = dx / length, dz / length
            dvx, dvz = vx[j] - vx[i], vz[j] - vz[i]
            rate = ex * dvx + ez * dvz
            dl = length - self.rest_length[m]
            if abs(dl) < self.critical:
                spring, tangent = self.cubic * dl * dl * dl, 3.0 * self.cubic * dl * dl
            else:  # np.sign(dl) * offset: dl is never 0 on this branch
                spring = (self.offset if dl > 0 else -self.offset) + self.stiffness * dl
                tangent = self.stiffness
            scale = self.member_scale[m]
            spring, tangent = scale * spring, scale * tangent
            yield i, j, ex, ez, length, dvx, dvz, spring + self.damping * rate, tangent

    def _transverse(self, x: list) -> tuple[list, list]:
        """Transverse loads P_x [N] and slopes [N/m] of every cable at displacements x [m].

        The linear law, or the exact one by its plain-float closed form
        (:func:`reference.cable.transverse_load_and_slope_float`; the array form's
        :func:`reference.ode.cable_transverse_law` takes the companion-matrix root, the same
        to round-off).
        """
        if self.transverse is None:
            c_x = self.transverse_stiffness
            return [k * xa for k, xa in zip(c_x, x)], c_x
        pairs = [cable.transverse_load_and_slope_float(xa, *c) for xa, c in zip(x, self.transverse)]
        return [p for p, _ in pairs], [k for _, k in pairs]

    def _cable(self, a: int, w: float) -> tuple[float, float]:
        """Vertical cable load P_z(w) [N] and slope [N/m] of subconductor a."""
        return cable_load(self.cable_poly, self.tables, a, w)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """dy/dt = (v [m/s], acceleration [m/s^2]) at state y [m, m/s]; t [s] is unused."""
        n = self.n
        state = y.tolist()
        x, z, vx, vz = state[:n], state[n:2 * n], state[2 * n:3 * n], state[3 * n:]
        spacer = [0.0] * (2 * n)
        for i, j, ex, ez, _, _, _, force, _ in self._members(x, z, vx, vz):
            fx, fz = force * ex, force * ez
            spacer[i] += fx
            spacer[n + i] += fz
            spacer[j] -= fx
            spacer[n + j] -= fz
        elastic = self._transverse(x)[0]
        elastic += [self._cable(a, z[a])[0] for a in range(n)]
        velocity = state[2 * n:]
        acceleration = [(spacer[r] - elastic[r]
                         - (self.viscous[r] + self.aero[r] * abs(velocity[r])) * velocity[r])
                        * self.inv_mass[r] for r in range(2 * n)]
        return np.array(velocity + acceleration)

    def force_jacobians(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dF/dq and dF/dv of the nodal forces at state y, shape (2n, 2n) each [N/m, N s/m].

        Term for term :func:`reference.ode.force_jacobians`, on plain floats (the static
        solve's Newton matrix and the lower blocks of :meth:`jacobian`); the cable slope is the
        law the forces use (the cubic fit or the tabulated one).
        """
        n = self.n
        n2 = 2 * n
        state = y.tolist()
        x, z, vx, vz = state[:n], state[n:n2], state[n2:3 * n], state[3 * n:]
        kq = [[0.0] * n2 for _ in range(n2)]
        kv = [[0.0] * n2 for _ in range(n2)]
        d = self.damping
        for i, j, ex, ez, length, dvx, dvz, force, tangent in self._members(x, z, vx, vz):
            e = (ex, ez)
            proj = ((1.0 - ex * ex, 0.0 - ex * ez), (0.0 - ez * ex, 1.0 - ez * ez))
            p = (proj[0][0] * dvx + proj[0][1] * dvz, proj[1][0] * dvx + proj[1][1] * dvz)
            km = [[tangent * (e[a] * e[b]) + d * (e[a] * p[b]) / length
                   + force * proj[a][b] / length for b in range(2)] for a in range(2)]
            cm = [[d * (e[a] * e[b]) for b in range(2)] for a in range(2)]
            rows_i, rows_j = (i, n + i), (j, n + j)
            for mat, out in ((km, kq), (cm, kv)):
                for a in range(2):
                    for b in range(2):
                        out[rows_i[a]][rows_j[b]] += mat[a][b]
                        out[rows_i[a]][rows_i[b]] -= mat[a][b]
                        out[rows_j[a]][rows_i[b]] += mat[a][b]
                        out[rows_j[a]][rows_j[b]] -= mat[a][b]
        transverse = self._transverse(x)[1]
        for a in range(n):
            kq[a][a] -= transverse[a]
            kq[n + a][n + a] -= self._cable(a, z[a])[1]
        velocity = state[n2:]
        for r in range(n2):
            kv[r][r] -= self.viscous[r] + 2.0 * self.aero[r] * abs(velocity[r])
        return np.array(kq), np.array(kv)

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """d(dy/dt)/dy, shape (4n, 4n): [[0, I], [M^-1 dF/dq, M^-1 dF/dv]] [1/s^2, 1/s].

        Term for term :func:`reference.ode.force_jacobians` and :func:`reference.ode.jacobian`.
        """
        n2 = 2 * self.n
        kq, kv = self.force_jacobians(y)
        jac = np.zeros((2 * n2, 2 * n2))
        jac[:n2, n2:] = np.eye(n2)
        inv_m = np.array(self.inv_mass)[:, None]
        jac[n2:, :n2] = inv_m * kq
        jac[n2:, n2:] = inv_m * kv
        return jac
