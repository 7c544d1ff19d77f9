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
time axis.  The Jacobian is sparse (scipy CSC) with a structure computed once per system
(:class:`FixedPattern`), refilled from the 3x3 blocks of every link, member and string.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from reference.ode import spacer_force, spacer_law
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
        # Member k = (a, b) spans node b minus node a: row k of this (m, n) matrix.
        difference = np.zeros((len(s.members), n))
        difference[np.arange(len(s.members)), s.members[:, 1]] = 1.0
        difference[np.arange(len(s.members)), s.members[:, 0]] = -1.0
        setattr_(self, "member_difference", difference)
        setattr_(self, "link_pattern", _link_pattern(n, segments))
        setattr_(self, "member_pattern", _member_pattern(free, s.members, s.stations))
        setattr_(self, "diagonal", np.arange(s.n_dof))
        # Work arrays of the right-hand side: positions (0) and velocities (1) of every node of
        # every chain, the supports in place (at rest), and the links' differences.
        setattr_(self, "node_shape", (n, free, 3))
        setattr_(self, "free_static", s.free_static_positions.copy())
        node_states = np.zeros((2,) + s.static_positions.shape)
        node_states[0] = s.static_positions
        setattr_(self, "node_states", node_states)
        setattr_(self, "link_differences", np.empty((2, n, segments, 3)))
        setattr_(self, "link_products", np.empty((2, n, segments, 3)))
        setattr_(self, "ones3", np.ones(3))  # @ ones3: the cheapest sum over the last axis
        setattr_(self, "rest_length_column", s.rest_length[:, None])
        setattr_(self, "member_scale_column", s.member_scale[:, None])
        # Flat indices of the station nodes: into node_states (positions, then velocities;
        # shape (2, n, S*3)) and into the (n, N-1, 3) free-node forces (shape (n*S*3,)).
        axis = np.arange(3)
        station_free = (np.arange(n)[:, None, None] * free
                        + np.array(s.stations, dtype=int)[None, :, None] - 1) * 3 + axis
        station_node = ((np.arange(n)[:, None, None] * (segments + 1)
                         + np.array(s.stations, dtype=int)[None, :, None]) * 3 + axis)
        setattr_(self, "station_force_index", station_free.ravel())
        setattr_(self, "station_state_index", (np.array([0, node_states[0].size])[:, None, None]
                                               + station_node.reshape(n, -1)[None]))
        # The same per member of every station, station-major (the Jacobian's order).
        setattr_(self, "rest_length_stations", np.tile(s.rest_length, len(s.stations)))
        setattr_(self, "member_scale_stations", np.tile(s.member_scale, len(s.stations)))
        # Strings (chain-major, then junction): node index, free index, DOF base.
        junctions = np.array(s.string_nodes, dtype=int)
        setattr_(self, "string_rows", junctions)
        setattr_(self, "string_free", junctions - 1)
        setattr_(self, "string_force_index", ((np.arange(n)[:, None, None] * free
                                               + junctions[None, :, None] - 1) * 3
                                              + np.arange(3)).ravel())
        string_dof = (3 * free * np.arange(n)[:, None] + 3 * (junctions[None, :] - 1)).ravel()
        setattr_(self, "string_pattern", _pattern(np.full(len(string_dof), -1), string_dof))
        # The Jacobian's entries, in a fixed order (dF/dq: links, members, strings; dF/dv:
        # links, members, the diagonal cable damping), each a signed entry of one element's
        # 3x3 block; their sparse matrices are assembled once here and refilled per call.
        patterns = (self.link_pattern, self.member_pattern, self.string_pattern)
        counts = (n * segments, len(s.members) * len(s.stations), n * len(junctions))
        gather_q, sign_q = _gather(patterns, counts)
        gather_v, sign_v = _gather(patterns[:2], counts[:2])
        setattr_(self, "stiffness_gather", (gather_q, sign_q))
        setattr_(self, "damping_gather", (gather_v, sign_v))
        rows_q = np.concatenate([p.rows for p in patterns])
        cols_q = np.concatenate([p.cols for p in patterns])
        rows_v = np.concatenate([self.link_pattern.rows, self.member_pattern.rows, self.diagonal])
        cols_v = np.concatenate([self.link_pattern.cols, self.member_pattern.cols, self.diagonal])
        setattr_(self, "stiffness_entries", (rows_q, cols_q))
        setattr_(self, "damping_entries", (rows_v, cols_v))
        dof = s.n_dof
        setattr_(self, "stiffness_assembly", FixedPattern(rows_q, cols_q, (dof, dof), "csr"))
        setattr_(self, "damping_assembly", FixedPattern(rows_v, cols_v, (dof, dof), "csr"))
        # d(dy/dt)/dy = [[0, I], [M^-1 dF/dq, M^-1 dF/dv]]: the identity's entries first.
        setattr_(self, "jacobian_assembly", FixedPattern(
            np.concatenate([self.diagonal, dof + rows_q, dof + rows_v]),
            np.concatenate([dof + self.diagonal, cols_q, dof + cols_v]), (2 * dof, 2 * dof),
            "csc"))
        setattr_(self, "stiffness_row_mass", self.inv_mass[rows_q])
        setattr_(self, "damping_row_mass", self.inv_mass[rows_v])


