"""Where the frame model's stop contacts ring: the rule both engines resolve finely (§15).

A blocked arm rings on a ~1-1.5 kHz mode of the light frame, damped at a fraction of a percent,
and the arms keep striking their stops (bouncing off and back) well after the first swing: in
the triple and quad at 60 mm until 5-6 s after the release, with a ring of up to 4 kN
peak-to-peak in the clamp force at 3.4 s, then they rest on their stops for the rest of the
run.  A resting arm is in contact but does not ring.  So "a hinge past its block angle" is not
the rule (it would resolve 58 s of a resting quad finely); the rule is:

* a **strike**: a hinge passes its block angle outwards between two samples (it meets its
  stop; :func:`strikes`);
* a **ring**: the hinge torques (damping included; divided by the arm length they are the
  clamp force's share the arm carries) are not carried by a straight line across a
  :data:`RING_CELL_S` cell within :data:`RING_TOLERANCE` of their peak so far
  (:func:`ringing`, on :func:`reference.sampling.unresolved_samples`).

Past the fixed first phase (:data:`reference.frame_system.IMPACT_PHASE_S`) the reference keeps
its fine samples where this rule holds and thins the rest to the coarse grid; the multibody
engine steps finely while a strike or a ring is under way and coarsely otherwise, redoing a
coarse piece finely when an arm struck inside it; the store keeps the samples that ring.
Each engine applies the rule to its own history: neither reads the other's.
"""

from __future__ import annotations

import numpy as np

from reference.sampling import COARSE_SAMPLE_S, unresolved_samples

RING_TOLERANCE = 1e-4
"""Largest miss of the hinge torques by a straight line across a cell, relative to the run's
peak |hinge torque| so far [-]: 2 % of the engine bar's tube (0.5 % of the peak force), so a
history thinned by it compares as the full one does."""

RING_CELL_S = COARSE_SAMPLE_S
"""Cell of the ring test [s]: the reference's coarse sample spacing, so a cell that passes is
one its coarse grid carries."""


def strikes(psi: np.ndarray, block_angle: float, before: np.ndarray | None = None) -> np.ndarray:
    """Samples at which some hinge has passed its block angle outwards since the sample before.

    Parameters
    ----------
    psi : numpy.ndarray, shape (n_t, n)
        Hinge rotations [rad].
    block_angle : float
        psi_b [rad].
    before : numpy.ndarray, shape (n,), optional
        The hinge rotations just before the first sample (a previous piece's last sample);
        without it the first sample is no strike.

    Returns
    -------
    numpy.ndarray of bool, shape (n_t,)
    """
    past = np.abs(np.asarray(psi, dtype=float)) > block_angle
    if len(past) == 0:
        return np.zeros(0, dtype=bool)
    previous = np.vstack([past[:1] if before is None else
                          (np.abs(np.asarray(before, dtype=float)) > block_angle)[None, :],
                          past[:-1]])
    return np.any(past & ~previous, axis=1)


def ringing(times: np.ndarray, psi: np.ndarray, torque: np.ndarray, block_angle: float,
            peak_torque: float, before: np.ndarray | None = None) -> np.ndarray:
    """Samples the coarse grid would lose: in (or next to) a cell that rings or holds a strike.

    Parameters
    ----------
    times : numpy.ndarray, shape (n_t,)
        Sample times [s], fine enough to show the ring (the engines' fine spacing).
    psi, torque : numpy.ndarray, shape (n_t, n)
        Hinge rotations [rad] and torques [N m] at those times.
    block_angle : float
        psi_b [rad].
    peak_torque : float
        The run's largest |hinge torque| so far [N m]: the tolerance is
        :data:`RING_TOLERANCE` of it.
    before : numpy.ndarray, shape (n,), optional
        Hinge rotations just before the first sample (see :func:`strikes`).

    Returns
    -------
    numpy.ndarray of bool, shape (n_t,)
    """
    return unresolved_samples(times, torque, RING_CELL_S, RING_TOLERANCE * peak_torque,
                              events=strikes(psi, block_angle, before))
