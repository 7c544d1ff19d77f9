"""Run scenes x method specs on an executor, storing each run as it finishes.

Library entry point for every batch of runs (reproduce, work-precision, stability)::

    from comparison.store import Store
    from comparison.sweep import run_sweep, plan

    tasks = plan(scenes, [MethodSpec("reference", "LSODA"), MethodSpec("multibody", "DOPRI5")])
    result = run_sweep(tasks, Store("out/store"), workers=2)
    for record in result.records:          # one RunRecord per task, in task order
        ...

A task whose key is already in the store is not run again.  Runs go to a
``concurrent.futures`` executor: a ``ProcessPoolExecutor`` by default, or any
``Executor`` passed in (a ``ThreadPoolExecutor``, a Dask client's
``get_executor()``...), or none at all with ``workers=1`` (in-process, in order).
A run that raises becomes an ``"error"`` record with the exception text; the batch goes on and
the run is retried next time (error records are never stored).  So does a record computed by
another code version (a cluster worker with another checkout).

Records are written by the process that calls :func:`run_sweep`, as each future finishes;
workers only compute and return the record, so a cluster's workers need no access to the store.
A sweep killed at any moment loses at most the runs in flight: rerun it and it does only those.
A stored record that fails its integrity checks (:meth:`comparison.store.Store.load`) is named in
one warning line, counted in :attr:`SweepResult.n_rejected` and run again, never used.  A new
record is read back from the store once written, so a record computed now and one found in the
store are the same object field for field (tables never depend on where a record came from).

The default pool's workers watch their parent (:func:`die_with_parent`): a sweep whose main
process is killed (SIGKILL, SIGTERM) leaves no worker behind holding its pipes.

:func:`use_executor` sets the executor for every sweep started inside it, for studies (the
work-precision chart, the stability map) that call :func:`run_sweep` themselves::

    with use_executor(client.get_executor()):
        run_stability("quad", store=store)
"""

from __future__ import annotations

import contextlib
import contextvars
import ctypes
import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Sequence

from tqdm import tqdm

from comparison.bounds import check_runs, check_workers
from comparison.engines import MethodSpec, check_spec, run
from comparison.files import digest
from comparison.formulations import DEFAULT_FORMULATION, formulation_of, get_formulation
from comparison.store import (RunRecord, Store, code_version, package_versions,
                              record_from_outcome, run_key, warn_rejected)
from reference.scene import Scene


@dataclass(frozen=True)
class Task:
    """One run to do: a scene, a method spec and the store key of the pair.

    The scene travels as its plain dict (``Scene.to_dict()``) so that a task pickles for any
    executor; :attr:`scene` rebuilds (and revalidates) it.
    """

    scene_dict: dict
    spec: MethodSpec
    key: str

    @property
    def scene(self) -> Scene:
        return scene_from_dict(self.scene_dict)


def scene_from_dict(data: dict) -> Scene:
    """Inverse of ``Scene.to_dict()``."""
    return Scene(data["bundle"], {k: v for k, v in data.items() if k != "bundle"})


@dataclass(frozen=True)
class SweepResult:
    """What a sweep returned.

    Attributes
    ----------
    records : tuple of RunRecord
        One per task, in task order (cached, newly run, or ``"error"`` records).
    n_cached : int
        Tasks found in the store (no solver work).
    n_run : int
        Tasks run now.
    wall_time_s : float
        Wall time of the whole sweep [s].
    n_rejected : int
        Stored records that failed their integrity checks and were run again (among ``n_run``).
    """

    records: tuple[RunRecord, ...]
    n_cached: int
    n_run: int
    wall_time_s: float
    n_rejected: int = 0

    @property
    def failed(self) -> tuple[RunRecord, ...]:
        """Records of runs that failed, raised, or whose static solve failed."""
        return tuple(r for r in self.records if not r.ok)


def plan(scenes: Iterable[Scene], specs: Sequence[MethodSpec]) -> list[Task]:
    """Every scene with every spec (scene-major order), each with its store key."""
    return [Task(scene.to_dict(), spec, run_key(scene, spec)) for scene in scenes for spec in specs]


