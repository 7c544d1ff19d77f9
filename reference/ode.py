"""The reference formulation: equations of motion as a first-order ODE (docs/model.md §3-7).

State ``y = (q, v)`` with ``q = (x_1..x_n, z_1..z_n)`` (see :mod:`reference.lumping`).
Gravity is dropped: the +m g of the equation of motion and the -m g preload of the
vertical cable spring cancel exactly (docs/model.md §3), so the vertical spring force
is just ``-P_z(z)``.  (The Exudyn formulation keeps both terms; agreement shows
the cancellation.)

Everything is written for one state in array form; :func:`member_forces` and
:func:`spacer_law` also broadcast over a leading time axis for post-processing.  What the
integrators call, :func:`rhs` and :func:`jacobian`, is the same arithmetic on plain Python
floats (:mod:`reference.scalar_rhs`, several times faster for these tiny systems); the tests
hold the two forms equal.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from reference import cable
from reference.lumping import LumpedSystem, transverse_constants
from reference.scalar_rhs import ScalarRhs


@dataclass(frozen=True)
class Equations:
    """Precomputed arrays for fast right-hand sides of one lumped system.

    Parameters
    ----------
    system : LumpedSystem
    """

    system: LumpedSystem

    def __post_init__(self) -> None:
        s = self.system
        n = s.n
        i, j = s.members[:, 0], s.members[:, 1]
        incidence = np.zeros((len(i), n))
        incidence[np.arange(len(i)), i] = 1.0
        incidence[np.arange(len(i)), j] = -1.0
        # Member k pushes +F e on i and -F e on j: nodal force = incidence^T (F e).  A matrix
        # product keeps the array form (time stacks, statics) to a few numpy calls.
        setattr_ = object.__setattr__
        setattr_(self, "incidence", incidence)
        setattr_(self, "ends", (i, j))
        setattr_(self, "inv_mass", np.tile(1.0 / s.mass, 2))
        setattr_(self, "reference", np.stack([s.nominal_x, s.nominal_z + s.z_shift]))
        setattr_(self, "viscous", np.tile(s.structural_damping, 2))
        setattr_(self, "aero", np.tile(s.aero_damping, 2))
        # Tabulated cable laws as plain lists for the scalar lookup of tabulated_load.
        setattr_(self, "tables", None if s.cable_tables is None else tuple(
            (t.knots.tolist(), t.coefficients.tolist()) for t in s.cable_tables))
        # The integrators' hot path: the same arithmetic for one state on plain floats.
        setattr_(self, "one_state", ScalarRhs(s, self.reference, self.tables))


def spacer_law(system: LumpedSystem, elongation, scale=1.0):
    """Spring force F_s(Delta l) and tangent dF_s/dDelta l of a member (docs/model.md §5).

    Parameters
    ----------
    elongation : float or numpy.ndarray
        Delta l [m].
    scale : float or numpy.ndarray
        The members' ``member_scale`` [-], broadcast against ``elongation`` (1: the constants
        as built with l_s).

    Returns
    -------
    force : numpy.ndarray
        [N], tension positive.
    tangent : numpy.ndarray
        [N/m].
    """
    dl = np.asarray(elongation, dtype=float)
    inner = np.abs(dl) < system.critical_elongation
    tangent = np.where(inner, 3.0 * system.spacer_cubic * dl * dl, system.spacer_stiffness)
    return spacer_force(system, dl, inner, scale), scale * tangent


def spacer_force(system: LumpedSystem, dl: np.ndarray, inner: np.ndarray | None = None,
                 scale=1.0) -> np.ndarray:
    """F_s(Delta l) alone [N] (the right-hand side needs no tangent); ``inner`` = |dl| < dl_0,
    ``scale`` as in :func:`spacer_law`."""
    if inner is None:
        inner = np.abs(dl) < system.critical_elongation
    return scale * np.where(inner, system.spacer_cubic * dl * dl * dl,
                            np.sign(dl) * system.spacer_offset + system.spacer_stiffness * dl)


def cable_transverse_law(system, x):
    """Transverse point load P_x(x) and its slope for every cable (docs/model.md §4).

    Parameters
    ----------
    system : LumpedSystem or CableSet
    x : numpy.ndarray, shape (..., n)
        Transverse displacements x_i [m].

    Returns
    -------
    load, slope : numpy.ndarray, shape (..., n)
        P_x [N] and dP_x/dx [N/m]: c_x x and c_x for the linear law, the exact law of
        :func:`reference.cable.transverse_load_and_slope` otherwise.
    """
    x = np.asarray(x, dtype=float)
    constants = transverse_constants(system)
    if constants is None:
        c_x = system.transverse_stiffness
        return c_x * x, np.broadcast_to(c_x, x.shape)
    return cable.transverse_load_and_slope(x, *constants)


def transverse_potential(system, x):
    """Potential of the transverse cable springs [J], per cable, shape of ``x`` (..., n).

    1/2 c_x x^2, or :func:`reference.cable.transverse_energy` for the exact law.
    """
    constants = transverse_constants(system)
    if constants is None:
        return 0.5 * system.transverse_stiffness * x**2
    return cable.transverse_energy(x, *constants)


def cable_vertical_law(system: LumpedSystem, w):
    """Vertical point load P_z(w) and its slope for every cable (docs/model.md §3).

    Parameters
    ----------
    w : numpy.ndarray, shape (..., n)
        Vertical displacements z_i [m], down positive.

    Returns
    -------
    load, slope : numpy.ndarray, shape (..., n)
        P_z [N] and dP_z/dw [N/m].
    """
    w = np.asarray(w, dtype=float)
    if system.cable_tables is None:  # the cubic fit; any tabulated law (exact, ...) below
        a1, a2, a3 = system.cable_poly.T
        return w * (a1 + w * (a2 + w * a3)), a1 + w * (2.0 * a2 + 3.0 * a3 * w)
    load = np.empty_like(w)
    slope = np.empty_like(w)
    for k, table in enumerate(system.cable_tables):
        wk = w[..., k]
        seg = np.clip(np.searchsorted(table.knots, wk) - 1, 0, len(table.knots) - 2)
        u = wk - table.knots[seg]
        c0, c1, c2, c3 = table.coefficients[seg].T if np.ndim(wk) else table.coefficients[seg]
        load[..., k] = c0 + u * (c1 + u * (c2 + u * c3))
        slope[..., k] = c1 + u * (2.0 * c2 + 3.0 * u * c3)
    return load, slope


def tabulated_load(eq: Equations, w: np.ndarray) -> np.ndarray:
    """P_z(w) [N] of the tabulated laws for one state, w shape (n,) [m]; the right-hand side's path.

    The same intervals and Horner form as :func:`cable_vertical_law`, in plain Python floats
    (bit-identical).  Hand-written because it is faster: on the quad (4 tables of 401 knots)
    5 us per call against 17 us for scipy's PPoly (load only; 3x) and 48 us for the numpy
    per-table lookup of :func:`cable_vertical_law` (10x; medians of shared-machine runs), which
    makes a tabulated law cost the right-hand side no more than the cubic fit.
    """
    out = []
    for wk, (knots, coefficients) in zip(w.tolist(), eq.tables):
        j = min(max(bisect.bisect_left(knots, wk) - 1, 0), len(knots) - 2)
        c0, c1, c2, c3 = coefficients[j]
        u = wk - knots[j]
        out.append(c0 + u * (c1 + u * (c2 + u * c3)))
    return np.array(out)


def member_kinematics(eq: Equations, q, v):
    """Member geometry: unit vectors, lengths, elongations and elongation rates.

    Parameters
    ----------
    q, v : numpy.ndarray, shape (..., 2n)

    Returns
    -------
    ex, ez, length, elongation, rate : numpy.ndarray, shape (..., m)
    """
    n = eq.system.n
    shape = q.shape[:-1] + (2, n)
    i, j = eq.ends
    # (..., 2, m): end-to-end vectors r_j - r_i and relative velocities of every member, by
    # gathering the two ends (on long histories a quarter faster than a product with the
    # incidence matrix, and the same numbers).
    position = q.reshape(shape) + eq.reference
    velocity = v.reshape(shape)
    d = position[..., j] - position[..., i]
    dv = velocity[..., j] - velocity[..., i]
    dx, dz = d[..., 0, :], d[..., 1, :]
    length = np.sqrt(dx * dx + dz * dz)
    ex, ez = dx / length, dz / length
    rate = ex * dv[..., 0, :] + ez * dv[..., 1, :]
    return ex, ez, length, length - eq.system.rest_length, rate


def member_forces(eq: Equations, q, v):
    """Axial member force F_s + F_ds [N], tension positive; shape (..., m)."""
    _, _, _, dl, rate = member_kinematics(eq, q, v)
    fs, _ = spacer_law(eq.system, dl, eq.system.member_scale)
    return fs + eq.system.spacer_damping * rate


def nodal_forces(eq: Equations, q, v) -> np.ndarray:
    """Generalised force on every coordinate (gravity dropped) [N], shape (2n,)."""
    s = eq.system
    n = s.n
    ex, ez, _, dl, rate = member_kinematics(eq, q, v)
    f = spacer_force(s, dl, scale=s.member_scale) + s.spacer_damping * rate
    load = cable_vertical_law(s, q[n:])[0] if eq.tables is None else tabulated_load(eq, q[n:])
    spacer = (np.concatenate([f * ex, f * ez]).reshape(2, -1) @ eq.incidence).ravel()
    elastic = np.concatenate([cable_transverse_law(s, q[:n])[0], load])
    return spacer - elastic - (eq.viscous + eq.aero * np.abs(v)) * v


def rhs(t: float, y: np.ndarray, eq: Equations) -> np.ndarray:
    """dy/dt = (v, M^-1 F(q, v)) for scipy's integrators.

    Parameters
    ----------
    t : float
        Time [s] (the system is autonomous; scipy passes it).
    y : numpy.ndarray, shape (4n,)
        State (q [m], v [m/s]).
    eq : Equations

    Returns
    -------
    numpy.ndarray, shape (4n,)
        (v [m/s], acceleration [m/s^2]).
    """
    # (v, M^-1 nodal_forces(q, v)), computed on plain floats (reference.scalar_rhs).
    return eq.one_state(t, y)


def force_jacobians(eq: Equations, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic dF/dq and dF/dv of :func:`nodal_forces`, shape (2n, 2n) each [N/m, N s/m].

    For member k with unit vector e, length l and relative velocity dv,
    the force on i is ``F e`` with ``F = F_s(l - l0) + d_s e.dv``; its derivative with
    respect to r_j is ``K = F_s' e e^T + d_s e ((I - e e^T) dv)^T / l + F (I - e e^T)/l``
    and with respect to v_j is ``C = d_s e e^T``; r_i and the force on j follow by sign.
    """
    s = eq.system
    n = s.n
    ex, ez, length, dl, rate = member_kinematics(eq, q, v)
    fs, tangent = spacer_law(s, dl, s.member_scale)
    f = fs + s.spacer_damping * rate
    kq = np.zeros((2 * n, 2 * n))
    kv = np.zeros((2 * n, 2 * n))
    for k, (i, j) in enumerate(s.members):
        e = np.array([ex[k], ez[k]])
        proj = np.eye(2) - np.outer(e, e)
        dv = np.array([v[j] - v[i], v[n + j] - v[n + i]])
        km = (tangent[k] * np.outer(e, e) + s.spacer_damping * np.outer(e, proj @ dv) / length[k]
              + f[k] * proj / length[k])
        cm = s.spacer_damping * np.outer(e, e)
        rows_i, rows_j = [i, n + i], [j, n + j]
        for mat, out in ((km, kq), (cm, kv)):
            out[np.ix_(rows_i, rows_j)] += mat
            out[np.ix_(rows_i, rows_i)] -= mat
            out[np.ix_(rows_j, rows_i)] += mat
            out[np.ix_(rows_j, rows_j)] -= mat
    _, slope = cable_vertical_law(s, q[n:])
    kq[np.arange(n), np.arange(n)] -= cable_transverse_law(s, q[:n])[1]
    kq[np.arange(n, 2 * n), np.arange(n, 2 * n)] -= slope
    damping = s.structural_damping + 2.0 * s.aero_damping * np.abs(v.reshape(2, n))
    kv[np.arange(2 * n), np.arange(2 * n)] -= damping.ravel()
    return kq, kv


