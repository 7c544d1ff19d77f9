"""Work-precision study: error against wall time for every method of both engines.

Conventions follow DiffEqDevTools/SciMLBenchmarks:

* one *line* per method, swept over tolerances (adaptive) or step sizes (fixed step), at the
  engine's default implementation (analytic Jacobian, symbolic user functions); the multibody
  adaptive methods twice, with the fine phase off (:data:`FINE_PHASE_OFF_S`: the tolerance
  sets the steps) and at the default fine phase; a few *implementation* lines (finite-difference
  Jacobian, Python user functions) for a separate chart;
* the error of each point is measured against a converged reference solution, and the
  tool proves it converged: a run one decade looser (:data:`CHECK_RTOL`) must agree with it
  to well below the smallest error plotted; the ratio is reported;
* the time of a point is the minimum of up to N integrations after a short warm-up
  (repeats stop early once their total passes a time budget, so one slow point does not
  dominate the run; the count is recorded), with the worker's CPU time beside it; a point that
  times out while starved of CPU by the other workers (:func:`starved`) is re-run once on its
  own;
* a failed or timed-out point is kept with NaN errors and its reason, never dropped;
* solver statistics (steps, RHS calls, Jacobians, rejected steps) are kept per point.

Errors are relative: max rotation, peak spacer force and static rotation against the
reference values (docs/model.md §8), the peaks read on the Hermite interpolant of each run's states
(:mod:`comparison.peaks`, the same reading for every engine and the reference), and the RMS
state error, the time-RMS of the coordinate
error over the run divided by the time-RMS of the reference coordinates.  For the RMS the
candidate is resampled onto the reference's stored sample times with a cubic Hermite
interpolant of its own positions and velocities (step-end sampling with 0.1 s steps would
otherwise show interpolation error, not integration error).

Runs go through :func:`comparison.sweep.run_sweep` (parallel workers, progress bar,
stored records, resume); a point's record carries its timings in ``solver_stats`` and its
RMS state error in ``metrics``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

from comparison.engines import COMPARED_ENGINES, ENGINES, MethodSpec
from comparison.files import digest
from comparison.store import RunRecord, Store, run_key
from comparison.machine import machine_snapshot
from comparison.studies.converged import (ATOL_PER_RTOL, ERROR_MEASURES, READING,
                                          ConvergedReference, PointWorker, converged_reference,
                                          relative_errors, scene_digest)
from comparison.sweep import Task, run_sweep
from reference.scene import Scene

ROUND_OFF = 1e-13
"""Relative errors below this are round-off agreement, not integration error (static rotation:
every run that ends near rest finds the same equilibrium)."""


NOISE_FACTOR = 10.0
"""An error is resolved only if it is at least this many times the reference's own uncertainty
(check run vs reference); smaller ones are reported as "at or below the noise floor"."""


@dataclass(frozen=True)
class Line:
    """One method variant and the settings it is swept over.

    Attributes
    ----------
    engine, method : str
    variant : str
        A value of the engine's named-choice setting that applies to the method
        (``variant_setting``): "analytic"/"fd" (reference Jacobian), "symbolic"/"python"
        (multibody user functions), or "" (none applies).
    parameter : str
        "rtol" (adaptive; atol = rtol * :data:`ATOL_PER_RTOL` for the reference,
        atol = rtol for Exudyn) or "step" [s].
    values : tuple of float
        Swept values, loosest first.
    variant_setting : str
        The setting ``variant`` belongs to (found from the engine's declarations if empty).
    extra : tuple of (str, value)
        Further fixed settings of every point (e.g. ``(("fine_phase_end", 1e-4),)``).
    tag : str
        Short text for the label saying what ``extra`` does ("fine phase off").
    role : str
        "main" (the integrator comparison chart) or "implementation" (the same integrator
        with another implementation choice: finite-difference Jacobian, Python user
        functions; charted separately).
    """

    engine: str
    method: str
    variant: str
    parameter: str
    values: tuple[float, ...]
    variant_setting: str = ""
    extra: tuple[tuple[str, Any], ...] = ()
    tag: str = ""
    role: str = "main"

    def __post_init__(self) -> None:
        # The setting a variant belongs to is the engine's one whose choices hold it.
        if self.variant and not self.variant_setting:
            owner = [s.name for s in ENGINES[self.engine].settings if self.variant in s.choices]
            if len(owner) != 1:
                raise ValueError(f"variant {self.variant!r}: not a choice of one "
                                 f"{self.engine} setting")
            object.__setattr__(self, "variant_setting", owner[0])

    @property
    def label(self) -> str:
        """``engine:method (variant, tag)``."""
        notes = [t for t in (self.variant, self.tag) if t]
        return f"{self.engine}:{self.method}" + (f" ({', '.join(notes)})" if notes else "")

    @property
    def adaptive(self) -> bool:
        return self.parameter == "rtol"

    def spec(self, value: float, t_end: float, timeout: float | None) -> MethodSpec:
        """The method spec of one point."""
        settings: dict[str, Any] = {"t_end": t_end}
        if timeout is not None:
            settings["timeout"] = timeout
        if self.parameter == "step":
            settings["step"] = value
        else:
            settings["rtol"] = value
            settings["atol"] = value * (ATOL_PER_RTOL if self.engine == "reference" else 1.0)
        if self.variant:
            settings[self.variant_setting] = self.variant
        settings.update(dict(self.extra))
        return MethodSpec(self.engine, self.method, settings)


FINE_PHASE_OFF_S = 1e-4
"""``fine_phase_end`` of the multibody adaptive lines charted over their tolerance [s]: the
fine phase then covers only the first step (Exudyn's 1e-4 s cap, before any impact), so the
step size is the error control's own.  The engine's default (fine first 0.1 s) is a separate
line: it shows what the default buys, not how the tolerance works."""


DEFAULT_POINTS = {"reference": ("LSODA", "rtol", 1e-7, ()),
                  "multibody": ("DOPRI5", "rtol", 1e-10, ())}
"""Each engine's default settings (reference LSODA rtol 1e-7, atol 1e-9; multibody DOPRI5
rtol = atol 1e-10 with its fine phase) as (method, parameter, value, extra) of a point; tests
hold these against the engines' own defaults."""


# Fixed-step grids: the largest step sits near the method's limit on the paper's scenes (a
# failure there is a result), the smallest keeps a 60 s run of the Python loop affordable.
_FIXED_STEPS = {
    ("reference", "RK4"): (1e-2, 5e-3, 2.5e-3),
    ("reference", "SymplecticEuler"): (4e-3, 2e-3, 1e-3),
    ("reference", "ExplicitEuler"): (1e-3, 5e-4, 2.5e-4),
    ("multibody", "GeneralizedAlpha"): (4e-3, 2e-3, 1e-3),
    ("multibody", "TrapezoidalIndex2"): (4e-3, 2e-3, 1e-3),
    ("multibody", "ExplicitEuler"): (8e-4, 4e-4, 2e-4),
    ("multibody", "ExplicitMidpoint"): (2e-3, 1e-3, 5e-4),
    ("multibody", "RK33"): (4e-3, 2e-3, 1e-3),
    ("multibody", "RK44"): (8e-3, 4e-3, 2e-3),
    ("multibody", "RK67"): (1e-2, 5e-3, 2.5e-3),
    ("multibody", "VelocityVerlet"): (4e-3, 2e-3, 1e-3),
}


_ADAPTIVE_RTOLS = {"reference": (1e-4, 1e-6, 1e-7, 1e-8, 1e-10),
                   "multibody": (1e-4, 1e-6, 1e-8, 1e-10)}
"""Tolerance grids; the reference's holds its default rtol 1e-7."""


_IMPLEMENTATION_METHODS = {("reference", "LSODA"), ("reference", "Radau"), ("reference", "BDF"),
                           ("multibody", "DOPRI5"), ("multibody", "RK44"),
                           ("multibody", "GeneralizedAlpha")}
"""Methods whose non-default implementation choice (finite-difference Jacobian, Python user
functions) is charted, in the small implementation chart: one adaptive, one explicit and one
implicit per engine shows the cost ratio without running every method twice."""


def default_lines(quick: bool = False) -> list[Line]:
    """Every method of both engines with its default grid, plus the implementation lines.

    The main chart's lines use each engine's default implementation (analytic Jacobian,
    symbolic user functions); the multibody adaptive methods are swept with the fine phase
    off (:data:`FINE_PHASE_OFF_S`) and again at the default fine phase.

    Parameters
    ----------
    quick : bool
        Two points per line (the loosest and one tighter), for tests.
    """
    lines = []
    for engine in (ENGINES[name] for name in COMPARED_ENGINES):
        for name, info in engine.methods.items():
            values = (_FIXED_STEPS[(engine.name, name)] if info.fixed_step
                      else _ADAPTIVE_RTOLS[engine.name])
            parameter = "step" if info.fixed_step else "rtol"
            choices = [(s.name, s.choices) for s in engine.settings if s.choices
                       and (info.implicit or not s.implicit_only)]
            extras = [((), "")]
            if engine.name == "multibody" and not info.fixed_step:
                extras = [((("fine_phase_end", FINE_PHASE_OFF_S),), "fine phase off"),
                          ((), "default fine phase")]
            for extra, tag in extras:
                if not choices:
                    lines.append(Line(engine.name, name, "", parameter, values, "", extra, tag))
                    continue
                for setting, options in choices:
                    lines.append(Line(engine.name, name, options[0], parameter, values, setting,
                                      extra, tag))
                    if (engine.name, name) in _IMPLEMENTATION_METHODS and not tag.startswith("default"):
                        lines += [Line(engine.name, name, other, parameter, values, setting,
                                       extra, tag, role="implementation")
                                  for other in options[1:]]
    if quick:
        lines = [dataclasses.replace(line, values=line.values[:2]) for line in lines]
    return lines


@dataclass(frozen=True)
class WorkPoint:
    """One point of a work-precision line (one CSV row).

    Attributes
    ----------
    line : Line
    value : float
        Its rtol [-] or step [s].
    status : str
        Run status ("success", "diverged", "solver_stopped", "timeout", "error").
    message : str
        Why the run ended, plus the static solve's message if that failed.
    time_s : float
        Minimum integration wall time over the timed runs [s] (the attempt's time if it failed).
    cpu_s : float
        Minimum CPU time of the worker over the same runs [s] (build, integration and static
        solve: ``time.process_time``); NaN for records without it.
    n_timed : int
        Timed runs behind ``time_s``.
    errors : dict
        Measure -> relative error [-], NaN if not available.
    metrics : dict
        The run's docs/model.md §8 metrics.
    stats : dict
        Solver statistics.
    """

    line: Line
    value: float
    status: str
    message: str
    time_s: float
    n_timed: int
    errors: dict[str, float]
    metrics: dict[str, float]
    stats: dict[str, Any] = field(default_factory=dict)
    cpu_s: float = math.nan
    rerun_serially: bool = False

    @property
    def is_default(self) -> bool:
        """This point is its engine's default settings (:data:`DEFAULT_POINTS`)."""
        method, parameter, value, extra = DEFAULT_POINTS[self.line.engine]
        return (self.line.method == method and self.line.parameter == parameter
                and self.value == value and self.line.extra == extra
                and self.line.role == "main")

    @property
    def ok(self) -> bool:
        """The run succeeded (its errors are finite where the measure exists)."""
        return self.status == "success"


@dataclass(frozen=True)
class WorkPrecisionResult:
    """A finished study.

    Attributes
    ----------
    scene : Scene
    t_end : float
        [s]
    reference : ConvergedReference
    points : tuple of WorkPoint
    n_timings : int
    wall_time_s : float
        Wall time of the whole study [s].
    timeout_s : float or None
        Wall-clock limit per run [s].
    machine : dict
        :func:`comparison.machine.machine_snapshot` at the start and end ("start"/"end").
    """

    scene: Scene
    t_end: float
    reference: ConvergedReference
    points: tuple[WorkPoint, ...]
    n_timings: int
    wall_time_s: float
    timeout_s: float | None = None
    machine: dict = field(default_factory=dict)

    @property
    def measures(self) -> dict[str, str]:
        """Error measure key -> label (:data:`comparison.studies.converged.ERROR_MEASURES`)."""
        return ERROR_MEASURES

    @property
    def noise_factor(self) -> float:
        """:data:`NOISE_FACTOR`."""
        return NOISE_FACTOR

    def noise_floor(self, measure: str) -> float:
        """Smallest error the reference can resolve [-]: :data:`NOISE_FACTOR` x its uncertainty,
        at least :data:`ROUND_OFF`.  Errors below it are drawn at it as "<= floor"."""
        return max(ROUND_OFF, NOISE_FACTOR * self.reference.uncertainty[measure])

    def smallest_error(self, measure: str) -> float:
        """Smallest resolved error (at or above :meth:`noise_floor`) of any point [-] (NaN if none)."""
        floor = self.noise_floor(measure)
        errs = [p.errors[measure] for p in self.points
                if p.ok and math.isfinite(p.errors[measure]) and p.errors[measure] >= floor]
        return min(errs) if errs else math.nan

    def convergence_ratio(self, measure: str) -> float:
        """Reference uncertainty / smallest plotted error: well below 1 proves convergence."""
        return self.reference.uncertainty[measure] / self.smallest_error(measure)

    def cheapest(self, engine: str, level: float, measure: str = "peak_force") -> WorkPoint | None:
        """The fastest successful point of an engine with error <= level, or None."""
        ok = [p for p in self.points if p.line.engine == engine and p.ok
              and p.errors[measure] <= level]
        return min(ok, key=lambda p: p.time_s) if ok else None


STARVED_CPU_SHARE = 0.8
"""A timed-out point whose worker had less CPU time than this share of its wall time was
starved by the other workers and is re-run on its own; at or above it, it is just slow."""


def cpu_share(record: RunRecord) -> float:
    """CPU time / wall time of a point's (first) timed run [-]; NaN if either is unknown."""
    cpu = record.solver_stats.get("cpu_min_s", math.nan)
    wall = record.solver_stats.get("time_min_s", math.nan)
    return cpu / wall if wall and wall > 0 else math.nan


def starved(record: RunRecord) -> bool:
    """The point was starved of CPU (share below :data:`STARVED_CPU_SHARE`, or unknown)."""
    share = cpu_share(record)
    return not share >= STARVED_CPU_SHARE


def _point_key(task: Task, ref: ConvergedReference, n_timings: int, budget: float,
               serial: bool = False) -> str:
    payload = {"run": task.key, "study": "work-precision", "reference": ref.record.key,
               "n_timings": n_timings, "time_budget_s": budget, "reading": READING}
    if serial:
        payload["rerun"] = "serial"
    return digest(payload)


def run_work_precision(scene: Scene, *, t_end: float = 60.0, lines: list[Line] | None = None,
                       quick: bool = False, n_timings: int = 3, time_budget_s: float = 2.0,
                       timeout: float | None = 20.0, store: Store, workers: int | None = None,
                       progress: bool | None = None) -> WorkPrecisionResult:
    """Run the work-precision study of one scene.

    Parameters
    ----------
    scene : Scene
    t_end : float
        End time of every run [s].
    lines : list of Line, optional
        Default :func:`default_lines` (``quick``).
    quick : bool
        Small grids (see :func:`default_lines`).
    n_timings : int
        Most timed runs per point after the warm-up (N of "min of N").
    time_budget_s : float
        Timed repeats of a point stop once they add up to this [s].
    timeout : float or None
        Wall-clock limit per run [s]; a point that hits it is kept as "timeout".
    store : Store
        Where records go (resume: finished points are not run again).
    workers : int, optional
        Worker processes (default: CPU count).
    progress : bool, optional
        tqdm bar (default: if stderr is a terminal).

    Returns
    -------
    WorkPrecisionResult
    """

    start = time.perf_counter()
    machine = {"start": machine_snapshot()}
    lines = lines if lines is not None else default_lines(quick)
    reference = converged_reference(scene, t_end, store, workers=workers, progress=progress)
    worker = PointWorker({scene_digest(scene.to_dict()): (reference.times, reference.coordinates)},
                         n_timings, time_budget_s, warm_up=True)
    tasks, owners = [], []
    for line in lines:
        for value in line.values:
            spec = line.spec(value, t_end, timeout)
            task = Task(scene.to_dict(), spec, run_key(scene, spec))
            tasks.append(dataclasses.replace(task, key=_point_key(task, reference, n_timings,
                                                                  time_budget_s)))
            owners.append((line, value))
    records = list(run_sweep(tasks, store, workers=workers, progress=progress,
                             worker=worker).records)
    # A point that timed out beside other workers may only have been starved of CPU: it is run
    # once more on its own (one process), and both outcomes are kept in the record's message.
    # One that had the CPU all along is slow, not starved: running it again alone would only
    # spend another timeout to learn the same.
    again = [i for i, rec in enumerate(records) if rec.status == "timeout" and starved(rec)]
    records = [dataclasses.replace(rec, message=f"{rec.message} (not re-run: it had the CPU for "
                                                f"{cpu_share(rec):.0%} of its wall time)")
               if rec.status == "timeout" and i not in again else rec
               for i, rec in enumerate(records)]
    if again:
        serial = [dataclasses.replace(tasks[i], key=_point_key(tasks[i], reference, n_timings,
                                                               time_budget_s, serial=True))
                  for i in again]
        for i, rec in zip(again, run_sweep(serial, store, workers=1, progress=progress,
                                           worker=worker).records):
            records[i] = dataclasses.replace(
                rec, message=f"{rec.message} (re-run serially after a timeout under load: "
                             f"{records[i].message})")
    points = tuple(_point(line, value, rec, reference.record.metrics, i in again)
                   for i, ((line, value), rec) in enumerate(zip(owners, records)))
    machine["end"] = machine_snapshot()
    return WorkPrecisionResult(scene, t_end, reference, points, n_timings,
                               time.perf_counter() - start, timeout, machine)


def _point(line: Line, value: float, rec: RunRecord, ref_metrics: dict,
           rerun: bool = False) -> WorkPoint:
    stats = dict(rec.solver_stats)
    timed = stats.pop("timed_runs_s", [])
    time_s = float(stats.pop("time_min_s", math.nan))
    cpu_s = float(stats.pop("cpu_min_s", math.nan))
    n_timed = int(stats.pop("n_timed", 0))
    ok = rec.status == "success"
    errors = (relative_errors(rec.metrics, ref_metrics) if ok
              else {m: math.nan for m in ERROR_MEASURES})
    message = rec.message
    if ok and rec.static_message != "converged":
        message += f"; static solve: {rec.static_message}"
    stats["timed_runs_s"] = timed
    return WorkPoint(line, value, rec.status, message, time_s, n_timed, errors,
                     dict(rec.metrics), stats, cpu_s, rerun)
