"""Damaged store files are named in one warning line and recomputed, never a crash or a hang
(issue 23): files that are not regular (FIFO, device, directory, a link to one), too large,
nested too deeply, or records whose digests were recomputed over a wrong shape or metric set.
"""

import hashlib
import io
import json
import os
import zipfile

import numpy as np
import pytest

from comparison import store as store_mod
from comparison.engines import MethodSpec
from comparison.store import BODY_DIGEST, MAX_RECORD_BYTES, Store, _body_digest
from comparison.sweep import plan, run_sweep
from reference.scene import preset

SPEC = MethodSpec("reference", "LSODA", {"t_end": 0.1})


def _tasks():
    return plan([preset("twin").with_({"ice.thickness": 0.01})], [SPEC])


@pytest.fixture
def stored(tmp_path):
    """A store with one good record: (store, key, the record's metrics)."""
    store = Store(tmp_path / "store")
    (record,) = run_sweep(_tasks(), store, workers=1, progress=False).records
    assert record.ok
    return store, record.key, record.metrics


def _rerun_warns_once(store, key, match):
    with pytest.warns(UserWarning) as caught:
        result = run_sweep(_tasks(), store, workers=1, progress=False)
    mine = [w for w in caught if f"store record {key[:12]}" in str(w.message)]
    assert len(mine) == 1, [str(w.message) for w in caught]
    assert "recomputed" in str(mine[0].message) and match in str(mine[0].message), mine[0].message
    assert "\n" not in str(mine[0].message)
    assert result.n_run == 1 and result.n_rejected == 1
    assert result.records[0].ok
    return result


def _rewrite(store, key, change_meta=None, change_arrays=None, npz_bytes=None):
    """Rewrite a record with every digest recomputed, as a careful forger would."""
    json_path, npz_path = store.root / f"{key}.json", store.root / f"{key}.npz"
    meta = json.loads(json_path.read_text())
    if change_arrays is not None:
        with np.load(npz_path) as z:
            arrays = {name: z[name] for name in z.files}
        change_arrays(arrays)
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        npz_bytes = buf.getvalue()
    if npz_bytes is not None:
        npz_path.write_bytes(npz_bytes)
        meta["histories_sha256"] = hashlib.sha256(npz_bytes).hexdigest()
    if change_meta is not None:
        change_meta(meta["record"])
    meta[BODY_DIGEST] = _body_digest(meta)
    json_path.write_text(json.dumps(meta))


@pytest.mark.parametrize("which", ["json", "npz"])
def test_a_record_linked_to_an_endless_device_is_refused_unread(stored, which):
    store, key, _ = stored
    path = store.root / f"{key}.{which}"
    path.unlink()
    path.symlink_to("/dev/zero")
    _rerun_warns_once(store, key, "not a regular file")
    assert not path.is_symlink()   # the recomputed record replaced the link, not /dev/zero


def test_a_record_that_is_a_fifo_does_not_block(stored):
    store, key, _ = stored
    path = store.root / f"{key}.json"
    path.unlink()
    os.mkfifo(path)
    _rerun_warns_once(store, key, "not a regular file")


def test_a_deeply_nested_record_is_named_not_a_recursion_error(stored):
    store, key, _ = stored
    (store.root / f"{key}.json").write_text("[" * 200_000 + "]" * 200_000)
    _rerun_warns_once(store, key, "nested")


def test_a_record_nested_within_the_recursion_limit_is_still_refused(stored):
    """500 levels parse, and the digest is recomputed over them: the depth bound refuses it."""
    store, key, _ = stored
    deep: list = []
    for _ in range(500):
        deep = [deep]
    _rewrite(store, key, change_meta=lambda r: r["solver_stats"].__setitem__("steps", deep))
    _rerun_warns_once(store, key, "nested")


