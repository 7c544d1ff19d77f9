"""The stop's stiffness and the fixed-step reference methods on the frame (issue 19, item 7)."""

from __future__ import annotations

import csv
import math
from types import SimpleNamespace

import pytest

from comparison.studies.frame_stability import Probe, Row, stop_scene
from reference.frame_system import build_frame

from conftest import run_cli


def _row(kinds, rest=1000.0, peak=1000.0):
    probes = tuple(Probe(f * 1e-4, f, SimpleNamespace(), k) for f, k in kinds)
    return Row(1.0, 5e6, peak, rest, False, 100.0, "RK4", 1e-4, probes)


@pytest.mark.parametrize("kinds, verdict", [
    ([(0.5, "accurate"), (0.8, "inaccurate"), (1.25, "diverged"), (2.0, "diverged")],
     "safe: nothing below h* diverged; diverges from 1.25 h*"),
    ([(0.5, "accurate"), (0.8, "accurate"), (1.25, "inaccurate"), (2.0, "inaccurate")],
     "safe: nothing below h* diverged; no probe up to 2 h* diverged"),
    ([(0.5, "accurate"), (0.8, "diverged"), (1.25, "diverged"), (2.0, "diverged")],
     "unsafe: diverged at 0.8 h*; diverges from 1.25 h*"),
])
def test_the_verdict_says_whether_the_limit_is_safe_and_where_runs_diverge(kinds, verdict):
    assert _row(kinds).verdict == verdict
    assert _row(()).verdict.startswith("not probed")


def test_the_stop_sets_the_limit_only_when_the_run_is_stiffer_than_the_rest_state():
    assert _row((), rest=1000.0, peak=1100.0).stop_sets_limit
    assert not _row((), rest=1000.0, peak=1040.0).stop_sets_limit


def test_the_stop_stiffness_scales_the_default_and_the_closed_form_arm_mode():
    base = build_frame(stop_scene("quad", 30.0, 1.0))
    stiff = build_frame(stop_scene("quad", 30.0, 10.0))
    assert stiff.stop_stiffness == pytest.approx(10 * base.stop_stiffness, rel=1e-12)
    m = float(base.iced_cables.mass[0])
    omega = math.sqrt((base.hinge_stiffness + base.stop_stiffness) / (m * base.arm_length**2))
    assert 2 * math.pi * base.rest_frequencies_hz["arm_blocked"] == pytest.approx(omega)


def test_the_eigenvalue_prediction_brackets_rk4s_divergence(tmp_path, capsys):
    # Independent routes: the limit from the Jacobian's eigenvalues and RK4's stability
    # polynomial against RK4 runs of the frame at 0.5-2 times that step.
    code, out, err = run_cli(capsys, "stability", "--bundle", "twin", "--spacer-model", "frame",
                             "--ice-mm", "10", "--quick", "--out", str(tmp_path),
                             "--workers", "1", "--no-progress")
    assert code == 0, out + err
    with open(tmp_path / "stability_frame_twin_10mm.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["probe_factor"] for r in rows] == ["0.5", "0.8", "1.25", "2"]
    kinds = [r["class"] for r in rows]
    assert "diverged" not in kinds[:2] and kinds[-1] == "diverged"
    for suffix in (".png", ".md", ".html"):
        assert (tmp_path / f"stability_frame_twin_10mm{suffix}").stat().st_size > 0


def test_a_single_conductor_has_no_frame(tmp_path, capsys):
    code, out, err = run_cli(capsys, "stability", "--bundle", "single", "--spacer-model",
                             "frame", "--out", str(tmp_path))
    assert code == 2 and "--bundle single: has no spacer" in err
