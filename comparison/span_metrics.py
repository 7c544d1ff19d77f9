"""Outputs of the span formulation (docs/model.md §13), computed the same way for every span engine.

The docs/model.md §8 keys (:data:`comparison.metrics.METRIC_KEYS`) are measured at the reporting
station (the spacer nearest mid-span): theta is the 2-D Procrustes angle of the clamped nodes'
(x, z) against their iced static positions, counter-clockwise positive seen with z UP (the
model's z points down), unwrapped in time, as :func:`comparison.metrics.rotation_deg`;
amplitudes are the clamped nodes' displacements from the iced statics; ``max_spacer_force_N``
is over every member of every spacer; ``sag_difference_m`` is the chain's Delta f.

Extra keys (docs/model.md §13), lists run over the stations named:

``theta_along_span_max_deg`` (list, one per free node 1..N-1)
    max over t of |theta| of the cross-section at that node; a node without a spacer is an
    untied cross-section, so read it with
``theta_fit_residual_max_m`` (list, one per free node)
    max over t of the RMS distance of the nodes from the best-fit rotated static section [m];
``span_node_y_m`` (list, one per free node)
    y of each node in the iced statics [m], the abscissa of the two lists above;
``max_torsion_between_spacers_deg``
    max over t and neighbouring spacer pairs of |theta(s_a) - theta(s_b)| (NaN, one spacer);
``peak_spacer_force_by_station_N`` (list, one per spacer, in ``system.stations`` order)
    max over t and the spacer's members of |F_s + F_ds|;
``max_link_tension_N``
    max over t and all links of the link's axial force (the engine's own history);
``max_support_reaction_N``
    max over t, chains and supports of |force the chain exerts on the support| (3-D norm).
"""

from __future__ import annotations

import numpy as np

from comparison.histories import Histories
from comparison.metrics import section_metrics
from reference.result import Trajectory
from reference.span_system import SpanSystem

SPAN_EXTRA_KEYS = (
    "theta_along_span_max_deg", "theta_fit_residual_max_m", "span_node_y_m",
    "max_torsion_between_spacers_deg", "peak_spacer_force_by_station_N", "max_link_tension_N",
    "max_support_reaction_N",
)
"""The docs/model.md §13 extras, beyond the §8 keys."""


