"""The span with a frame at every station, in minimal coordinates (docs/model.md §13, §15).

Coordinates.  The chains' node displacements q (``q.reshape(n, N-1, 3)``, :mod:`reference.span_ode`)
lose the x and z of every clamped node: the frame at station s sets them, through its own
minimal coordinates ``p_s = (x_C, z_C, phi, beta_1 .. beta_n)`` of :mod:`reference.frame_ode`,

    (x, z) of node (i, s) = its iced static (x, z) + r_i(p_s) - (X_i, Z_i),

with r_i the clamp end of arm i of the lumped frame, whose clamps rest at the nominal X_i, Z_i
(the frame's geometry at a station is the lumped one moved to the station, see
:mod:`reference.span_frame_system`).  The clamped node's y stays a coordinate of its own.  So
the state is ``Q = (q_kept, p_1 .. p_S)``, ``q_kept`` every node coordinate but the clamped x
and z: 3n(N-1) - 2nS + S(n+3) values, and its velocity U.

Equations.  A kept coordinate is a point mass: ``m q_kept'' = F`` with F the chains' own forces
(:func:`reference.span_ode.nodal_forces`: links, weight, cable damping, strings; the chains
have no members).  Station s is the frame of §15 with the station's nodes as its pinned
masses and the chains' forces on those nodes (x, z) as the forces on them:
``M_s(p_s) p_s'' = body_forces(p_s, p_s', m_nodes, F_nodes)`` (:func:`reference.frame_ode.body_forces`,
Lagrange's equations of frame, arms and pinned masses; the node's y does not enter M_s
since the pin leaves it free).  The mass matrix is block diagonal: one (n+3)^2 block per
station, the point masses' diagonal elsewhere.

The pin force on node (i, s), the clamp force of §15, comes from Newton's law of that node:
``F_pin = m_node r'' - F_chain`` (x, z), as the lumped frame's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from reference.frame_ode import body_forces, body_mass_matrix, clamp_points, hinge_torque, kinematics
from reference.span_frame_scalar import FrameStations
from reference.span_frame_system import SpanFrameSystem
from reference.span_ode import SpanEquations, link_kinematics, link_law, nodal_forces
from reference.span_ode import energy as span_energy


@dataclass(frozen=True)
class SpanFrameEquations:
    """Index arrays of one span-frame system's minimal coordinates.

    Parameters
    ----------
    system : SpanFrameSystem
        With the node values of the phase it integrates (:meth:`SpanFrameSystem.at`).
    kernel : {"numpy", "compiled"}
        The integrators' path (:func:`rhs`): the chains' forces from
        :func:`reference.span_ode.nodal_forces` and the frames' terms on floats
        (:func:`accelerations`), or all of it compiled
        (:func:`reference.span_frame_kernel.span_frame_rhs`, numba: the chains' forces of the
        span's compiled right-hand side, the same to round-off, and the frames' terms of the
        float code, the same to the bit).  The array forms (statics, histories) are numpy's
        either way.
    """

    system: SpanFrameSystem
    kernel: str = "numpy"

    def __post_init__(self) -> None:
        s = self.system
        chains, n = s.chains, s.chains.n
        setattr_ = object.__setattr__
        eq = SpanEquations(chains)
        setattr_(self, "chain_equations", eq)
        columns = np.array(chains.stations) - 1                       # free-node index per station
        base = 3 * (chains.n_free * np.arange(n)[None, :] + columns[:, None])   # (S, n)
        slaved = np.zeros(chains.n_dof, dtype=bool)
        slaved[base.ravel()] = slaved[base.ravel() + 2] = True
        setattr_(self, "slaved_x", base)
        setattr_(self, "slaved_z", base + 2)
        setattr_(self, "kept", np.flatnonzero(~slaved))
        setattr_(self, "n_kept", int((~slaved).sum()))
        setattr_(self, "n_frame", n + 3)
        setattr_(self, "n_minimal", self.n_kept + s.n_stations * (n + 3))
        setattr_(self, "inv_mass_kept", eq.inv_mass[self.kept])
        setattr_(self, "node_mass", chains.mass[:, columns].T.copy())          # (S, n)
        setattr_(self, "dashpot", chains.dashpot[:, columns].T.copy())
        setattr_(self, "drag", chains.drag[:, columns].T.copy())
        setattr_(self, "weight", chains.weight[:, columns].T.copy())
        setattr_(self, "columns", columns)
        setattr_(self, "nominal", np.stack([s.frame.nominal_x, s.frame.nominal_z], axis=1))
        # The single-state path: the chains' node arrays, refilled per call, and the frames
        # on floats.
        setattr_(self, "node_buffers", (np.zeros(chains.n_dof), np.zeros(chains.n_dof)))
        setattr_(self, "stations", FrameStations(self))
        compiled = None
        if self.kernel == "compiled":
            from reference.span_frame_kernel import span_frame_rhs  # imports numba, as span runs do
            compiled = span_frame_rhs(self)
        setattr_(self, "compiled_rhs", compiled)

    def split(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kept coordinates (..., n_kept), frame coordinates (..., S, n+3)) of a minimal vector."""
        lead = values.shape[:-1]
        return (values[..., :self.n_kept],
                values[..., self.n_kept:].reshape(lead + (self.system.n_stations, self.n_frame)))


