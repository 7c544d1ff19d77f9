"""Derived figures of a lumped system that say how to read it (docs/model.md §14): what ``explain`` prints.

* the damping ratio of each lumped mass in each direction, d_1 / (2 sqrt(k m)), with the
  transverse spring c_x (x) and the small-load vertical stiffness k_z0 (z);
* the cubic fit's own error over the range the shedding cable actually moves, [-Delta f, +Delta f].
"""

from __future__ import annotations

import numpy as np

from reference.lumping import LumpedSystem

FIT_ERROR_POINTS = 401
"""Samples of [-Delta f, +Delta f] on which the cubic is compared with the exact law."""


def damping_ratios(system: LumpedSystem) -> tuple[np.ndarray, np.ndarray]:
    """Fraction of critical damping of every lumped mass, from the viscous dashpot d_1 alone.

    A mass m on a spring k with a dashpot d has the damping ratio d / (2 sqrt(k m)).

    Returns
    -------
    x, z : numpy.ndarray, shape (n,)
        With k = c_x (x) and k = k_z0 (z) [-].
    """
    d1, m = system.structural_damping, system.mass
    return (d1 / (2.0 * np.sqrt(system.transverse_stiffness * m)),
            d1 / (2.0 * np.sqrt(system.small_load_stiffness * m)))


def cubic_fit_error(system: LumpedSystem) -> dict[str, float]:
    """Largest force error of the cubic fit against its exact law over [-Delta f, +Delta f].

    The error is max |P_fit(w) - P_exact(w)| divided by max |P_exact(w)| over that range, for
    each cable state (the cubic is fitted on the wider [-R, R], docs/model.md §3); the exact law is
    the one the cubic was fitted to (the parabola's, or the catenary's).

    Returns
    -------
    dict
        ``{"iced": error, "bare": error}`` [-]; NaN without ice (Delta f = 0, no range), and
        "iced" NaN for the single conductor (no cable stays iced).
    """
    delta_f = system.sag_difference
    if not delta_f > 0.0:
        return {"iced": float("nan"), "bare": float("nan")}
    w = np.linspace(-delta_f, delta_f, FIT_ERROR_POINTS)
    shed = system.shed_index
    iced_index = 1 if shed == 0 else 0
    out = {}
    for name, state, k in (("iced", system.iced, iced_index), ("bare", system.bare, shed)):
        if k >= system.n:  # the single conductor (docs/model.md §16) keeps no iced cable
            out[name] = float("nan")
            continue
        exact = state.point_load(w)[0]
        a1, a2, a3 = system.cable_poly[k]
        fit = w * (a1 + w * (a2 + w * a3))
        out[name] = float(np.max(np.abs(fit - exact)) / np.max(np.abs(exact)))
    return out
