"""Observed order of the fixed-step methods, and the sign change that makes an error stall."""

import math
from collections import namedtuple
from types import SimpleNamespace

import pytest

from comparison.studies.observed_order import observed_orders

REF = {"hermite_max_spacer_force_N": 1000.0, "hermite_max_rotation_deg": 50.0}  # Hermite reads
Line = namedtuple("Line", "role parameter label")  # hashable, as the study's Line


def _point(line, h, signed_force):
    # RMS error e = 3 h^2 (order 2); the peak force's signed error as given; rotation exact h^4.
    rel = abs(signed_force) / 1000.0
    return SimpleNamespace(line=line, value=h, ok=True,
                           errors={"peak_force": rel, "max_rotation": 2 * h ** 4 / 50.0,
                                   "rms_state": 3 * h ** 2, "static_rotation": 0.0},
                           metrics={"hermite_max_spacer_force_N": 1000.0 + signed_force,
                                    "hermite_max_rotation_deg": 50.0 + 2 * h ** 4})


def _result(points, floor=1e-14):
    return SimpleNamespace(points=points, noise_floor=lambda measure: floor,
                           reference=SimpleNamespace(record=SimpleNamespace(metrics=REF)))


def test_orders_by_hand_and_the_sign_change_named():
    line = Line("main", "step", "reference:RK4")
    adaptive = Line("main", "rtol", "reference:LSODA")
    # Peak force: -0.097 N at h = 4e-3, then +0.118 N, +0.0077 N (the measured RK4 pattern).
    pts = [_point(line, 4e-3, -0.097), _point(line, 2e-3, 0.118), _point(line, 1e-3, 0.0077),
           SimpleNamespace(line=adaptive, value=1e-6, ok=True, errors={}, metrics={})]
    rows = {r.measure: r for r in observed_orders(_result(pts))}
    assert set(rows) == {"peak_force", "max_rotation", "rms_state"}        # adaptive left out
    rms = rows["rms_state"]
    assert rms.steps == (4e-3, 2e-3, 1e-3)
    assert rms.pair_orders == pytest.approx((2.0, 2.0)) and rms.fitted_order == pytest.approx(2.0)
    assert rows["max_rotation"].fitted_order == pytest.approx(4.0)
    force = rows["peak_force"]
    # log(0.097 / 0.118) / log 2 = -0.28: the "stall"; then log2(0.118 / 0.0077) = 3.94.
    assert force.pair_orders == pytest.approx((math.log2(0.097 / 0.118), math.log2(0.118 / 0.0077)))
    assert force.sign_changes == ((4e-3, 2e-3),)
    assert rows["rms_state"].sign_changes == ()


def test_unresolved_errors_are_not_an_order():
    line = Line("main", "step", "multibody:RK44")
    pts = [_point(line, 4e-3, 1.0), _point(line, 2e-3, 0.0625), _point(line, 1e-3, 0.06)]
    (force, *_) = observed_orders(_result(pts, floor=6.1e-5))
    # 0.06 N / 1000 N = 6e-5 is below the floor 6.1e-5: the last pair has no order.
    assert force.pair_orders[0] == pytest.approx(4.0) and math.isnan(force.pair_orders[1])
    assert force.fitted_order == pytest.approx(4.0)
