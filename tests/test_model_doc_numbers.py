"""The measured values docs/model.md states as the project's (where the specification's ranges
were off) are what the model computes."""

import pytest

from reference.lumping import lump
from reference.lumping_summary import damping_ratios
from reference.scene import preset


def _quad(mm, **changes):
    return lump(preset("quad").with_({"ice.thickness": mm / 1000, **changes}))


def test_catenary_sag_difference_against_the_parabola():
    ratios = [_quad(mm, **{"model.cable_law": "catenary"}).sag_difference
              / _quad(mm).sag_difference - 1 for mm in (10, 20, 30, 40, 50, 60)]
    # docs/model.md §14: "Δf 0.762-0.798 % larger (0.798 % at 10 mm)"
    assert 100 * min(ratios) == pytest.approx(0.762, abs=5e-4)
    assert max(ratios) == ratios[0] and 100 * ratios[0] == pytest.approx(0.798, abs=5e-4)


def test_damping_ratios_of_the_lumped_masses_at_30mm():
    system = _quad(30)
    x, z = damping_ratios(system)
    bare = system.shed_index
    iced = [i for i in range(system.n) if i != bare]
    # docs/model.md §14: 27.3 % to 45.2 % iced, 39.4 % to 71.3 % bare.
    assert [round(100 * z[iced[0]], 1), round(100 * x[iced[0]], 1)] == [27.3, 45.2]
    assert [round(100 * z[bare], 1), round(100 * x[bare], 1)] == [39.4, 71.3]
    text = open("docs/model.md", encoding="utf-8").read()
    assert "27.3 % (vertical) to 45.2 % (transverse)" in text and "39.4 % to 71.3 %" in text
    assert "0.762-0.798 % larger" in text


def test_the_quoted_effects_of_composite_ice_and_the_diagonals_constants():
    from comparison.api import simulate

    def quad30(**changes):
        return simulate(bundle="quad", ice_mm=30, changes=changes).metrics

    plain = quad30()
    ice = quad30(**{"model.ice_stiffness": "composite"})
    diagonals = quad30(**{"spacer.diagonal_constants": "member-length"})
    # docs/model.md §2: Δf 0.862 -> 0.441 m, max rotation 51.6 -> 18.2 deg, force 2823 -> 942 N.
    assert [round(m["sag_difference_m"], 3) for m in (plain, ice)] == [0.862, 0.441]
    assert [round(m["max_rotation_deg"], 1) for m in (plain, ice)] == [51.6, 18.2]
    assert [round(m["max_spacer_force_N"]) for m in (plain, ice)] == [2823, 942]
    # §5: max rotation 51.636 -> 51.635, static 42.528 -> 42.531 deg, force 2823 -> 2900 N.
    assert round(diagonals["max_rotation_deg"], 3) == 51.635
    assert round(diagonals["static_rotation_deg"], 3) == 42.531
    assert round(diagonals["max_spacer_force_N"]) == 2900
    text = open("docs/model.md", encoding="utf-8").read()
    assert "falls from 0.862 m to 0.441 m" in text and "51.6° to 18.2°" in text
    assert "51.636° to 51.635°" in text and "2823 N to 2900 N (+2.7 %)" in text
