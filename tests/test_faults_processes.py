"""Clean process trees: the pool workers of a sweep die with their parent (issue 15).

A ``--workers 2`` sweep runs in a subprocess; once its two workers exist, the main process gets
SIGKILL, SIGTERM or SIGINT (the main process alone, not its process group, as a supervisor or
``kill PID`` sends it), and no worker may be alive 5 s later.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.system  # kills subprocesses

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01:0.06:6",
         "--method", "reference:Radau", "--t-end", "30", "--workers", "2", "--no-progress"]
"""Six runs of a few seconds each: both workers are busy when the signal comes."""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")  # a zombie has died; only its reaper is missing


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError):
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT],
                         ids=["SIGKILL", "SIGTERM", "SIGINT"])
def test_no_worker_outlives_its_parent(tmp_path, sig):
    proc = subprocess.Popen([sys.executable, "-m", "comparison", *SWEEP, "--out", str(tmp_path)],
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len(workers) < 2:
            assert proc.poll() is None, proc.communicate()
            workers = _children(proc.pid)
            time.sleep(0.05)
        assert len(workers) >= 2, "the pool never started"
        time.sleep(0.5)   # both busy in a run
        proc.send_signal(sig)
        # The pipes are closed only when every holder (the workers too) has exited: a caller
        # reading them must not hang.
        proc.communicate(timeout=15)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        survivors = [w for w in workers if _alive(w)]
        assert survivors == [], f"workers {survivors} outlived their parent"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


def _stderr_line_with(proc, text: str, found: list) -> None:
    """Read the subprocess's stderr line by line until one contains ``text`` (the event)."""
    for line in iter(proc.stderr.readline, b""):
        if text.encode() in line:
            found.append(line.decode())
            return


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_second_ctrl_c_ends_adequacy_and_its_workers(tmp_path):
    """SIGINT to the main process (as ``kill -INT``; the workers keep running their span runs
    of minutes each): the runs in flight must not hold the process, and a second SIGINT must
    end it (it used to print "interrupted" and then wait for the workers at exit)."""
    proc = subprocess.Popen([sys.executable, "-m", "comparison", "adequacy", "--bundles", "twin",
                             "--thicknesses", "10,20,30", "--span-t-end", "250",
                             "--lumped-t-end", "250", "--workers", "2", "--no-progress",
                             "--out", str(tmp_path)],
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    workers: list[int] = []
    try:
        while len(workers) < 2:   # the event: both workers exist
            assert proc.poll() is None, proc.stderr.read()
            workers = _children(proc.pid)
            time.sleep(0.05)
        time.sleep(1.0)   # both busy in a run
        os.kill(proc.pid, signal.SIGINT)
        found: list = []
        reader = threading.Thread(target=_stderr_line_with, args=(proc, "interrupted", found),
                                  daemon=True)
        reader.start()
        reader.join(timeout=10)   # the fixed CLI says it at once; the old one only at its end
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGINT)
        proc.wait(timeout=120)   # a hang guard, not a time bound: it must exit at all
        assert proc.returncode != 0
        for _ in range(100):
            if not any(_alive(w) for w in workers):
                break
            time.sleep(0.1)
        assert [w for w in workers if _alive(w)] == []
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
