"""Peaks read the same way for every engine: on a cubic Hermite interpolant of the run's states.

An engine samples its run where it likes: the reference's adaptive methods on dense output
(every 50 us in the impact window, 2 ms after), Exudyn at its step ends (with 0.1 s steps
after the impact, and at the integrator's own step sizes when no fine phase caps them).  A peak
taken from those samples carries the sampling error of its spacing, which for large steps is
far above the integration error, so charting it against a tolerance shows the sampling, not
the error control.

:func:`hermite_peaks` reads the largest member force, its time and the largest rotation from
the states themselves: between two samples the coordinates are the cubic Hermite interpolant
of the sample coordinates and velocities, the velocities that of the velocities and the
accelerations (the formulation's right-hand side at the sample states), so the reading error
is O(h^4) in the sample spacing.  The member force along it is docs/model.md §5's law
(:func:`reference.ode.member_forces`) of the interpolated state, the same function for every
engine: the reading then differs between engines only through their states, i.e. through
their integrators.  (The engines' own force outputs are what ``compare`` and ``reproduce``
hold against each other.)  The refinement looks at the intervals beside the few largest
sampled values (an interval beside a lower sample can hold a higher peak when steps are
coarse), scans each on a sub-grid and polishes the best point with a bounded scalar
maximisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from comparison.metrics import rotation_deg
from reference.hermite import cubic_hermite
from reference.lumping import LumpedSystem
from reference.ode import Equations, member_forces, rhs

CANDIDATES = 5
"""Local maxima of the sampled values whose neighbouring intervals are refined."""


SUBGRID = 16
"""Points per interval of the scan before the polish."""


PEAK_KEYS = {"force": "hermite_max_spacer_force_N", "force_time": "hermite_time_of_max_spacer_force_s",
             "rotation": "hermite_max_rotation_deg", "rotation_time": "hermite_time_of_max_rotation_s"}
"""Metric keys under which a study record stores the Hermite reading."""


@dataclass(frozen=True)
class Peaks:
    """Peaks read on the Hermite interpolant.

    Attributes
    ----------
    force : float
        Largest |member force| [N].
    force_time : float
        When [s].
    rotation : float
        Largest |rotation angle| [deg].
    rotation_time : float
        When [s].
    """

    force: float
    force_time: float
    rotation: float
    rotation_time: float

    def as_metrics(self) -> dict[str, float]:
        """The reading under :data:`PEAK_KEYS`."""
        return {PEAK_KEYS[name]: float(getattr(self, name)) for name in PEAK_KEYS}


class _Interpolant:
    """Cubic Hermite interpolant of (q, v) on one interval [t0, t1]."""

    def __init__(self, t0, t1, y0, y1, f0, f1):
        self.ends = (t0, t1, y0, y1, f0, f1)

    def __call__(self, t):
        return cubic_hermite(np.atleast_1d(t)[:, None], *self.ends)


def _candidate_intervals(values: np.ndarray) -> list[int]:
    """Left sample index of the intervals beside the largest local maxima of ``values``."""
    n = len(values)
    if n < 2:
        return []
    inner = np.flatnonzero((values[1:-1] >= values[:-2]) & (values[1:-1] >= values[2:])) + 1
    maxima = np.concatenate([[0] if values[0] >= values[1] else [], inner,
                             [n - 1] if values[-1] >= values[-2] else []]).astype(int)
    best = maxima[np.argsort(values[maxima])[::-1][:CANDIDATES]]
    return sorted({k for m in best for k in (m - 1, m) if 0 <= k < n - 1})


def _refine(values: np.ndarray, times: np.ndarray, curve_on) -> tuple[float, float]:
    """Largest value of a curve known at the samples and on each interval by ``curve_on(k)``.

    ``curve_on(k)`` returns a function t -> value array on [times[k], times[k+1]].
    """
    k_best = int(np.argmax(values))
    best, at = float(values[k_best]), float(times[k_best])
    for k in _candidate_intervals(values):
        curve = curve_on(k)
        grid = np.linspace(times[k], times[k + 1], SUBGRID + 1)
        scan = curve(grid)
        j = int(np.argmax(scan))
        lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, SUBGRID)]
        polish = minimize_scalar(lambda t: -float(curve(t)[0]), bounds=(lo, hi), method="bounded",
                                 options={"xatol": 1e-12 + 1e-9 * (hi - lo)})
        for value, t in ((float(scan[j]), float(grid[j])), (-float(polish.fun), float(polish.x))):
            if value > best:
                best, at = value, t
    return best, at


def hermite_peaks(system: LumpedSystem, times: np.ndarray, coordinates: np.ndarray,
                  velocities: np.ndarray) -> Peaks:
    """Peak member force and rotation of a run, read on the Hermite interpolant of its states.

    Parameters
    ----------
    system : LumpedSystem
    times : numpy.ndarray, shape (n_t,)
        Sample times [s], strictly increasing.
    coordinates, velocities : numpy.ndarray, shape (n_t, 2n)
        q [m] and dq/dt [m/s] at those times.

    Returns
    -------
    Peaks
        NaN everywhere if the states are not finite.
    """
    times = np.asarray(times, dtype=float)
    q, v = np.asarray(coordinates, dtype=float), np.asarray(velocities, dtype=float)
    if len(times) == 0 or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        return Peaks(math.nan, math.nan, math.nan, math.nan)
    eq = Equations(system)
    n2 = system.n_dof
    y = np.hstack([q, v])
    slopes: dict[int, np.ndarray] = {}

    def slope(k: int) -> np.ndarray:
        # Accelerations only where an interval is refined: rhs is not vectorised over time.
        if k not in slopes:
            slopes[k] = rhs(float(times[k]), y[k], eq)
        return slopes[k]

    def state_on(k: int) -> _Interpolant:
        return _Interpolant(times[k], times[k + 1], y[k], y[k + 1], slope(k), slope(k + 1))

    # Every member's force at every scan point: the largest may switch members between samples.
    forces = np.abs(member_forces(eq, q, v))

    def force_on(k: int):
        state = state_on(k)

        def curve(t):
            s = state(t)
            return np.max(np.abs(member_forces(eq, s[:, :n2], s[:, n2:])), axis=1)
        return curve

    force, force_time = _refine(forces.max(axis=1), times, force_on)

    theta = rotation_deg(system, q)

    def rotation_on(k: int):
        state = state_on(k)

        def curve(t):
            th = rotation_deg(system, state(t)[:, :n2])
            # Onto the branch of the unwrapped history (within one interval the bundle turns
            # far less than 180 deg, so the nearest branch to the sample is the right one).
            return np.abs(th + 360.0 * np.round((theta[k] - th) / 360.0))
        return curve

    rotation, rotation_time = _refine(np.abs(theta), times, rotation_on)
    return Peaks(force, force_time, rotation, rotation_time)