def check_batch(tasks: Sequence[Task], workers: int | None = None) -> None:
    """Raise ArgumentError (a ValueError) for a batch one of whose runs breaks a bound or a
    rule of its method, or for a bad worker count: the whole batch is refused before its first
    run (:mod:`comparison.bounds`, the CLI's own checks), never run into a MemoryError."""
    check_workers(workers)
    for spec in {digest([t.spec.engine, t.spec.method, t.spec.settings]): t.spec
                 for t in tasks}.values():
        check_spec(spec)
    check_runs((t.scene_dict, t.spec) for t in {t.key: t for t in tasks}.values())


def run_task(task: Task) -> RunRecord:
    """Run one task and return its record; the default worker (top level, so it pickles).

    An exception inside the run becomes an ``"error"`` record instead of ending the sweep.
    """
    try:
        return record_from_outcome(run(task.scene, task.spec), task.key)
    except Exception as exc:  # noqa: BLE001 - one broken run must not end the batch
        return error_record(task, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")


def error_record(task: Task, message: str) -> RunRecord:
    """A record for a run that raised: NaN metrics (those of the scene's formulation), no
    histories."""
    try:
        formulation = get_formulation(formulation_of(task.scene))
    except Exception:  # noqa: BLE001 - the scene itself may be what broke the run
        formulation = get_formulation(DEFAULT_FORMULATION)
    try:
        system = formulation.build(task.scene)
        geometry = (tuple(float(v) for v in system.nominal_x),
                    tuple(float(v) for v in system.nominal_z), int(system.shed_index))
    except Exception:  # noqa: BLE001 - the scene itself may be what broke the run
        geometry = ((), (), -1)
    return RunRecord(
        key=task.key, scene=dict(task.scene_dict), engine=task.spec.engine,
        method=task.spec.method, settings=dict(task.spec.settings), effective_settings={},
        status="error", message=message, static_message="not attempted: run raised",
        metrics={k: float("nan") for k in formulation.metric_keys}, wall_time_s=float("nan"),
        solver_stats={}, static_coordinates=None, static_x=None, static_z=None,
        nominal_x=geometry[0], nominal_z=geometry[1], shed_index=geometry[2],
        versions=package_versions(), code_version=code_version(), histories=None)


_DEFAULT_EXECUTOR: contextvars.ContextVar[Executor | None] = contextvars.ContextVar(
    "sweep_executor", default=None)


@contextlib.contextmanager
def use_executor(executor: Executor | None) -> Iterator[Executor | None]:
    """Run every :func:`run_sweep` inside the block on ``executor`` unless it is given its own.

    Parameters
    ----------
    executor : concurrent.futures.Executor or None
        None leaves the default (local processes) in place.
    """
    token = _DEFAULT_EXECUTOR.set(executor)
    try:
        yield executor
    finally:
        _DEFAULT_EXECUTOR.reset(token)


PARENT_POLL_S = 0.5
"""How often a pool worker checks that its parent still lives [s]."""
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Pool initializer: end this worker process when the process that started it dies.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``); on
    every POSIX system a daemon thread also polls ``os.getppid()`` and exits once the worker has
    been reparented.  Without this, a sweep whose main process is killed leaves its workers
    computing for minutes, holding the pipes a caller may be reading.
    """
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the polling thread does the job
            pass
    if parent == 1:  # the parent died even before this worker started: orphaned already
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def _terminate_workers(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's worker processes: a sweep stopped by Ctrl-C would otherwise wait in
    ``shutdown`` (and again at interpreter exit) for every run in flight to finish."""
    # ``_processes`` (pid -> Process) is private, but the only handle on the workers before
    # Python 3.14's terminate_workers(); a pool that never started one has None.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    for process in processes:
        process.join()
    # A worker killed while it wrote its result leaves the pool's reader thread waiting for
    # the rest of that message; the parent's own copy of the pipe's write end keeps it from
    # ever seeing the end of the pipe, so ``shutdown`` waited for that thread for ever (seen
    # once: the SIGINT case of tests/test_faults_processes.py). With every writer closed the
    # read ends, the pool counts as broken and its thread exits.
    result_queue = getattr(pool, "_result_queue", None)
    if processes and result_queue is not None:
        result_queue._writer.close()


