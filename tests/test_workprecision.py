"""Work-precision: error measures, NaN handling of failed points, outputs."""

import csv
import math
from types import SimpleNamespace

import numpy as np
import pytest

from comparison.output.document import render_markdown
from comparison.output.summaries import work_precision_blocks
from comparison.output.tables import write_work_precision_csv
from comparison.peaks import PEAK_KEYS
from comparison.store import Store
from comparison.studies.converged import relative_errors, relative_rms_error
from comparison.studies import work_precision
from comparison.studies.work_precision import Line, run_work_precision
from reference.scene import preset


def test_rms_error_measures():
    t = np.linspace(0.0, 2.0, 201)
    q = np.column_stack([np.sin(t), np.cos(t)])
    v = np.column_stack([np.cos(t), -np.sin(t)])
    assert relative_rms_error(t, q, t, q, v) == pytest.approx(0.0, abs=1e-15)
    # Coarse samples of the same function: Hermite resampling keeps the error small.
    tc = t[::20]
    assert relative_rms_error(t, q, tc, q[::20], v[::20]) < 1e-4
    # A constant relative offset of 1 % gives 1 %.
    assert relative_rms_error(t, q, t, 1.01 * q, 1.01 * v) == pytest.approx(0.01, rel=1e-9)
    # A run that stops early or is not finite has no error.
    assert math.isnan(relative_rms_error(t, q, t[:100], q[:100], v[:100]))
    bad = q.copy()
    bad[5] = np.nan
    assert math.isnan(relative_rms_error(t, q, t, bad, v))


def test_relative_errors_nan_for_missing():
    # The errors read the Hermite peaks (comparison.peaks), never the engines' sampled maxima.
    ref = {PEAK_KEYS["force"]: 100.0, PEAK_KEYS["rotation"]: 50.0, "static_rotation_deg": 40.0,
           "max_spacer_force_N": 1.0}
    errs = relative_errors({PEAK_KEYS["force"]: 101.0, PEAK_KEYS["rotation"]: 49.0,
                            "max_spacer_force_N": 2.0,
                            "static_rotation_deg": float("nan"), "rms_state_error_rel": 0.5}, ref)
    assert errs["peak_force"] == pytest.approx(0.01)
    assert errs["max_rotation"] == pytest.approx(0.02)
    assert math.isnan(errs["static_rotation"]) and errs["rms_state"] == 0.5
    # A record without the Hermite reading has no error (no silent fall-back to samples).
    assert math.isnan(relative_errors({"max_spacer_force_N": 1.0}, ref)["peak_force"])


def test_small_study_keeps_failed_points(tmp_path):
    # No timeout: whether a point finishes must not depend on the machine's load.
    lines = [Line("reference", "LSODA", "analytic", "rtol", (1e-4, 1e-7)),
             Line("reference", "ExplicitEuler", "", "step", (1e-4, 0.05))]
    scene = preset("quad").with_({"ice.thickness": 0.04})
    result = run_work_precision(scene, t_end=0.5, lines=lines, n_timings=2, timeout=None,
                                store=Store(tmp_path / "store"), workers=1, progress=False)
    assert len(result.points) == 4
    failed = [p for p in result.points if not p.ok]
    assert len(failed) == 1 and failed[0].status == "diverged" and failed[0].value == 0.05
    assert all(math.isnan(e) for e in failed[0].errors.values())
    good = [p for p in result.points if p.ok]
    assert all(p.n_timed >= 1 and p.time_s > 0 and p.stats["steps"] > 0 for p in good)
    lsoda = sorted((p for p in good if p.line.method == "LSODA"), key=lambda p: -p.value)
    assert lsoda[1].errors["peak_force"] < lsoda[0].errors["peak_force"]
    assert result.convergence_ratio("peak_force") < 0.1
    # Errors are resolved only above 10x the reference's own uncertainty, never below it.
    for measure in ("peak_force", "max_rotation", "rms_state"):
        floor = result.noise_floor(measure)
        assert floor >= 10 * result.reference.uncertainty[measure] and floor >= 1e-13
        assert not result.smallest_error(measure) < floor
    assert result.cheapest("reference", 1e-2) is not None
    write_work_precision_csv(result, tmp_path / "wp.csv")
    rows = list(csv.DictReader(open(tmp_path / "wp.csv")))
    assert len(rows) == 4 and sum(r["status"] == "diverged" for r in rows) == 1
    assert [r["err_peak_force"] for r in rows if r["status"] == "diverged"] == ["nan"]
    assert "Failed points (1 of 4" in render_markdown(work_precision_blocks(result))
    # Resume: a second call finds every point in the store.
    again = run_work_precision(scene, t_end=0.5, lines=lines, n_timings=2, timeout=None,
                               store=Store(tmp_path / "store"), workers=1, progress=False)
    assert [p.time_s for p in again.points] == [p.time_s for p in result.points]
    assert [p.stats["timed_runs_s"] for p in again.points] == [p.stats["timed_runs_s"]
                                                               for p in result.points]