@dataclass(frozen=True, eq=False)
class FixedPattern:
    """A sparse matrix of fixed structure, refilled from a fixed list of (row, col) entries.

    The entries may repeat a position (their values are added, as scipy's COO conversion
    does); the structure (canonical: sorted, no duplicates) is computed once, each refill is
    one ``bincount`` and a matrix built from its arrays without sorting or summing again.

    Parameters
    ----------
    rows, cols : numpy.ndarray of int
        Position of every entry.
    shape : tuple of int
    fmt : {"csr", "csc"}
    """

    rows: np.ndarray
    cols: np.ndarray
    shape: tuple[int, int]
    fmt: str

    def __post_init__(self) -> None:
        major, minor = (self.rows, self.cols) if self.fmt == "csr" else (self.cols, self.rows)
        n_major = self.shape[0] if self.fmt == "csr" else self.shape[1]
        n_minor = self.shape[1] if self.fmt == "csr" else self.shape[0]
        keys, slot = np.unique(np.asarray(major, dtype=np.int64) * n_minor + minor,
                               return_inverse=True)
        object.__setattr__(self, "slot", slot.ravel())
        object.__setattr__(self, "indices", (keys % n_minor).astype(np.int32))
        object.__setattr__(self, "indptr", np.searchsorted(
            keys // n_minor, np.arange(n_major + 1)).astype(np.int32))

    @property
    def nnz(self) -> int:
        """Stored entries of the assembled matrix."""
        return len(self.indices)

    def data(self, values: np.ndarray) -> np.ndarray:
        """The assembled matrix's data array from one value per entry."""
        return np.bincount(self.slot, weights=values, minlength=self.nnz)

    def matrix(self, values: np.ndarray):
        """The assembled scipy matrix of one value per entry."""
        kind = sparse.csr_matrix if self.fmt == "csr" else sparse.csc_matrix
        return kind((self.data(values), self.indices, self.indptr), shape=self.shape)


def _gather(patterns, counts) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices into the stacked 3x3 blocks of the patterns' elements (the patterns'
    elements one after the other, ``counts`` of them each) and the sign of every entry, in
    the order of the patterns' ``rows``."""
    gather, signs = [], []
    first = 0
    for pattern, count in zip(patterns, counts):
        for keep, sign in zip(pattern.select, pattern.sign):
            index = 9 * (first + keep)[:, None] + np.arange(9)[None, :]
            gather.append(index.ravel())
            signs.append(np.full(index.size, sign))
        first += count
    if not gather:
        return np.zeros(0, dtype=int), np.zeros(0)
    return np.concatenate(gather), np.concatenate(signs)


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
    shape = (s.n, s.n_free, 3)
    peaks, lows, reactions = [], [], []
    for lo in range(0, len(q), chunk):
        qc, vc = q[lo:lo + chunk], v[lo:lo + chunk]
        # Positions (0) and velocities (1) of every node, supports in place and at rest: one
        # difference, product and sum over x, y, z for both (as nodal_forces).
        nodes = np.zeros((2, len(qc)) + s.static_positions.shape)
        nodes[0] = s.static_positions
        nodes[0, :, :, 1:-1] += qc.reshape((-1,) + shape)
        nodes[1, :, :, 1:-1] = vc.reshape((-1,) + shape)
        d = nodes[..., 1:, :] - nodes[..., :-1, :]
        product = d * d[0]
        sums = product[..., 0] + product[..., 1] + product[..., 2]  # |d|^2 and d.dv
        length = np.sqrt(sums[0])
        tension = link_law(s, length, sums[1] / length)
        peaks.append(tension.max(axis=(-2, -1)))
        lows.append(tension.min(axis=(-2, -1)))
        ends = [0, -1]  # the support reactions need the first and last link of each chain
        e = d[0][..., ends, :] / length[..., ends, None]
        reactions.append(_with_strings(eq, qc, _reactions(e, tension[..., ends])))
    return np.concatenate(peaks), np.concatenate(lows), np.concatenate(reactions)


def nodal_forces(eq: SpanEquations, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Force on every free-node coordinate (gravity included) [N], shape (3n(N-1),).

    The hot path of every integrator: one state, written into preallocated node arrays with
    the supports in place, positions and velocities side by side so that each difference,
    product and sum over (x, y, z) is one operation for both (the broadcasting helpers above
    cost more than the arithmetic).
    """
    s = eq.system
    nodes = eq.node_states
    np.add(eq.free_static, q.reshape(eq.node_shape), out=nodes[0, :, 1:-1])
    nodes[1, :, 1:-1] = v.reshape(eq.node_shape)
    d = np.subtract(nodes[:, :, 1:], nodes[:, :, :-1], out=eq.link_differences)
    sums = np.multiply(d, d[0], out=eq.link_products) @ eq.ones3  # |d|^2 and d.dv per link
    length = np.sqrt(sums[0])
    # T / length, T = (EA/l_0)(length - l_0) + c_ax e.dv, e = d / length.
    ratio = (s.link_stiffness * (length - s.link_length)
             + s.link_damping * (sums[1] / length)) / length
    if s.tension_only:
        ratio[length <= s.link_length] = 0.0
    pull = ratio[..., None] * d[0]  # force of each link on its start node
    forces = pull[:, 1:] - pull[:, :-1]  # free node k: link k+1 starts, link k ends there
    if len(s.members):  # the single conductor (docs/model.md §16) has no spacer
        at = nodes.reshape(-1)[eq.station_state_index]  # (2, n, S*3)
        dm = (eq.member_difference @ at).reshape(2, len(s.members), -1, 3)  # (2, m, S, 3)
        msums = (dm * dm[0]) @ eq.ones3
        mlength = np.sqrt(msums[0])
        fs = spacer_force(s, mlength - eq.rest_length_column, None, eq.member_scale_column)
        member_pull = ((fs + s.spacer_damping * (msums[1] / mlength)) / mlength)[..., None] * dm[0]
        # Member (a, b) pulls a by +F e and b by -F e: the incidence matrix sums them per node
        # (flat indices: a 1-D fancy index costs a third of a 2-D one).
        flat_forces = forces.reshape(-1)
        flat_forces[eq.station_force_index] += (
            eq.incidence @ member_pull.reshape(len(s.members), -1)).reshape(-1)
    if len(eq.string_rows):  # a string pulls its junction towards the tower point
        ds = nodes[0][:, eq.string_rows] - s.string_anchor
        sl = np.sqrt((ds * ds) @ eq.ones3)
        st = s.string_stiffness * (sl - s.string_length)
        st[sl <= s.string_length] = 0.0
        forces.reshape(-1)[eq.string_force_index] -= ((st / sl)[..., None] * ds).reshape(-1)
    forces = forces.reshape(-1)
    forces += eq.gravity_force
    forces -= (eq.viscous + eq.aero * np.abs(v)) * v
    return forces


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
    out = np.empty(2 * dof)
    out[:dof] = v
    np.multiply(nodal_forces(eq, q, v), eq.inv_mass, out=out[dof:])
    return out


def _element_blocks(stiffness, damping, force, e, length, dv):
    """3x3 blocks K = dF_start/d(end - start) and C = dF_start/d(v_end - v_start).

    For a two-node element with force ``F = F_el(length) + c e.dv`` on the start node along e:
    ``K = F_el' e e^T + c e ((I - e e^T) dv)^T / length + F (I - e e^T)/length``,
    ``C = c e e^T``.  Arrays over elements (E,); stiffness F_el', damping c and force F per
    element (a slack tension-only link has c = 0).
    """
    eet = e[:, :, None] * e[:, None, :]
    proj = np.eye(3) - eet
    across = dv - e * (e * dv).sum(axis=-1, keepdims=True)  # (I - e e^T) dv
    inv_length = 1.0 / length
    k = (stiffness[:, None, None] * eet
         + (damping * inv_length)[:, None, None] * e[:, :, None] * across[:, None, :]
         + (force * inv_length)[:, None, None] * proj)
    return k, damping[:, None, None] * eet


def _element_state(eq: SpanEquations, q: np.ndarray, v: np.ndarray):
    """Every two-node element of the Jacobian's patterns in their order (links chain-major,
    members station-major, strings): unit vectors e (E, 3), lengths [m], relative
    velocities dv (E, 3) [m/s], tangent stiffness [N/m], dashpot [N s/m] and axial force [N]."""
    s = eq.system
    nodes = eq.node_states
    np.add(eq.free_static, q.reshape(eq.node_shape), out=nodes[0, :, 1:-1])
    nodes[1, :, 1:-1] = v.reshape(eq.node_shape)
    d = nodes[:, :, 1:] - nodes[:, :, :-1]  # links: (2, n, N, 3), positions and velocities
    at = nodes.reshape(-1)[eq.station_state_index]
    dm = (eq.member_difference @ at).reshape(2, len(s.members), len(eq.stations), 3)
    ds = nodes[0][:, eq.string_rows] - s.string_anchor
    relative = np.concatenate([d[0].reshape(-1, 3), dm[0].swapaxes(0, 1).reshape(-1, 3),
                               ds.reshape(-1, 3)])
    motion = np.concatenate([d[1].reshape(-1, 3), dm[1].swapaxes(0, 1).reshape(-1, 3),
                             np.zeros((ds.size // 3, 3))])
    length = np.sqrt((relative * relative) @ eq.ones3)
    e = relative / length[:, None]
    rate = (e * motion) @ eq.ones3
    links, members = d[0].size // 3, dm[0].size // 3
    ll, lm, ls = length[:links], length[links:links + members], length[links + members:]
    tension = link_law(s, ll, rate[:links])
    # A slack tension-only link has neither spring nor dashpot: its blocks vanish.
    taut = (ll > s.link_length) if s.tension_only else np.ones_like(ll, dtype=bool)
    fs, tangent = spacer_law(s, lm - eq.rest_length_stations, eq.member_scale_stations)
    string_taut = ls > s.string_length
    stiffness = np.concatenate([np.where(taut, s.link_stiffness, 0.0), tangent,
                                np.where(string_taut, s.string_stiffness, 0.0)])
    damping = np.concatenate([np.where(taut, s.link_damping, 0.0),
                              np.full(members, s.spacer_damping), np.zeros(len(ls))])
    force = np.concatenate([tension, fs + s.spacer_damping * rate[links:links + members],
                            np.where(string_taut, s.string_stiffness * (ls - s.string_length),
                                     0.0)])
    return e, length, motion, stiffness, damping, force


def jacobian_entries(eq: SpanEquations, q: np.ndarray, v: np.ndarray):
    """Values of dF/dq and dF/dv at the entries ``eq.stiffness_entries``,
    ``eq.damping_entries`` [N/m], [N s/m]."""
    e, length, dv, stiffness, damping, force = _element_state(eq, q, v)
    k, c = _element_blocks(stiffness, damping, force, e, length, dv)
    (gather_q, sign_q), (gather_v, sign_v) = eq.stiffness_gather, eq.damping_gather
    # Cable damping is diagonal: dashpot c_1' and the drag's slope 2 c_2' |v|.
    damping_diagonal = eq.viscous + 2.0 * eq.aero * np.abs(v)
    return (sign_q * k.reshape(-1)[gather_q],
            np.concatenate([sign_v * c.reshape(-1)[gather_v], -damping_diagonal]))


def force_jacobians(eq: SpanEquations, q: np.ndarray, v: np.ndarray):
    """Analytic dF/dq and dF/dv of :func:`nodal_forces`, sparse CSR (3n(N-1))^2 [N/m, N s/m]."""
    kq, kv = jacobian_entries(eq, q, v)
    return eq.stiffness_assembly.matrix(kq), eq.damping_assembly.matrix(kv)


def jacobian(t: float, y: np.ndarray, eq: SpanEquations) -> sparse.csc_matrix:
    """Analytic sparse d(dy/dt)/dy: [[0, I], [M^-1 dF/dq, M^-1 dF/dv]] (CSC)."""
    dof = eq.system.n_dof
    kq, kv = jacobian_entries(eq, y[:dof], y[dof:])
    return eq.jacobian_assembly.matrix(
        np.concatenate([np.ones(dof), eq.stiffness_row_mass * kq, eq.damping_row_mass * kv]))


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
