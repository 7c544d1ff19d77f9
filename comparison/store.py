"""A directory of finished runs, one record per run, keyed so that a rerun skips finished work.

Layout: ``<root>/<key>.json`` (metrics, status, messages, settings, scene, versions, ...) and
``<root>/<key>.npz`` (compact time histories, as the run's formulation defines them:
:attr:`comparison.formulations.Formulation.histories`; further histories as ``extra_<name>``).
The key (:func:`run_key`) is a sha256 of the canonical JSON of the scene, engine, method,
settings and :func:`code_version`, so a changed input or changed numerics code is a different
key.

Writes are atomic (:func:`comparison.files.write_atomic`: temporary file in the same directory, fsync,
``os.replace``, fsync of the directory): the npz first, then the JSON, which names the npz's
sha256, so the JSON's presence is the commit point.  The JSON also carries ``body_sha256``, a
digest of everything else in it (format, histories digest, the whole record), so a record is
used only as written.  A record whose JSON does not parse, has another format, whose body does
not match its digest, whose values have the wrong types, whose scene does not hash to its key,
or whose npz is missing or does not match its hash is *rejected*: one warning line names it, it
is never used, and the sweep runs it again (its new files replace the old ones).  Temporary
files left by a killed writer are never read and are removed by :meth:`Store.clean_temporaries`
(only names of exactly the shape the store writes: a user's files in a shared directory are
never touched).

Bytes are deterministic: JSON with sorted keys, npz as a zip with fixed timestamps; only the
wall times (``wall_time_s`` and the :data:`TIMING_STATS` of ``solver_stats``) differ between two
runs of the same inputs.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import io
import json
import os
import platform
import stat
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from comparison.bounds import MAX_OUTPUT_VALUES
from comparison.errors import ArgumentError
from comparison.formulations import compact_outcome_histories
from comparison.files import (digest, probe_writable, read_limited,
                              remove_abandoned_temporaries, write_atomic)
from comparison.histories import Histories
from reference import kernels

if TYPE_CHECKING:  # annotations only: the store keeps records, it runs nothing
    from comparison.engines import MethodSpec, RunOutcome
    from reference.scene import Scene

RECORD_FORMAT = 1
"""Version of the record layout; part of the key, so a new layout never reads an old record."""

_CODE_DIRS = ("reference", "multibody")
_CODE_FILES = ("comparison/engines.py", "comparison/formulations.py", "comparison/metrics.py",
               "comparison/histories.py", "comparison/store.py", "comparison/span_metrics.py",
               "comparison/peaks.py", "comparison/span_bars_metrics.py",
               "comparison/frame_metrics.py", "comparison/span_frame_metrics.py",
               "comparison/jump_metrics.py")
"""Sources whose change changes results (numerics, metrics, record layout): every comparison
module a run's record is made with (a test holds this list to what the engines, formulations
and store import) besides the ones in :data:`NO_RESULT_MODULES`."""

NO_RESULT_MODULES = ("comparison/__init__.py", "comparison/errors.py", "comparison/bounds.py",
                     "comparison/files.py")
"""Comparison modules a run imports that change no number in its record: the package's lazy
API, the error types, the input bounds (which refuse, never change, a value) and atomic file
writes and digests (a change in a digest changes every key, so no stale record is found)."""

_ZIP_TIME = (1980, 1, 1, 0, 0, 0)
"""Fixed member timestamp, so equal arrays give equal npz bytes."""

TIMING_STATS = ("build_s", "timed_runs_s")
"""``solver_stats`` entries that are wall-clock times [s]: with ``wall_time_s`` (and the body
digest that covers them) the only stored values that differ between two runs of the same
inputs."""

BODY_DIGEST = "body_sha256"
"""JSON entry holding :func:`comparison.files.digest` of every other entry of the record file."""

MAX_RECORD_BYTES = 16 << 20
"""Largest record file read [bytes]: a record is tens of kB (its metrics, settings, scene and
versions); anything near this is not one of ours."""

MAX_HISTORIES_BYTES = 8 * int(MAX_OUTPUT_VALUES) + (1 << 20)
"""Largest histories file read, on disk and expanded [bytes]: the largest history a run may
record (:data:`comparison.bounds.MAX_OUTPUT_VALUES` float64 values), plus the archive's own
bytes."""

MAX_JSON_DEPTH = 16
"""Deepest nesting of a record file: a record is four levels deep (the file, the record, the
scene or metrics, a list value)."""

STORE_TARGETS = r"[0-9a-f]{64}\.(json|npz)"
"""Names of the files the store writes (``<key>.json``, ``<key>.npz``): the only targets whose
temporaries :meth:`Store.clean_temporaries` may remove."""



@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Package version plus a hash of the numerics sources, e.g. ``"0.1.0+3f2a9c1d04b7"``."""
    root = Path(__file__).resolve().parent.parent
    sources = hashlib.sha256()
    paths = sorted(p for d in _CODE_DIRS for p in (root / d).glob("*.py"))
    paths += [root / f for f in _CODE_FILES]
    for path in paths:
        sources.update(path.relative_to(root).as_posix().encode())
        sources.update(path.read_bytes())
    # Which span right-hand side runs here (numba installed or not) changes the last digits
    # of a span run, so the two never share a record.
    sources.update(f"span kernel: {kernels.DEFAULT_KERNEL}".encode())
    try:
        version = importlib.metadata.version("spacer-xcheck")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    return f"{version}+{sources.hexdigest()[:12]}"