def test_an_oversized_record_is_refused_unread(stored):
    store, key, _ = stored
    with open(store.root / f"{key}.json", "r+b") as f:
        f.truncate(MAX_RECORD_BYTES + 1)   # sparse: no disk, no memory
    _rerun_warns_once(store, key, "larger than")


@pytest.mark.parametrize("change", [
    lambda a: a.__setitem__("x", a["x"][:, :1]),                 # one subconductor missing
    lambda a: a.__setitem__("rotation_deg", a["rotation_deg"][:-1]),   # one sample short
    lambda a: a.__setitem__("member_forces", a["member_forces"][:, :0]),  # no members
    lambda a: a.__setitem__("times", a["times"][::-1].copy()),  # not increasing
    lambda a: a.__setitem__("z", a["z"].astype(str)),           # not numbers
], ids=["x-columns", "rotation-length", "no-members", "times-order", "z-strings"])
def test_a_history_of_the_wrong_shape_is_refused_though_its_digests_match(stored, change):
    store, key, _ = stored
    _rewrite(store, key, change_arrays=change)
    _rerun_warns_once(store, key, "histor")


@pytest.mark.parametrize("change", [
    lambda r: r.__setitem__("metrics", {}),
    lambda r: r["metrics"].pop("max_rotation_deg"),
], ids=["empty", "one-missing"])
def test_a_record_with_another_metric_set_is_refused_though_its_digest_matches(stored, change):
    store, key, metrics = stored
    _rewrite(store, key, change_meta=change)
    result = _rerun_warns_once(store, key, "metric")
    assert result.records[0].metrics == metrics


def test_a_zip_bomb_of_histories_is_refused_unexpanded(stored, monkeypatch):
    """A few kB on disk that expand beyond the limit (made small here: 1 MB) are never
    expanded: the sizes the archive declares are checked first."""
    monkeypatch.setattr(store_mod, "MAX_HISTORIES_BYTES", 1 << 20)
    store, key, _ = stored
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("times.npy", "w") as f:
            np.lib.format.write_array(f, np.zeros(1 << 18))   # 2 MB of zeros
    assert len(buf.getvalue()) < 1 << 16
    _rewrite(store, key, npz_bytes=buf.getvalue())
    _rerun_warns_once(store, key, "larger than")


# ----------------------------------------------------------------------------- record paths


def test_a_record_path_that_is_a_directory_is_found_before_the_first_run(tmp_path, counted_runs):
    store = Store(tmp_path / "store")
    (task,) = _tasks()
    (store.root / f"{task.key}.json").mkdir(parents=True)
    with pytest.raises(ValueError) as caught:
        run_sweep([task], store, workers=1, progress=False)
    assert f"{task.key}.json" in str(caught.value) and "directory" in str(caught.value)
    assert ".tmp" not in str(caught.value)
    assert counted_runs == []
    assert [p.name for p in store.root.iterdir()] == [f"{task.key}.json"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_store_is_found_before_the_first_run(tmp_path, counted_runs):
    store = Store(tmp_path / "store")
    store.root.mkdir()
    store.root.chmod(0o500)
    try:
        with pytest.raises(ValueError, match="cannot write"):
            run_sweep(_tasks(), store, workers=1, progress=False)
    finally:
        store.root.chmod(0o700)
    assert counted_runs == []


def test_a_store_under_a_file_is_found_before_the_first_run(tmp_path, capsys, counted_runs):
    """A store that cannot be created (root writes anywhere, but not under a file)."""
    from tests.conftest import run_cli

    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ValueError, match="cannot write"):
        run_sweep(_tasks(), Store(blocker / "store"), workers=1, progress=False)
    code, _, err = run_cli(capsys, "readings", "--bundles", "twin", "--thicknesses", "10",
                           "--t-end", "0.1", "--workers", "1", "--no-progress",
                           "--out", str(tmp_path / "o"), "--store", str(blocker / "store"))
    assert code == 2 and "--store" in err and ".tmp" not in err and "Traceback" not in err
    assert counted_runs == []
