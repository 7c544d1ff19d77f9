"""Outputs of the spacer-damper frame (docs/model.md §15), computed the same way for every engine.

A frame run reports what a bars run does (§8: theta from the subconductor positions, the
amplitudes, Delta f), with the clamp force in place of the member force
(``max_spacer_force_N`` is the largest pin force on a subconductor), plus:

``max_clamp_force_N``
    max over t and subconductors of |pin force on the subconductor| [N] (the reference from
    Newton's law of that mass, the multibody engine from its joint's constraint force);
``max_hinge_torque_Nm``
    max over t and hinges of |M_i|, damping included [N m];
``max_hinge_rotation_deg``
    max over t and hinges of |psi_i| [deg];
``time_blocked_s``
    time within the first :data:`BLOCKED_WINDOW_S` with any hinge past
    :data:`BLOCKED_MARGIN` psi_b [s] (with the defaults the quad's static state rests on the
    stop's edge, so a bare psi_b would count round-off as blocking).

The bars model reports ``max_clamp_force_N`` too (:func:`bars_clamp_forces`), so the two spacer
models compare like for like.
"""

from __future__ import annotations

import numpy as np

from comparison.histories import Histories, resample
from comparison.metrics import (JUMP_KEY, LUMPED_EXTRA_KEYS, METRIC_KEYS, compute_metrics,
                                max_jump_m, rotation_deg)
from reference.frame_rings import RING_TOLERANCE, strikes
from reference.frame_system import IMPACT_PHASE_S
from reference.result import StaticResult, Trajectory
from reference.sampling import STORED_COARSE_STEP_S, compact_times, unresolved_samples

FRAME_EXTRA_KEYS = ("max_clamp_force_N", "max_hinge_torque_Nm", "max_hinge_rotation_deg",
                    "time_blocked_s")
"""The §15 keys beyond §8."""

BLOCKED_WINDOW_S = 20.0
"""``time_blocked_s`` counts the first 20 s after the release (docs/model.md §15)."""
BLOCKED_MARGIN = 1.01
"""A hinge counts as blocked past 1.01 psi_b (docs/model.md §15)."""


def time_blocked(times: np.ndarray, psi_deg: np.ndarray, block_deg: float) -> float:
    """Time [s] in [0, BLOCKED_WINDOW_S] with any |psi| > 1.01 psi_b, from sampled histories.

    Each sample interval counts as blocked for the share of it where the linear interpolant of
    the largest |psi| lies above the threshold (so two engines' different sample grids give the
    same time up to the curvature between samples).
    """
    t = np.asarray(times)
    level = np.max(np.abs(psi_deg), axis=1) - BLOCKED_MARGIN * block_deg
    inside = t <= BLOCKED_WINDOW_S
    t, level = t[inside], level[inside]
    if len(t) < 2:
        return 0.0
    a, b, dt = level[:-1], level[1:], np.diff(t)
    both = (a > 0) & (b > 0)
    cross = (a > 0) != (b > 0)
    share = np.where(cross, np.maximum(a, b) / np.where(cross, np.abs(a - b), 1.0), 0.0)
    return float(np.sum(dt * both) + np.sum(dt * share))


def frame_metrics(system, trajectory: Trajectory, static: StaticResult) -> dict[str, float]:
    """The §8 keys and the §15 extras of one frame run (``member_forces``: clamp forces)."""
    out = compute_metrics(system, trajectory, static.coordinates, static.forces)
    # The jump from the iced static position, which the frame's weight puts below the cable's
    # own equilibrium (quad 30 mm: 17.95 mm): the start, not Delta f.
    z_shed = trajectory.coordinates[:, system.n + system.shed_index]
    out[JUMP_KEY] = max_jump_m(z_shed, float(z_shed[0]))
    out.update(frame_extra_metrics(system, trajectory, out["max_spacer_force_N"]))
    return out


def frame_extra_metrics(system, trajectory: Trajectory, clamp_force: float) -> dict[str, float]:
    """The §15 keys of a frame run, lumped or span: ``clamp_force`` (its largest pin force
    [N], the run's ``max_spacer_force_N``) and every hinge's history in the extras
    ``hinge_rotation_deg`` and ``hinge_torque_Nm``."""
    psi = trajectory.extras["hinge_rotation_deg"]
    return {
        "max_clamp_force_N": clamp_force,
        "max_hinge_torque_Nm": float(np.max(np.abs(trajectory.extras["hinge_torque_Nm"]))),
        "max_hinge_rotation_deg": float(np.max(np.abs(psi))),
        "time_blocked_s": time_blocked(trajectory.times, psi, np.degrees(system.block_angle)),
    }


