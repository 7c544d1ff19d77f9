"""Sweep runner and run store: keys, resume, corrupt records, atomic and deterministic writes."""

import dataclasses
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from comparison import files as files_mod
from comparison import store as store_mod
from comparison import sweep as sweep_mod
from comparison.engines import MethodSpec
from comparison.files import write_atomic
from comparison.histories import Histories, compact_histories
from comparison.store import Store, run_key
from comparison.sweep import plan, run_sweep, run_task
from reference.scene import preset

SHORT = {"t_end": 0.3}
"""A run this short takes ~0.05 s with LSODA: enough to exercise every code path."""


def _scenes():
    return [preset("twin").with_({"ice.thickness": 0.01}), preset("quad").with_({"ice.thickness": 0.04})]


def _tasks():
    return plan(_scenes(), [MethodSpec("reference", "LSODA", SHORT)])


CALLS: list[str] = []


def recording_worker(task):
    """Runs the task and notes its key (in-process sweeps only)."""
    CALLS.append(task.key)
    return run_task(task)


def refusing_worker(task):
    raise AssertionError(f"solver work for {task.key[:12]} that the store already holds")


def test_keys_are_stable_and_change_with_every_input():
    scene, spec = _scenes()[1], MethodSpec("reference", "LSODA", SHORT)
    key = run_key(scene, spec)
    assert key == run_key(preset("quad").with_({"ice.thickness": 0.04}), MethodSpec("reference", "LSODA", dict(SHORT)))
    assert len(key) == 64
    others = {run_key(scene.with_({"ice.thickness": 0.05}), spec),
              run_key(scene, MethodSpec("reference", "BDF", SHORT)),
              run_key(scene, MethodSpec("reference", "LSODA", {"t_end": 0.3, "rtol": 1e-8})),
              run_key(scene, MethodSpec("reference", "LSODA", {}))}
    assert key not in others and len(others) == 4


def test_second_sweep_does_no_solver_work(tmp_path):
    CALLS.clear()
    store = Store(tmp_path)
    first = run_sweep(_tasks(), store, workers=1, worker=recording_worker, progress=False)
    assert len(CALLS) == 2 and first.n_run == 2 and first.n_cached == 0
    assert all(r.ok for r in first.records)
    second = run_sweep(_tasks(), store, workers=1, worker=refusing_worker, progress=False)
    assert second.n_run == 0 and second.n_cached == 2
    assert [r.key for r in second.records] == [t.key for t in _tasks()]
    assert second.records[1].metrics == first.records[1].metrics
    np.testing.assert_array_equal(second.records[1].histories.member_forces,
                                  first.records[1].histories.member_forces)


def test_duplicate_tasks_run_once(tmp_path):
    CALLS.clear()
    tasks = _tasks()
    result = run_sweep(tasks + tasks[:1], Store(tmp_path), workers=1, worker=recording_worker,
                       progress=False)
    assert len(CALLS) == 2 and len(result.records) == 3


@pytest.mark.parametrize("damage", ["truncate_json", "garbage_npz", "missing_npz", "other_key"])
def test_corrupt_record_is_missing_and_rerun(tmp_path, damage):
    store = Store(tmp_path)
    run_sweep(_tasks(), store, workers=1, progress=False)
    key = _tasks()[0].key
    json_path, npz_path = tmp_path / f"{key}.json", tmp_path / f"{key}.npz"
    if damage == "truncate_json":
        json_path.write_bytes(json_path.read_bytes()[:200])   # a writer killed mid-file
    elif damage == "garbage_npz":
        npz_path.write_bytes(npz_path.read_bytes()[:-10] + b"0123456789")
    elif damage == "missing_npz":
        npz_path.unlink()
    else:
        meta = json.loads(json_path.read_text())
        meta["record"]["key"] = "0" * 64
        json_path.write_text(json.dumps(meta))
    assert store.get(key) is None
    CALLS.clear()
    result = run_sweep(_tasks(), store, workers=1, worker=recording_worker, progress=False)
    assert CALLS == [key] and result.n_cached == 1
    assert store.get(key) is not None


def test_atomic_write_keeps_the_old_file_when_interrupted(tmp_path, monkeypatch):
    target = tmp_path / "a.json"
    write_atomic(target, b"old")

    def crash(src, dst):
        raise KeyboardInterrupt  # killed between writing the temporary file and the rename

    monkeypatch.setattr(files_mod.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, b"new")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]  # no temporary left


def test_same_inputs_give_the_same_bytes(tmp_path):
    task = _tasks()[1]
    a, b = Store(tmp_path / "a"), Store(tmp_path / "b")
    a.put(run_task(task))
    b.put(run_task(task))
    npz = [(s.root / f"{task.key}.npz").read_bytes() for s in (a, b)]
    assert npz[0] == npz[1]
    texts = []
    for s in (a, b):
        meta = json.loads((s.root / f"{task.key}.json").read_text())
        meta["record"].pop("wall_time_s")  # timings aside
        meta.pop(store_mod.BODY_DIGEST)     # and the digest that covers them
        texts.append(json.dumps(meta, sort_keys=True))
    assert texts[0] == texts[1]


