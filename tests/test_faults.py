"""Fault injection: a hostile user against the store, the outputs, the bounds and the console.

Each case asserts the exit code, one clear line, no traceback, and that nothing was lost or
silently changed (issue 15).  Process-kill cases are in ``test_faults_processes.py``.
"""

import csv
import io
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from comparison.agreement import Tolerances, compare_histories, compare_metrics
from comparison.engines import MethodSpec
from comparison.files import STALE_TMP_AGE_S, digest, remove_abandoned_temporaries
from comparison.histories import Histories
from comparison.metrics import METRIC_KEYS
from comparison.output.tables import write_results_csv
from comparison.store import Store
from comparison.sweep import plan, run_sweep
from reference.scene import PARAMETERS, SceneError, from_toml, preset
from tests.conftest import cpu_limited, run_cli

SHORT = {"t_end": 0.3}
ROOT = Path(__file__).resolve().parent.parent


def _tasks(bundles=("twin", "triple"), thicknesses=(0.01,)):
    scenes = [preset(b).with_({"ice.thickness": t}) for b in bundles for t in thicknesses]
    return plan(scenes, [MethodSpec("reference", "LSODA", SHORT)])


def _swept(tmp_path):
    store = Store(tmp_path / "store")
    first = run_sweep(_tasks(), store, workers=1, progress=False)
    assert all(r.ok for r in first.records)
    return store, first


def _json_path(store, key):
    return store.root / f"{key}.json"


def _edit(store, key, change):
    path = _json_path(store, key)
    meta = json.loads(path.read_text())
    change(meta["record"])
    path.write_text(json.dumps(meta, sort_keys=True, indent=1))


def _one_line(err: str) -> None:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1, err


# ----------------------------------------------------------------------------- store integrity

@pytest.mark.parametrize("tamper", [
    lambda r: r["metrics"].__setitem__("max_spacer_force_N", 1.0),          # edited metric
    lambda r: r["scene"].__setitem__("ice.thickness", 0.05),                # edited scene
    lambda r: r["metrics"].__setitem__("max_rotation_deg", "big"),          # wrong type
    lambda r: r.__setitem__("shed_index", "one"),                           # wrong type
    lambda r: r.__setitem__("status", 3),                                   # wrong type
], ids=["metric", "scene", "metric-type", "field-type", "status-type"])
def test_a_tampered_record_is_reported_recomputed_and_never_used(tmp_path, tamper):
    store, first = _swept(tmp_path)
    key = first.records[0].key
    _edit(store, key, tamper)
    with pytest.warns(UserWarning, match=f"store record {key[:12]}.*recomputed") as caught:
        second = run_sweep(_tasks(), store, workers=1, progress=False)
    assert len(caught) == 1
    assert second.n_run == 1 and second.n_cached == 1 and second.n_rejected == 1
    assert second.records[0].metrics == first.records[0].metrics
    assert second.records[0].scene == first.records[0].scene
    assert store.get(key) is not None  # the recomputed record replaced the tampered one


def test_a_record_whose_scene_and_digest_were_both_rewritten_is_still_refused(tmp_path):
    """Editing the scene and recomputing the body digest by hand: the key no longer matches."""
    store, first = _swept(tmp_path)
    key = first.records[0].key
    path = _json_path(store, key)
    meta = json.loads(path.read_text())
    meta["record"]["scene"]["ice.thickness"] = 0.05
    meta["body_sha256"] = digest({k: v for k, v in meta.items() if k != "body_sha256"})
    path.write_text(json.dumps(meta))
    with pytest.warns(UserWarning, match="scene does not hash to its key"):
        assert store.get(key) is None


def test_an_untouched_store_gives_no_warning(tmp_path, recwarn):
    store, first = _swept(tmp_path)
    second = run_sweep(_tasks(), store, workers=1, progress=False)
    assert second.n_cached == 2 and second.n_rejected == 0
    assert not [w for w in recwarn if "store record" in str(w.message)]


