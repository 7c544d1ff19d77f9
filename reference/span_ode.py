"""The reference span formulation: chains of links as a first-order ODE (docs/model.md §13).

State ``y = (q, v)``, q the displacement of every free node from its iced static position,
``q.reshape(n, N-1, 3)`` (see :mod:`reference.span_system`).  Forces on the free nodes:

* links: linear elastic with an axial dashpot, ``T = (EA/l_0)(length - l_0) + c_ax dlength/dt``,
  and by default (docs/model.md §16, ``SpanSystem.tension_only``) no force at all, spring nor
  dashpot, while a link is shorter than l_0: a cable cannot push;
* spacer members between the nodes of one station: the docs/model.md §5 law plus its dashpot, on the
  3-D distance of the two nodes (at rest the nodes of a station share y);
* suspension strings of a line section (docs/model.md §16): a tension-only spring from the tower
  point to each junction node, no dashpot;
* gravity: the node weights after shedding, +z (kept: the chain's static balance is the links'
  tension against the iced weights, so the shedding chain starts out of balance);
* cable damping: the dashpot ``-c_1' v`` on x, y and z, the drag ``-c_2' v|v|`` on x and z.

Every function takes one state; the post-processing ones (:func:`member_forces`,
:func:`link_tensions`, :func:`support_reactions`, :func:`energy`) also broadcast over a leading
time axis.  The Jacobian is sparse (scipy CSC), assembled from 3x3 blocks per link and member.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from reference.ode import spacer_law
from reference.span_system import SpanSystem


@dataclass(frozen=True)
class SpanEquations:
    """Precomputed index arrays for fast right-hand sides and Jacobians of one span system.

    Parameters
    ----------
    system : SpanSystem
    """

    system: SpanSystem

    def __post_init__(self) -> None:
        s = self.system
        n, free, segments = s.n, s.n_free, s.segments
        setattr_ = object.__setattr__
        setattr_(self, "inv_mass", np.repeat(1.0 / s.mass.ravel(), 3))
        setattr_(self, "gravity_force", np.stack([np.zeros_like(s.weight), np.zeros_like(s.weight),
                                                  s.weight], axis=-1).ravel())
        setattr_(self, "viscous", np.repeat(s.dashpot.ravel(), 3))
        # Drag acts on x and z only (docs/model.md §13): a 0 in y.
        setattr_(self, "aero", (s.drag[..., None] * np.array([1.0, 0.0, 1.0])).ravel())
        setattr_(self, "stations", np.array(s.stations, dtype=int))
        incidence = np.zeros((n, len(s.members)))
        incidence[s.members[:, 0], np.arange(len(s.members))] = 1.0
        incidence[s.members[:, 1], np.arange(len(s.members))] = -1.0
        setattr_(self, "incidence", incidence)
        setattr_(self, "link_pattern", _link_pattern(n, segments))
        setattr_(self, "member_pattern", _member_pattern(free, s.members, s.stations))
        setattr_(self, "diagonal", np.arange(s.n_dof))
        # Work arrays of the right-hand side: every node of every chain, supports in place.
        setattr_(self, "node_shape", (n, free, 3))
        setattr_(self, "free_static", s.free_static_positions.copy())
        setattr_(self, "node_positions", s.static_positions.copy())
        setattr_(self, "node_velocities", np.zeros_like(s.static_positions))
        setattr_(self, "rest_length_column", s.rest_length[:, None])
        setattr_(self, "member_scale_column", s.member_scale[:, None])
        # Rows of the flattened node array (chain-major, N+1 nodes per chain) at each member's
        # two ends, shape (m, S).
        station_rows = np.array(s.stations)[None, :]
        setattr_(self, "member_start", s.members[:, :1] * (segments + 1) + station_rows)
        setattr_(self, "member_end", s.members[:, 1:] * (segments + 1) + station_rows)
        # Strings (chain-major, then junction): node index, free index, DOF base.
        junctions = np.array(s.string_nodes, dtype=int)
        setattr_(self, "string_rows", junctions)
        setattr_(self, "string_free", junctions - 1)
        string_dof = (3 * free * np.arange(n)[:, None] + 3 * (junctions[None, :] - 1)).ravel()
        setattr_(self, "string_pattern", _pattern(np.full(len(string_dof), -1), string_dof))


def _block(rows_base: np.ndarray, cols_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of 3x3 blocks at DOF bases, row-major within each block."""
    r = rows_base[:, None, None] + np.arange(3)[None, :, None]
    c = cols_base[:, None, None] + np.arange(3)[None, None, :]
    r, c = np.broadcast_arrays(r, c)
    return r.ravel(), c.ravel()


