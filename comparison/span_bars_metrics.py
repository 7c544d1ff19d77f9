"""The clamp force of the bars in the span formulation (docs/model.md §13, §15).

The span with frames reports ``max_clamp_force_N``, the largest pin force on a clamped node over
every station (:mod:`comparison.span_frame_metrics`); the bars span reports it too, so the two
spacer models compare like for like in the span as in the lumped formulation
(:func:`comparison.frame_metrics.bars_clamp_forces`).  A bars station's clamp force on node i
is the net force of its members on that node, |sum_j F_ij e_ij| with e_ij the unit vector from
node i to node j in 3-D (the chains' nodes of one station need not share their y), from the
engine's own member forces and node positions, so each engine's clamp force is its own.
"""

from __future__ import annotations

import numpy as np

from comparison.jump_metrics import JUMP_KEYS, SPAN_LINK_KEYS, span_jump_metrics
from comparison.metrics import METRIC_KEYS
from comparison.span_metrics import SPAN_EXTRA_KEYS, compute_span_metrics
from reference.result import StaticResult, Trajectory

SPAN_BARS_KEYS = METRIC_KEYS + SPAN_EXTRA_KEYS + JUMP_KEYS + SPAN_LINK_KEYS + ("max_clamp_force_N",)
"""The span bars' metrics, in table order."""


def span_bars_clamp_forces(system, coordinates: np.ndarray,
                           member_forces: np.ndarray) -> np.ndarray:
    """|sum_j F_ij e_ij| on every clamped node of every station [N], shape (n_t, S, n).

    Parameters
    ----------
    system : reference.span_system.SpanSystem
    coordinates : numpy.ndarray, shape (n_t, 3 n (N-1))
        Node displacements from the iced statics [m].
    member_forces : numpy.ndarray, shape (n_t, S m)
        Axial force of every member of every station, tension positive, station-major in
        ``system.stations`` order [N].
    """
    positions = system.positions(coordinates)                 # (n_t, n, N-1, 3)
    nodes = np.asarray(system.stations) - 1                   # free-node index of each station
    p = np.moveaxis(positions[:, :, nodes, :], 1, 2)          # (n_t, S, n, 3)
    m = len(system.members)
    forces = np.asarray(member_forces).reshape(len(p), len(nodes), m)
    net = np.zeros_like(p)
    for k, (a, b) in enumerate(system.members):
        d = p[:, :, b] - p[:, :, a]
        pull = forces[:, :, k, None] * d / np.linalg.norm(d, axis=-1, keepdims=True)
        # Member k pulls a towards b with +F e_ab and b towards a (tension positive).
        net[:, :, a] += pull
        net[:, :, b] -= pull
    return np.linalg.norm(net, axis=-1)


def span_bars_metrics(system, trajectory: Trajectory, static: StaticResult) -> dict:
    """The span's metrics of one bars run (§8 at the reporting station, the §13 extras, the
    jumps and links) plus ``max_clamp_force_N`` over every station."""
    clamp = span_bars_clamp_forces(system, trajectory.coordinates, trajectory.member_forces)
    return {**compute_span_metrics(system, trajectory, static.coordinates, static.forces),
            **span_jump_metrics(system, trajectory),
            "max_clamp_force_N": float(np.max(clamp))}
