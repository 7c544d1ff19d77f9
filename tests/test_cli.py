"""The CLI contract: JSON keys, exit codes, one-line errors."""

import json
import subprocess
import sys

import pytest

from comparison.metrics import METRIC_KEYS
from reference.scene import KEYS

from conftest import cpu_limited, run_cli


def test_simulate_json_has_every_metric_and_scene_key(capsys):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "quad", "--ice-mm", "20", "--t-end", "5", "--json")
    assert code == 0, err
    record = json.loads(out)
    assert set(METRIC_KEYS) <= set(record) and set(KEYS) <= set(record)
    assert record["engine"] == "reference" and record["method"] == "LSODA"
    assert record["wall_time_s"] > 0 and record["ice.thickness"] == 0.02
    assert record["status"] == "success"


def test_simulate_table_and_explain(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--bundle", "twin", "--ice-mm", "10", "--t-end", "3")
    assert code == 0 and "max_rotation_deg" in out
    code, out, _ = run_cli(capsys, "explain", "--bundle", "twin", "--ice-mm", "30")
    assert code == 0
    assert "56713.8" in out and "3132.2" in out and "1268.4" in out and "7937.3" in out


@pytest.mark.parametrize("argv,fragment", [
    (["simulate", "--bundle", "quad", "--ice-mm", "30", "--set", "ice.thicknes=0.1"], "did you mean 'ice.thickness'"),
    (["simulate", "--bundle", "quad", "--ice-mm", "300"], "ice.thickness = 0.3: must be in [0, 0.2] m"),
    (["simulate", "--bundle", "quad", "--ice-mm", "nan"], "--ice-mm = nan"),
    (["simulate", "--bundle", "quad", "--ice-mm", "x"], "invalid float value: 'x'"),
    (["simulate", "--bundle", "hexa", "--ice-mm", "30"], "invalid choice: 'hexa'"),
    (["simulate", "--ice-mm", "30"], "--bundle: missing"),
    (["simulate", "--bundle", "quad", "--method", "RK99"], "must be one of RK45, DOP853"),
    (["simulate", "--bundle", "quad", "--rtol", "-1"], "rtol (--rtol) = -1.0: must be a finite number > 0"),
    (["simulate", "--bundle", "quad", "--set", "noequals"], "must be KEY=VALUE"),
    (["simulate", "--bundle", "quad", "--set", "ice.shedding_subconductor=7"], "in 1..4"),
    (["simulate", "--bundle", "quad", "--scenario", "/nonexistent.toml"], "cannot be read"),
    (["simulate", "--bundle", "quad", "--uf", "python"], "not an option of the reference engine"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, fragment):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


def test_solver_failure_exits_3(capsys):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "quad", "--ice-mm", "30", "--method", "RK45",
                          "--rtol", "1e-13", "--atol", "1e-15", "--timeout", "0.05", "--json")
    assert code == 3 and json.loads(out)["status"] == "timeout" and "solver failure" in err


def test_scenario_file_and_module_entry_point(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('bundle = "triple"\n[ice]\nthickness = 0.02\n')
    done = subprocess.run([sys.executable, "-m", "comparison", "simulate", "--scenario", str(f),
                           "--t-end", "2", "--json"], capture_output=True, text=True,
                          preexec_fn=cpu_limited(120))
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert record["bundle"] == "triple" and record["ice.thickness"] == 0.02


def test_missing_exudyn_is_bad_input_not_a_traceback():
    code = ("import sys; sys.modules['exudyn'] = None\n"  # makes 'import exudyn' fail
            "from comparison.cli import main\n"
            "sys.exit(main(['simulate', '--bundle', 'quad', '--engine', 'multibody', '--t-end', '1']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          preexec_fn=cpu_limited(120))
    assert done.returncode == 2, done.stderr
    assert "needs exudyn" in done.stderr and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1


@pytest.mark.parametrize("command", [["reproduce"], ["stability", "--bundle", "quad", "--quick"],
                                     ["work-precision", "--bundle", "quad", "--ice-mm", "40", "--quick"]])
def test_unwritable_output_directory_is_one_line_exit_2(capsys, tmp_path, command):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, err = run_cli(capsys, *command, "--out", str(blocker / "out"))
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert str(blocker) in err
