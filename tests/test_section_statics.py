"""The section's equilibrium after the middle span sheds, against a three-span model by hand.

After a shed in the middle span of a section on suspension strings (docs/model.md §16) the iced
outer spans pull the strings outward, the bare middle span gets longer and rises far more than Δf
(the shedding study's jumps in a section are 2.5-13 times Δf).  The hand model: parabolic elastic
spans (stretched length S + q² S³ / (24 H²) = L0 (1 + H / EA), L0 from the iced state with the
strings vertical), the middle span bare and S + 2δ long, the outer ones iced and S − δ, and each
string in balance, H_outer − H_mid = V δ / sqrt(ℓ² − δ²) with V the weight it carries.  One root
in the swing δ; the chain's static solve (N = 20 links per span) must agree.
"""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from comparison.engines import MethodSpec, run
from reference.lumping import lump
from reference.scene import Scene, preset

STRING_M = 3.0


def _hand_model(ice_mm: float) -> tuple[float, float]:
    """(string swing δ [m], static rise of the middle span's mid-span [m]) by hand."""
    s = lump(preset("single").with_({"ice.thickness": ice_mm / 1000}))
    span, ea = 200.0, s.iced.axial_stiffness
    q0, q1, h1 = s.bare.weight_per_length, s.iced.weight_per_length, s.iced.tension
    insulator = 100.0 * 9.81

    def stretched(length, q, tension):
        return length + q * q * length**3 / (24 * tension * tension)

    unstretched = stretched(span, q1, h1) / (1 + h1 / ea)

    def tension(length, q):
        return brentq(lambda h: stretched(length, q, h) - unstretched * (1 + h / ea), 10.0, 1e7)

    def balance(d):
        middle, outer = span + 2 * d, span - d
        carried = q0 * middle / 2 + q1 * outer / 2 + insulator
        return (tension(outer, q1) - tension(middle, q0)
                - carried * d / math.sqrt(STRING_M**2 - d * d))

    d = brentq(balance, 1e-6, 0.99 * STRING_M)
    middle = span + 2 * d
    rise = (q1 * span**2 / (8 * h1) - q0 * middle**2 / (8 * tension(middle, q0))
            + STRING_M * (1 - math.sqrt(1 - (d / STRING_M) ** 2)))
    return d, rise


@pytest.mark.parametrize("ice_mm", [10.0, 30.0])
def test_the_sections_rise_after_a_shed_is_its_statics(ice_mm):
    scene = Scene("single", {"ice.thickness": ice_mm / 1000, "model.formulation": "span",
                             "section.spans": 3, "section.insulator_length": STRING_M})
    assert scene["shedding.span"] == 2
    outcome = run(scene, MethodSpec("reference", "Radau", {"t_end": 0.3}))
    assert outcome.static_message == "converged"
    nodes = outcome.static_coordinates.reshape(-1, 3)   # free nodes, from the iced statics
    per_span = scene["span.segments"]
    rise = -nodes[per_span + per_span // 2 - 1, 2]       # the middle span's mid node, z down
    swing = nodes[2 * per_span - 1, 1]                   # the right junction, along the line
    d, hand_rise = _hand_model(ice_mm)
    assert rise == pytest.approx(hand_rise, rel=0.01)    # 1.724 / 1.735 m at 10 mm
    assert swing == pytest.approx(d, rel=0.04)           # 0.115 / 0.118 m at 10 mm
    # Far more than the span's Δf between fixed supports (0.23 m at 10 mm, 0.86 m at 30 mm).
    assert rise > 4 * lump(preset("single").with_({"ice.thickness": ice_mm / 1000})).sag_difference
