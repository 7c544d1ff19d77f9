"""Speed against accuracy on the frame with hinged arms (docs/model.md §15): a constrained system.

::

    from comparison.studies.frame_work_precision import run_frame_work_precision
    result = run_frame_work_precision(scene, Store("out/store"))
    result.points          # error against CPU time, per method line and setting

The frame is where the two engines integrate different equations: the reference its minimal
coordinates (an ODE, n + 3 DOF) with scipy's integrators, the multibody engine rigid bodies on
revolute joints (an index-3 DAE) with Exudyn's implicit integrators, the only ones that take
joints.  Each *line* is one method swept over its accuracy parameter: the reference's adaptive
methods over rtol (atol = rtol × :data:`ATOL_PER_RTOL`), Exudyn's GeneralizedAlpha at several
spectral radii ρ∞ and TrapezoidalIndex2 (no numerical damping) over the step of the fine
phases (``fine_step``: the impact phase and while the arms strike or ring; the coarse step
stays at its default, 1 ms).

Errors are relative, against a converged reference (LSODA at :data:`REFERENCE_RTOL`), of the max
rotation, the static rotation and the peak clamp force, as the runs report them (the reference
refines its force peak on its dense output; Exudyn's is its largest sample, at most ~0.2 %
below the true peak of the ~1 kHz stop impact at a 2e-5 s step: (π f h)²/2).  The reference is
shown converged by a check run one decade looser; its difference is the noise floor of every
error.  Time is the worker's CPU time of the whole run (build, integration, static solve):
a loaded machine does not inflate it.  A failed point is kept with its reason.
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

T_END_S = 5.0
"""End time [s]: the max rotation comes within 2.5 s and the stop impacts in the first 2 s; the
static solve starts from the end state (it converges from a swinging one, docs/model.md §8)."""

REFERENCE_RTOL = 1e-10
CHECK_RTOL = 1e-9
ATOL_PER_RTOL = 1e-2
"""The converged reference (LSODA), its check one decade looser, and atol = rtol × this."""

MEASURES: dict[str, str] = {"max_rotation": "max_rotation_deg",
                            "static_rotation": "static_rotation_deg",
                            "peak_clamp_force": "max_clamp_force_N"}
"""Error measure -> the metric it is the relative error of."""

ENGINE_BAR = {"max_rotation": None, "static_rotation": None, "peak_clamp_force": 5e-3}
"""The engine bar per measure (docs: 0.05° on a rotation, 0.5 % on a force): a rotation's bar is
absolute, so it is turned into a relative one with the reference's value (:func:`within_bar`)."""
ROTATION_BAR_DEG = 0.05

STUDY = "frame-work-precision-v1"
"""Part of every point's store key: records measured this way are not served to other studies."""


@dataclass(frozen=True)
class Line:
    """One method and the setting it is swept over.

    Attributes
    ----------
    engine, method : str
    parameter : str
        "rtol" or "fine_step" [s].
    values : tuple of float
        Loosest first.
    options : dict
        Exudyn timeIntegration options of every point (the spectral radius).
    timeout : float or None
        Wall-clock limit per run [s] (None: none).
    """

    engine: str
    method: str
    parameter: str
    values: tuple[float, ...]
    options: Mapping[str, Any] = field(default_factory=dict)
    timeout: float | None = None

    @property
    def label(self) -> str:
        rho = self.options.get("generalizedAlpha.spectralRadius")
        return f"{self.engine}:{self.method}" + ("" if rho is None else f" ρ∞={rho:g}")

    def spec(self, value: float, t_end: float) -> MethodSpec:
        """The run of one point."""
        settings: dict[str, Any] = {"t_end": t_end}
        if self.parameter == "rtol":
            settings.update(rtol=value, atol=value * ATOL_PER_RTOL)
        else:
            settings[self.parameter] = value
        if self.options:
            settings["options"] = dict(self.options)
        if self.timeout is not None:
            settings["timeout"] = self.timeout
        return MethodSpec(self.engine, self.method, settings)


_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
_FINE_STEPS = (2e-4, 1e-4, 5e-5, 2e-5, 1e-5)