def chain_state(eqf: SpanFrameEquations, q: np.ndarray, u: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The chains' node displacements and velocities (..., 3n(N-1)) of minimal Q, U [m, m/s]."""
    q_full, v_full, _ = _chain_state(eqf, q, u)
    return q_full, v_full


def _chain_state(eqf: SpanFrameEquations, q: np.ndarray, u: np.ndarray):
    # chain_state, and the frames' kinematics it took, for the force terms after it.
    frame = eqf.system.frame
    kept_q, frame_q = eqf.split(q)
    kept_u, frame_u = eqf.split(u)
    moved = kinematics(frame, frame_q)
    r, v = clamp_points(frame, frame_q, frame_u, moved)         # (..., S, n, 2)
    shift = r - eqf.nominal
    lead = q.shape[:-1]
    dof = eqf.system.chains.n_dof
    q_full, v_full = np.zeros(lead + (dof,)), np.zeros(lead + (dof,))
    q_full[..., eqf.kept], v_full[..., eqf.kept] = kept_q, kept_u
    q_full[..., eqf.slaved_x], q_full[..., eqf.slaved_z] = shift[..., 0], shift[..., 1]
    v_full[..., eqf.slaved_x], v_full[..., eqf.slaved_z] = v[..., 0], v[..., 1]
    return q_full, v_full, moved


def _frame_terms(eqf: SpanFrameEquations, q, u, on_clamps, moved):
    # Generalised forces and mass matrices of every station's frame, (..., S, n+3[, n+3]).
    _, frame_q = eqf.split(q)
    _, frame_u = eqf.split(u)
    frame = eqf.system.frame
    return (body_forces(frame, frame_q, frame_u, eqf.node_mass, on_clamps, moved),
            body_mass_matrix(frame, frame_q, eqf.node_mass, moved))


def accelerations(eqf: SpanFrameEquations, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """U' of one state (n_minimal,) [m/s^2, rad/s^2]: the integrators' numpy path, the frames'
    terms on floats (:mod:`reference.span_frame_scalar`, equal to the array form of
    :func:`_frame_terms` to round-off)."""
    q_full, v_full = eqf.node_buffers
    q_full[eqf.kept], v_full[eqf.kept] = q[:eqf.n_kept], u[:eqf.n_kept]
    eqf.stations.place(q.tolist(), u.tolist(), q_full, v_full)
    force = nodal_forces(eqf.chain_equations, q_full, v_full)
    return np.concatenate([force[eqf.kept] * eqf.inv_mass_kept,
                           eqf.stations.accelerations(force)])


def rhs(t: float, y: np.ndarray, eqf: SpanFrameEquations) -> np.ndarray:
    """dy/dt of the first-order state y = (Q, U) for scipy's integrators, on the path of
    ``eqf.kernel``."""
    if eqf.compiled_rhs is not None:
        return eqf.compiled_rhs(t, y)
    k = eqf.n_minimal
    return np.concatenate([y[k:], accelerations(eqf, y[:k], y[k:])])


def static_residual(eqf: SpanFrameEquations, q: np.ndarray) -> np.ndarray:
    """Net force on every kept coordinate [N] and generalised force on every frame
    coordinate [N, N m] at rest: zero at an equilibrium."""
    zero = np.zeros_like(q)
    q_full, v_full, moved = _chain_state(eqf, q, zero)
    force = nodal_forces(eqf.chain_equations, q_full, v_full)
    on_clamps = np.stack([force[eqf.slaved_x], force[eqf.slaved_z]], axis=-1)
    generalized, _ = _frame_terms(eqf, q, zero, on_clamps, moved)
    return np.concatenate([force[eqf.kept], generalized.ravel()])


def _clamp_node_forces(eqf: SpanFrameEquations, q_full: np.ndarray, v_full: np.ndarray
                       ) -> np.ndarray:
    """The chains' forces on the clamped nodes, (x, z), broadcasting over time: (n_t, S, n, 2).

    The links on both sides of the node, its weight and its cable damping (a station is never
    a junction, so no string acts there): :func:`reference.span_ode.nodal_forces`' terms for
    these nodes only, over a whole history at once.
    """
    chains = eqf.system.chains
    e, length, rate, _ = link_kinematics(eqf.chain_equations, q_full, v_full)
    pull = link_law(chains, length, rate)[..., None] * e            # (n_t, n, N, 3)
    k = eqf.columns
    net = pull[..., :, k + 1, :] - pull[..., :, k, :]                # (n_t, n, S, 3)
    net = np.swapaxes(net, -3, -2)[..., [0, 2]]                      # (n_t, S, n, 2)
    lead = q_full.shape[:-1]
    vel = v_full.reshape(lead + (chains.n, chains.n_free, 3))[..., k, :][..., [0, 2]]
    vel = np.swapaxes(vel, -3, -2)                                   # (n_t, S, n, 2)
    damping = -(eqf.dashpot[..., None] + eqf.drag[..., None] * np.abs(vel)) * vel
    net = net + damping
    net[..., 1] += eqf.weight
    return net


def clamp_forces(eqf: SpanFrameEquations, q: np.ndarray, u: np.ndarray,
                 chunk: int = 2000) -> np.ndarray:
    """Pin force on every clamped node from Newton's law of that node, (x, z) [N]: (n_t, S, n, 2).

    ``F_pin = m r'' - F_chain``, with r'' from the frame's accelerations (the clamp end's
    acceleration, as :func:`reference.frame_ode.clamp_forces`).
    """
    frame = eqf.system.frame
    out = []
    for lo in range(0, len(q), chunk):
        qc, uc = q[lo:lo + chunk], u[lo:lo + chunk]
        q_full, v_full, moved = _chain_state(eqf, qc, uc)
        on_clamps = _clamp_node_forces(eqf, q_full, v_full)
        generalized, mass = _frame_terms(eqf, qc, uc, on_clamps, moved)
        acc = np.linalg.solve(mass, generalized[..., None])[..., 0]
        _, fu = eqf.split(uc)
        h, dh, e, de = moved
        a = frame.arm_length
        r_dd = (acc[..., None, :2] + acc[..., 2, None, None] * dh + a * acc[..., 3:, None] * de
                - (fu[..., 2] ** 2)[..., None, None] * h - (fu[..., 3:] ** 2)[..., None] * a * e)
        out.append(eqf.node_mass[..., None] * r_dd - on_clamps)
    return np.concatenate(out) if out else np.zeros((0, eqf.system.n_stations, frame.n, 2))


def hinge_histories(eqf: SpanFrameEquations, q: np.ndarray, u: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hinge rotation psi [deg] and torque M [N m], (n_t, S*n) station-major, and every
    frame's rotation phi [deg], (n_t, S)."""
    _, fq = eqf.split(q)
    _, fu = eqf.split(u)
    psi = fq[..., 3:] - fq[..., 2:3]
    torque = hinge_torque(eqf.system.frame, fq, fu)
    lead = q.shape[:-1]
    return (np.degrees(psi).reshape(lead + (-1,)), torque.reshape(lead + (-1,)),
            np.degrees(fq[..., 2]))


def jacobian_sparsity(eqf: SpanFrameEquations) -> sparse.csc_matrix:
    """Structural nonzeros of d(dy/dt)/dy for scipy's finite-difference Jacobian.

    The chains' force pattern (:func:`reference.span_ode.jacobian_sparsity`'s lower blocks)
    carried to the minimal coordinates through the map full <- minimal (a clamped x or z
    depends on all of its station's frame coordinates), then mixed within each station by
    the inverse of its mass block.
    """
    chains = eqf.system.chains
    dof, k = chains.n_dof, eqf.n_minimal
    chain_pattern = _chain_force_pattern(eqf.chain_equations)        # (dof, dof)
    rows, cols = list(eqf.kept), list(range(eqf.n_kept))
    station_block = np.arange(eqf.n_frame)
    for s in range(eqf.system.n_stations):
        first = eqf.n_kept + s * eqf.n_frame
        for dof_index in np.concatenate([eqf.slaved_x[s], eqf.slaved_z[s]]):
            rows.extend([dof_index] * eqf.n_frame)
            cols.extend(first + station_block)
    to_minimal = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(dof, k))
    forces = (to_minimal.T @ chain_pattern @ to_minimal).tocsr()
    mix_rows, mix_cols = list(range(eqf.n_kept)), list(range(eqf.n_kept))
    for s in range(eqf.system.n_stations):
        first = eqf.n_kept + s * eqf.n_frame
        block = first + station_block
        mix_rows.extend(np.repeat(block, eqf.n_frame))
        mix_cols.extend(np.tile(block, eqf.n_frame))
    mixing = sparse.csr_matrix((np.ones(len(mix_rows)), (mix_rows, mix_cols)), shape=(k, k))
    lower = (mixing @ forces).tocsr()
    lower.data[:] = 1.0
    identity = sparse.identity(k, format="csr")
    return sparse.bmat([[None, identity], [lower, lower]], format="csc")


def _chain_force_pattern(eq: SpanEquations) -> sparse.csr_matrix:
    lp, sp = eq.link_pattern, eq.string_pattern
    rows = np.concatenate([lp.rows, sp.rows, eq.diagonal])
    cols = np.concatenate([lp.cols, sp.cols, eq.diagonal])
    dof = eq.system.n_dof
    pattern = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(dof, dof))
    pattern.data[:] = 1.0
    return pattern


def energy(eqf: SpanFrameEquations, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Kinetic plus potential energy of chains and frames [J]; broadcasts over time.

    The chains' (:func:`reference.span_ode.energy` of the node state: every node's kinetic
    energy, links, strings, the nodes' weights) plus the frames': the kinetic energy of frame
    and arms, 1/2 u^T M_0 u with M_0 the mass matrix without pinned masses (the pinned nodes
    are the chains'), their weights -m g z (z down), and the hinges' elastomer and stop.  With
    every damping constant zero this is conserved, which the tests use.
    """
    frame = eqf.system.frame
    q_full, v_full, moved = _chain_state(eqf, q, u)
    chains = span_energy(eqf.chain_equations, q_full, v_full)
    _, fq = eqf.split(q)
    _, fu = eqf.split(u)
    bodies = body_mass_matrix(frame, fq, np.zeros_like(eqf.node_mass), moved)
    kinetic = 0.5 * np.einsum("...si,...sij,...sj->...", fu, bodies, fu)
    h, _, e, _ = moved
    a, g = frame.arm_length, frame.gravity
    centre_z = eqf.system.station_centres[:, 1] + fq[..., 1]                  # (..., S)
    arm_z = centre_z[..., None] + h[..., 1] + (a / 2) * e[..., 1]             # (..., S, n)
    gravity = -g * np.sum(frame.frame_mass * centre_z + frame.arm_mass * np.sum(arm_z, axis=-1),
                          axis=-1)
    psi = fq[..., 3:] - fq[..., 2:3]
    past = np.maximum(np.abs(psi) - frame.block_angle, 0.0)
    hinges = np.sum(0.5 * frame.hinge_stiffness * psi**2 + 0.5 * frame.stop_stiffness * past**2,
                    axis=(-2, -1))
    return chains + kinetic + gravity + hinges