@dataclass(frozen=True)
class _BlockPattern:
    """Where the four 3x3 blocks (start/end x start/end) of two-node elements go.

    ``select[k]`` picks the elements whose block k exists (both nodes free), ``sign[k]`` is its
    sign against the element's K, and ``rows[k]``, ``cols[k]`` its entries.
    """

    select: tuple[np.ndarray, ...]
    sign: tuple[float, ...]
    rows: np.ndarray
    cols: np.ndarray


def _pattern(start_dof: np.ndarray, end_dof: np.ndarray) -> _BlockPattern:
    """Blocks of elements between nodes with DOF bases start_dof, end_dof (-1: fixed node).

    The force on the start node is +F e, e along end - start, so its derivative with respect
    to the end node is +K and to the start node -K; the end node's force is the negative.
    """
    select, sign, rows, cols = [], [], [], []
    for row, col, sgn in ((start_dof, start_dof, -1.0), (start_dof, end_dof, 1.0),
                          (end_dof, start_dof, 1.0), (end_dof, end_dof, -1.0)):
        keep = np.flatnonzero((row >= 0) & (col >= 0))
        r, c = _block(row[keep], col[keep])
        select.append(keep)
        sign.append(sgn)
        rows.append(r)
        cols.append(c)
    return _BlockPattern(tuple(select), tuple(sign), np.concatenate(rows), np.concatenate(cols))


def _link_pattern(n: int, segments: int) -> _BlockPattern:
    """Links in order (chain, link): link j of chain i runs from node j to node j+1."""
    free = segments - 1
    node = np.arange(segments + 1)
    dof_of_node = np.where((node >= 1) & (node <= free), 3 * (node - 1), -1)
    chain_base = 3 * free * np.arange(n)[:, None]
    start = np.where(dof_of_node[:-1] >= 0, chain_base + dof_of_node[:-1], -1).ravel()
    end = np.where(dof_of_node[1:] >= 0, chain_base + dof_of_node[1:], -1).ravel()
    return _pattern(start, end)


def _member_pattern(free: int, members: np.ndarray, stations) -> _BlockPattern:
    """Members in order (station, member): member (a, b) at station s joins node s of a and b."""
    st = np.asarray(stations, dtype=int)[:, None]
    start = (3 * free * members[None, :, 0] + 3 * (st - 1)).ravel()
    end = (3 * free * members[None, :, 1] + 3 * (st - 1)).ravel()
    return _pattern(start, end)


def link_kinematics(eq: SpanEquations, q, v):
    """Geometry of every link: unit vectors, lengths and elongation rates.

    Parameters
    ----------
    q, v : numpy.ndarray, shape (..., 3n(N-1))

    Returns
    -------
    e : numpy.ndarray, shape (..., n, N, 3)
    length, rate : numpy.ndarray, shape (..., n, N)
        [m], [m/s].
    dv : numpy.ndarray, shape (..., n, N, 3)
        Velocity of the end node relative to the start node [m/s].
    """
    s = eq.system
    lead = np.shape(q)[:-1]
    pos = s.positions(q)
    vel = np.asarray(v).reshape(lead + (s.n, s.n_free, 3))
    support = s.static_positions[:, [0, -1], :]
    pos_full = np.concatenate([np.broadcast_to(support[:, :1], lead + (s.n, 1, 3)), pos,
                               np.broadcast_to(support[:, 1:], lead + (s.n, 1, 3))], axis=-2)
    zero = np.zeros(lead + (s.n, 1, 3))
    vel_full = np.concatenate([zero, vel, zero], axis=-2)
    d = np.diff(pos_full, axis=-2)
    dv = np.diff(vel_full, axis=-2)
    length = np.sqrt(np.sum(d * d, axis=-1))
    e = d / length[..., None]
    rate = np.sum(e * dv, axis=-1)
    return e, length, rate, dv