def package_versions() -> dict[str, str]:
    """Versions of python, numpy, scipy and exudyn (read from metadata: exudyn is not imported)."""
    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "exudyn"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def run_key(scene: Scene, spec: MethodSpec) -> str:
    """sha256 hex of the scene, engine, method, settings, code version and record format."""
    payload = {"scene": scene.to_dict(), "engine": spec.engine, "method": spec.method,
               "settings": spec.settings, "code": code_version(), "format": RECORD_FORMAT}
    return digest(payload)


@dataclass(frozen=True)
class RunRecord:
    """One finished (or failed) run as stored.

    Attributes
    ----------
    key : str
        :func:`run_key` of the scene and spec.
    scene : dict
        ``Scene.to_dict()``.
    engine, method : str
    settings : dict
        Settings requested (the spec's), part of the key.
    effective_settings : dict
        Settings the engine reports it used (defaults filled in).
    status : str
        A :class:`reference.result.Status` value, or ``"error"`` if the run raised (such a
        record is returned by a sweep but never stored).
    message, static_message : str
        Why the run ended; "converged" or why the static solve failed.
    metrics : dict
        docs/model.md §8 key -> value (NaN where not available).
    wall_time_s : float
        Lumping + integration + static solve [s].
    solver_stats : dict
        Steps, right-hand-side calls, ... as the engine reports them.
    static_coordinates : tuple of float or None
        Static equilibrium q = (x..., z...) [m].
    static_x, static_z : tuple of float or None
        Physical static positions per subconductor [m], z down, of the reported cross-section
        (lumped: nominal + z_shift + q; span: the reporting station's clamped nodes).
    nominal_x, nominal_z : tuple of float
        Nominal positions of the all-iced bundle [m], z down.
    shed_index : int
        0-based index of the bare subconductor.
    versions : dict
        :func:`package_versions` of the process that ran it.
    code_version : str
    histories : Histories or None
        Compact histories (:func:`compact_histories`); None for an error record.
    """

    key: str
    scene: dict
    engine: str
    method: str
    settings: dict
    effective_settings: dict
    status: str
    message: str
    static_message: str
    metrics: dict
    wall_time_s: float
    solver_stats: dict
    static_coordinates: tuple | None
    static_x: tuple | None
    static_z: tuple | None
    nominal_x: tuple
    nominal_z: tuple
    shed_index: int
    versions: dict
    code_version: str
    histories: Histories | None

    @property
    def label(self) -> str:
        """``engine:method``."""
        return f"{self.engine}:{self.method}"

    @property
    def ok(self) -> bool:
        """The run succeeded and its static solve converged."""
        return self.status == "success" and self.static_message == "converged"

    @property
    def bundle(self) -> str:
        return self.scene["bundle"]

    @property
    def ice_mm(self) -> float:
        """Radial ice thickness [mm]."""
        return 1000.0 * self.scene["ice.thickness"]

    def to_json_dict(self) -> dict:
        """Everything but the histories, JSON-ready."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__
                if name != "histories"}


def _clean(value: Any) -> Any:
    """Numpy scalars/arrays to plain Python, for JSON."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def record_from_outcome(outcome: RunOutcome, key: str) -> RunRecord:
    """The record of a run (histories compacted)."""
    from comparison.formulations import formulation_of, get_formulation  # registry imports us
    traj, system = outcome.trajectory, outcome.system
    static_q = outcome.static_coordinates
    if static_q is not None:
        px, pz = get_formulation(formulation_of(outcome.scene)).static_section(system, static_q)
        static = (tuple(_clean(static_q)), tuple(_clean(px)), tuple(_clean(pz)))
    else:
        static = (None, None, None)
    return RunRecord(
        key=key, scene=outcome.scene.to_dict(), engine=outcome.spec.engine,
        method=outcome.spec.method, settings=_clean(outcome.spec.settings),
        effective_settings=_clean(traj.settings), status=traj.status.value,
        message=traj.message, static_message=outcome.static_message,
        metrics=_clean(outcome.metrics), wall_time_s=float(outcome.wall_time_s),
        solver_stats=_clean(traj.stats), static_coordinates=static[0], static_x=static[1],
        static_z=static[2], nominal_x=tuple(_clean(system.nominal_x)),
        nominal_z=tuple(_clean(system.nominal_z)), shed_index=int(system.shed_index),
        versions=package_versions(), code_version=code_version(),
        histories=compact_outcome_histories(outcome))