def test_cli_reports_a_tampered_record_in_one_line_and_exits_by_the_recomputed_truth(tmp_path, capsys):
    argv = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01,0.02",
            "--method", "reference:LSODA", "--t-end", "0.3", "--workers", "1", "--no-progress",
            "--out", str(tmp_path)]
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    before = (tmp_path / "results.csv").read_text()
    store = Store(tmp_path / "store")
    key = next(store.keys())
    _edit(store, key, lambda r: r["metrics"].__setitem__("max_spacer_force_N", "x"))
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    assert "Traceback" not in err and err.count(f"store record {key[:12]}") == 1
    assert "1 computed, 1 from the store" in out
    drop = before.splitlines()[0].split(",").index("wall_time_s")
    strip = lambda text: [r[:drop] + r[drop + 1:] for r in csv.reader(io.StringIO(text))]
    assert strip((tmp_path / "results.csv").read_text()) == strip(before)


# ----------------------------------------------------------------------------- cleanup

def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_cleanup_never_touches_files_the_tool_did_not_write(tmp_path):
    host, dead = socket.gethostname(), _dead_pid()
    key = "a" * 64
    own_dead = tmp_path / f".{key}.json~{host}~{dead}~abc_12x.tmp"
    foreign = [tmp_path / ".backup.tmp",                         # a user's hidden temp file
               tmp_path / f".notes.txt~{host}~{dead}~abc.tmp",   # looks ours, target is not
               tmp_path / f".{key}.json.tmp",                    # no writer fields
               tmp_path / "results.csv.tmp"]
    for p in (own_dead, *foreign):
        p.write_bytes(b"user data")
    old = time.time() - 10 * STALE_TMP_AGE_S
    for p in foreign:
        os.utime(p, (old, old))
    assert Store(tmp_path).clean_temporaries() == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in foreign)


def test_the_tool_removes_its_own_leftovers_in_out(tmp_path, capsys):
    host, dead = socket.gethostname(), _dead_pid()
    leftover = tmp_path / f".results.csv~{host}~{dead}~q1w2e3.tmp"
    users = tmp_path / ".draft.tmp"
    for p in (leftover, users):
        p.write_bytes(b"x")
    code, out, err = run_cli(capsys, "sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01",
                             "--method", "reference:LSODA", "--t-end", "0.3", "--workers", "1",
                             "--no-progress", "--out", str(tmp_path))
    assert code == 0, err
    assert not leftover.exists() and users.exists()


def test_remove_abandoned_temporaries_takes_the_target_pattern(tmp_path):
    host, dead = socket.gethostname(), _dead_pid()
    mine = tmp_path / f".fig5.png~{host}~{dead}~x.tmp"
    mine.write_bytes(b"x")
    assert remove_abandoned_temporaries(tmp_path, r"[0-9a-f]{64}\.(json|npz)") == 0
    assert remove_abandoned_temporaries(tmp_path, r"[\w.-]+\.png") == 1


# ----------------------------------------------------------------------------- deterministic outputs

def test_results_csv_does_not_depend_on_where_a_record_came_from(tmp_path):
    # Bundle and ice vary: the scene's key order (ice.thickness before ice.shedding_subconductor)
    # differs from a sorted one, as a record read from JSON had it.
    both = ("twin", "triple"), (0.01, 0.02)
    fresh = run_sweep(_tasks(*both), Store(tmp_path / "a"), workers=1, progress=False).records
    partial = Store(tmp_path / "b")
    run_sweep(_tasks(("twin",), (0.01,)), partial, workers=1, progress=False)
    mixed = run_sweep(_tasks(*both), partial, workers=1, progress=False)
    assert mixed.n_cached == 1 and mixed.n_run == 3
    write_results_csv(fresh, tmp_path / "fresh.csv")
    write_results_csv(mixed.records, tmp_path / "mixed.csv")
    header = lambda p: p.read_text().splitlines()[0]
    assert header(tmp_path / "fresh.csv") == header(tmp_path / "mixed.csv")
    assert header(tmp_path / "fresh.csv").startswith("bundle,")
    drop = header(tmp_path / "fresh.csv").split(",").index("wall_time_s")
    rows = lambda p: [r[:drop] + r[drop + 1:] for r in csv.reader(p.open())]
    assert rows(tmp_path / "fresh.csv") == rows(tmp_path / "mixed.csv")


