"""docs/model.md §16's check values from the independent prototype: fixed supports, linear links,
N = 20, lumped-equivalent damping, 20 s, jump at mid-span (the reporting station).

Slow (a minute of CPU in all).  Measured (reference, Radau): single 30 mm instant 1.2120 m,
propagating 50 m/s 1.5268 m; quad instant 0.4538 m and 48.91 deg, propagating 0.6657 m and
66.56 deg; single 10 / 50 mm instant 0.3102 / 2.3545 m: all within 0.06 % and 0.04 deg.
"""

from __future__ import annotations

import numpy as np
import pytest

from comparison.jump_metrics import span_jump_metrics
from comparison.span_metrics import compute_span_metrics
from reference.scene import Scene
from reference.span_solve import solve_span
from reference.span_system import build_span

CASES = [  # bundle, ice [m], mode, jump [m], max rotation [deg]
    ("single", 0.03, "instant", 1.212, None),
    ("single", 0.03, "propagating", 1.527, None),
    ("quad", 0.03, "instant", 0.454, 48.9),
    ("quad", 0.03, "propagating", 0.666, 66.6),
    ("single", 0.01, "instant", 0.310, None),
    ("single", 0.05, "instant", 2.355, None),
]


@pytest.mark.slow
@pytest.mark.parametrize("bundle, ice, mode, jump, rotation", CASES)
def test_prototype_check_values(bundle, ice, mode, jump, rotation):
    system = build_span(Scene(bundle, {
        "model.formulation": "span", "ice.thickness": ice, "span.link_law": "linear",
        "shedding.mode": mode, "shedding.speed": 50.0}))
    run = solve_span(system, t_end=20.0)
    assert span_jump_metrics(system, run)["jump_at_reporting_station_m"] == pytest.approx(
        jump, rel=0.03)
    if rotation is not None:
        metrics = compute_span_metrics(system, run, None, None)
        assert abs(metrics["max_rotation_deg"] - rotation) <= 1.5


@pytest.mark.slow
def test_jump_grows_linearly_with_the_sag_difference():
    # §16: 0.310 / 1.212 / 2.355 m at 10 / 30 / 50 mm, R^2 0.9996.
    sag, jump = [], []
    for ice in (0.01, 0.03, 0.05):
        system = build_span(Scene("single", {"model.formulation": "span", "ice.thickness": ice,
                                             "span.link_law": "linear"}))
        sag.append(system.sag_difference)
        jump.append(span_jump_metrics(system, solve_span(system, t_end=20.0))[
            "jump_at_reporting_station_m"])
    r2 = np.corrcoef(sag, jump)[0, 1] ** 2
    assert r2 > 0.999
