"""Output quantities of docs/model.md §8, computed the same way for every engine.

The rotation angle theta is the best-fit rigid rotation (2-D Procrustes about the
centroid) of the current subconductor positions relative to the nominal ones,
counter-clockwise positive seen with z UP (the model's z points down, so
y = -z), unwrapped in time.
"""

from __future__ import annotations

import numpy as np

from reference.lumping import LumpedSystem
from reference.result import Trajectory

METRIC_KEYS = (
    "max_rotation_deg", "time_of_max_rotation_s", "static_rotation_deg",
    "max_spacer_force_N", "time_of_max_spacer_force_s", "static_max_spacer_force_N",
    "max_vertical_amplitude_m", "max_transverse_amplitude_m", "sag_difference_m",
)
"""Every metric key of docs/model.md §8, in the order tables print them.

``max_vertical_amplitude_m`` keeps its §8 definition, max |z_i| from each mass's own cable
equilibrium; in the lumped model the shed mass starts Delta f below its bare equilibrium, so the
largest |z| is its start offset (= ``sag_difference_m``) unless it overshoots by more than Delta f:
it is not the jump.  The jump is :data:`JUMP_KEY`."""

JUMP_KEY = "max_jump_m"
"""docs/model.md §8: the largest rise of the shed subconductor above its iced static position
[m] (lumped: of its mass)."""

LUMPED_EXTRA_KEYS = (JUMP_KEY,)
"""The lumped formulation's metrics beyond :data:`METRIC_KEYS`."""

OVERSHOOT = "bare_overshoot_m"
"""A derived quantity, not stored: how far the shed subconductor rose above its bare equilibrium,
:data:`JUMP_KEY` - ``sag_difference_m`` [m] (:func:`bare_overshoot_m`)."""


def rotation_deg(system: LumpedSystem, coordinates: np.ndarray) -> np.ndarray:
    """Procrustes rotation angle of the bundle [deg], unwrapped along the first axis.

    Parameters
    ----------
    system : LumpedSystem
    coordinates : numpy.ndarray, shape (2n,) or (n_t, 2n)
        q = (x..., z...) [m].

    Returns
    -------
    numpy.ndarray, shape () or (n_t,)
    """
    q = np.atleast_2d(coordinates)
    px, pz = system.positions(q)
    # Centred nominal (a) and current (b) shapes in a z-up frame.
    ax = system.nominal_x - system.nominal_x.mean()
    ay = -(system.nominal_z - system.nominal_z.mean())
    bx = px - px.mean(axis=1, keepdims=True)
    by = -(pz - pz.mean(axis=1, keepdims=True))
    cross = np.sum(ax * by - ay * bx, axis=1)
    dot = np.sum(ax * bx + ay * by, axis=1)
    theta = np.degrees(np.unwrap(np.arctan2(cross, dot)))
    if system.n == 1:  # one conductor has no rotation (docs/model.md §16)
        theta = np.full_like(theta, np.nan)
    return theta if np.ndim(coordinates) == 2 else theta[0]


def compute_metrics(system: LumpedSystem, trajectory: Trajectory,
                    static_coordinates: np.ndarray | None,
                    static_forces: np.ndarray | None) -> dict[str, float]:
    """All docs/model.md §8 outputs of one run.

    Parameters
    ----------
    system : LumpedSystem
    trajectory : Trajectory
        The run; its member forces are the engine's own.
    static_coordinates, static_forces : numpy.ndarray or None
        Equilibrium from the engine's static solver; None gives NaN statics.

    Returns
    -------
    dict
        Key -> value in the units of the key's suffix.
    """
    theta = rotation_deg(system, trajectory.coordinates)
    static_theta = (float(rotation_deg(system, static_coordinates))
                    if static_coordinates is not None else None)
    n = system.n
    metrics = section_metrics(trajectory.times, theta, static_theta, trajectory.member_forces,
                              static_forces, trajectory.coordinates[:, n:],
                              trajectory.coordinates[:, :n], system.sag_difference)
    metrics[JUMP_KEY] = max_jump_m(trajectory.coordinates[:, n + system.shed_index],
                                   system.sag_difference)
    return metrics


def max_jump_m(z_shed: np.ndarray, sag_difference: float) -> float:
    """The lumped jump: the largest rise of the shed mass above its iced static position [m].

    Parameters
    ----------
    z_shed : numpy.ndarray, shape (n_t,)
        The shed mass's z (down) from its own bare cable equilibrium [m]; it starts at
        ``sag_difference``, its iced static position.
    sag_difference : float
        Delta f [m].

    Returns
    -------
    float
        max over time of (Delta f - z) [m]: 0 at the start, Delta f when the mass reaches its
        bare equilibrium, more when it overshoots it.
    """
    return float(np.max(sag_difference - np.asarray(z_shed)))


def bare_overshoot_m(metrics: dict[str, float]) -> float:
    """How far the shed subconductor rose above its bare equilibrium [m]: jump - Delta f.

    Negative when it never reached it (the spacers held it down); NaN for a run without a jump.
    """
    return float(metrics.get(JUMP_KEY, float("nan"))) - float(metrics["sag_difference_m"])


def section_metrics(times: np.ndarray, theta: np.ndarray, static_theta: float | None,
                    member_forces: np.ndarray, static_forces: np.ndarray | None,
                    vertical: np.ndarray, transverse: np.ndarray,
                    sag_difference: float) -> dict[str, float]:
    """The docs/model.md §8 keys from one cross-section's histories, for every formulation.

    Parameters
    ----------
    times : numpy.ndarray, shape (n_t,)
        [s]
    theta : numpy.ndarray, shape (n_t,)
        Unwrapped rotation of the reported section [deg].
    static_theta : float or None
        Its rotation at the static equilibrium [deg] (None: the static solve failed).
    member_forces : numpy.ndarray, shape (n_t, m)
        Every member force the formulation reports [N].
    static_forces : numpy.ndarray or None
        Member forces at the equilibrium [N].
    vertical, transverse : numpy.ndarray
        Displacements z and x of the section's subconductors, time-major [m].
    sag_difference : float
        Delta f [m].
    """
    nan = float("nan")
    # The single conductor (docs/model.md §16) has no section to rotate and no member: NaN.
    rotates = bool(np.any(np.isfinite(theta)))
    k_rot = int(np.argmax(np.abs(theta))) if rotates else 0
    if static_theta is None or not rotates:
        static_theta = nan
    else:
        # On the branch of the unwrapped history: a bundle that settles past 180 deg keeps
        # its angle instead of jumping by 360 deg.
        static_theta += 360.0 * round((theta[-1] - static_theta) / 360.0)
    forces = np.abs(member_forces)
    members = forces.shape[-1] > 0
    k_force = int(np.argmax(forces.max(axis=1))) if members else 0
    return {
        "max_rotation_deg": float(abs(theta[k_rot])),
        "time_of_max_rotation_s": float(times[k_rot]) if rotates else nan,
        "static_rotation_deg": static_theta,
        "max_spacer_force_N": float(forces[k_force].max()) if members else nan,
        "time_of_max_spacer_force_s": float(times[k_force]) if members else nan,
        "static_max_spacer_force_N": (float(np.max(np.abs(static_forces)))
                                      if static_forces is not None and members else nan),
        "max_vertical_amplitude_m": float(np.max(np.abs(vertical))),
        "max_transverse_amplitude_m": float(np.max(np.abs(transverse))),
        "sag_difference_m": float(sag_difference),
    }