def _csv_without_timing(path: Path) -> list[list[str]]:
    rows = list(csv.reader(path.open()))
    drop = rows[0].index("wall_time_s") if "wall_time_s" in rows[0] else len(rows[0])
    return [r[:drop] + r[drop + 1:] for r in rows]


def test_a_resumed_reproduction_writes_the_same_tables(tmp_path, capsys):
    """Half the grid from the store, half computed now: the same CSVs as one fresh run."""
    common = ["reproduce", "--method", "reference:LSODA", "--method", "reference:Radau",
              "--t-end", "0.3", "--workers", "1", "--no-progress"]
    both = ["--bundles", "twin,triple", "--thicknesses", "10,20"]   # two scene keys vary
    fresh, resumed = tmp_path / "fresh", tmp_path / "resumed"
    assert run_cli(capsys, *common, *both, "--out", str(fresh))[0] == 0
    assert run_cli(capsys, *common, "--bundles", "twin", "--thicknesses", "10",
                   "--out", str(resumed))[0] == 0
    code, out, err = run_cli(capsys, *common, *both, "--out", str(resumed))
    assert code == 0 and "(6 computed, 2 from the store)" in out, out + err
    for name in ("results.csv", "agreement.csv"):
        assert _csv_without_timing(fresh / name) == _csv_without_timing(resumed / name), name
    assert (fresh / "agreement.csv").read_bytes() == (resumed / "agreement.csv").read_bytes()


def test_a_fresh_record_equals_the_stored_one(tmp_path):
    store = Store(tmp_path)
    fresh = run_sweep(_tasks(), store, workers=1, progress=False).records
    cached = run_sweep(_tasks(), store, workers=1, progress=False).records
    for a, b in zip(fresh, cached):
        assert list(a.scene) == list(b.scene)
        assert list(a.settings) == list(b.settings)
        assert a.to_json_dict() == b.to_json_dict()


# ----------------------------------------------------------------------------- check before work


SWEEP_ONE = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01",
             "--method", "reference:LSODA", "--t-end", "0.3", "--workers", "1", "--no-progress"]


@pytest.mark.parametrize("where", ["out-is-a-file", "store-under-a-file", "out-under-dev-null"])
def test_an_impossible_output_is_found_before_the_first_run(tmp_path, capsys, counted_runs, where):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    if where == "out-is-a-file":
        extra, named = ["--out", str(blocker)], str(blocker)
    elif where == "store-under-a-file":
        extra, named = ["--out", str(tmp_path / "o"), "--store", str(blocker / "s")], str(blocker / "s")
    else:
        extra, named = ["--out", "/dev/null/out"], "/dev/null/out"
    code, out, err = run_cli(capsys, *SWEEP_ONE, *extra)
    assert code == 2
    _one_line(err)
    assert named in err and ".tmp" not in err
    assert counted_runs == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_out_is_found_before_the_first_run(tmp_path, capsys, counted_runs):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        code, _, err = run_cli(capsys, *SWEEP_ONE, "--out", str(out))
    finally:
        out.chmod(0o700)
    assert code == 2 and str(out) in err and ".tmp" not in err
    _one_line(err)
    assert counted_runs == []


@pytest.mark.parametrize("argv", [
    ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01", "--method",
     "reference:RK45,step=0.001"],
    ["reproduce", "--bundles", "twin", "--thicknesses", "10", "--method",
     "reference:LSODA,step=0.001", "--method", "multibody:DOPRI5"],
], ids=["sweep", "reproduce"])
def test_a_setting_the_method_does_not_take_is_exit_2_before_any_run(tmp_path, capsys,
                                                                     counted_runs, argv):
    code, _, err = run_cli(capsys, *argv, "--t-end", "0.3", "--workers", "1", "--no-progress",
                           "--out", str(tmp_path))
    assert code == 2, err
    _one_line(err)
    assert "step" in err and "adaptive" in err
    assert counted_runs == []


