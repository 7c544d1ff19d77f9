"""The conductor catalogue, conductor.name, and the three ways to give the bare state."""

import pytest

from reference import cable
from reference.conductors import (CATALOGUE_KEYS, catalogue, find, line_label, tension_in_rts,
                                  tensions_in_rts)
from reference.scene import PARAMETERS, SceneError, bare_tension, from_toml, preset

from conftest import run_cli

INCH, SQ_INCH, LBF, LB_PER_FT = 0.0254, 0.0254**2, 4.4482216152605, 0.45359237 / 0.3048
DRAKE_TOML = "docs/examples/drake_line.toml"


def _error(fn):
    with pytest.raises(SceneError) as info:
        fn()
    return str(info.value)


def test_catalogue_has_the_named_conductors_each_with_a_source():
    rows = catalogue()
    assert {"Bersfort", "Drake", "Cardinal", "Falcon"} <= set(rows)
    assert {r.type for r in rows.values()} == {"ACSR", "AAAC"}
    for row in rows.values():
        assert set(row.values) == set(CATALOGUE_KEYS) and len(row.source) > 20
        assert all(value > 0 for value in row.values.values())


def test_bersfort_row_is_the_paper_case():
    defaults = {p.key: p.default for p in PARAMETERS}
    assert catalogue()["Bersfort"].values == {k: defaults[k] for k in CATALOGUE_KEYS}
    assert preset("quad")["conductor.name"] == "Bersfort"


def test_drake_row_matches_the_go95_table_in_us_units():
    # CPUC GO 95 Table 23, 795 kcmil 26/7: 1.108 in, 0.7261 in2, 31 200 lb, 1.093 lb/ft
    d = find("Drake").values
    assert d["conductor.diameter"] == pytest.approx(1.108 * INCH, rel=2e-4)
    assert d["conductor.area"] == pytest.approx(0.7261 * SQ_INCH, rel=2e-4)
    assert d["conductor.rated_tensile_strength"] == pytest.approx(31200 * LBF, rel=2e-4)
    assert d["conductor.mass_per_length"] == pytest.approx(1.093 * LB_PER_FT, rel=5e-4)


def test_every_catalogue_row_passes_the_plausibility_rules():
    for name in catalogue():
        preset("quad").with_({"conductor.name": name})


def test_name_selects_the_row_and_any_key_still_overrides():
    drake = preset("quad").with_({"conductor.name": "drake"})  # case-insensitive
    assert drake["conductor.name"] == "Drake" and drake["conductor.diameter"] == 0.02814
    thick = drake.with_({"conductor.diameter": 0.03})
    assert thick["conductor.diameter"] == 0.03 and thick["conductor.area"] == drake["conductor.area"]
    assert thick.changed_keys() == {"conductor.name": "Drake", "conductor.diameter": 0.03}
    back = thick.with_({"conductor.name": "Bersfort"})  # switching resets the catalogue keys
    assert back["conductor.diameter"] == 0.0356


def test_unknown_name_and_own_conductor():
    assert "did you mean 'Drake'?" in _error(lambda: preset("quad").with_({"conductor.name": "Drak"}))
    own = {"conductor.name": "MyLine", "conductor.diameter": 0.03, "conductor.area": 5e-4,
           "conductor.mass_per_length": 1.7, "conductor.youngs_modulus": 70e9,
           "conductor.rated_tensile_strength": 150e3}
    s = preset("quad").with_(own)
    assert s["conductor.name"] == "MyLine" and line_label(s).startswith("MyLine (user-defined)")
    del own["conductor.area"]
    assert "needs conductor.area" in _error(lambda: preset("quad").with_(own))


def test_bare_state_is_exactly_one_key():
    q = preset("quad")
    assert q["span.bare_sag"] == 6.0 and q["span.bare_tension"] is None
    by_tension = q.with_({"span.bare_tension": 30e3})
    assert by_tension["span.bare_sag"] is None and bare_tension(by_tension) == 30e3
    assert by_tension.with_({"span.bare_sag": 5.0})["span.bare_tension"] is None
    msg = _error(lambda: q.with_({"span.bare_sag": 5.0, "span.bare_tension_rts": 0.2}))
    assert "span.bare_sag = 5.0 and span.bare_tension_rts = 0.2" in msg and "exactly one" in msg


def test_bare_tension_from_each_key_agrees():
    q = preset("quad")
    h_sag = bare_tension(q)
    assert h_sag == pytest.approx(19375, abs=0.5)  # docs/model.md §10, b = 0
    # the same state given as a tension and as a fraction of RTS
    assert bare_tension(q.with_({"span.bare_tension": h_sag})) == h_sag
    rts = q["conductor.rated_tensile_strength"]
    assert bare_tension(q.with_({"span.bare_tension_rts": h_sag / rts})) == pytest.approx(h_sag, rel=1e-15)
    assert tension_in_rts(q, h_sag) == pytest.approx(100 * h_sag / 180e3)


def test_tensions_in_rts_of_a_lumped_system():
    from conftest import lumped
    iced, bare = tensions_in_rts(lumped("twin", 30))
    # docs/model.md §10: H = 56714 N iced, 19375 N bare at 30 mm; Bersfort RTS 180 kN
    assert iced == pytest.approx(100 * 56714 / 180e3, abs=0.01)
    assert bare == pytest.approx(100 * 19375 / 180e3, abs=0.01)


def test_tension_above_rts_is_refused():
    s = preset("quad").with_({"conductor.name": "Partridge"})  # RTS 50.0 kN
    msg = _error(lambda: s.with_({"span.bare_tension": 60e3}))
    assert "at or above conductor.rated_tensile_strength" in msg


def test_drake_scenario_file_loads():
    s = from_toml(DRAKE_TOML)
    assert s["conductor.name"] == "Drake" and s["ice.thickness"] == 0.025 and s["span.length"] == 400.0
    assert s.bundle == "quad" and s["spacer.rated_load"] == 10e3
    assert bare_tension(s) == pytest.approx(0.2 * 138.8e3)
    q0 = s["conductor.mass_per_length"] * s["environment.gravity"]
    assert cable.sag(q0, 400.0, bare_tension(s)) == pytest.approx(1.627 * 9.81 * 400**2 / (8 * 27760))
    assert line_label(s) == "Drake (ACSR 26/7), span 400 m"


def test_drake_scenario_runs_explain_and_simulate(capsys):
    # Needs reference.lumping to take H_0 from reference.scene.bare_tension (see the report).
    code, out, err = run_cli(capsys, "explain", "--scenario", DRAKE_TOML)
    assert code == 0, err
    assert f"{0.2 * 138.8e3:.1f}" in out  # the bare tension H_0 = 20 % RTS
    code, out, err = run_cli(capsys, "simulate", "--scenario", DRAKE_TOML, "--t-end", "0.5", "--json")
    assert code == 0, err
    assert '"conductor.name": "Drake"' in out
