"""Speed against accuracy by method lines, each point against one converged reference run.

::

    from comparison.studies.frame_work_precision import FRAME
    from comparison.studies.line_study import run_line_study
    result = run_line_study(FRAME, scene, Store("out/store"))
    result.points          # error against CPU time, per method line and setting

The machinery the frame's (:mod:`comparison.studies.frame_work_precision`) and the span's
(:mod:`comparison.studies.span_work_precision`) studies share; a :class:`Design` says what is
studied.  Each *line* is one method swept over its accuracy parameter (a tolerance or a step).
Errors are relative, against a converged reference run of the design's reference method, of
the design's measures (a max and a static rotation and a peak force), as the runs report them.
The reference is shown converged by a check run one decade looser; its difference is the noise
floor of every error.  Time is the worker's CPU time of the whole run (build, integration,
static solve): a loaded machine does not inflate it.  A failed point is kept with its reason.
The bars model's own study (:mod:`comparison.studies.work_precision`) also times repeated runs
and charts the RMS state error; this one runs each point once.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

from comparison.engines import MethodSpec, run
from comparison.files import digest
from comparison.store import RunRecord, Store, record_from_outcome
from comparison.sweep import Task, plan, run_sweep
from reference.scene import Scene

ATOL_PER_RTOL = 1e-2
"""atol = rtol × this, for every adaptive point and the reference runs."""

ROTATION_BAR_DEG = 0.05
FORCE_BAR = 5e-3
"""The engine bar: 0.05° on a rotation (absolute: turned into a relative one with the
reference's value), 0.5 % on a force."""


@dataclass(frozen=True)
class Line:
    """One method and the setting it is swept over.

    Attributes
    ----------
    engine, method : str
    parameter : str
        "rtol", or the name of a step setting [s] ("fine_step", "step").
    values : tuple of float
        Loosest first.
    options : dict
        Exudyn timeIntegration options of every point (the spectral radius).
    settings : dict
        Engine settings every point of the line shares (e.g. ``newton_tol`` [N]); part of the
        label.
    scaled : dict
        Engine settings that follow the swept value: setting -> factor (``{"late_step": 25}``:
        the step after the impact window 25 times the swept one), so the whole run refines
        along the line; part of the label.
    timeout : float or None
        Wall-clock limit per run [s] (None: none).
    """

    engine: str
    method: str
    parameter: str
    values: tuple[float, ...]
    options: Mapping[str, Any] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)
    scaled: Mapping[str, float] = field(default_factory=dict)
    timeout: float | None = None

    @property
    def label(self) -> str:
        rho = self.options.get("generalizedAlpha.spectralRadius")
        return (f"{self.engine}:{self.method}" + ("" if rho is None else f" ρ∞={rho:g}")
                + "".join(f" {k}={f:g}×{self.parameter}" for k, f in self.scaled.items())
                + "".join(f" {k}={v:g}" for k, v in self.settings.items()))

    def spec(self, value: float, t_end: float) -> MethodSpec:
        """The run of one point."""
        settings: dict[str, Any] = {"t_end": t_end, **self.settings,
                                    **{k: f * value for k, f in self.scaled.items()}}
        if self.parameter == "rtol":
            settings.update(rtol=value, atol=value * ATOL_PER_RTOL)
        else:
            settings[self.parameter] = value
        if self.options:
            settings["options"] = dict(self.options)
        if self.timeout is not None:
            settings["timeout"] = self.timeout
        return MethodSpec(self.engine, self.method, settings)


@dataclass(frozen=True)
class Design:
    """What one study measures: its model, reference, measures and lines.

    Attributes
    ----------
    name : str
        Short name in file stems ("frame": ``work_precision_frame_quad_30mm``).
    title : str
        The model in titles ("frame model").
    section : str
        Where docs/model.md describes the model ("§15").
    reference_method : str
        The reference engine's method of the converged reference and its check.
    reference_rtol, check_rtol : float
        Their tolerances (the check one decade looser).
    measures : dict
        Error measure -> (metric key, label); a key ending in ``_deg`` is a rotation.
    lines, quick_lines : tuple of Line
        Every line of the study; two points per engine for tests (``--quick``).
    t_end : float
        Default end time of every run [s].
    study : str
        Part of every point's store key: records measured this way are not served elsewhere.
    markers : str
        What the chart's circles and squares are (its caption).
    """

    name: str
    title: str
    section: str
    reference_method: str
    reference_rtol: float
    check_rtol: float
    measures: Mapping[str, tuple[str, str]]
    lines: tuple[Line, ...]
    quick_lines: tuple[Line, ...]
    t_end: float
    study: str
    markers: str

    def metric(self, measure: str) -> str:
        return self.measures[measure][0]

    def label(self, measure: str) -> str:
        return self.measures[measure][1]

    def reference_spec(self, rtol: float, t_end: float) -> MethodSpec:
        return MethodSpec("reference", self.reference_method,
                          {"rtol": rtol, "atol": rtol * ATOL_PER_RTOL, "t_end": t_end})

    def relative_errors(self, metrics: Mapping[str, Any],
                        reference: Mapping[str, Any]) -> dict[str, float]:
        """|value − reference| / |reference| of every measure (NaN where a value is missing)."""
        out = {}
        for measure in self.measures:
            key = self.metric(measure)
            value, ref = metrics.get(key), reference.get(key)
            ok = value is not None and ref is not None and math.isfinite(value) and ref != 0
            out[measure] = abs(value - ref) / abs(ref) if ok else math.nan
        return out

    def bar(self, measure: str, reference: Mapping[str, Any]) -> float:
        """The engine bar of a measure as a relative error [-]."""
        key = self.metric(measure)
        return ROTATION_BAR_DEG / abs(float(reference[key])) if key.endswith("_deg") else FORCE_BAR

    def within_bar(self, errors: Mapping[str, float], reference: Mapping[str, Any]) -> bool:
        """Every measure inside the engine bar: 0.05° on the rotations, 0.5 % on the force."""
        return all(errors[m] <= self.bar(m, reference) for m in self.measures)