def _declared_order(scene: dict, metrics: dict) -> dict:
    """The metrics in their formulation's declared order (the JSON sorts its keys), so a record
    read back lists them as the run that made it did."""
    from comparison.formulations import formulation_of, get_formulation  # registry imports us
    order = get_formulation(formulation_of(scene)).metric_keys
    return {**{k: metrics[k] for k in order if k in metrics}, **metrics}


def _npz_bytes(h: Histories) -> bytes:
    arrays = {"times": h.times, "rotation_deg": h.rotation_deg, "x": h.x, "z": h.z,
              "member_forces": h.member_forces,
              "member_labels": np.array(h.member_labels, dtype="U16"),
              **{f"extra_{name}": values for name, values in h.extras.items()}}
    buf = io.BytesIO()
    # Stored, not deflated: deflating took 842 ms per 2.2 MB record against 35 ms stored (loaded
    # machine, the 20 largest records of a work-precision run) for files only 13 % smaller.
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_STORED
            with zf.open(info, "w") as f:
                np.lib.format.write_array(f, np.ascontiguousarray(arr), allow_pickle=False)
    return buf.getvalue()


class _TooLarge(ValueError):
    """An archive that would expand beyond :data:`MAX_HISTORIES_BYTES`."""


def _histories_from_npz(data: bytes) -> Histories:
    # The sizes the archive declares, before anything is expanded: a few kB of deflated zeros
    # may stand for gigabytes.
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        expanded = sum(info.file_size for info in zf.infolist())
    if expanded > MAX_HISTORIES_BYTES:
        raise _TooLarge(f"its histories would expand to {expanded} bytes, larger than "
                        f"{MAX_HISTORIES_BYTES}")
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        extras = {name[len("extra_"):]: z[name] for name in z.files if name.startswith("extra_")}
        return Histories(z["times"], z["rotation_deg"], z["x"], z["z"], z["member_forces"],
                         tuple(str(s) for s in z["member_labels"]), extras)


