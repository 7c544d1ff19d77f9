"""The scene: presets, overrides, TOML files, and every validation rule."""

import math

import pytest

from reference.scene import KEYS, Scene, SceneError, from_toml, parse_value, preset


def test_presets_hold_every_key_with_paper_defaults():
    for bundle, shed in (("twin", 2), ("triple", 3), ("quad", 4)):
        s = preset(bundle)
        assert set(s.values) == set(KEYS)
        assert s["ice.shedding_subconductor"] == shed
        assert s["span.length"] == 200.0 and s["conductor.diameter"] == 0.0356


def test_with_changes_one_key_and_keeps_the_original():
    base = preset("quad")
    changed = base.with_({"ice.thickness": 0.04})
    assert changed["ice.thickness"] == 0.04 and base["ice.thickness"] == 0.03
    assert changed.changed_keys() == {"ice.thickness": 0.04}
    assert base.with_(bundle="twin")["ice.shedding_subconductor"] == 2


def test_scene_is_frozen():
    s = preset("twin")
    with pytest.raises(TypeError):
        s.values["ice.thickness"] = 1.0  # type: ignore[index]


def test_toml_scenario_loads_tables(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('bundle = "triple"\n[ice]\nthickness = 0.05\n[model]\ncable_law = "exact"\n')
    s = from_toml(f)
    assert s.bundle == "triple" and s["ice.thickness"] == 0.05 and s["model.cable_law"] == "exact"


def _error(fn):
    with pytest.raises(SceneError) as info:
        fn()
    return str(info.value)


@pytest.mark.parametrize("key,value,fragment", [
    ("conductor.diameter", -0.01, "must be > 0"),
    ("conductor.area", 0.0, "must be > 0"),
    ("span.length", math.inf, "must be finite"),
    ("span.bare_sag", math.nan, "must be finite"),
    ("conductor.damping_ratio", -0.1, "must be >= 0"),
    ("ice.thickness", 0.5, "must be in [0, 0.2] m"),
    ("ice.thickness", "thick", "must be a number"),
    ("ice.density", True, "not a boolean"),
    ("ice.shedding_subconductor", 5, "in 1..4"),
    ("ice.shedding_subconductor", 0, "in 1..4"),
    ("ice.shedding_subconductor", 2.5, "integer"),
    ("model.cable_law", "spline", "must be one of polynomial, exact"),
    ("model.fit_half_range", -1.0, "'auto', 'delta-f' or a number > 0"),
    ("model.modal_mass_fraction", 1.5, "in (0, 1]"),
    ("span.bare_sag", 60.0, "span.length/4"),
    ("spacer.critical_elongation", 0.6, "must be < spacer.length"),
])
def test_each_rule_names_key_value_and_rule(key, value, fragment):
    msg = _error(lambda: preset("quad").with_({key: value}))
    assert msg.startswith(key) and fragment in msg
    assert repr(value) in msg or str(value) in msg


def test_unknown_key_gets_did_you_mean():
    msg = _error(lambda: preset("quad").with_({"ice.thicknes": 0.02}))
    assert "unknown key 'ice.thicknes'" in msg and "did you mean 'ice.thickness'" in msg


def test_unknown_bundle_and_table(tmp_path):
    assert "must be one of single, twin, triple, quad" in _error(lambda: Scene("hexa"))
    f = tmp_path / "s.toml"
    f.write_text('bundle = "quad"\n[spacers]\nlength = 0.4\n')
    assert "did you mean '[spacer]'" in _error(lambda: from_toml(f))


def test_bad_files_are_scene_errors(tmp_path):
    assert "cannot be read" in _error(lambda: from_toml(tmp_path / "missing.toml"))
    f = tmp_path / "bad.toml"
    f.write_text("bundle = quad\n")
    assert "is not valid TOML" in _error(lambda: from_toml(f))
    f.write_text("[ice]\nthickness = 0.01\n")
    assert "'bundle' is missing" in _error(lambda: from_toml(f))
    f.write_bytes(b"\xff\xfe")
    assert "not UTF-8" in _error(lambda: from_toml(f))


def test_parse_value_types():
    assert parse_value("ice.thickness", "0.02") == 0.02
    assert parse_value("ice.shedding_subconductor", "3") == 3
    assert parse_value("model.fit_half_range", "auto") == "auto"
    assert "must be a number" in _error(lambda: parse_value("ice.density", "heavy"))
    assert "did you mean" in _error(lambda: parse_value("ice.densty", "1"))


@pytest.mark.parametrize("changes,fragment", [
    # Absurd magnitudes stop at the scene's plausible ranges now (issue 15), before any lumping
    # could divide by zero or overflow.
    ({"spacer.critical_elongation": 1e-300}, "(plausible range)"),
    ({"environment.gravity": 1e-300}, "(plausible range)"),
    ({"ice.density": 1e300}, "(plausible range)"),
    ({"ice.density": 1e20}, "(plausible range)"),
    ({"model.fit_half_range": 0.1}, "must be >= the release displacement Delta f = 0.8622 m"),
])
def test_values_valid_alone_that_give_no_usable_system(changes, fragment):
    from reference.lumping import lump
    msg = _error(lambda: lump(preset("quad").with_(changes)))
    assert fragment in msg
    assert next(iter(changes)) in msg  # names the key to look at


# The span formulation's keys (docs/model.md §13).

def test_span_keys_have_the_model_defaults():
    s = preset("quad")
    assert s["model.formulation"] == "lumped" and s["model.span_damping"] == "lumped-equivalent"
    assert s["span.segments"] == 20 and s["spacer.positions"] == (0.5,)
    assert s["span.axial_damping_ratio"] == 0.05


def test_spacer_positions_from_toml_cli_and_store_round_trip(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('bundle = "quad"\n[spacer]\npositions = [0.75, 0.25, 0.5]\n'
                 '[span]\nsegments = 8\n[model]\nformulation = "span"\n')
    s = from_toml(f)
    assert s["spacer.positions"] == (0.25, 0.5, 0.75)  # sorted: the order names no new scene
    assert parse_value("spacer.positions", "0.25,0.5,0.75") == (0.25, 0.5, 0.75)
    assert parse_value("spacer.positions", "0.5") == (0.5,)
    # The store writes to_dict() as JSON (a list) and rebuilds the scene from it.
    import json
    data = json.loads(json.dumps(s.to_dict()))
    rebuilt = Scene(data.pop("bundle"), data)
    assert rebuilt == s and rebuilt.changed_keys() == s.changed_keys()
    assert s.changed_keys()["spacer.positions"] == (0.25, 0.5, 0.75)


@pytest.mark.parametrize("changes,key,fragment", [
    ({"span.segments": 7}, "span.segments", "even integer"),
    ({"span.segments": 0}, "span.segments", "even integer"),
    ({"span.segments": 2.5}, "span.segments", "even integer"),
    ({"model.formulation": "beam"}, "model.formulation", "must be one of lumped, span"),
    ({"model.span_damping": "none"}, "model.span_damping", "lumped-equivalent, modal"),
    ({"span.axial_damping_ratio": -0.01}, "span.axial_damping_ratio", "must be >= 0"),
    ({"spacer.positions": (0.0,)}, "spacer.positions", "in (0, 1)"),
    ({"spacer.positions": (1.0,)}, "spacer.positions", "in (0, 1)"),
    ({"spacer.positions": (0.5, 0.5)}, "spacer.positions", "distinct"),
    ({"spacer.positions": ()}, "spacer.positions", "at least one"),
    ({"spacer.positions": ("a",)}, "spacer.positions", "list of numbers"),
    ({"spacer.positions": (True,)}, "spacer.positions", "list of numbers"),
    ({"spacer.positions": (math.nan,)}, "spacer.positions", "finite"),
    ({"spacer.positions": (0.33,)}, "spacer.positions", "not on the node grid of span.segments = 20"),
    ({"span.segments": 2, "spacer.positions": (0.25, 0.5, 0.75)}, "spacer.positions",
     "need at least 4 links, span.segments = 2"),
    ({"span.segments": 6, "spacer.positions": (0.25, 0.5)}, "spacer.positions",
     "0.25 is not on the node grid of span.segments = 6"),
])
def test_each_span_rule_names_the_key(changes, key, fragment):
    msg = _error(lambda: preset("quad").with_(changes))
    assert msg.startswith(key) and fragment in msg and "\n" not in msg


def test_parse_value_of_a_bad_position_list_names_the_key():
    msg = _error(lambda: parse_value("spacer.positions", "0.25;0.5"))
    assert msg.startswith("spacer.positions") and "separated by commas" in msg


def test_cli_rejects_odd_segments_in_one_line(capsys):
    from conftest import run_cli
    code, out, err = run_cli(capsys, "simulate", "--bundle", "quad", "--set", "span.segments=7")
    assert code == 2 and err.strip().count("\n") == 0 and "span.segments = 7" in err
