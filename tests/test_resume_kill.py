"""No data lost: a sweep SIGKILLed at any moment and started again ends as if never killed.

The sweeps that are killed run in a subprocess (``spacer-xcheck sweep``, in-process runs so that
the kill points are reproducible); the uninterrupted sweep and the final resume run in the test's
own process, with the same code.  Two kills land inside a write: the subprocess's ``os.replace`` blocks before
the n-th rename of a record file, so the temporary file is complete on disk and unrenamed when
the SIGKILL comes; one more kill lands wherever the sweep happens to be.  The resumed store and
outputs are compared byte for byte with those of an uninterrupted sweep, timings aside.
"""

import csv
import io
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from comparison.files import STALE_TMP_AGE_S
from comparison.store import BODY_DIGEST, TIMING_STATS, Store
from conftest import cpu_limited, run_cli

pytestmark = pytest.mark.system  # kills subprocesses: default suite and CI, not the inner loop

SWEEP = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01:0.04:4",
         "--method", "reference:LSODA", "--method", "multibody:DOPRI5", "--t-end", "0.5",
         "--workers", "1", "--no-progress"]
"""8 short runs (4 scenes x 2 engines, ~0.1 s each)."""
N_RUNS = 8

# Runs the CLI; with HOLD=json:N (or npz:N) the N-th rename of a store file of that kind
# blocks (after the temporary file is fully written and fsynced) until the process is killed.
SCRIPT = r"""
import os, sys, time
from pathlib import Path
hold = os.environ.get("HOLD")
if hold:
    kind, n = hold.split(":")
    real_replace, count = os.replace, [0]
    def replace(src, dst, *args, **kwargs):
        if Path(dst).suffix == "." + kind and Path(dst).parent == Path(os.environ["STORE"]):
            count[0] += 1
            if count[0] == int(n):
                # Written whole, then renamed: the test waits for the marker to exist and then
                # reads it, so it must never see it empty (a race seen once in CI).
                marker = Path(os.environ["MARKER"])
                marker.with_suffix(".part").write_text(str(src))
                real_replace(marker.with_suffix(".part"), marker)
                time.sleep(120)
        return real_replace(src, dst, *args, **kwargs)
    os.replace = replace
from comparison.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _start(out: Path, hold: str | None = None) -> subprocess.Popen:
    env = {**os.environ, "STORE": str(out / "store"), "MARKER": str(out.parent / "marker")}
    if hold:
        env["HOLD"] = hold
    (out.parent / "marker").unlink(missing_ok=True)
    return subprocess.Popen([sys.executable, "-c", SCRIPT, *SWEEP, "--out", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=cpu_limited(120))


def _wait_for(condition, proc: subprocess.Popen) -> bool:
    """Poll until ``condition()``; False if the process ended first.

    No deadline: the sweep either reaches the condition or ends (a held rename writes the
    marker first), however slowly a loaded machine runs it.
    """
    while not condition():
        if proc.poll() is not None:
            return False
        time.sleep(0.005)
    return True


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL


def _n_json(store: Path) -> int:
    return len(list(store.glob("*.json")))


def _tmp(store: Path) -> list[Path]:
    return sorted(store.glob(".*.tmp"))


def _json_without_timings(path: Path) -> str:
    meta = json.loads(path.read_text())
    meta.pop(BODY_DIGEST)   # a digest of the whole body, timings included
    meta["record"].pop("wall_time_s")
    for name in TIMING_STATS:
        meta["record"]["solver_stats"].pop(name, None)
    return json.dumps(meta, sort_keys=True)


def _csv_without(path: Path, column: str) -> str:
    rows = list(csv.reader(path.open()))
    drop = rows[0].index(column)
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([r[:drop] + r[drop + 1:] for r in rows])
    return buf.getvalue()


def test_killed_and_resumed_sweep_equals_an_uninterrupted_one(tmp_path, capsys):
    # The uninterrupted sweep and the final resume need no process to kill: in-process.
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    code, stdout, stderr = run_cli(capsys, *SWEEP, "--out", str(clean))
    assert code == 0, stdout + stderr
    store = killed / "store"

    # Kill 1: the 3rd record's npz is in place, its JSON written to a temporary file, unrenamed.
    proc = _start(killed, hold="json:3")
    assert _wait_for(lambda: (tmp_path / "marker").exists(), proc)
    _kill(proc)
    assert _n_json(store) == 2 and len(list(store.glob("*.npz"))) == 3
    assert _tmp(store) == [Path((tmp_path / "marker").read_text())]   # the JSON's temporary

    # Kill 2: inside the 2nd npz write of the resumed sweep (an npz temporary left behind).
    proc = _start(killed, hold="npz:2")
    assert _wait_for(lambda: (tmp_path / "marker").exists(), proc)
    _kill(proc)
    assert _n_json(store) == 3
    # Kill 1's stray was cleaned when this sweep started; only this kill's npz temporary is left.
    assert _tmp(store) == [Path((tmp_path / "marker").read_text())]
    assert ".npz~" in _tmp(store)[0].name

    # Kill 3: wherever the sweep is once a 5th record exists (maybe mid-run, maybe mid-write).
    proc = _start(killed)
    if _wait_for(lambda: _n_json(store) >= 5, proc):
        _kill(proc)

    # Resume to the end: only the missing runs are computed, the strays are gone.
    n_before = sum(Store(store).get(k) is not None for k in Store(store).keys())
    code, stdout, stderr = run_cli(capsys, *SWEEP, "--out", str(killed))
    assert code == 0, stdout + stderr
    assert f"({N_RUNS - n_before} computed, {n_before} from the store)" in stdout
    assert _tmp(store) == []

    names = sorted(p.name for p in store.iterdir())
    assert names == sorted(p.name for p in (clean / "store").iterdir())
    assert len(names) == 2 * N_RUNS
    for name in names:
        a, b = clean / "store" / name, store / name
        if name.endswith(".npz"):
            assert a.read_bytes() == b.read_bytes(), name
        else:
            assert _json_without_timings(a) == _json_without_timings(b), name
    assert (_csv_without(clean / "results.csv", "wall_time_s")
            == _csv_without(killed / "results.csv", "wall_time_s"))
    assert (clean / "agreement.csv").read_bytes() == (killed / "agreement.csv").read_bytes()


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid  # reaped: no process has it (until the kernel reuses it, which is rare)


def test_clean_temporaries_removes_only_abandoned_files(tmp_path):
    host = socket.gethostname()
    a, b, c, d, e = (letter * 64 for letter in "abcde")   # store keys: 64 hex digits
    dead = tmp_path / f".{a}.json~{host}~{_dead_pid()}~x1.tmp"
    alive = tmp_path / f".{b}.json~{host}~{os.getpid()}~x2.tmp"
    foreign = tmp_path / f".{c}.npz~otherhost~1~x3.tmp"
    old_foreign = tmp_path / f".{d}.npz~otherhost~1~x4.tmp"
    record = tmp_path / f"{e}.json"
    for p in (dead, alive, foreign, old_foreign, record):
        p.write_bytes(b"x")
    old = time.time() - STALE_TMP_AGE_S - 60
    os.utime(old_foreign, (old, old))
    assert Store(tmp_path).clean_temporaries() == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        p.name for p in (alive, foreign, record))


@pytest.mark.parametrize("hold", ["npz:1", "json:1"])
def test_a_write_killed_before_its_rename_leaves_no_record(tmp_path, hold):
    """The commit point is the JSON rename: before it the run does not exist for the store."""
    out = tmp_path / "out"
    proc = _start(out, hold=hold)
    assert _wait_for(lambda: (tmp_path / "marker").exists(), proc)
    _kill(proc)
    store = Store(out / "store")
    assert list(store.keys()) == [] and len(_tmp(out / "store")) == 1