@pytest.mark.parametrize("flag,value", [("--bundles", "twin,twin"), ("--thicknesses", "10,10.0")])
def test_reproduce_refuses_duplicates(tmp_path, capsys, counted_runs, flag, value):
    argv = {"--bundles": "twin", "--thicknesses": "10"}
    argv[flag] = value
    code, _, err = run_cli(capsys, "reproduce", *[x for kv in argv.items() for x in kv],
                           "--t-end", "0.3", "--workers", "1", "--out", str(tmp_path))
    assert code == 2 and flag in err and "twice" in err
    _one_line(err)
    assert counted_runs == []


def test_compare_refuses_different_end_times(capsys):
    code, _, err = run_cli(capsys, "compare", "--bundle", "twin", "--method",
                           "reference:LSODA,t_end=0.5", "--method", "multibody:DOPRI5,t_end=1")
    assert code == 2 and "t_end" in err
    _one_line(err)


def test_compare_accepts_one_end_time_given_per_method(capsys):
    code, out, err = run_cli(capsys, "compare", "--bundle", "twin", "--ice-mm", "10", "--method",
                             "reference:LSODA,t_end=0.3", "--method", "reference:Radau,t_end=0.3")
    assert code in (0, 1), err


def test_a_scenarios_shedding_index_is_not_silently_replaced_by_bundle(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('bundle = "twin"\n[ice]\nshedding_subconductor = 1\n')
    code, _, err = run_cli(capsys, "simulate", "--scenario", str(path), "--bundle", "quad",
                           "--t-end", "0.1")
    assert code == 2 and "ice.shedding_subconductor" in err and "--bundle" in err
    _one_line(err)
    # Given explicitly, the flag settles it.
    code, out, err = run_cli(capsys, "simulate", "--scenario", str(path), "--bundle", "quad",
                             "--set", "ice.shedding_subconductor=2", "--t-end", "0.1", "--json")
    assert code == 0, err
    assert json.loads(out)["ice.shedding_subconductor"] == 2


# ----------------------------------------------------------------------------- bounds

@pytest.mark.parametrize("argv", [
    ["simulate", "--bundle", "twin", "--t-end", "1e9"],
    ["simulate", "--bundle", "twin", "--engine", "multibody", "--t-end", "1e9"],
    ["simulate", "--bundle", "twin", "--t-end", "1e-9"],
    ["compare", "--bundle", "twin", "--t-end", "1e9"],
    ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01", "--t-end", "1e9"],
    ["reproduce", "--bundles", "twin", "--thicknesses", "10", "--t-end", "1e9"],
    ["simulate", "--bundle", "twin", "--engine", "multibody", "--method", "RK44", "--step",
     "1e-12"],
    ["simulate", "--bundle", "quad", "--set", "model.formulation=span", "--set",
     "span.segments=1000", "--t-end", "500"],
], ids=["huge", "huge-mb", "tiny", "compare", "sweep", "reproduce", "tiny-step", "big-output"])
def test_resource_bounds_are_exit_2_in_one_line(tmp_path, capsys, counted_runs, argv):
    # Refused before any work: no run, and little CPU (this process's, all threads; CPU time,
    # not wall time, so a loaded machine does not fail it).
    start = time.process_time()
    code, _, err = run_cli(capsys, *argv, *(["--out", str(tmp_path)]
                                            if argv[0] in ("sweep", "reproduce") else []))
    assert code == 2, err
    _one_line(err)
    assert time.process_time() - start < 5.0
    assert counted_runs == []


def test_a_device_file_as_scenario_is_read_with_a_limit():
    # Reading /dev/zero without a limit would burn CPU (and memory) until killed.
    start = time.process_time()
    with pytest.raises(SceneError, match="larger than"):
        from_toml("/dev/zero")
    assert time.process_time() - start < 2.0


def test_a_huge_scenario_file_is_refused(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text('bundle = "twin"\n' + "# padding\n" * 200_000)
    with pytest.raises(SceneError, match="larger than"):
        from_toml(path)


def test_a_deeply_nested_toml_is_a_scene_error(tmp_path, capsys):
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    code, _, err = run_cli(capsys, "simulate", "--scenario", str(path), "--t-end", "0.1")
    assert code == 2 and "nested" in err
    _one_line(err)


_UNBOUNDED_BEFORE = [p.key for p in PARAMETERS if p.kind is float and p.plausible is None
                     and p.key not in ("span.bare_sag", "span.bare_tension")]


@pytest.mark.parametrize("key", _UNBOUNDED_BEFORE)
def test_an_absurd_physical_value_is_exit_2_naming_the_key(capsys, key):
    code, _, err = run_cli(capsys, "simulate", "--bundle", "twin", "--set", f"{key}=1e308",
                           "--t-end", "0.1")
    assert code == 2 and key in err
    _one_line(err)


@pytest.mark.parametrize("key", [p.key for p in PARAMETERS if p.kind is float])
def test_every_number_key_refuses_an_overflowing_value_in_the_scene(key):
    """Not one float key left that would pass 1e308 on to the constants (overflow, inf)."""
    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        preset("twin").with_({key: 1e308})


# ----------------------------------------------------------------------------- tolerances

def test_the_absolute_floor_is_declared():
    tol = Tolerances()
    assert tol.force_abs_N == 1e-3 and tol.amplitude_abs_m == 1e-6
    assert "1e-03 N" in tol.describe() or "0.001 N" in tol.describe()


def test_round_off_at_a_near_zero_force_is_no_disagreement():
    base = {k: 1.0 for k in METRIC_KEYS}
    other = dict(base)
    base["max_spacer_force_N"], other["max_spacer_force_N"] = 2.88e-3, 2.87e-3
    base["max_vertical_amplitude_m"], other["max_vertical_amplitude_m"] = 2e-7, 2.5e-7
    verdict = {m.key: m.verdict for m in compare_metrics(base, other)}
    assert verdict["max_spacer_force_N"] == "pass"
    assert verdict["max_vertical_amplitude_m"] == "pass"
    # Above the floor the relative tolerance still judges.
    other["max_spacer_force_N"] = 2.88e-3 + 2e-3
    verdict = {m.key: m.verdict for m in compare_metrics(base, other)}
    assert verdict["max_spacer_force_N"] == "fail"


def test_force_tube_widening_has_the_floor():
    t = np.linspace(0, 1, 101)
    h = Histories(t, np.zeros_like(t), np.zeros((101, 2)), np.zeros((101, 2)),
                  2.88e-3 * np.ones((101, 1)), ("F1-2",))
    g = Histories(t, np.zeros_like(t), np.zeros((101, 2)), np.zeros((101, 2)),
                  2.87e-3 * np.ones((101, 1)), ("F1-2",))
    force = [d for d in compare_histories(h, g) if d.unit == "N"]
    assert force and all(d.passed for d in force)
    g2 = Histories(t, np.zeros_like(t), np.zeros((101, 2)), np.zeros((101, 2)),
                   5e-3 * np.ones((101, 1)), ("F1-2",))
    assert not all(d.passed for d in compare_histories(h, g2) if d.unit == "N")


def test_engines_agree_at_a_tenth_of_a_millimetre_of_ice(capsys):
    code, out, err = run_cli(capsys, "compare", "--bundle", "twin", "--set",
                             "ice.thickness=0.0001", "--t-end", "1")
    assert code == 0, out + err


# ----------------------------------------------------------------------------- tracebacks

# The CLI with dask's Client counted: a line on stderr for each one constructed.
COUNTED_CLIENTS = r"""
import sys
try:
    import distributed
except ImportError:   # no cluster extra: the CLI says so before any Client
    pass
else:
    real_init = distributed.Client.__init__
    def counted_init(self, *args, **kwargs):
        sys.stderr.write("test: a dask Client was constructed\n")
        real_init(self, *args, **kwargs)
    distributed.Client.__init__ = counted_init
from comparison.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _closed_loopback_port() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"   # nothing listens once closed


@pytest.mark.parametrize("address,reason", [
    ("garbage", "malformed address"), ("tcp://no such host:::", "malformed address"),
    ("inproc://", "malformed address"), ("inproc://127.0.0.1/1234/1", "malformed address"),
    (_closed_loopback_port(), "connection refused")],
    ids=["garbage", "spaces", "inproc", "inproc-full", "closed-port"])
def test_an_unusable_scheduler_is_one_line_and_quick(tmp_path, capsys, monkeypatch, address,
                                                     reason):
    """Quick by construction, not by a clock: the address is refused before any Client
    exists (no connect timeout, no destructor waiting 20 s and printing a traceback); counting
    the Clients constructed checks that without timing anything.  In-process: the refusal is
    the same code in a subprocess, and the one subprocess below checks the process's exit."""
    distributed = pytest.importorskip("distributed")
    constructed = []
    real_init = distributed.Client.__init__

    def counted_init(self, *args, **kwargs):
        constructed.append(args)
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(distributed.Client, "__init__", counted_init)
    code, out, err = run_cli(capsys, "sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01",
                             "--t-end", "0.3", "--out", str(tmp_path), "--scheduler", address)
    assert code == 2 and not constructed
    _one_line(err)
    assert "--scheduler" in err and reason in err
    assert "cannot connect within" not in err


def test_an_unusable_scheduler_ends_the_process_without_a_destructor_traceback(tmp_path):
    """The whole process, to its exit: a Client's destructor would print after main returns."""
    proc = subprocess.run([sys.executable, "-c", COUNTED_CLIENTS, "sweep", "--bundle", "twin",
                           "--vary", "ice.thickness=0.01", "--t-end", "0.3", "--out",
                           str(tmp_path), "--scheduler", _closed_loopback_port()],
                          capture_output=True, text=True, preexec_fn=cpu_limited(120), cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2
    assert "a dask Client was constructed" not in proc.stderr
    _one_line(proc.stderr)
    assert "--scheduler" in proc.stderr and "connection refused" in proc.stderr


def test_a_tiny_multibody_timeout_is_a_timeout_status(capsys):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "twin", "--engine", "multibody",
                             "--timeout", "1e-9", "--t-end", "0.5")
    assert code == 3, err
    _one_line(err)
    assert "timeout" in (out + err).lower()


@pytest.mark.parametrize("env", [{"PYTHONIOENCODING": "latin-1"}, {"PYTHONIOENCODING": "ascii"},
                                 {"LANG": "C", "LC_ALL": "C", "PYTHONUTF8": "0",
                                  "PYTHONCOERCECLOCALE": "0"}],
                         ids=["latin-1", "ascii", "C"])
@pytest.mark.parametrize("argv", [["keys"], ["explain", "--bundle", "twin"]],
                         ids=["keys", "explain"])
def test_a_non_utf8_console_prints_without_a_traceback(env, argv):
    proc = subprocess.run([sys.executable, "-m", "comparison", *argv], capture_output=True,
                          preexec_fn=cpu_limited(60), cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT), **env})
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert b"Traceback" not in proc.stderr
    assert len(proc.stdout) > 100


def test_after_the_first_ctrl_c_a_second_one_is_fatal_and_the_caller_gets_its_handler_back(
        capsys, monkeypatch):
    """The first SIGINT stops the command; while its cleanup runs (a pool's shutdown, the exit
    hooks), SIGINT must have its default action, or a second Ctrl-C can hang on a stuck
    cleanup (seen once in a loaded suite: adequacy waited on its pool after two SIGINTs).
    In-process (an explicit argv), the caller's own handler is restored when main returns."""
    import argparse
    import signal

    from comparison import cli

    during_cleanup = []

    def interrupted_command(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)   # the first Ctrl-C, delivered here
            time.sleep(5)                           # never reached: the handler raises
        finally:
            during_cleanup.append(signal.getsignal(signal.SIGINT))

    def parser(only=None):
        p = argparse.ArgumentParser(prog="spacer-xcheck")
        p.set_defaults(func=interrupted_command, command="fake")
        return p

    monkeypatch.setattr(cli, "build_parser", parser)
    # Python's own handler, as a command line process has it (a pytest-xdist worker may not).
    caller = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        code, out, err = run_cli(capsys)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, caller)
    assert code == 130 and "interrupted" in err
    assert during_cleanup == [signal.SIG_DFL]
