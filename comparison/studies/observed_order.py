"""Observed order of the fixed-step methods of a work-precision study, and where it stalls.

For each fixed-step line (engine:method swept over its step h) and error measure, the order
between neighbouring steps is p = log(e_1 / e_2) / log(h_1 / h_2), and the fitted order is the
least-squares slope of log e against log h over the resolved points (error above the noise
floor of the converged reference).  The peak-force error is a *signed* quantity: the run's peak
minus the reference's.  Where it changes sign between two steps, its magnitude passes through
zero in between, so the point nearer that crossing is small by cancellation and the next halving
of h seems to "stall" (or even to grow) although the method converges at its order; such pairs
are named (:attr:`OrderRow.sign_changes`).  A pair whose errors sit at the noise floor is not
counted either: there the reference, not the method, limits the error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from comparison.studies.converged import _METRIC_OF

ORDER_MEASURES = ("peak_force", "max_rotation", "rms_state")
"""The measures whose order is reported."""


@dataclass(frozen=True)
class OrderRow:
    """One fixed-step line and measure.

    Attributes
    ----------
    label : str
        ``engine:method``.
    measure : str
    steps : tuple of float
        Steps of the successful points, largest first [s].
    errors : tuple of float
        Their relative errors [-].
    pair_orders : tuple of float
        Order between neighbouring steps (NaN where either error is unresolved).
    fitted_order : float
        Slope of log e against log h over the resolved points (NaN with fewer than two).
    sign_changes : tuple of (float, float)
        Neighbouring steps between which the signed error changes sign (peak force only).
    """

    label: str
    measure: str
    steps: tuple[float, ...]
    errors: tuple[float, ...]
    pair_orders: tuple[float, ...]
    fitted_order: float
    sign_changes: tuple[tuple[float, float], ...]


def _signed(point, reference: dict, measure: str) -> float:
    key = _METRIC_OF.get(measure)
    if key is None:
        return math.nan
    return float(point.metrics.get(key, math.nan)) - float(reference.get(key, math.nan))


def observed_orders(result) -> list[OrderRow]:
    """Every fixed-step main line of a :class:`WorkPrecisionResult`, per :data:`ORDER_MEASURES`."""
    lines = list(dict.fromkeys(p.line for p in result.points
                               if p.line.role == "main" and p.line.parameter == "step"))
    reference = result.reference.record.metrics
    rows = []
    for line in lines:
        pts = sorted((p for p in result.points if p.line == line and p.ok), key=lambda p: -p.value)
        for measure in ORDER_MEASURES:
            floor = result.noise_floor(measure)
            good = [p for p in pts if math.isfinite(p.errors[measure]) and p.errors[measure] > 0]
            steps = tuple(p.value for p in good)
            errors = tuple(p.errors[measure] for p in good)
            resolved = [e > floor for e in errors]
            pairs = tuple(
                math.log(errors[i] / errors[i + 1]) / math.log(steps[i] / steps[i + 1])
                if resolved[i] and resolved[i + 1] else math.nan
                for i in range(len(good) - 1))
            fit = [(math.log(h), math.log(e)) for h, e, r in zip(steps, errors, resolved) if r]
            fitted = (float(np.polyfit(*zip(*fit), 1)[0]) if len(fit) >= 2 else math.nan)
            signs = [_signed(p, reference, measure) for p in good]
            changes = tuple((steps[i], steps[i + 1]) for i in range(len(good) - 1)
                            if signs[i] * signs[i + 1] < 0)
            rows.append(OrderRow(line.label, measure, steps, errors, pairs, fitted, changes))
    return rows
