"""The claims under every reading (docs/model.md §14): the first-mode mass fraction, the ±Δf fit
range, the robustness verdicts, and the readings command end to end on a tiny grid."""

import csv
import math

import numpy as np
import pytest
from scipy.linalg import eigh_tridiagonal

from comparison.studies.claims import CLAIMS, Judgement
from comparison.studies.readings import (FIRST_MODE_MASS_FRACTION, READINGS, Reading,
                                         ReadingsResult, default_spec, robustness)
from reference.lumping import lump
from reference.lumping_summary import cubic_fit_error
from reference.scene import SceneError, parse_value, preset

from conftest import lumped, run_cli


def _string_first_mode(tension, mass_per_length, length, nodes=400):
    """omega_1 [rad/s] of a taut string, fixed at both ends, by finite differences: an
    independent route to (pi/L) sqrt(H/mu), which the fraction's derivation uses."""
    h = length / (nodes + 1)
    diagonal = np.full(nodes, 2.0 * tension / (mass_per_length * h**2))
    off = np.full(nodes - 1, -tension / (mass_per_length * h**2))
    lowest = eigh_tridiagonal(diagonal, off, select="i", select_range=(0, 0),
                              eigvals_only=True)[0]
    # Second-order differences underestimate omega^2 by (pi h / L)^2 / 12; Richardson-free at
    # 400 nodes that is 5e-6 relative, far below the tolerance below.
    return math.sqrt(lowest)


def test_first_mode_fraction_matches_a_string_first_mode():
    assert FIRST_MODE_MASS_FRACTION == pytest.approx(0.405284735)
    s = lumped("quad", 30, **{"model.modal_mass_fraction": FIRST_MODE_MASS_FRACTION})
    spacer_share = lumped("quad", 30).mass - 0.5 * np.array(
        [st.mass_per_length for st in (s.iced, s.iced, s.iced, s.bare)]) * 200.0
    for k, state in enumerate((s.iced, s.iced, s.iced, s.bare)):
        omega = _string_first_mode(state.tension, state.mass_per_length, 200.0)
        cable_mass = s.mass[k] - spacer_share[k]
        # The lumped transverse spring 4H/L on the lumped cable mass rings at the span's mode.
        assert math.sqrt(s.transverse_stiffness[k] / cable_mass) == pytest.approx(omega, rel=1e-4)
        # ... which is what the fraction says: m = (4H/L) / omega_1^2 as a share of mu L.
        fraction = s.transverse_stiffness[k] / omega**2 / (state.mass_per_length * 200.0)
        assert fraction == pytest.approx(FIRST_MODE_MASS_FRACTION, rel=1e-4)


def test_fit_range_delta_f_fits_the_cubic_on_the_release_range():
    assert parse_value("model.fit_half_range", "delta-f") == "delta-f"
    for mm in (10, 30, 60):
        auto = lumped("quad", mm)
        tight = lumped("quad", mm, **{"model.fit_half_range": "delta-f"})
        assert tight.fit_half_range == tight.sag_difference == auto.sag_difference
        assert auto.fit_half_range == max(1.0, 2 * auto.sag_difference)   # default unchanged
        # Fitted on the range it is judged on, the cubic's own error there is smaller.
        assert cubic_fit_error(tight)["bare"] < cubic_fit_error(auto)["bare"]
    with pytest.raises(SceneError, match="'auto', 'delta-f' or a number > 0"):
        lump(preset("quad").with_({"model.fit_half_range": "delta"}))


def test_readings_change_one_key_each_from_the_default():
    assert READINGS[0].changes == {}
    keys = [next(iter(r.changes)) for r in READINGS[1:]]
    assert all(len(r.changes) == 1 for r in READINGS[1:])
    assert set(keys) == {"model.cable_law", "model.cable_damping", "model.modal_mass_fraction",
                         "model.spacer_damping_modulus", "model.fit_half_range",
                         "model.ice_stiffness", "spacer.diagonal_constants",
                         "model.transverse_law"}
    for r in READINGS[1:]:                          # every alternative differs from the default
        (key, value), = r.changes.items()
        assert preset("quad")[key] != value


def _result(verdicts):
    """A ReadingsResult whose judgements have the given verdict per reading for every claim."""
    readings = tuple(Reading(name, {} if i == 0 else {"model.cable_law": "exact"})
                     for i, name in enumerate(verdicts))
    judged = {name: {n: Judgement(v.get(n, "reproduced"), "", "", 1, 1) for n, _, _ in CLAIMS}
              for name, v in verdicts.items()}
    return ReadingsResult(readings, (), default_spec(), (), judged, 0, 0, 0.0)


