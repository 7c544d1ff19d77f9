"""The frame's work-precision study (docs/model.md §15, issue 19 item 7): errors, the bar, the command."""

from __future__ import annotations

import math

import pytest

from comparison.studies.frame_work_precision import FRAME, LINES
from comparison.studies.line_study import Line

from conftest import run_cli, run_quick_line_study

REFERENCE = {"max_rotation_deg": 50.0, "static_rotation_deg": 40.0, "max_clamp_force_N": 2e4}


def test_errors_are_relative_to_the_reference_and_nan_where_missing():
    errors = FRAME.relative_errors({"max_rotation_deg": 50.5, "static_rotation_deg": 40.0,
                                    "max_clamp_force_N": None}, REFERENCE)
    assert errors["max_rotation"] == pytest.approx(0.01)
    assert errors["static_rotation"] == 0.0
    assert math.isnan(errors["peak_clamp_force"])


@pytest.mark.parametrize("rotation, force, inside", [
    (50.049, 2.0099e4, True),     # 0.049 deg and 0.495 %
    (50.051, 2.0e4, False),       # the rotation bar is 0.05 deg absolute
    (50.0, 2.0101e4, False),      # the force bar is 0.5 %
])
def test_the_engine_bar_is_absolute_on_rotations_and_relative_on_the_force(rotation, force,
                                                                           inside):
    errors = FRAME.relative_errors({"max_rotation_deg": rotation, "static_rotation_deg": 40.0,
                                    "max_clamp_force_N": force}, REFERENCE)
    assert FRAME.within_bar(errors, REFERENCE) is inside


def test_every_line_asks_the_engine_for_what_its_method_takes():
    from comparison.engines import check_formulation, check_spec
    for line in LINES:
        for value in line.values:
            spec = line.spec(value, 1.0)
            check_spec(spec)                            # raises on an undeclared setting
            check_formulation(spec, "lumped-frame")     # and on one the frame does not take
    gen_alpha = Line("multibody", "GeneralizedAlpha", "fine_step", (1e-4,),
                     {"generalizedAlpha.spectralRadius": 0.6}, timeout=30.0)
    assert gen_alpha.spec(1e-4, 2.0).settings == {
        "t_end": 2.0, "fine_step": 1e-4, "options": {"generalizedAlpha.spectralRadius": 0.6},
        "timeout": 30.0}
    assert gen_alpha.label == "multibody:GeneralizedAlpha ρ∞=0.6"


def test_the_quick_study_writes_its_files_and_resumes(tmp_path, capsys):
    argv = ("--bundle", "twin", "--ice-mm", "10", "--set", "spacer.model=frame")
    stem = "work_precision_frame_twin_10mm"
    rows, out = run_quick_line_study(capsys, tmp_path, stem, *argv)
    assert [r["line"] for r in rows] == ["reference:LSODA"] * 2 + [
        "multibody:GeneralizedAlpha ρ∞=0.9"] * 2
    assert all(r["status"] == "success" and float(r["cpu_s"]) > 0 for r in rows)
    # Every error is a real difference from the reference, below 1 %, and the finer point of
    # each line is at least as close on the max rotation.
    for a, b in ((rows[0], rows[1]), (rows[2], rows[3])):
        assert 0 < float(b["max_rotation_err"]) <= float(a["max_rotation_err"]) < 1e-2
    assert "4 points (6 runs computed, 0 from the store)" in out
    _, out = run_quick_line_study(capsys, tmp_path, stem, *argv)
    assert "4 points (0 runs computed, 6 from the store)" in out


def test_a_span_frame_is_refused_with_the_formulations_it_takes(tmp_path, capsys):
    code, out, err = run_cli(capsys, "work-precision", "--quick", "--bundle", "quad",
                             "--set", "model.formulation=span", "--set", "spacer.model=frame",
                             "--out", str(tmp_path))
    assert code == 2 and out == ""
    assert ("work-precision: the span-frame formulation is not studied yet; the study takes "
            "lumped, lumped-frame, span") in err