def _progress_bar(total: int, progress: bool | None) -> tqdm:
    # Auto mode: a bar only for a person watching a terminal, never in logs or pipes.
    enabled = sys.stderr.isatty() if progress is None else progress
    return tqdm(total=total, disable=not enabled, file=sys.stderr, unit="run", leave=False,
                dynamic_ncols=True)


def run_sweep(tasks: Sequence[Task], store: Store, *, executor: Executor | None = None,
              workers: int | None = None, progress: bool | None = None,
              worker: Callable[[Task], RunRecord] = run_task) -> SweepResult:
    """Run the tasks not yet in the store, storing each record as it finishes.

    Parameters
    ----------
    tasks : sequence of Task
        From :func:`plan`; duplicates (same key) are run once.
    store : Store
    executor : concurrent.futures.Executor, optional
        Where runs go; not shut down here.  Default: the one set by :func:`use_executor`, else a
        ``ProcessPoolExecutor`` of ``workers`` processes, or in-process when ``workers == 1``.
    workers : int, optional
        Processes of the default executor (default: the executor's own default, the CPU count).
    progress : bool, optional
        Show a tqdm bar on stderr, one tick per finished run; default: only if stderr is a TTY.
    worker : callable
        ``worker(task) -> RunRecord``; must be a picklable top-level function for process
        executors.

    Returns
    -------
    SweepResult
    """
    start = time.perf_counter()
    check_batch(tasks, workers)
    if executor is None:
        executor = _DEFAULT_EXECUTOR.get()
    store.clean_temporaries()
    found: dict[str, RunRecord] = {}
    pending: dict[str, Task] = {}
    n_rejected = 0
    for task in tasks:
        if task.key in found or task.key in pending:
            continue
        record, problem = store.load(task.key, (task.scene_dict, task.spec))
        if problem:
            warn_rejected(store.root / f"{task.key}.json", problem)
            n_rejected += 1
        if record is not None:
            found[task.key] = record
        else:
            pending[task.key] = task
    n_cached = len(found)
    if pending:
        store.check_writable(pending)

    def finish(record: RunRecord) -> None:
        if record.status != "error" and record.code_version != code_version():
            # A cluster worker with another checkout would file its numbers under this
            # code's key; the store would then serve them as this code's results.
            record = error_record(pending[record.key], f"worker ran code {record.code_version}, "
                                  f"this sweep is {code_version()}: install the same version "
                                  "on every worker")
        if record.status != "error":
            store.put(record)
            # Read back: a record computed now equals one found in the store next time.
            task = pending[record.key]
            record = store.get(record.key, (task.scene_dict, task.spec)) or record
        found[record.key] = record
        bar.update(1)

    with _progress_bar(len(pending), progress) as bar:
        if pending and executor is None and workers == 1:
            for task in pending.values():
                finish(worker(task))
        elif pending:
            own = executor is None
            pool = (ProcessPoolExecutor(max_workers=workers, initializer=die_with_parent)
                    if own else executor)
            try:
                futures = {pool.submit(worker, task): task for task in pending.values()}
                for future in as_completed(futures):
                    try:
                        record = future.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. a worker process that died
                        record = error_record(futures[future], f"{type(exc).__name__}: {exc}")
                    finish(record)
            except BaseException:
                if own:   # Ctrl-C, SIGTERM: stop the runs in flight instead of waiting for them
                    _terminate_workers(pool)
                raise
            finally:
                if own:
                    pool.shutdown(cancel_futures=True)
    return SweepResult(tuple(found[t.key] for t in tasks), n_cached, len(pending),
                       time.perf_counter() - start, n_rejected)