LINES: tuple[Line, ...] = (
    Line("reference", "LSODA", "rtol", _RTOLS),
    Line("reference", "Radau", "rtol", _RTOLS[:4]),
    Line("reference", "BDF", "rtol", _RTOLS[:4]),
    Line("reference", "DOP853", "rtol", _RTOLS),
    *(Line("multibody", "GeneralizedAlpha", "fine_step", _FINE_STEPS,
           {"generalizedAlpha.spectralRadius": rho}) for rho in (0.6, 0.9, 1.0)),
    Line("multibody", "TrapezoidalIndex2", "fine_step", _FINE_STEPS),
)
"""Every line of the study (GeneralizedAlpha's default ρ∞ is 0.9)."""


def quick_lines() -> tuple[Line, ...]:
    """Two points of one line per engine: the study's plumbing, for tests."""
    return (Line("reference", "LSODA", "rtol", (1e-4, 1e-6)),
            Line("multibody", "GeneralizedAlpha", "fine_step", (1e-4, 5e-5),
                 {"generalizedAlpha.spectralRadius": 0.9}))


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
class FrameWorkPrecision:
    """A finished study: the reference, its check and noise floor, every point."""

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


def relative_errors(metrics: Mapping[str, Any], reference: Mapping[str, Any]) -> dict[str, float]:
    """|value − reference| / |reference| of every measure (NaN where a value is missing)."""
    out = {}
    for measure, key in MEASURES.items():
        value, ref = metrics.get(key), reference.get(key)
        ok = value is not None and ref is not None and math.isfinite(value) and ref != 0
        out[measure] = abs(value - ref) / abs(ref) if ok else math.nan
    return out


def within_bar(errors: Mapping[str, float], reference: Mapping[str, Any]) -> bool:
    """Every measure inside the engine bar: 0.05° on the rotations, 0.5 % on the force."""
    for measure, key in MEASURES.items():
        bar = ENGINE_BAR[measure]
        if bar is None:
            bar = ROTATION_BAR_DEG / abs(float(reference[key]))
        if not errors[measure] <= bar:
            return False
    return True


def _study_tasks(scene: Scene, specs) -> list[Task]:
    return [dataclasses.replace(t, key=digest({"run": t.key, "study": STUDY}))
            for t in plan([scene], list(specs))]


def run_frame_work_precision(scene: Scene, store: Store, *, t_end: float = T_END_S,
                             lines: tuple[Line, ...] = LINES, workers: int | None = None,
                             progress: bool | None = None) -> FrameWorkPrecision:
    """The reference and its check, then every point of every line; errors against the reference.

    Raises
    ------
    RuntimeError
        If the reference or its check failed: nothing can be measured without them.
    """
    def reference_spec(rtol: float) -> MethodSpec:
        return MethodSpec("reference", "LSODA", {"rtol": rtol, "atol": rtol * ATOL_PER_RTOL,
                                                 "t_end": t_end})
    specs = [reference_spec(REFERENCE_RTOL), reference_spec(CHECK_RTOL)]
    specs += [line.spec(v, t_end) for line in lines for v in line.values]
    sweep = run_sweep(_study_tasks(scene, specs), store, workers=workers, progress=progress,
                      worker=TimedWorker())
    reference, check, *records = sweep.records
    for rec in (reference, check):
        if not rec.ok:
            raise RuntimeError(f"frame reference run {rec.label} {rec.settings} failed: "
                               f"{rec.message}; static: {rec.static_message}")
    noise = relative_errors(check.metrics, reference.metrics)
    points, k = [], 0
    for line in lines:
        for value in line.values:
            rec = records[k]
            k += 1
            errors = (relative_errors(rec.metrics, reference.metrics) if rec.ok
                      else dict.fromkeys(MEASURES, math.nan))
            points.append(Point(line, value, rec, errors))
    return FrameWorkPrecision(scene, t_end, reference, check, noise, tuple(points),
                              sweep.n_run, sweep.n_cached)


def cheapest_within_bar(result: FrameWorkPrecision, line: Line) -> Point | None:
    """The line's point of least CPU time with every measure inside the engine bar, or None."""
    good = [p for p in result.line_points(line)
            if p.record.ok and within_bar(p.errors, result.reference.metrics)]
    return min(good, key=lambda p: p.cpu_s) if good else None