def test_record_keeps_what_a_report_needs(tmp_path):
    store = Store(tmp_path)
    (record,) = run_sweep(_tasks()[1:], store, workers=1, progress=False).records
    loaded = store.get(record.key)
    assert loaded.ok and loaded.label == "reference:LSODA" and loaded.ice_mm == 40.0
    assert loaded.settings == SHORT and loaded.effective_settings["t_end"] == 0.3
    assert set(loaded.versions) == {"python", "numpy", "scipy", "exudyn"}
    assert loaded.code_version == store_mod.code_version()
    assert len(loaded.static_x) == 4 and loaded.shed_index == 3
    assert loaded.histories.member_labels == ("1-2", "1-3", "1-4", "2-3", "2-4", "3-4")
    assert loaded.solver_stats["steps"] > 0 and loaded.message


def test_a_run_that_raises_is_an_error_record_and_not_stored(tmp_path, monkeypatch):
    def broken(scene, spec):
        raise RuntimeError("engine bug")

    monkeypatch.setattr(sweep_mod, "run", broken)
    store = Store(tmp_path)
    result = run_sweep(_tasks(), store, workers=1, progress=False)
    assert [r.status for r in result.records] == ["error", "error"]
    assert "engine bug" in result.records[0].message and len(result.failed) == 2
    assert list(store.keys()) == []
    with pytest.raises(ValueError, match="no histories"):
        store.put(result.records[0])


def test_process_pool_and_injected_executor(tmp_path):
    default = run_sweep(_tasks(), Store(tmp_path / "p"), workers=2, progress=False)
    assert default.n_run == 2 and all(r.ok for r in default.records)
    with ThreadPoolExecutor(max_workers=2) as pool:
        injected = run_sweep(_tasks(), Store(tmp_path / "t"), executor=pool, progress=False)
        assert pool.submit(lambda: 1).result() == 1  # the sweep does not shut a lent executor down
    assert [r.metrics for r in injected.records] == [r.metrics for r in default.records]
    assert len(list(Path(tmp_path / "t").glob("*.json"))) == 2


def test_compact_histories_full_start_and_a_shared_late_grid():
    def hist(times):
        v = np.sin(times)
        return Histories(times, v, np.c_[v, v], np.c_[v, v], np.c_[v], ("1-2",))

    a = compact_histories(hist(np.concatenate([np.arange(0, 0.2, 5e-5), np.arange(0.2, 30, 2e-3), [30.0]])))
    b = compact_histories(hist(np.sort(np.concatenate([[0.0, 30.0], np.random.default_rng(0).uniform(0, 30, 20000)]))))
    assert np.count_nonzero(a.times <= 0.2) == 4001           # every native sample kept
    np.testing.assert_array_equal(a.times[a.times > 0.2], b.times[b.times > 0.2])
    assert np.count_nonzero(a.times > 0.2) == 2980 and a.times[-1] == 30.0
    np.testing.assert_allclose(a.rotation_deg, np.sin(a.times), atol=1e-5)


def other_code_worker(task):
    """A worker whose checkout differs from the submitter's (e.g. a stale cluster node)."""
    return dataclasses.replace(run_task(task), code_version="0.0.0+stale")


def test_a_record_from_other_code_is_an_error_and_not_stored(tmp_path):
    store = Store(tmp_path)
    result = run_sweep(_tasks(), store, workers=1, worker=other_code_worker, progress=False)
    assert [r.status for r in result.records] == ["error", "error"]
    assert "worker ran code 0.0.0+stale" in result.records[0].message
    assert list(store.keys()) == []


def test_the_code_version_covers_every_module_a_record_is_made_with():
    # A fresh interpreter (the suite's has every module loaded): what the engines, formulations
    # and store import is what makes a record, so each such file must be hashed into the code
    # version or declared free of results; otherwise a changed metric reuses stale records.
    import subprocess
    import sys
    loaded = subprocess.run(
        [sys.executable, "-c", "import sys, comparison.engines, comparison.formulations, "
         "comparison.store; print('\\n'.join(m.__file__ for n, m in sys.modules.items() "
         "if n.startswith('comparison') and getattr(m, '__file__', None)))"],
        capture_output=True, text=True, check=True).stdout.split()
    root = Path(store_mod.__file__).resolve().parent.parent
    names = {Path(f).resolve().relative_to(root).as_posix() for f in loaded}
    assert "comparison/frame_metrics.py" in names                  # the check sees the modules
    missing = names - set(store_mod._CODE_FILES) - set(store_mod.NO_RESULT_MODULES)
    assert not missing, f"not in store._CODE_FILES: {sorted(missing)}"