def link_law(system: SpanSystem, length, rate):
    """Axial force of links of these lengths [m] and elongation rates [m/s], tension positive [N].

    The §13 law ``(EA/l_0)(length - l_0) + c_ax rate``; with ``system.tension_only`` (docs/model.md
    §16) zero while the link is shorter than l_0 (its dashpot then acts only while taut, so a
    taut link closing fast may still carry a small dashpot compression).
    """
    tension = system.link_stiffness * (length - system.link_length) + system.link_damping * rate
    if system.tension_only:
        tension = np.where(length > system.link_length, tension, 0.0)
    return tension


def link_tensions(eq: SpanEquations, q, v):
    """Axial force of every link, spring plus dashpot, tension positive [N]; (..., n, N)."""
    _, length, rate, _ = link_kinematics(eq, q, v)
    return link_law(eq.system, length, rate)


def string_forces(eq: SpanEquations, q):
    """Unit vectors from tower point to junction, lengths and tensions of the strings.

    Returns
    -------
    e : numpy.ndarray, shape (..., n, S-1, 3)
    length, tension : numpy.ndarray, shape (..., n, S-1)
        [m], [N]; tension-only: zero while a string is not longer than its length.
    """
    s = eq.system
    d = s.positions(q)[..., eq.string_free, :] - s.string_anchor
    length = np.sqrt(np.sum(d * d, axis=-1))
    tension = np.where(length > s.string_length,
                       s.string_stiffness * (length - s.string_length), 0.0)
    return d / length[..., None], length, tension


def member_kinematics(eq: SpanEquations, q, v):
    """Geometry of every spacer member, station-major.

    Returns
    -------
    e : numpy.ndarray, shape (..., S, m, 3)
    length, elongation, rate : numpy.ndarray, shape (..., S, m)
    dv : numpy.ndarray, shape (..., S, m, 3)
    """
    s = eq.system
    lead = np.shape(q)[:-1]
    pos = s.positions(q)[..., :, eq.stations - 1, :]  # (..., n, S, 3)
    vel = np.asarray(v).reshape(lead + (s.n, s.n_free, 3))[..., :, eq.stations - 1, :]
    a, b = s.members[:, 0], s.members[:, 1]
    d = np.swapaxes(pos[..., b, :, :] - pos[..., a, :, :], -3, -2)  # (..., S, m, 3)
    dv = np.swapaxes(vel[..., b, :, :] - vel[..., a, :, :], -3, -2)
    length = np.sqrt(np.sum(d * d, axis=-1))
    e = d / length[..., None]
    return e, length, length - s.rest_length, np.sum(e * dv, axis=-1), dv


def member_forces(eq: SpanEquations, q, v):
    """Axial member force F_s + F_ds [N], tension positive, station-major: (..., S*m)."""
    s = eq.system
    _, _, dl, rate, _ = member_kinematics(eq, q, v)
    fs, _ = spacer_law(s, dl, s.member_scale)
    force = fs + s.spacer_damping * rate
    return force.reshape(force.shape[:-2] + (-1,))


def _reactions(e: np.ndarray, tension: np.ndarray) -> np.ndarray:
    """(..., n, 2, 3) support forces from link unit vectors and tensions: the first link pulls
    the left support toward node 1 (+T e), the last pulls the right one toward node N-1 (-T e)."""
    left = tension[..., :, 0, None] * e[..., :, 0, :]
    right = -tension[..., :, -1, None] * e[..., :, -1, :]
    return np.stack([left, right], axis=-2)


