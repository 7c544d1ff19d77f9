"""docs/model.md §16: the line section (equal spans on suspension strings), both engines.

Small chains (N = 8) and short runs; the §16 prototype check values are in
``tests/test_section_checks.py`` behind ``slow``.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from comparison.jump_metrics import span_jump_metrics
from reference.scene import Scene, SceneError, preset
from reference.span_ode import SpanEquations, nodal_forces, support_reactions
from reference.span_solve import solve_span
from reference.span_system import build_span

from conftest import run_cli

SECTION = {"model.formulation": "span", "span.segments": 8, "section.spans": 3,
           "section.insulator_length": 3.0}


def _section(bundle="single", **changes):
    return build_span(Scene(bundle, {**SECTION, **changes}))


def _iced(system):
    return replace(system, mass=system.mass_iced, weight=system.mass_iced * system.gravity)


def test_the_iced_section_is_at_rest_and_its_strings_carry_the_spans():
    system = _section("twin")
    zero = np.zeros(system.n_dof)
    eq = SpanEquations(_iced(system))
    assert np.max(np.abs(nodal_forces(eq, zero, zero))) <= 1e-3
    reactions = support_reactions(eq, zero, zero)  # (n, 2 dead ends + 2 strings, 3)
    assert reactions.shape == (2, 4, 3)
    # Vertical balance: the supports and strings hold every node's weight (z down), to the
    # static solve's 1e-3 N per node.
    np.testing.assert_allclose(reactions[..., 2].sum(axis=1), system.mass_iced.sum(axis=1)
                               * system.gravity, atol=1e-3 * system.n_free)
    # A symmetric section: the two strings mirror each other and lean towards the middle
    # span only slightly (the end spans hang from a dead end 3 m higher).
    left, right = reactions[0, 2], reactions[0, 3]
    np.testing.assert_allclose([left[1], left[2]], [-right[1], right[2]], rtol=1e-6)
    assert abs(left[1]) < 0.01 * left[2]
    junction = system.static_positions[0, 8]
    assert junction[2] == pytest.approx(3.0 + left[2] / 1e7 * (left[2] / np.linalg.norm(left)),
                                        rel=1e-4)
    # The spacers stand in every span; the reporting one is the middle span's.
    assert system.stations == (4, 12, 20) and system.reporting_station == 1


def test_only_the_shedding_span_sheds_and_its_junctions_lose_half_their_ice():
    system = _section(**{"shedding.span": 2})
    ice = system.mass_iced[0, 10] - system.mass[0, 10]  # node 11, inside the shedding span
    assert ice > 0.0
    node = np.arange(1, 24)
    inside = (node > 8) & (node < 16)
    np.testing.assert_allclose(system.mass_iced[0] - system.mass[0],
                               np.where(inside, ice, np.where(np.isin(node, (8, 16)),
                                                              ice / 2, 0.0)))
    assert np.all(np.isinf(system.release_time[0][~inside & ~np.isin(node, (8, 16))]))


def test_one_span_ignores_the_string_keys_bit_for_bit():
    base = {"model.formulation": "span", "span.segments": 8}
    a = solve_span(build_span(Scene("twin", base)), t_end=0.3)
    b = solve_span(build_span(Scene("twin", {**base, "section.insulator_stiffness": 1e5,
                                             "section.insulator_mass": 900.0})), t_end=0.3)
    np.testing.assert_array_equal(a.coordinates, b.coordinates)


@pytest.mark.slow
def test_short_stiff_strings_tend_to_fixed_supports():
    # A string of length l under T ~ 16 kN is a pendulum of horizontal stiffness T / l: as l
    # shrinks the middle span moves as the one span between fixed supports.  Measured at N = 8:
    # l = 1 cm (1.6e6 N/m, against the span's axial EA/L = 2.5e5 N/m) jumps 1.404 m, 1 mm
    # 1.255 m, 0.1 mm 1.2395 m, the fixed span 1.2372 m.
    fixed = build_span(Scene("single", {"model.formulation": "span", "span.segments": 8}))
    stiff = _section(**{"section.insulator_length": 1e-4, "section.insulator_stiffness": 1e9,
                        "section.insulator_mass": 0.0})
    jump_fixed = span_jump_metrics(fixed, solve_span(fixed, t_end=1.5))["max_jump_m"]
    jump_stiff = span_jump_metrics(stiff, solve_span(stiff, t_end=1.5))["max_jump_m"]
    assert jump_stiff == pytest.approx(jump_fixed, rel=0.005)


def test_long_strings_let_the_shed_span_jump_higher():
    # 3 m strings let the spans trade length: the shed span's tension falls further.
    fixed = build_span(Scene("single", {"model.formulation": "span", "span.segments": 8}))
    loose = _section()
    jump_fixed = span_jump_metrics(fixed, solve_span(fixed, t_end=1.0))["max_jump_m"]
    assert span_jump_metrics(loose, solve_span(loose, t_end=1.0))["max_jump_m"] > 1.5 * jump_fixed


def test_engines_agree_on_a_section_with_a_wave():
    from multibody.span_solve import solve_span as solve_exudyn
    system = _section("twin", **{"shedding.mode": "propagating", "shedding.speed": 100.0})
    ref = solve_span(system, t_end=1.0, rtol=1e-7, atol=1e-9)
    mb = solve_exudyn(system, t_end=1.0)
    a, b = span_jump_metrics(system, ref), span_jump_metrics(system, mb)
    for key in ("max_jump_m", "jump_at_reporting_station_m", "max_support_tension_N"):
        assert b[key] == pytest.approx(a[key], rel=1e-4), key
    assert mb.extras["support_reactions_N"].shape[1:] == (2, 4, 3)
    np.testing.assert_allclose(mb.extras["support_reactions_N"][0],
                               ref.extras["support_reactions_N"][0], atol=1e-3)
    assert np.max(np.abs(mb.member_forces)) == pytest.approx(np.max(np.abs(ref.member_forces)),
                                                             rel=2e-3)


@pytest.mark.parametrize("changes, message", [
    ({"section.spans": 3}, "fixed supports decouple the spans"),
    ({"section.spans": 2, "section.insulator_length": 3.0, "shedding.span": 3},
     r"shedding.span = 3: must be an integer in 1..section.spans = 2"),
    ({"section.spans": 0}, "section.spans = 0: must be an integer >= 1"),
])
def test_bad_sections_are_scene_errors(changes, message):
    with pytest.raises(SceneError, match=message):
        Scene("quad", {"model.formulation": "span", **changes})


def test_a_section_made_by_changing_a_preset_sheds_in_its_middle_span(capsys):
    # The CLI's --set goes through Scene.with_: the default shedding span must follow the span
    # count (it stayed at 1, an end span, when a preset's one span became three).
    three = preset("quad").with_(SECTION)
    assert three["shedding.span"] == 2
    assert three.with_({"section.spans": 5})["shedding.span"] == 3        # the new middle
    chosen = three.with_({"shedding.span": 1})
    assert chosen.with_({"section.spans": 5})["shedding.span"] == 1       # a choice stays
    code, out, err = run_cli(capsys, "simulate", "--bundle", "single", "--set",
                             "model.formulation=span", "--set", "span.segments=8", "--set",
                             "section.spans=3", "--set", "section.insulator_length=3",
                             "--t-end", "0.05", "--json")
    assert code == 0, err
    assert json.loads(out)["shedding.span"] == 2