def warn_rejected(path: Path, problem: str) -> None:
    """One warning line for a record that is not used: ``store record <key> (<path>): ...``."""
    warnings.warn(f"store record {path.stem[:12]} ({path}): {problem}; not used, the run is "
                  "recomputed", stacklevel=3)


def _body_digest(meta: dict) -> str:
    """Digest of every entry of a record file but the body digest itself."""
    return digest({k: v for k, v in meta.items() if k != BODY_DIGEST})


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _numbers(value: Any) -> bool:
    return isinstance(value, list) and all(_is_number(v) for v in value)


_TYPE_CHECKS = {
    "str": lambda v: isinstance(v, str),
    "dict": lambda v: isinstance(v, dict),
    "float": _is_number,
    "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "tuple": _numbers,
    "tuple | None": lambda v: v is None or _numbers(v),
}
"""Annotation of a :class:`RunRecord` field -> the check of its JSON value."""


def _type_problem(fields: dict) -> str | None:
    """Why the JSON values do not fit :class:`RunRecord`'s fields, or None.

    Driven by the dataclass annotations, so a field added to the record is checked too; the
    metrics must moreover all be numbers, or lists of numbers (the span formulation's values
    along the span and per spacer): the tables and the agreement compute with them.
    """
    declared = {name: f.type for name, f in RunRecord.__dataclass_fields__.items()
                if name != "histories"}
    if set(fields) != set(declared):
        return f"has other fields than a record ({', '.join(sorted(set(fields) ^ set(declared)))})"
    for name, annotation in declared.items():
        check = _TYPE_CHECKS.get(str(annotation))
        if check is not None and not check(fields[name]):
            return f"{name} = {fields[name]!r:.40}: wrong type (must be {annotation})"
    for name, value in fields["metrics"].items():
        if not (_is_number(value) or (isinstance(value, list) and all(map(_is_number, value)))):
            return f"metric {name} = {value!r:.40}: must be a number or a list of numbers"
    return None


