"""Clean process trees: the pool workers of a sweep die with their parent (issue 15).

A ``--workers 2`` sweep runs in a subprocess; once its two workers are computing, the main
process gets SIGKILL, SIGTERM or SIGINT (the main process alone, not its process group, as a
supervisor or ``kill PID`` sends it), and no worker may outlive it.

No wait here is bounded by wall-clock time, which a loaded machine stretches at will: each ends
on an event (the workers exist, they have computed, the parent has exited).  Once the parent
has exited, every worker must already be dead or being killed (a zombie, exiting, or with the
SIGKILL its parent's death sends pending): that is read from /proc, not waited for.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import cpu_limited

pytestmark = pytest.mark.system  # kills subprocesses

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01:0.06:6",
         "--method", "reference:Radau", "--t-end", "30", "--workers", "2", "--no-progress"]
"""Six runs of a few seconds of CPU each: both workers are busy when the signal comes."""
BUSY_CPU_S = 0.3
"""CPU time each worker has used before the signal [s]: it is inside a run, past its imports."""
RECHECKS = 20
"""Reads of a worker that looks alive after its parent's exit: a worker that has just taken its
SIGKILL from the queue shows neither the signal nor the exit flag for an instant."""
_PF_EXITING = 0x4
"""``task_struct.flags`` bit of a process inside ``exit()`` (field 9 of /proc/PID/stat)."""
_SIGKILL_BIT = 1 << (signal.SIGKILL - 1)
POLL_S = 0.05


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


def _cpu_s(pid: int) -> float:
    """CPU time (user + system) a process has used [s]; 0 once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_until(condition, *, while_alive: subprocess.Popen | None = None, what: str) -> None:
    """Poll until ``condition()``; fail if ``while_alive`` exits first (the event never came)."""
    while not condition():
        if while_alive is not None and while_alive.poll() is not None:
            raise AssertionError(f"the sweep ended before {what}: {while_alive.communicate()}")
        time.sleep(POLL_S)


def _doomed(pid: int) -> bool:
    """The process is gone, a zombie, exiting, or has SIGKILL pending: it cannot run on."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        status = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return True
    if stat[0] in ("Z", "X") or int(stat[6]) & _PF_EXITING:
        return True
    pending = [int(line.split()[1], 16) for line in status.splitlines()
               if line.startswith(("SigPnd:", "ShdPnd:"))]
    return any(mask & _SIGKILL_BIT for mask in pending)


def _survivors(workers: list[int]) -> list[int]:
    """Workers not doomed, each read up to :data:`RECHECKS` times (a count, not a deadline)."""
    out = []
    for w in workers:
        for _ in range(RECHECKS):
            if _doomed(w):
                break
            time.sleep(POLL_S)
        else:
            out.append(w)
    return out


def _ignores_sigint(pid: int) -> bool:
    """Whether the process ignores SIGINT (the SigIgn mask of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGINT - 1)))
    return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT],
                         ids=["SIGKILL", "SIGTERM", "SIGINT"])
def test_no_worker_outlives_its_parent(tmp_path, sig):
    proc = subprocess.Popen([sys.executable, "-m", "comparison", *SWEEP, "--out", str(tmp_path)],
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=cpu_limited(120, default_sigint=True))
    workers: list[int] = []
    try:
        assert not _ignores_sigint(proc.pid)
        _wait_until(lambda: len(_children(proc.pid)) >= 2, while_alive=proc,
                    what="its pool started")
        workers = _children(proc.pid)
        _wait_until(lambda: all(_cpu_s(w) >= BUSY_CPU_S for w in workers), while_alive=proc,
                    what="both workers computed")
        proc.send_signal(sig)
        # The parent exits (SIGINT: once the runs in progress end, a bounded amount of CPU);
        # the pipes close only when every holder (the workers too) has exited: a caller
        # reading them must not hang.
        proc.wait()
        survivors = _survivors(workers)
        assert survivors == [], f"workers {survivors} outlived their parent"
        proc.communicate()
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
                            start_new_session=True,
                            preexec_fn=cpu_limited(300, default_sigint=True))
    workers: list[int] = []
    try:
        assert not _ignores_sigint(proc.pid)   # else the SIGINTs below would test nothing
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


def _write_half_a_result_and_wait(marker: str) -> None:
    """Pool task: put the first bytes of a result message into the pool's result pipe, as a
    worker killed in the middle of sending its record leaves it, then wait to be killed."""
    import multiprocessing
    import struct

    result_queue = multiprocessing.current_process()._args[1]   # _process_worker's argument
    os.write(result_queue._writer.fileno(), struct.pack("!i", 1000) + b"cut short")
    Path(marker).write_text("written")
    time.sleep(3600)


def test_a_result_cut_short_by_the_kill_does_not_hang_the_shutdown(tmp_path):
    # The pool's reader thread has half a message and waits for the rest; the sweep's Ctrl-C
    # path (_terminate_workers, then shutdown) must still end. Before the fix this hung in
    # shutdown for ever (the SIGINT case above, once in CI): the test then never ends.
    from concurrent.futures import ProcessPoolExecutor

    from comparison.sweep import _terminate_workers

    marker = tmp_path / "marker"
    pool = ProcessPoolExecutor(max_workers=1)
    pool.submit(_write_half_a_result_and_wait, str(marker))
    while not marker.exists():   # the event: the cut-short message is in the pipe
        time.sleep(POLL_S)
    _terminate_workers(pool)
    pool.shutdown(cancel_futures=True)   # returns: the reader saw the pipe's end
    assert not any(p.is_alive() for p in (pool._processes or {}).values())