def frame_histories(system, trajectory: Trajectory) -> Histories:
    """Rotation, the subconductors' x and z, one clamp force per subconductor (``clamp1``...);
    extras ``hinge_rotation_deg`` and ``hinge_torque_Nm`` (stored, not compared)."""
    n = system.n
    labels = tuple(f"clamp{i + 1}" for i in range(n))
    extras = {key: np.asarray(trajectory.extras[key])
              for key in ("hinge_rotation_deg", "hinge_torque_Nm")}
    return Histories(trajectory.times, rotation_deg(system, trajectory.coordinates),
                     trajectory.coordinates[:, :n], trajectory.coordinates[:, n:],
                     trajectory.member_forces, labels, extras)


def compact_frame_histories(system, h: Histories) -> Histories:
    """A frame run thinned for the store, its stop contacts kept whole.

    Every sample of the impact phase (:data:`reference.frame_system.IMPACT_PHASE_S`); after it
    the shared late grid of :func:`reference.sampling.compact_times` plus every sample of the
    grid's cells that ring (the clamp forces not carried by a straight line across the cell
    within :data:`reference.frame_rings.RING_TOLERANCE` of their peak) or in which an arm
    strikes its stop (:func:`reference.frame_rings.strikes`), so two engines' stored histories
    compare their rings, not a 10 ms interpolation of them.
    """
    t = h.times
    late = t >= IMPACT_PHASE_S
    keep = ~late
    if np.count_nonzero(late) > 1:
        peak = float(np.max(np.abs(h.member_forces), initial=0.0))
        psi = np.radians(h.extras["hinge_rotation_deg"][late])
        keep[late] = unresolved_samples(t[late], h.member_forces[late], STORED_COARSE_STEP_S,
                                        RING_TOLERANCE * peak,
                                        events=strikes(psi, system.block_angle))
    times = np.union1d(t[keep], compact_times(float(t[-1]), IMPACT_PHASE_S,
                                              STORED_COARSE_STEP_S))

    def thin(values: np.ndarray) -> np.ndarray:
        return resample(times, t, values)

    return Histories(times, thin(h.rotation_deg), thin(h.x), thin(h.z), thin(h.member_forces),
                     h.member_labels, {name: thin(v) for name, v in h.extras.items()})


def bars_clamp_forces(system, coordinates: np.ndarray, member_forces: np.ndarray) -> np.ndarray:
    """|sum_j F_ij e_ij| on every subconductor of the bars model [N], time-major (n_t, n).

    From the engine's own member forces and the subconductor positions (e_ij from i to j), so
    each engine's clamp force is its own.
    """
    x, z = system.positions(coordinates)
    i, j = system.members[:, 0], system.members[:, 1]
    dx, dz = x[..., j] - x[..., i], z[..., j] - z[..., i]
    length = np.hypot(dx, dz)
    fx, fz = member_forces * dx / length, member_forces * dz / length
    n = system.n
    net_x = np.zeros(x.shape[:-1] + (n,))
    net_z = np.zeros_like(net_x)
    for k, (a, b) in enumerate(system.members):
        # Member k pulls i towards j with +F e and j towards i with -F e (tension positive).
        net_x[..., a] += fx[..., k]
        net_z[..., a] += fz[..., k]
        net_x[..., b] -= fx[..., k]
        net_z[..., b] -= fz[..., k]
    return np.hypot(net_x, net_z)


def bars_metrics(system, trajectory: Trajectory, static: StaticResult) -> dict[str, float]:
    """The lumped bars model's §8 keys plus ``max_clamp_force_N`` (docs/model.md §15)."""
    out = compute_metrics(system, trajectory, static.coordinates, static.forces)
    clamp = bars_clamp_forces(system, trajectory.coordinates, trajectory.member_forces)
    out["max_clamp_force_N"] = float(np.max(clamp))
    return out


BARS_KEYS = METRIC_KEYS + LUMPED_EXTRA_KEYS + ("max_clamp_force_N",)
"""The lumped bars model's metrics."""
FRAME_KEYS = METRIC_KEYS + LUMPED_EXTRA_KEYS + FRAME_EXTRA_KEYS
"""The lumped frame model's metrics."""