def _with_strings(eq: SpanEquations, q, reactions: np.ndarray) -> np.ndarray:
    """The dead ends' reactions followed by the pull of every string on its tower point."""
    if not len(eq.string_rows):
        return reactions
    e, _, tension = string_forces(eq, q)
    return np.concatenate([reactions, tension[..., None] * e], axis=-2)


def support_reactions(eq: SpanEquations, q, v):
    """Force each chain exerts on its supports, (x, y, z) [N]; (..., n, 2 + S-1, 3): the left
    and right dead ends, then the tower point of every string of a section."""
    e, length, rate, _ = link_kinematics(eq, q, v)
    return _with_strings(eq, q, _reactions(e, link_law(eq.system, length, rate)))


def link_histories(eq: SpanEquations, q: np.ndarray, v: np.ndarray,
                   chunk: int = 2000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Largest and smallest link force and the support reactions of every sample of a run.

    Parameters
    ----------
    q, v : numpy.ndarray, shape (n_t, 3n(N-1))
    chunk : int
        Samples per block (bounds the memory of the per-link temporaries).

    Returns
    -------
    max_tension, min_tension : numpy.ndarray, shape (n_t,)
        Max and min over all links of the axial force, spring plus dashpot [N].
    reactions : numpy.ndarray, shape (n_t, n, 2 + S-1, 3)
        As :func:`support_reactions` [N].
    """
    s = eq.system
    peaks, lows, reactions = [], [], []
    for lo in range(0, len(q), chunk):
        e, length, rate, _ = link_kinematics(eq, q[lo:lo + chunk], v[lo:lo + chunk])
        tension = link_law(s, length, rate)
        peaks.append(tension.max(axis=(-2, -1)))
        lows.append(tension.min(axis=(-2, -1)))
        reactions.append(_with_strings(eq, q[lo:lo + chunk], _reactions(e, tension)))
    return np.concatenate(peaks), np.concatenate(lows), np.concatenate(reactions)


def nodal_forces(eq: SpanEquations, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Force on every free-node coordinate (gravity included) [N], shape (3n(N-1),).

    The hot path of every integrator: one state, written into preallocated node arrays with
    the supports in place (the broadcasting helpers above cost more than the arithmetic).
    """
    s = eq.system
    pos, vel = eq.node_positions, eq.node_velocities
    pos[:, 1:-1] = eq.free_static + q.reshape(eq.node_shape)
    vel[:, 1:-1] = v.reshape(eq.node_shape)
    d = pos[:, 1:] - pos[:, :-1]
    dv = vel[:, 1:] - vel[:, :-1]
    length = np.sqrt(np.einsum("ijk,ijk->ij", d, d))
    e = d / length[..., None]
    tension = (s.link_stiffness * (length - s.link_length)
               + s.link_damping * np.einsum("ijk,ijk->ij", e, dv))
    if s.tension_only:
        tension[length <= s.link_length] = 0.0
    pull = tension[..., None] * e  # force of each link on its start node
    forces = pull[:, 1:] - pull[:, :-1]  # free node k: link k+1 starts, link k ends there
    if len(s.members):  # the single conductor (docs/model.md §16) has no spacer
        at = eq.stations
        flat_pos, flat_vel = pos.reshape(-1, 3), vel.reshape(-1, 3)
        dm = flat_pos[eq.member_end] - flat_pos[eq.member_start]  # (m, S, 3)
        dvm = flat_vel[eq.member_end] - flat_vel[eq.member_start]
        mlength = np.sqrt(np.einsum("ijk,ijk->ij", dm, dm))
        em = dm / mlength[..., None]
        fs, _ = spacer_law(s, mlength - eq.rest_length_column, eq.member_scale_column)
        member_pull = (fs + s.spacer_damping * np.einsum("ijk,ijk->ij", em, dvm))[..., None] * em
        # Member (a, b) pulls a by +F e and b by -F e: the incidence matrix sums them per node.
        forces[:, at - 1] += (eq.incidence @ member_pull.reshape(len(s.members), -1)).reshape(
            s.n, len(at), 3)
    if len(eq.string_rows):  # a string pulls its junction towards the tower point
        ds = pos[:, eq.string_rows] - s.string_anchor
        sl = np.sqrt(np.einsum("ijk,ijk->ij", ds, ds))
        st = s.string_stiffness * (sl - s.string_length)
        st[sl <= s.string_length] = 0.0
        forces[:, eq.string_free] -= (st / sl)[..., None] * ds
    return forces.ravel() + eq.gravity_force - (eq.viscous + eq.aero * np.abs(v)) * v


def rhs(t: float, y: np.ndarray, eq: SpanEquations) -> np.ndarray:
    """dy/dt = (v, M^-1 F(q, v)) for scipy's integrators.

    Parameters
    ----------
    t : float
        Time [s] (autonomous; scipy passes it).
    y : numpy.ndarray, shape (6n(N-1),)
        State (q [m], v [m/s]).
    eq : SpanEquations
    """
    dof = eq.system.n_dof
    q, v = y[:dof], y[dof:]
    return np.concatenate([v, nodal_forces(eq, q, v) * eq.inv_mass])


def _element_blocks(stiffness, damping, force, e, length, dv):
    """3x3 blocks K = dF_start/d(end - start) and C = dF_start/d(v_end - v_start).

    For a two-node element with force ``F = F_el(length) + c e.dv`` on the start node along e:
    ``K = F_el' e e^T + c e ((I - e e^T) dv)^T / length + F (I - e e^T)/length``,
    ``C = c e e^T``.  Arrays over elements; stiffness F_el' and force F per element, c a scalar
    or one per element (a slack tension-only link has c = 0).
    """
    eet = e[..., :, None] * e[..., None, :]
    proj = np.eye(3) - eet
    proj_dv = np.einsum("...ij,...j->...i", proj, dv)
    c = np.asarray(damping)[..., None, None]
    k = (stiffness[..., None, None] * eet
         + c * e[..., :, None] * proj_dv[..., None, :] / length[..., None, None]
         + force[..., None, None] * proj / length[..., None, None])
    return k, c * eet


def _scatter(pattern: _BlockPattern, blocks: np.ndarray) -> np.ndarray:
    """Data of the four blocks per element, in the order of ``pattern.rows``."""
    flat = blocks.reshape(-1, 9)
    return np.concatenate([sign * flat[keep].ravel()
                           for keep, sign in zip(pattern.select, pattern.sign)])


def force_jacobians(eq: SpanEquations, q: np.ndarray, v: np.ndarray):
    """Analytic dF/dq and dF/dv of :func:`nodal_forces`, sparse CSR (3n(N-1))^2 [N/m, N s/m]."""
    s = eq.system
    dof = s.n_dof
    e, length, rate, dv = link_kinematics(eq, q, v)
    tension = link_law(s, length, rate)
    # A slack tension-only link has neither spring nor dashpot: its blocks vanish.
    taut = (length > s.link_length) if s.tension_only else np.ones_like(length, dtype=bool)
    kl, cl = _element_blocks(np.where(taut, s.link_stiffness, 0.0),
                             np.where(taut, s.link_damping, 0.0), tension, e, length, dv)
    em, mlength, dl, mrate, mdv = member_kinematics(eq, q, v)
    fs, tangent = spacer_law(s, dl, s.member_scale)
    km, cm = _element_blocks(tangent, s.spacer_damping, fs + s.spacer_damping * mrate,
                             em, mlength, mdv)
    es, slength, stension = string_forces(eq, q)
    ks, _ = _element_blocks(np.where(slength > s.string_length, s.string_stiffness, 0.0), 0.0,
                            stension, es, slength, np.zeros_like(es))
    lp, mp, sp = eq.link_pattern, eq.member_pattern, eq.string_pattern
    rows = np.concatenate([lp.rows, mp.rows])
    cols = np.concatenate([lp.cols, mp.cols])
    kq = sparse.csr_matrix((np.concatenate([_scatter(lp, kl), _scatter(mp, km), _scatter(sp, ks)]),
                            (np.concatenate([rows, sp.rows]), np.concatenate([cols, sp.cols]))),
                           shape=(dof, dof))
    # Cable damping is diagonal: dashpot c_1' and the drag's slope 2 c_2' |v|.
    damping = eq.viscous + 2.0 * eq.aero * np.abs(v)
    kv = sparse.csr_matrix((np.concatenate([_scatter(lp, cl), _scatter(mp, cm), -damping]),
                            (np.concatenate([rows, eq.diagonal]),
                             np.concatenate([cols, eq.diagonal]))), shape=(dof, dof))
    return kq, kv


def jacobian(t: float, y: np.ndarray, eq: SpanEquations) -> sparse.csc_matrix:
    """Analytic sparse d(dy/dt)/dy: [[0, I], [M^-1 dF/dq, M^-1 dF/dv]] (CSC)."""
    dof = eq.system.n_dof
    kq, kv = force_jacobians(eq, y[:dof], y[dof:])
    inv_m = sparse.diags(eq.inv_mass)
    identity = sparse.identity(dof, format="csr")
    return sparse.bmat([[None, identity], [inv_m @ kq, inv_m @ kv]], format="csc")


def jacobian_sparsity(eq: SpanEquations) -> sparse.csc_matrix:
    """Structural nonzeros of :func:`jacobian` (for scipy's finite-difference Jacobian), from
    the block patterns themselves (a value-based pattern would lose entries that vanish at
    one state, e.g. the x-y coupling of a link lying in the y-z plane)."""
    dof = eq.system.n_dof
    lp, mp = eq.link_pattern, eq.member_pattern
    rows = np.concatenate([lp.rows, mp.rows, eq.string_pattern.rows, eq.diagonal])
    cols = np.concatenate([lp.cols, mp.cols, eq.string_pattern.cols, eq.diagonal])
    block = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(dof, dof))
    block.data[:] = 1.0
    identity = sparse.identity(dof, format="csr")
    return sparse.bmat([[None, identity], [block, block]], format="csc")