def _depth(value: Any) -> int:
    """Nesting depth of parsed JSON (a number or string is 0), without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, level = stack.pop()
        deepest = max(deepest, level)
        if deepest > MAX_JSON_DEPTH:
            break
        if isinstance(item, dict):
            stack.extend((v, level + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, level + 1) for v in item)
    return deepest


def _metrics_problem(fields: dict) -> str | None:
    """Why the metrics lack one the record's formulation measures, or None.

    Further metrics are allowed (a study's worker adds its own, e.g. the work-precision
    errors); their types are :func:`_type_problem`'s.
    """
    from comparison.formulations import formulation_of, get_formulation  # registry imports us
    try:
        name = formulation_of(fields["scene"])
    except ValueError as exc:        # a scene no registered formulation takes
        return str(exc)[:300]
    missing = [k for k in get_formulation(name).metric_keys if k not in fields["metrics"]]
    if missing:
        return (f"its metrics lack {len(missing)} of the {name} formulation's "
                f"({', '.join(missing)})")[:300]
    return None


def _histories_problem(h: Histories, scene: dict) -> str | None:
    """Why the histories do not have the shapes of a run of ``scene``, or None.

    ``times`` (n_t,) strictly increasing, ``rotation_deg`` (n_t,), ``x`` and ``z`` (n_t, n) for
    the bundle's n subconductors, ``member_forces`` (n_t, m) with one label per member and at
    least one member (none for a single conductor), every extra (n_t, ...); every array of
    numbers.
    """
    from reference.parameters import BUNDLES

    n = BUNDLES[scene["bundle"]]
    arrays = {"times": h.times, "rotation_deg": h.rotation_deg, "x": h.x, "z": h.z,
              "member_forces": h.member_forces,
              **{f"extra_{k}": v for k, v in h.extras.items()}}
    for name, values in arrays.items():
        if not np.issubdtype(values.dtype, np.number):
            return f"{name} has dtype {values.dtype}, not numbers"
    n_t = h.times.shape[0] if h.times.ndim == 1 else -1
    m = len(h.member_labels)
    want = {"times": (n_t,), "rotation_deg": (n_t,), "x": (n_t, n), "z": (n_t, n),
            "member_forces": (n_t, m)}
    if n_t < 1:
        return f"times has shape {h.times.shape}, not (n_t,) with n_t >= 1"
    for name, shape in want.items():
        if arrays[name].shape != shape:
            return f"{name} has shape {arrays[name].shape}, not {shape}"
    if m < 1 and n > 1:             # a single conductor has no spacer, so no member
        return "have no member forces"
    for name, values in arrays.items():
        if name.startswith("extra_") and (values.ndim < 1 or values.shape[0] != n_t):
            return f"{name} has shape {values.shape}, not ({n_t}, ...)"
    if n_t > 1 and not np.all(np.diff(h.times) > 0):
        return "times are not strictly increasing"
    return None


def _checked_scene(fields: dict, expected: tuple[dict, Any] | None) -> tuple[dict, str | None]:
    """The fields with the scene rebuilt (validated, keys in the scene's own order), or why not.

    The record must be the one asked for: its scene, engine, method and settings those of
    ``expected`` (a task's scene dict and spec), or, without ``expected``, hashing to the
    record's key by :func:`run_key`.  A record whose scene was edited is a record of another run.
    """
    from comparison.engines import MethodSpec  # runtime imports: engines sits above the store
    from reference.scene import Scene, SceneError

    data = fields["scene"]
    try:
        scene = Scene(data.get("bundle"), {k: v for k, v in data.items() if k != "bundle"})
    except SceneError as exc:
        return fields, f"its scene is invalid ({exc})"
    spec = MethodSpec(fields["engine"], fields["method"], fields["settings"])
    if expected is None:
        same = run_key(scene, spec) == fields["key"]
    else:
        scene_dict, want = expected
        same = (digest(scene.to_dict()) == digest(scene_dict)
                and digest([spec.engine, spec.method, spec.settings])
                == digest([want.engine, want.method, want.settings]))
    if not same:
        return fields, "its scene does not hash to its key"
    return {**fields, "scene": scene.to_dict()}, None


class Store:
    """The run records under one directory (created on first write).

    Parameters
    ----------
    root : path-like
    """

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    def _json_path(self, key: str) -> Path:
        return self.root / f"{key}.json"

    def _npz_path(self, key: str) -> Path:
        return self.root / f"{key}.npz"

    def load(self, key: str, expected: tuple[dict, Any] | None = None
             ) -> tuple[RunRecord | None, str | None]:
        """The record stored under ``key`` and, if it cannot be used, why.

        Parameters
        ----------
        key : str
        expected : (dict, MethodSpec), optional
            The scene dict and spec the record must hold (a sweep's task, whose key may be its
            own derivation); default: they must hash to ``key`` by :func:`run_key`.

        Returns
        -------
        record : RunRecord or None
            None if missing or rejected.
        problem : str or None
            None for a valid or a missing record (no JSON file); else why the record is
            rejected (it is then never used, and a sweep runs it again).
        """
        try:
            raw = read_limited(self._json_path(key), MAX_RECORD_BYTES)
        except FileNotFoundError:
            return None, None
        except OSError as exc:
            return None, f"cannot be read ({exc.strerror or exc})"
        try:
            meta = json.loads(raw.decode("utf-8"))
        except RecursionError:
            return None, "is nested too deeply to be a record"
        except ValueError:   # UnicodeDecodeError included
            return None, "is not valid JSON"
        if _depth(meta) > MAX_JSON_DEPTH:
            return None, f"is nested too deeply to be a record (more than {MAX_JSON_DEPTH} levels)"
        if not isinstance(meta, dict) or meta.get("format") != RECORD_FORMAT:
            return None, f"is not a record of format {RECORD_FORMAT}"
        if meta.get(BODY_DIGEST) != _body_digest(meta):
            return None, "its body does not match its digest (edited or damaged)"
        fields = meta.get("record")
        if not isinstance(fields, dict) or fields.get("key") != key:
            return None, "is filed under another key"
        problem = _type_problem(fields)
        if problem:
            return None, problem
        try:
            data = read_limited(self._npz_path(key), MAX_HISTORIES_BYTES)
        except OSError as exc:
            return None, f"its histories file is missing or unreadable ({exc.strerror or exc})"
        if hashlib.sha256(data).hexdigest() != meta.get("histories_sha256"):
            return None, "its histories do not match their digest"
        fields, problem = _checked_scene(fields, expected)
        if problem:
            return None, problem
        fields["metrics"] = _declared_order(fields["scene"], fields["metrics"])
        for name in ("static_coordinates", "static_x", "static_z", "nominal_x", "nominal_z"):
            if fields[name] is not None:
                fields[name] = tuple(fields[name])
        problem = _metrics_problem(fields)
        if problem:
            return None, problem
        try:
            histories = _histories_from_npz(data)
        except _TooLarge as exc:
            return None, str(exc)
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
            return None, f"cannot be read back ({type(exc).__name__})"
        problem = _histories_problem(histories, fields["scene"])
        if problem:
            return None, f"its histories {problem}"
        return RunRecord(**fields, histories=histories), None

    def get(self, key: str, expected: tuple[dict, Any] | None = None) -> RunRecord | None:
        """The record stored under ``key``, or None if missing or rejected (with one warning
        line naming the record and why: it is then recomputed, never used); ``expected`` as in
        :meth:`load`."""
        record, problem = self.load(key, expected)
        if problem:
            warn_rejected(self._json_path(key), problem)
        return record

    def __contains__(self, key: str) -> bool:
        return self.get(key) is not None

    def put(self, record: RunRecord) -> None:
        """Store a record atomically (npz first, then the JSON that vouches for it).

        Raises
        ------
        ValueError
            For an error record (no histories): a run that raised is retried, never cached.
        """
        if record.histories is None:
            raise ValueError(f"record {record.key[:12]} ({record.label}) has no histories; "
                             "only finished runs are stored")
        self.root.mkdir(parents=True, exist_ok=True)
        data = _npz_bytes(record.histories)
        write_atomic(self._npz_path(record.key), data)
        meta = {"format": RECORD_FORMAT, "histories_sha256": hashlib.sha256(data).hexdigest(),
                "record": record.to_json_dict()}
        meta[BODY_DIGEST] = _body_digest(meta)
        text = json.dumps(meta, sort_keys=True, indent=1, allow_nan=True) + "\n"
        write_atomic(self._json_path(record.key), text.encode("utf-8"))

    def check_writable(self, keys) -> None:
        """Raise ArgumentError (a ValueError) unless the records of ``keys`` can be written:
        the directory is created and probed, and no record path is a directory (which the
        atomic rename could not replace).  Called before a sweep's first run, so an impossible
        store is found before the work, not after it.
        """
        try:
            probe_writable(self.root)
        except OSError as exc:
            raise ArgumentError(f"store {str(self.root)!r}: cannot write there "
                                f"({exc.strerror})") from None
        for key in keys:
            for path in (self._json_path(key), self._npz_path(key)):
                try:
                    is_dir = stat.S_ISDIR(os.lstat(path).st_mode)
                except FileNotFoundError:
                    continue
                if is_dir:
                    raise ArgumentError(f"store record {str(path)!r}: is a directory, so the "
                                        "run's record cannot be written there; move it away")

    def clean_temporaries(self) -> int:
        """Remove the temporary files that killed writers left behind.

        Readers never look at them (they match no ``<key>.json``); removing them only keeps the
        directory tidy.  Only temporaries of :data:`STORE_TARGETS` are considered, and a file
        another live process is writing is left alone.

        Returns
        -------
        int
            Number of files removed.
        """
        if not self.root.is_dir():
            return 0
        return remove_abandoned_temporaries(self.root, STORE_TARGETS)

    def keys(self) -> Iterator[str]:
        """Keys of the JSON files present (valid or not), sorted."""
        if not self.root.is_dir():
            return iter(())
        return iter(sorted(p.stem for p in self.root.glob("*.json")))
