"""The importable API: what the CLI does, as functions that return result objects.

* :func:`simulate` runs one scene with one engine (``spacer-xcheck simulate``);
* :func:`compare` runs several methods on one scene, or takes runs already made, and judges
  their agreement (``spacer-xcheck compare``);
* :func:`load_store` reads every finished run of a sweep's store (``reproduce``, ``sweep``,
  ``work-precision``, ``stability`` write them).

Every result has ``.metrics`` (docs/model.md §8 key -> value), ``.histories`` (named numpy arrays
with units, :class:`HistorySet`) and ``.to_records()`` (a list of flat dicts, one per run,
ready for ``pandas.DataFrame`` or ``csv.DictWriter``).  Bad input raises the error the CLI
reports as exit 2 (:data:`comparison.errors.BAD_INPUT_ERRORS`: a ValueError naming the input,
the value and the rule); a solver failure is a result whose ``status`` says why.

A prebuilt, changed Exudyn model runs through the same path: ``simulate(model=model)`` (a
:class:`multibody.build.Model` from :func:`multibody.build.build`, items added since), and its
metrics are measured and its static equilibrium solved on that model.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from comparison.formulations import formulation_of, outcome_histories
from comparison.agreement import PairAgreement, Tolerances, compare_outcomes
from comparison.bounds import check_runs, check_same_end
from comparison.engines import ENGINES, MethodSpec, RunOutcome, check_spec, default_specs, run
from comparison.errors import EngineError
from comparison.histories import Histories
from comparison.store import RunRecord, Store
from reference.scene import Scene, from_toml, ice_thickness_from_mm, preset

__all__ = ["CompareResult", "History", "HistorySet", "RunResult", "StoreResult", "compare",
           "load_store", "simulate"]


# --------------------------------------------------------------------------------------------
# Histories with names and units.
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class History:
    """One named time history.

    Attributes
    ----------
    name : str
        ``rotation``, ``x1``.., ``z1``.., ``F1-2``.. (1-based, docs/model.md numbering).
    unit : str
        ``deg``, ``m`` or ``N``.
    times : numpy.ndarray, shape (n_t,)
        [s]
    values : numpy.ndarray, shape (n_t,)
        In ``unit``.
    """

    name: str
    unit: str
    times: np.ndarray
    values: np.ndarray


class HistorySet(Mapping[str, History]):
    """The compared histories of one run: a read-only mapping name -> :class:`History`.

    The rotation angle theta [deg], the displacements x_i, z_i [m] (z down, from each cable's
    own equilibrium) and the member forces F_i-j [N] (tension positive), all at the run's own
    sample times (a stored run: its compact histories).
    """

    def __init__(self, histories: Histories) -> None:
        self._times = np.asarray(histories.times)
        self._items = {name: History(name, unit, self._times, np.asarray(values))
                       for name, unit, values in histories.channels()}

    def __getitem__(self, name: str) -> History:
        try:
            return self._items[name]
        except KeyError:
            raise KeyError(f"history {name!r}: not one of {', '.join(self._items)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    @property
    def times(self) -> np.ndarray:
        """Sample times [s], shape (n_t,)."""
        return self._times

    @property
    def units(self) -> dict[str, str]:
        """Name -> unit."""
        return {name: h.unit for name, h in self._items.items()}

    def array(self, names: Sequence[str] | None = None) -> np.ndarray:
        """The histories as columns, shape (n_t, k), in the order of ``names`` (default all)."""
        names = list(self) if names is None else list(names)
        return np.column_stack([self[name].values for name in names])

    def to_records(self) -> list[dict[str, float]]:
        """One dict per sample time: ``{"t": ..., "rotation": ..., "x1": ..., ...}``."""
        names = list(self)
        table = self.array(names)
        return [{"t": float(t), **dict(zip(names, map(float, row)))}
                for t, row in zip(self._times, table)]


# --------------------------------------------------------------------------------------------
# Results.
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunResult:
    """One run, made here (:func:`simulate`) or read from a store (:func:`load_store`).

    Attributes
    ----------
    name : str
        ``engine:method``, or the name given to :func:`simulate`.
    scene : dict
        Every scene key -> value (SI units).
    engine, method, status, message, static_message : str
        ``status`` is ``success`` or why the run failed; ``static_message`` is ``converged``
        or why the static solve failed.
    metrics : dict
        docs/model.md §8 key -> value (NaN where not available).
    histories : HistorySet
        Named histories with units.
    settings : dict
        The settings the engine reports it used.
    wall_time_s : float
        Build + integration + static solve [s].
    outcome : comparison.engines.RunOutcome or None
        The full outcome (trajectory at every sample, system) of a run made here.
    record : comparison.store.RunRecord or None
        The stored record of a run read from a store.
    """

    name: str
    scene: dict
    engine: str
    method: str
    status: str
    message: str
    static_message: str
    metrics: dict
    histories: HistorySet
    settings: dict
    wall_time_s: float
    outcome: RunOutcome | None = field(default=None, repr=False)
    record: RunRecord | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        """The run succeeded and its static solve converged."""
        return self.status == "success" and self.static_message == "converged"

    @classmethod
    def from_outcome(cls, outcome: RunOutcome, name: str | None = None) -> "RunResult":
        """The result of a :func:`comparison.engines.run` outcome."""
        traj = outcome.trajectory
        return cls(name or outcome.spec.label, outcome.scene.to_dict(), outcome.spec.engine,
                   outcome.spec.method, traj.status.value, traj.message,
                   outcome.static_message, dict(outcome.metrics),
                   HistorySet(outcome_histories(outcome)), dict(traj.settings),
                   float(outcome.wall_time_s), outcome=outcome)

    @classmethod
    def from_record(cls, record: RunRecord) -> "RunResult":
        """The result of a stored :class:`comparison.store.RunRecord`."""
        return cls(record.label, dict(record.scene), record.engine, record.method,
                   record.status, record.message, record.static_message, dict(record.metrics),
                   HistorySet(record.histories), dict(record.effective_settings),
                   float(record.wall_time_s), record=record)

    def to_records(self) -> list[dict[str, Any]]:
        """``[one flat dict]``: metrics, scene keys, name, engine, method, status, messages,
        wall time (and ``key`` for a stored run) -- the row of a results table."""
        row: dict[str, Any] = {**self.metrics, **self.scene, "name": self.name,
                               "engine": self.engine, "method": self.method,
                               "status": self.status, "message": self.message,
                               "static_message": self.static_message,
                               "wall_time_s": self.wall_time_s}
        if self.record is not None:
            row["key"] = self.record.key
        return [row]


def _unique(names: Sequence[str]) -> list[str]:
    # Two runs with one label (the reference model and a changed one) stay apart: "#2".
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


@dataclass(frozen=True)
class CompareResult:
    """Runs of one scene judged against the first (the baseline).

    Attributes
    ----------
    runs : tuple of RunResult
    pairs : tuple of comparison.agreement.PairAgreement
        One per run after the first: metric differences, history errors, verdicts.
    tolerances : Tolerances
    """

    runs: tuple[RunResult, ...]
    pairs: tuple[PairAgreement, ...]
    tolerances: Tolerances

    @property
    def passed(self) -> bool:
        """Every run agrees with the baseline within the tolerances."""
        return all(p.passed for p in self.pairs)

    @property
    def names(self) -> list[str]:
        """Run names, made unique (``multibody:DOPRI5#2`` for a second run of one label)."""
        return _unique([r.name for r in self.runs])

    @property
    def metrics(self) -> dict[str, dict]:
        """Run name -> its metrics."""
        return {name: r.metrics for name, r in zip(self.names, self.runs)}

    @property
    def histories(self) -> dict[str, HistorySet]:
        """Run name -> its histories."""
        return {name: r.histories for name, r in zip(self.names, self.runs)}

    def differences(self, name: str) -> dict[str, float]:
        """Metric key -> (run - baseline) of the run ``name`` (not the baseline)."""
        k = self.names.index(name)
        if k == 0:
            raise ValueError(f"{name!r} is the baseline")
        return {m.key: m.other - m.baseline for m in self.pairs[k - 1].metrics}

    def to_records(self) -> list[dict[str, Any]]:
        """One row per run, with ``baseline`` (its name), ``agrees`` (None for the
        baseline) and ``failures`` (the metrics and histories outside the tolerances)."""
        rows = []
        for k, (name, r) in enumerate(zip(self.names, self.runs)):
            (row,) = r.to_records()
            row["name"] = name
            row["baseline"] = self.names[0]
            pair = self.pairs[k - 1] if k else None
            row["agrees"] = None if pair is None else pair.passed
            row["failures"] = "" if pair is None else ",".join(pair.failures())
            rows.append(row)
        return rows


@dataclass(frozen=True)
class StoreResult:
    """Every valid record of a store, in key order.

    Attributes
    ----------
    root : pathlib.Path
    runs : tuple of RunResult
    """

    root: Path
    runs: tuple[RunResult, ...]

    def __len__(self) -> int:
        return len(self.runs)

    def __iter__(self) -> Iterator[RunResult]:
        return iter(self.runs)

    @property
    def metrics(self) -> dict[str, dict]:
        """Record key -> metrics."""
        return {r.record.key: r.metrics for r in self.runs}

    @property
    def histories(self) -> dict[str, HistorySet]:
        """Record key -> (compact) histories."""
        return {r.record.key: r.histories for r in self.runs}

    def to_records(self) -> list[dict[str, Any]]:
        """One row per stored run (as :meth:`RunResult.to_records`)."""
        return [row for r in self.runs for row in r.to_records()]


# --------------------------------------------------------------------------------------------
# The functions.
# --------------------------------------------------------------------------------------------

def _scene(scene: Scene | str | Path | None, bundle: str | None, ice_mm: float | None,
           changes: Mapping[str, Any] | None) -> Scene:
    if isinstance(scene, Scene):
        out = scene
    elif scene is not None:
        out = from_toml(scene)
    elif bundle is not None:
        out = preset(bundle)
    else:
        raise EngineError("scene: missing; give scene=Scene or a scenario path, or bundle=")
    if bundle is not None and bundle != out.bundle:
        out = out.with_(bundle=bundle)
    updates = dict(changes or {})
    if ice_mm is not None:
        updates["ice.thickness"] = ice_thickness_from_mm(ice_mm)
    return out.with_(updates) if updates else out


def simulate(scene: Scene | str | Path | None = None, *, bundle: str | None = None,
             ice_mm: float | None = None, changes: Mapping[str, Any] | None = None,
             engine: str | None = None, method: str | None = None, model: Any | None = None,
             name: str | None = None, **settings: Any) -> RunResult:
    """Run one scene with one engine and measure it (``spacer-xcheck simulate``).

    Parameters
    ----------
    scene : Scene or path-like, optional
        A :class:`reference.scene.Scene`, or a scenario TOML file; else ``bundle``.
    bundle : {"twin", "triple", "quad"}, optional
        The paper's preset (30 mm of ice), or the bundle of ``scene``.
    ice_mm : float, optional
        Radial ice thickness [mm].
    changes : mapping, optional
        Scene keys to change, SI values (``{"spacer.damping_ratio": 0.1}``).
    engine : str, optional
        ``"reference"`` (default) or ``"multibody"`` (default with a ``model``).
    method : str, optional
        The engine's method (default its default: LSODA, DOPRI5).
    model : multibody.build.Model, optional
        A prebuilt, possibly changed Exudyn model of the scene (engine multibody): it is
        integrated and its static equilibrium solved as it is, never rebuilt; the scene
        must be the one it was built from (default: ``model.system.scene``).
    name : str, optional
        The result's name (default ``engine:method``, with ``+model`` for a prebuilt model).
    **settings
        The engine's settings: ``t_end`` [s], ``rtol``, ``atol``, ``step`` [s], ``timeout``
        [s], ``uf``, ``jac``, ... (``comparison.engines.ENGINES[engine].settings``).

    Returns
    -------
    RunResult

    Raises
    ------
    ValueError
        Bad input (unknown key, engine, method or setting; a value breaking its rule), as
        :data:`comparison.errors.BAD_INPUT_ERRORS`.
    """
    if model is not None:
        engine = engine or "multibody"
        if scene is None and bundle is None:
            scene = model.system.scene
    engine = engine or "reference"
    if engine not in ENGINES:
        raise EngineError(f"engine {engine!r}: must be one of {', '.join(ENGINES)}")
    the_scene = _scene(scene, bundle, ice_mm, changes)
    if model is not None and the_scene != model.system.scene:
        raise EngineError("scene: is not the scene the model was built from "
                          "(model.system.scene); leave scene, bundle and changes out")
    # The engine's default in the scene's formulation (the frame's joints take implicit ones).
    default_method = ENGINES[engine].default_for(formulation_of(the_scene))
    spec = MethodSpec(engine, method or default_method, dict(settings))
    check_spec(spec)
    check_runs([(the_scene, spec)])
    outcome = run(the_scene, spec, model=model)
    default = spec.label + ("+model" if model is not None else "")
    return RunResult.from_outcome(outcome, name or default)


def _spec(item: str | MethodSpec, settings: Mapping[str, Any], formulation: str) -> MethodSpec:
    if isinstance(item, MethodSpec):
        spec = MethodSpec(item.engine, item.method, {**settings, **item.settings})
    else:
        engine, _, method = str(item).partition(":")
        if engine not in ENGINES:
            raise EngineError(f"method {item!r}: engine {engine!r} must be one of "
                              f"{', '.join(ENGINES)}")
        spec = MethodSpec(engine, method or ENGINES[engine].default_for(formulation),
                          dict(settings))
    check_spec(spec)
    return spec


def compare(*runs: RunResult, methods: Sequence[str | MethodSpec] | None = None,
            scene: Scene | str | Path | None = None, bundle: str | None = None,
            ice_mm: float | None = None, changes: Mapping[str, Any] | None = None,
            tolerances: Tolerances | None = None, **settings: Any) -> CompareResult:
    """Judge runs of one scene against the first (``spacer-xcheck compare``).

    Either pass runs already made (``compare(reference_run, changed_run)``, e.g. a model
    before and after a change), or let it run ``methods`` on a scene.

    Parameters
    ----------
    *runs : RunResult
        Runs made by :func:`simulate` (of one scene); the first is the baseline.
    methods : sequence of str or MethodSpec, optional
        ``"engine:method"`` or :class:`comparison.engines.MethodSpec` to run when no runs are
        given (default reference:LSODA and multibody:DOPRI5).
    scene, bundle, ice_mm, changes
        The scene, as in :func:`simulate` (only with ``methods``).
    tolerances : Tolerances, optional
        Agreement tolerances (default the project's: 0.05 deg, 0.5 %).
    **settings
        Settings of every run (``t_end`` ...), with ``methods`` only.

    Returns
    -------
    CompareResult

    Raises
    ------
    ValueError
        Fewer than two runs, runs of different scenes, a run made elsewhere (from a store),
        or bad input as :func:`simulate`.
    """
    tolerances = tolerances or Tolerances()
    if runs:
        if methods is not None or scene is not None or bundle is not None or settings:
            raise EngineError("compare: give either runs or methods/scene/settings, not both")
        results = list(runs)
        # Runs to different end times differ by construction: no disagreement to report.
        check_same_end([MethodSpec(r.engine, r.method, {"t_end": r.settings["t_end"]}
                                   if "t_end" in r.settings else {}) for r in results])
    else:
        the_scene = _scene(scene, bundle, ice_mm, changes)
        formulation = formulation_of(the_scene)
        specs = [_spec(m, settings, formulation)
                 for m in (methods or [s.engine for s in default_specs()])]
        check_same_end(specs)
        check_runs((the_scene, spec) for spec in specs)   # every run refused before the first
        results = [RunResult.from_outcome(run(the_scene, spec)) for spec in specs]
    missing = [r.name for r in results if r.outcome is None]
    if missing:
        raise EngineError(f"compare: runs {missing} have no full outcome (read from a store); "
                          "compare runs made by simulate")
    pairs = compare_outcomes([r.outcome for r in results], tolerances)
    return CompareResult(tuple(results), tuple(pairs), tolerances)


def load_store(path: str | Path) -> StoreResult:
    """Every finished run of a store (a sweep's ``--store``, default ``OUT/store``).

    Parameters
    ----------
    path : path-like
        The store directory, or an output directory holding ``store/``.

    Returns
    -------
    StoreResult
        Valid records only (a half-written or foreign file is skipped, as a sweep does).

    Raises
    ------
    FileNotFoundError
        If the directory does not exist.
    """
    root = Path(path)
    if (root / "store").is_dir():
        root = root / "store"
    if not root.is_dir():
        raise FileNotFoundError(f"store {root}: no such directory")
    store = Store(root)
    records = [store.get(key) for key in store.keys()]
    return StoreResult(root, tuple(RunResult.from_record(r) for r in records if r is not None))