def energy(eq: SpanEquations, q, v):
    """Kinetic + link strain + spacer + gravity potential energy [J]; broadcasts over time.

    The gravity potential is -sum W z with the weights after shedding (z down).  With every
    damping constant zero this is conserved, which the tests use.
    """
    s = eq.system
    lead = np.shape(q)[:-1]
    vel = np.asarray(v).reshape(lead + (s.n, s.n_free, 3))
    kinetic = 0.5 * np.sum(s.mass[..., None] * vel**2, axis=(-3, -2, -1))
    _, length, _, _ = link_kinematics(eq, q, v)
    stretch = length - s.link_length
    if s.tension_only:  # a slack link stores nothing
        stretch = np.maximum(stretch, 0.0)
    links = 0.5 * s.link_stiffness * np.sum(stretch ** 2, axis=(-2, -1))
    _, _, dl, _, _ = member_kinematics(eq, q, v)
    d0 = s.critical_elongation
    outer = (s.spacer_cubic * d0**4 / 4 + s.spacer_offset * (np.abs(dl) - d0)
             + s.spacer_stiffness * (dl**2 - d0**2) / 2)
    spacer = np.sum(s.member_scale * np.where(np.abs(dl) < d0, s.spacer_cubic * dl**4 / 4, outer),
                    axis=(-2, -1))
    _, slength, _ = string_forces(eq, q)
    strings = 0.5 * s.string_stiffness * np.sum(
        np.maximum(slength - s.string_length, 0.0) ** 2, axis=(-2, -1))
    z = s.positions(q)[..., 2]
    gravity = -np.sum(s.weight * z, axis=(-2, -1))
    return kinetic + links + spacer + strings + gravity