def jacobian(t: float, y: np.ndarray, eq: Equations) -> np.ndarray:
    """Analytic d(dy/dt)/dy for the implicit scipy methods.

    Returns
    -------
    numpy.ndarray, shape (4n, 4n)
        Blocks [[0, I], [M^-1 dF/dq, M^-1 dF/dv]] [1/s^2 and 1/s in the lower blocks], with
        dF/dq and dF/dv those of :func:`force_jacobians`, computed on plain floats
        (:mod:`reference.scalar_rhs`).
    """
    return eq.one_state.jacobian(t, y)


def mechanical_energy(eq: Equations, q, v):
    """Kinetic plus elastic energy [J] (polynomial cable law, gravity dropped); broadcasts.

    With every damping constant zero this is conserved, which the tests use.  The transverse
    potential is 1/2 c_x x^2, or the closed form of :func:`reference.cable.transverse_energy`
    for the exact law.
    """
    s = eq.system
    n = s.n
    x, z = q[..., :n], q[..., n:]
    kinetic = 0.5 * np.sum(np.tile(s.mass, 2) * v**2, axis=-1)
    a1, a2, a3 = s.cable_poly.T
    cable_e = np.sum(transverse_potential(s, x)
                     + a1 * z**2 / 2 + a2 * z**3 / 3 + a3 * z**4 / 4, axis=-1)
    _, _, _, dl, _ = member_kinematics(eq, q, v)
    inner = np.abs(dl) < s.critical_elongation
    d0 = s.critical_elongation
    outer = (s.spacer_cubic * d0**4 / 4 + s.spacer_offset * (np.abs(dl) - d0)
             + s.spacer_stiffness * (dl**2 - d0**2) / 2)
    spacer_e = np.sum(s.member_scale * np.where(inner, s.spacer_cubic * dl**4 / 4, outer), axis=-1)
    return kinetic + cable_e + spacer_e
