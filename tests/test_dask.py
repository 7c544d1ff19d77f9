"""Sweeps on a Dask cluster (``--scheduler``): same records as a local run, same store, resume.

An in-process ``LocalCluster`` (one worker thread) stands in for a real cluster: the sweep
still goes through the scheduler, the client's executor and the records' round trip, without
the seconds of starting worker processes that import the project.  CI installs the cluster
extra, so these run there (skipped only where dask.distributed is not installed).
"""

import pytest

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.system  # a local Dask cluster: in the default suite, not the inner loop

from comparison import cluster as cluster_mod  # noqa: E402
from comparison.store import Store  # noqa: E402

from conftest import run_cli  # noqa: E402

SWEEP = ["sweep", "--bundle", "quad", "--vary", "ice.thickness=0.04", "--method",
         "reference:LSODA", "--method", "multibody:DOPRI5", "--t-end", "1", "--no-progress"]
"""One scene, both engines: two short runs."""


@pytest.fixture(scope="module")
def scheduler():
    # In-process, but on a loopback TCP address: the tool takes only network schemes
    # (an inproc:// address is refused before any Client exists, tests/test_faults.py).
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def _records(root):
    store = Store(root)
    return {k: store.get(k) for k in store.keys()}


def test_sweep_on_the_cluster_equals_a_local_sweep_and_resumes(tmp_path, capsys, scheduler):
    code, out, err = run_cli(capsys, *SWEEP, "--scheduler", scheduler, "--out", str(tmp_path / "d"))
    assert code == 0, out + err
    assert "(2 computed, 0 from the store)" in out
    code, out, err = run_cli(capsys, *SWEEP, "--workers", "1", "--out", str(tmp_path / "l"))
    assert code == 0, out + err

    on_cluster, local = _records(tmp_path / "d" / "store"), _records(tmp_path / "l" / "store")
    assert len(on_cluster) == 2 and on_cluster.keys() == local.keys()
    for key, record in on_cluster.items():
        assert record.ok and record.metrics == local[key].metrics     # bit for bit
        assert record.effective_settings == local[key].effective_settings

    code, out, err = run_cli(capsys, *SWEEP, "--scheduler", scheduler, "--out", str(tmp_path / "d"))
    assert code == 0 and "(0 computed, 2 from the store)" in out, out + err


def test_reproduce_on_the_cluster(tmp_path, capsys, scheduler):
    argv = ["reproduce", "--out", str(tmp_path), "--bundles", "twin", "--thicknesses", "10",
            "--t-end", "0.5", "--method", "reference:LSODA", "--method", "reference:DOP853",
            "--no-progress", "--scheduler", scheduler]
    code, out, err = run_cli(capsys, *argv)
    assert code == 0 and "2 computed" in out, out + err
    code, out, err = run_cli(capsys, *argv)
    assert code == 0 and "0 computed, 2 from the store" in out, out + err


@pytest.mark.parametrize("command", [
    ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01,0.02"],
    ["reproduce", "--bundles", "twin", "--thicknesses", "10"],
    ["work-precision", "--bundle", "twin", "--quick"],
    ["stability", "--bundle", "twin", "--quick"],
])
def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, command):
    monkeypatch.setattr(cluster_mod, "CONNECT_TIMEOUT_S", 0.5)
    code, out, err = run_cli(capsys, *command, "--out", str(tmp_path), "--scheduler",
                          "tcp://127.0.0.1:9")
    assert code == 2
    # Nothing listens on the discard port of the loopback: refused at once, before Dask.
    assert err.count("\n") == 1 and "--scheduler 'tcp://127.0.0.1:9': nothing listens" in err
    assert list(tmp_path.glob("store/*.json")) == []
