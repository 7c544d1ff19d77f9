"""The cubic Hermite interpolant of one step, from its end values and slopes (one definition).

Used wherever a state is needed between samples that carry their time derivative: the
fixed-step integrators' output (:mod:`reference.fixed_step`), the peak refinement of the
odeint runs (:mod:`reference.odeint_run`) and the matched peak reading of every engine
(:mod:`comparison.peaks`).
"""

from __future__ import annotations

import numpy as np


def cubic_hermite(t, t0, t1, y0, y1, f0, f1) -> np.ndarray:
    """Value at t of the cubic through (t0, y0) and (t1, y1) with slopes f0 and f1.

    Parameters
    ----------
    t, t0, t1 : float or numpy.ndarray
        Evaluation time and interval ends [s]; arrays of shape (k, 1) evaluate k intervals
        (or k times) against states of shape (k, d) at once.
    y0, y1 : numpy.ndarray
        Values at the ends.
    f0, f1 : numpy.ndarray
        Time derivatives at the ends [value / s].

    Returns
    -------
    numpy.ndarray
        Broadcast of the inputs.
    """
    h = t1 - t0
    s = (t - t0) / h
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s**2 * (3 - 2 * s)
    h11 = s**2 * (s - 1)
    return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1