@dataclass(frozen=True)
class TimedWorker:
    """Sweep worker: one run, its CPU time (``time.process_time`` of build, integration and
    static solve) kept in the record's ``solver_stats["cpu_s"]`` (picklable)."""

    def __call__(self, task: Task) -> RunRecord:
        started = time.process_time()
        outcome = run(task.scene, task.spec)
        cpu = time.process_time() - started
        record = record_from_outcome(outcome, task.key)
        return dataclasses.replace(record, solver_stats={**record.solver_stats, "cpu_s": cpu})


@dataclass(frozen=True)
class Point:
    """One point of a line: its setting, record and errors (NaN where it failed)."""

    line: Line
    value: float
    record: RunRecord
    errors: dict[str, float]

    @property
    def cpu_s(self) -> float:
        return float(self.record.solver_stats.get("cpu_s", math.nan))


@dataclass(frozen=True)
class LineStudy:
    """A finished study: its design, the reference, its check and noise floor, every point."""

    design: Design
    scene: Scene
    t_end: float
    reference: RunRecord
    check: RunRecord
    noise: dict[str, float]
    points: tuple[Point, ...]
    n_run: int
    n_cached: int

    def line_points(self, line: Line) -> list[Point]:
        return [p for p in self.points if p.line == line]


def _study_tasks(design: Design, scene: Scene, specs) -> list[Task]:
    return [dataclasses.replace(t, key=digest({"run": t.key, "study": design.study}))
            for t in plan([scene], list(specs))]


def run_line_study(design: Design, scene: Scene, store: Store, *, t_end: float | None = None,
                   lines: tuple[Line, ...] | None = None, workers: int | None = None,
                   progress: bool | None = None) -> LineStudy:
    """The reference and its check, then every point of every line; errors against the reference.

    Parameters
    ----------
    design : Design
    scene : Scene
    store : Store
    t_end : float, optional
        End time of every run [s] (default the design's).
    lines : tuple of Line, optional
        Default the design's lines.

    Raises
    ------
    RuntimeError
        If the reference or its check failed: nothing can be measured without them.
    """
    t_end = design.t_end if t_end is None else t_end
    lines = design.lines if lines is None else lines
    specs = [design.reference_spec(design.reference_rtol, t_end),
             design.reference_spec(design.check_rtol, t_end)]
    specs += [line.spec(v, t_end) for line in lines for v in line.values]
    sweep = run_sweep(_study_tasks(design, scene, specs), store, workers=workers,
                      progress=progress, worker=TimedWorker())
    reference, check, *records = sweep.records
    for rec in (reference, check):
        if not rec.ok:
            raise RuntimeError(f"{design.name} reference run {rec.label} {rec.settings} failed: "
                               f"{rec.message}; static: {rec.static_message}")
    noise = design.relative_errors(check.metrics, reference.metrics)
    points, k = [], 0
    for line in lines:
        for value in line.values:
            rec = records[k]
            k += 1
            errors = (design.relative_errors(rec.metrics, reference.metrics) if rec.ok
                      else dict.fromkeys(design.measures, math.nan))
            points.append(Point(line, value, rec, errors))
    return LineStudy(design, scene, t_end, reference, check, noise, tuple(points),
                     sweep.n_run, sweep.n_cached)


def cheapest_within_bar(result: LineStudy, line: Line) -> Point | None:
    """The line's point of least CPU time with every measure inside the engine bar, or None."""
    design, ref = result.design, result.reference.metrics
    good = [p for p in result.line_points(line)
            if p.record.ok and design.within_bar(p.errors, ref)]
    return min(good, key=lambda p: p.cpu_s) if good else None