def section_rotation(reference_xz: np.ndarray, current_xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Procrustes angle and fit residual of cross-sections.

    Parameters
    ----------
    reference_xz : numpy.ndarray, shape (..., n, 2)
        Static (x, z) of the n nodes of each section [m], z down.
    current_xz : numpy.ndarray, shape (n_t, ..., n, 2)
        Current (x, z) [m].

    Returns
    -------
    theta : numpy.ndarray, shape (n_t, ...)
        Best-fit rotation [deg], counter-clockwise seen with z up, unwrapped along axis 0.
    residual : numpy.ndarray, shape (n_t, ...)
        RMS distance of the centred current nodes from the rotated centred reference [m].
    """
    a = reference_xz - reference_xz.mean(axis=-2, keepdims=True)
    b = current_xz - current_xz.mean(axis=-2, keepdims=True)
    ax, ay = a[..., 0], -a[..., 1]  # z-up frame
    bx, by = b[..., 0], -b[..., 1]
    cross = np.sum(ax * by - ay * bx, axis=-1)
    dot = np.sum(ax * bx + ay * by, axis=-1)
    angle = np.arctan2(cross, dot)
    if a.shape[-2] == 1:  # one conductor has no rotation (docs/model.md §16)
        angle = np.full_like(angle, np.nan)
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    rx, ry = c * ax - s * ay, s * ax + c * ay
    residual = np.sqrt(np.mean((bx - rx) ** 2 + (by - ry) ** 2, axis=-1))
    return np.degrees(np.unwrap(angle, axis=0)), residual


def compute_span_metrics(system: SpanSystem, trajectory: Trajectory,
                         static_q: np.ndarray | None,
                         static_forces: np.ndarray | None) -> dict:
    """docs/model.md §8 outputs at the reporting station plus the §13 extras of one span run.

    Parameters
    ----------
    system : SpanSystem
    trajectory : Trajectory
        A span run (coordinates (n_t, 3n(N-1)), member forces station-major, extras
        ``"max_link_tension_N"`` and ``"support_reactions_N"``).
    static_q, static_forces : numpy.ndarray or None
        Equilibrium from the engine's static solve; None gives NaN statics.

    Returns
    -------
    dict
        Key -> float, or list of floats for the per-station extras (module docstring).
    """
    nan = float("nan")
    static_xz = system.free_static_positions[..., [0, 2]]  # (n, N-1, 2)
    reference = np.swapaxes(static_xz, 0, 1)  # (N-1, n, 2): one section per node
    current = np.swapaxes(system.positions(trajectory.coordinates)[..., [0, 2]], 1, 2)
    theta, residual = section_rotation(reference, current)  # (n_t, N-1)

    report = system.stations[system.reporting_station] - 1  # free-node index
    static_theta = None
    if static_q is not None:
        static_current = np.swapaxes(system.positions(static_q)[..., [0, 2]], 0, 1)[None]
        static_theta = float(section_rotation(reference, static_current)[0][0, report])

    forces = np.abs(trajectory.member_forces)
    # The station's force columns: its members (bars), or one clamp per chain (the frame).
    n_members = len(system.station_force_names)
    per_station = (forces.reshape(len(forces), len(system.stations), n_members).max(axis=(0, 2))
                   if n_members else np.full(len(system.stations), nan))
    q = trajectory.coordinates.reshape(len(trajectory.times), system.n, system.n_free, 3)
    clamped = q[:, :, report, :]
    station_theta = theta[:, np.array(system.stations) - 1]
    torsion = (float(np.max(np.abs(np.diff(station_theta, axis=1))))
               if len(system.stations) > 1 else nan)
    reactions = np.linalg.norm(trajectory.extras["support_reactions_N"], axis=-1)
    return {
        **section_metrics(trajectory.times, theta[:, report], static_theta,
                          trajectory.member_forces, static_forces, clamped[..., 2],
                          clamped[..., 0], system.sag_difference),
        "theta_along_span_max_deg": np.max(np.abs(theta), axis=0).tolist(),
        "theta_fit_residual_max_m": np.max(residual, axis=0).tolist(),
        "span_node_y_m": system.free_static_positions[0, :, 1].tolist(),
        "max_torsion_between_spacers_deg": torsion,
        "peak_spacer_force_by_station_N": per_station.tolist(),
        "max_link_tension_N": float(np.max(trajectory.extras["max_link_tension_N"])),
        "max_support_reaction_N": float(np.max(reactions)),
    }


def _history_order(system: SpanSystem) -> list[int]:
    """Station indices in the order the histories hold their members: reporting station first."""
    report = system.reporting_station
    return [report] + [k for k in range(len(system.stations)) if k != report]


def span_static_member_forces(system: SpanSystem, forces: np.ndarray | None) -> np.ndarray | None:
    """Static member forces (station-major, ``system.stations`` order) in the histories' column
    order, reporting station first (:func:`span_histories`) [N]; None stays None."""
    if forces is None:
        return None
    m = len(system.station_force_names)
    return np.asarray(forces).reshape(len(system.stations), m)[_history_order(system)].ravel()


def span_histories(system: SpanSystem, trajectory: Trajectory):
    """What a span run keeps and compares: the reporting station, not the whole chain.

    Rotation and x, z displacements (from the iced statics) of the reporting station's clamped
    nodes; every member force with the reporting station's members first (labels
    ``"s<fraction>:<i>-<j>"``); extras ``"rotation_by_station_deg"`` (n_t, S) in
    ``system.stations`` order, ``"max_link_tension_N"`` (n_t, 1) and
    ``"support_reaction_norm_N"`` (n_t, n (2 + S-1)): |force on the left, right support| and on
    every string's tower point (docs/model.md §16) per chain.
    The full 3n(N-1) state is not kept (the §13 extras along the span are metrics already).
    """
    static_xz = system.free_static_positions[..., [0, 2]]
    columns = np.array(system.stations) - 1
    reference = np.swapaxes(static_xz[:, columns], 0, 1)           # (S, n, 2)
    current = np.swapaxes(system.positions(trajectory.coordinates)[:, :, columns][..., [0, 2]],
                          1, 2)                                     # (n_t, S, n, 2)
    theta = section_rotation(reference, current)[0]                 # (n_t, S)
    report = system.reporting_station
    n_t = len(trajectory.times)
    q = trajectory.coordinates.reshape(n_t, system.n, system.n_free, 3)
    clamped = q[:, :, system.stations[report] - 1, :]
    names = system.station_force_names
    order = _history_order(system)
    forces = trajectory.member_forces.reshape(n_t, len(system.stations), len(names))[:, order]
    labels = tuple(f"s{system.stations[k] / system.segments:g}:{name}"
                   for k in order for name in names)
    reactions = np.linalg.norm(trajectory.extras["support_reactions_N"], axis=-1)
    extras = {"rotation_by_station_deg": theta,
              "max_link_tension_N": np.asarray(trajectory.extras["max_link_tension_N"])[:, None],
              "support_reaction_norm_N": reactions.reshape(n_t, -1)}
    return Histories(trajectory.times, theta[:, report], clamped[..., 0], clamped[..., 2],
                     forces.reshape(n_t, -1), labels, extras)