@pytest.mark.slow
def test_quick_commands_write_the_report_figures(tmp_path):
    from comparison.cli import main

    assert main(["work-precision", "--bundle", "quad", "--ice-mm", "40", "--quick",
                 "--out", str(tmp_path)]) == 0
    assert (tmp_path / "work_precision_quad_40mm.png").stat().st_size > 0
    assert main(["stability", "--bundle", "quad", "--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "stability_quad.png").stat().st_size > 0


def test_default_points_are_the_engines_defaults():
    from comparison.engines import ENGINES
    from comparison.studies.work_precision import ATOL_PER_RTOL, DEFAULT_POINTS, default_lines
    from multibody import solve as mb
    from reference import solve as ref

    assert DEFAULT_POINTS["reference"][:3] == (ENGINES["reference"].default_method, "rtol",
                                               ref.DEFAULT_RTOL)
    assert ref.DEFAULT_ATOL == pytest.approx(ref.DEFAULT_RTOL * ATOL_PER_RTOL)
    assert DEFAULT_POINTS["multibody"][:3] == (ENGINES["multibody"].default_method, "rtol",
                                               mb.DEFAULT_RTOL)
    assert mb.DEFAULT_ATOL == mb.DEFAULT_RTOL
    # Each default is a point of a main line of the default grid.
    for engine, (method, _, value, extra) in DEFAULT_POINTS.items():
        assert any(l.engine == engine and l.method == method and value in l.values
                   and l.extra == extra and l.role == "main" for l in default_lines())


def test_a_starved_timeout_is_rerun_serially_and_reported(tmp_path, monkeypatch):
    # Every timeout counts as starved here (no share reaches 2): the re-run path runs.
    monkeypatch.setattr(work_precision, "STARVED_CPU_SHARE", 2.0)
    lines = [Line("reference", "ExplicitEuler", "", "step", (1e-6,))]
    scene = preset("quad").with_({"ice.thickness": 0.04})
    result = run_work_precision(scene, t_end=0.3, lines=lines, n_timings=1, timeout=0.05,
                                store=Store(tmp_path / "store"), workers=1, progress=False)
    (p,) = result.points
    assert p.status == "timeout" and p.rerun_serially
    assert "re-run serially" in p.message and math.isfinite(p.cpu_s)
    text = render_markdown(work_precision_blocks(result))
    assert "timeout 1" in text and "timeout per run 0.05 s" in text
    assert "load average" in text and "CPU" in text


def test_a_timeout_that_had_the_cpu_is_not_rerun(tmp_path, monkeypatch):
    # A timeout whose run had the CPU is slowness, not starvation.  Whether this run had the
    # CPU depends on the machine's load, so every share counts as enough here (the mirror of
    # the starved test above); the share itself is judged in the test below.
    monkeypatch.setattr(work_precision, "STARVED_CPU_SHARE", 0.0)
    lines = [Line("reference", "ExplicitEuler", "", "step", (1e-6,))]
    scene = preset("quad").with_({"ice.thickness": 0.04})
    result = run_work_precision(scene, t_end=0.3, lines=lines, n_timings=1, timeout=0.2,
                                store=Store(tmp_path / "store"), workers=1, progress=False)
    (p,) = result.points
    assert p.status == "timeout" and not p.rerun_serially
    assert "not re-run: it had the CPU for" in p.message


def test_starvation_is_judged_by_the_cpu_share_of_the_timed_run():
    def record(cpu, wall):
        return SimpleNamespace(solver_stats={"cpu_min_s": cpu, "time_min_s": wall})

    assert work_precision.starved(record(5.0, 20.0))          # a quarter of a CPU
    assert not work_precision.starved(record(19.5, 20.0))     # had it all along
    assert work_precision.starved(SimpleNamespace(solver_stats={}))  # unknown: re-run
    assert work_precision.cpu_share(record(10.0, 20.0)) == pytest.approx(0.5)


def test_cheapest_method_per_level_per_scene_and_over_all():
    from comparison.output.summaries import cheapest_rows
    from comparison.studies.work_precision import WorkPoint, WorkPrecisionResult

    fast = Line("reference", "RK45", "", "rtol", (1e-4, 1e-6))
    slow = Line("reference", "LSODA", "analytic", "rtol", (1e-4, 1e-6))
    mb = Line("multibody", "DOPRI5", "symbolic", "rtol", (1e-4,))

    def point(line, value, err, t):
        errors = {"peak_force": err, "max_rotation": err, "static_rotation": 0.0, "rms_state": err}
        return WorkPoint(line, value, "success", "", t, 1, errors, {}, {}, t)

    def result(bundle, points):
        scene = preset(bundle).with_({"ice.thickness": 0.04})
        return WorkPrecisionResult(scene, 1.0, SimpleNamespace(), tuple(points), 1, 0.0)

    # Scene A: RK45 reaches 1e-3 cheapest; scene B: only LSODA does.
    a = result("quad", [point(fast, 1e-4, 5e-4, 0.1), point(slow, 1e-4, 5e-4, 0.3),
                        point(mb, 1e-4, 5e-4, 0.01)])
    b = result("twin", [point(fast, 1e-4, 5e-2, 0.1), point(slow, 1e-4, 5e-4, 0.2),
                        point(mb, 1e-4, 5e-3, 0.01)])
    rows = cheapest_rows([a, b], levels=(1e-3,))
    assert rows[0][0] == "quad 40 mm" and rows[0][2].startswith("reference:RK45")
    assert rows[1][0] == "twin 40 mm" and rows[1][2].startswith("reference:LSODA")
    assert rows[1][5] == "none reached it"
    overall = rows[2]
    assert overall[0] == "all scenes (total)" and overall[2].startswith("reference:LSODA")
    assert overall[3] == "0.5" and overall[5] == "none on every scene"