def test_robustness_says_which_claims_hinge_on_a_reading():
    result = _result({"default": {"3b": "not reproduced"},
                      "a": {"3b": "not reproduced", "2c": "not reproduced"},
                      "b": {"3b": "not reproduced", "2b": "partly reproduced",
                            "2c": "partly reproduced (incomplete)"},
                      "c": {"3b": "not reproduced", "1": "not evaluable"}})
    found = {r.number: r for r in robustness(result)}
    assert found["3b"].kind == "robust" and found["3b"].statement == (
        "robust: not reproduced under every reading")
    assert found["2b"].kind == "hinges" and found["2b"].statement.startswith(
        "hinges on b: partly reproduced there")
    assert found["2c"].kind == "depends" and dict(found["2c"].changed) == {
        "a": "not reproduced", "b": "partly reproduced"}
    assert found["1"].kind == "hinges"                 # a reading where it cannot be judged
    assert found["4"].kind == "robust"


TINY = ["--bundles", "quad,twin", "--thicknesses", "10,60", "--t-end", "1", "--no-progress"]


def test_readings_command_writes_everything_and_resumes(tmp_path, capsys):
    code, stdout, err = run_cli(capsys, "readings", "--out", str(tmp_path), "--workers", "2", *TINY)
    assert code == 0, stdout + err
    runs = len(READINGS) * 4
    assert f"{runs} runs ({runs} computed, 0 from the store)" in stdout
    for name in ("readings.csv", "readings_runs.csv", "readings.png", "readings.md",
                 "readings.html"):
        assert (tmp_path / name).stat().st_size > 0, name
    with open(tmp_path / "readings.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(READINGS) * len(CLAIMS)
    assert {r["reading"] for r in rows} == {r.name for r in READINGS}
    by = {(r["claim"], r["reading"]): r for r in rows}
    assert by[("3b", "docs/model.md")]["verdict"] == "not reproduced"    # quad above twin at 60 mm
    assert by[("3b", "docs/model.md")]["numbers"].startswith("0/2 (60 mm: twin ")
    assert by[("2a", "docs/model.md")]["verdict"] == "not evaluable"     # needs the triple
    with open(tmp_path / "readings_runs.csv") as f:
        assert len(list(csv.DictReader(f))) == runs
    summary = (tmp_path / "readings.md").read_text()
    assert "| # | paper | docs/model.md | cable law: exact |" in summary and "robust" in summary
    assert "![" in summary and "(readings.png)" in summary

    code, stdout, _ = run_cli(capsys, "readings", "--out", str(tmp_path), "--workers", "1", *TINY)
    assert code == 0 and f"(0 computed, {runs} from the store)" in stdout

    # reproduce into the same directory, same reference runs: the report gains the section.
    code, stdout, err = run_cli(capsys, "reproduce", "--out", str(tmp_path), "--workers", "1",
                                "--method", "reference:LSODA", *TINY)
    assert code == 0 and "(0 computed, 4 from the store)" in stdout, stdout + err
    report = (tmp_path / "report.md").read_text()
    assert "## The paper's claims under every reading" in report
    assert "| # | paper | docs/model.md | cable law: exact |" in report
    assert "Not yet produced: run spacer-xcheck readings" not in report


def test_reproduce_without_readings_says_how_to_get_them(tmp_path, capsys):
    code, _, _ = run_cli(capsys, "reproduce", "--out", str(tmp_path), "--workers", "1",
                         "--method", "reference:LSODA", "--bundles", "twin", "--thicknesses",
                         "20", "--t-end", "0.5", "--no-progress")
    assert code == 0
    assert "Not yet produced: run spacer-xcheck readings" in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("extra, message", [
    (["--bundles", "hexa"], "--bundles: 'hexa'"),
    (["--thicknesses", "10,x"], "comma-separated"),
    (["--method", "reference:Nope"], "must be one of"),
    (["--t-end", "-1"], "t_end (--t-end) = -1.0"),
    (["--workers", "0"], "workers (--workers) = 0: must be in [1, 1024]"),
])
def test_readings_bad_input_exit_2(tmp_path, capsys, extra, message):
    code, _, err = run_cli(capsys, "readings", "--out", str(tmp_path), *extra)
    assert code == 2 and message in err
