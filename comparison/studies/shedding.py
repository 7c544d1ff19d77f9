"""The shedding study: jump height against the sag difference, the wave's speed and start, and the
supports (docs/model.md §16).

::

    from comparison.studies.shedding import SheddingPlan, run_shedding
    result = run_shedding(SheddingPlan(), Store("out/store"))
    result.verdicts          # each published trend judged per support, with its numbers

Two supports: ``fixed`` (the one span of §13 between fixed supports) and ``section`` (a 3-span
section on 3 m strings, shedding in the middle span).  Two parts, all on the span formulation
with the reference engine at its default method (stored, resumable, any executor: the runs go
through :func:`comparison.sweep.run_sweep`):

* **Δf**: the single conductor, instant shedding, at every ice thickness: jump at mid-span against
  the sag difference, a least-squares line (slope, intercept, R², largest residual);
* **the wave**: every bundle at one ice thickness, instant and propagating at every speed, from
  mid-span (start 0.5) and from one end (start 0): the jump at mid-span, max rotation, peak
  spacer force and support tension.

The published trends, judged per support (:func:`judge`): the jump grows about linearly with Δf
(R² >= 0.99); a propagating shed jumps less than an instant one, falling with slower propagation
to about half (every speed below instant, the slowest at most 0.6 of it); shedding from mid-span
outward is the worst propagating case (its jump at least the end start's at every speed).
A few points are run on the multibody engine too (:attr:`SheddingPlan.cross_check`) and their
jumps compared with the reference's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from comparison.engines import ENGINES, MethodSpec
from comparison.store import RunRecord, Store
from comparison.studies.record_point import RecordPoint
from comparison.sweep import plan, run_sweep
from reference.scene import Scene

SUPPORTS = {
    "fixed": {},
    "section": {"section.spans": 3, "section.insulator_length": 3.0},
}
"""Support name -> scene keys (docs/model.md §16)."""

INSTANT = math.inf
"""The speed that labels an instant shed in the study's tables."""


@dataclass(frozen=True)
class SheddingPlan:
    """What the study runs.

    Attributes
    ----------
    thicknesses_mm : tuple of float
        Ice of the Δf part (single conductor, instant) [mm].
    bundles : tuple of str
        Bundles of the wave part.
    wave_ice_mm : float
        Ice of the wave part [mm].
    speeds : tuple of float
        Propagation speeds [m/s] (instant is always run).
    starts : tuple of float
        ``shedding.start`` values (0.5 mid-span, 0 one end).
    supports : tuple of str
        Keys of :data:`SUPPORTS`.
    segments : int
        Links per span N.
    t_end : float
        End time of every run [s].
    cross_check : tuple of (str, str, float)
        (support, bundle, speed) points also run on the multibody engine (start mid-span, at
        ``wave_ice_mm``; speed ``inf`` is instant; a speed not in ``speeds`` is taken as the
        nearest planned one, so the reference run to compare with is part of the study).
    """

    thicknesses_mm: tuple[float, ...] = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
    bundles: tuple[str, ...] = ("single", "twin", "quad")
    wave_ice_mm: float = 30.0
    speeds: tuple[float, ...] = (10.0, 20.0, 50.0, 100.0, 200.0, 500.0)
    starts: tuple[float, ...] = (0.5, 0.0)
    supports: tuple[str, ...] = ("fixed", "section")
    segments: int = 20
    t_end: float = 20.0
    cross_check: tuple[tuple[str, str, float], ...] = (("fixed", "single", 50.0),
                                                       ("section", "quad", 50.0))


@dataclass(frozen=True)
class Point(RecordPoint):
    """One run of the study: its coordinates and the metrics it reports."""

    part: str          # "delta-f" or "wave"
    support: str
    bundle: str
    ice_mm: float
    speed: float       # INSTANT for an instant shed [m/s]
    start: float
    record: RunRecord


def scene_of(plan_: SheddingPlan, support: str, bundle: str, ice_mm: float, speed: float,
             start: float) -> Scene:
    """The scene of one point."""
    values = {"model.formulation": "span", "span.segments": plan_.segments,
              "ice.thickness": ice_mm / 1000.0, **SUPPORTS[support]}
    if math.isfinite(speed):
        values.update({"shedding.mode": "propagating", "shedding.speed": speed,
                       "shedding.start": start})
    return Scene(bundle, values)


def points_of(plan_: SheddingPlan) -> list[tuple]:
    """Every (part, support, bundle, ice, speed, start) of the plan, each once per part."""
    out = [("delta-f", s, "single", b, INSTANT, 0.5)
           for s in plan_.supports for b in plan_.thicknesses_mm]
    for s in plan_.supports:
        for bundle in plan_.bundles:
            out.append(("wave", s, bundle, plan_.wave_ice_mm, INSTANT, 0.5))
            out += [("wave", s, bundle, plan_.wave_ice_mm, v, start)
                    for start in plan_.starts for v in plan_.speeds]
    return out


def default_spec(plan_: SheddingPlan, engine: str = "reference") -> MethodSpec:
    """The engine's default method in the span formulation, with the plan's end time.

    The span's, not the engine's lumped default: for the reference that is Radau on the sparse
    analytic Jacobian, not LSODA on a dense finite-difference one (twin, 3-span section, 50 m/s,
    20 s: 9.7 s CPU against 178 s, the metrics equal to 5e-8).
    """
    return MethodSpec(engine, ENGINES[engine].default_for("span"), {"t_end": plan_.t_end})


@dataclass(frozen=True)
class Fit:
    """Least-squares line jump = slope Δf + intercept of one support."""

    support: str
    slope: float
    intercept: float
    r2: float
    max_residual_m: float
    sag_m: tuple[float, ...]
    jump_m: tuple[float, ...]


@dataclass(frozen=True)
class Verdict:
    """One published trend under one support."""

    trend: str
    support: str
    verdict: str       # "holds", "partly", "fails" or "not evaluable"
    numbers: str


@dataclass(frozen=True)
class SheddingResult:
    """The study's runs and what they show."""

    plan: SheddingPlan
    points: tuple[Point, ...]
    fits: tuple[Fit, ...]
    verdicts: tuple[Verdict, ...]
    cross_checks: tuple[tuple[str, str, float, float, float], ...]
    n_run: int
    n_cached: int
    wall_time_s: float
    overstatement: dict = field(default_factory=dict)

    @property
    def failed(self) -> tuple[Point, ...]:
        return tuple(p for p in self.points if not p.ok)

    def wave(self, support: str, bundle: str, start: float) -> list[Point]:
        """The wave points of one support, bundle and start, by falling speed (instant first)."""
        rows = [p for p in self.points if p.part == "wave" and p.support == support
                and p.bundle == bundle and (p.start == start or math.isinf(p.speed))]
        return sorted(rows, key=lambda p: -p.speed)


def fit_line(support: str, points: Sequence[Point]) -> Fit:
    """The least-squares line of jump at mid-span against Δf over the successful points."""
    good = [p for p in points if p.ok]
    sag = np.array([p.metric("sag_difference_m") for p in good])
    jump = np.array([p.metric("jump_at_reporting_station_m") for p in good])
    if len(good) < 2:
        return Fit(support, math.nan, math.nan, math.nan, math.nan, tuple(sag), tuple(jump))
    slope, intercept = np.polyfit(sag, jump, 1)
    residual = jump - (slope * sag + intercept)
    total = np.sum((jump - jump.mean()) ** 2)
    r2 = 1.0 - float(np.sum(residual**2) / total) if total > 0 else math.nan
    return Fit(support, float(slope), float(intercept), r2, float(np.max(np.abs(residual))),
               tuple(float(s) for s in sag), tuple(float(j) for j in jump))


def _wave_runs(points: Sequence[Point], support: str, bundle: str) -> dict[tuple, Point]:
    """The successful wave-part runs of one support and bundle by (speed [m/s], start)."""
    return {(p.speed, p.start): p for p in points if p.part == "wave" and p.ok
            and p.support == support and p.bundle == bundle}


def judge(result_points: Sequence[Point], fits: Sequence[Fit],
          plan_: SheddingPlan) -> tuple[Verdict, ...]:
    """Each published trend per support, with the numbers that decide it (module docstring)."""
    verdicts = []
    for fit in fits:
        verdict = ("not evaluable" if math.isnan(fit.r2) else
                   "holds" if fit.r2 >= 0.99 else "partly" if fit.r2 >= 0.95 else "fails")
        verdicts.append(Verdict("jump linear in Δf", fit.support, verdict,
                                f"slope {fit.slope:.3f}, R² {fit.r2:.4f}, largest residual "
                                f"{fit.max_residual_m:.3f} m"))
    for support in plan_.supports:
        ratios, worst = [], []
        for bundle in plan_.bundles:
            by = _wave_runs(result_points, support, bundle)
            instant = by.get((INSTANT, 0.5))
            if instant is None:
                continue
            base = instant.metric("jump_at_reporting_station_m")
            for v in plan_.speeds:
                mid, end = by.get((v, 0.5)), by.get((v, 0.0))
                if mid is not None:
                    ratios.append((bundle, v, mid.metric("jump_at_reporting_station_m") / base))
                if mid is not None and end is not None:
                    worst.append((bundle, v, mid.metric("jump_at_reporting_station_m")
                                  - end.metric("jump_at_reporting_station_m")))
        verdicts.append(_wave_verdict(support, ratios, plan_))
        verdicts.append(_start_verdict(support, worst))
    return tuple(verdicts)


def _wave_verdict(support: str, ratios, plan_: SheddingPlan) -> Verdict:
    trend = "propagating jumps less, to ~half when slow"
    if not ratios:
        return Verdict(trend, support, "not evaluable", "no propagating run")
    below = sum(r < 1.0 for _, _, r in ratios)
    slowest = min(plan_.speeds)
    slow = [r for _, v, r in ratios if v == slowest]
    numbers = (f"jump / instant {min(r for *_, r in ratios):.2f}-{max(r for *_, r in ratios):.2f}"
               f" ({below} of {len(ratios)} below 1); at {slowest:g} m/s "
               + ", ".join(f"{b} {r:.2f}" for b, v, r in ratios if v == slowest))
    if below == len(ratios) and slow and max(slow) <= 0.6:
        verdict = "holds"
    elif below:
        verdict = "partly"
    else:
        verdict = "fails"
    return Verdict(trend, support, verdict, numbers)


def _start_verdict(support: str, worst) -> Verdict:
    trend = "mid-span start is the worst propagating case"
    if not worst:
        return Verdict(trend, support, "not evaluable", "no pair of starts")
    ahead = sum(d >= 0.0 for *_, d in worst)
    numbers = (f"jump(mid) − jump(end) {min(d for *_, d in worst):+.3f} to "
               f"{max(d for *_, d in worst):+.3f} m ({ahead} of {len(worst)} >= 0)")
    verdict = "holds" if ahead == len(worst) else "partly" if ahead else "fails"
    return Verdict(trend, support, verdict, numbers)


def instant_overstatement(points: Sequence[Point], plan_: SheddingPlan) -> dict:
    """(support, bundle) -> metric -> (instant / the propagating run at the slowest and fastest
    speed from mid-span): how far instant shedding, and so the lumped model, over- (> 1) or
    understates (< 1) the jump, the rotation, the force and the support tension."""
    keys = ("jump_at_reporting_station_m", "max_rotation_deg", "max_spacer_force_N",
            "max_support_tension_N")
    out = {}
    for support in plan_.supports:
        for bundle in plan_.bundles:
            by = _wave_runs(points, support, bundle)
            instant = by.get((INSTANT, 0.5))
            if instant is None:
                continue
            row = {}
            for key in keys:
                ratio = [instant.metric(key) / by[(v, 0.5)].metric(key)
                         for v in (min(plan_.speeds), max(plan_.speeds)) if (v, 0.5) in by]
                row[key] = tuple(ratio)
            out[(support, bundle)] = row
    return out


def _planned_speed(plan_: SheddingPlan, speed: float) -> float:
    """The plan's speed nearest (in ratio) to a cross-check's, so that the multibody point has
    its reference twin among the planned runs; instant stays instant."""
    if math.isinf(speed) or not plan_.speeds:
        return INSTANT
    return min(plan_.speeds, key=lambda v: abs(math.log(v / speed)))


def run_shedding(plan_: SheddingPlan, store: Store, *, workers: int | None = None,
                 progress: bool | None = None) -> SheddingResult:
    """Run (or read from the store) every point and the cross-checks; fit and judge."""
    coords = points_of(plan_)
    spec = default_spec(plan_)
    scenes = [scene_of(plan_, s, b, ice, v, start) for _, s, b, ice, v, start in coords]
    checks = [(s, b, _planned_speed(plan_, v)) for s, b, v in plan_.cross_check
              if s in plan_.supports and b in plan_.bundles]
    check_scenes = [scene_of(plan_, s, b, plan_.wave_ice_mm, v, 0.5) for s, b, v in checks]
    tasks = plan(scenes, [spec]) + plan(check_scenes, [default_spec(plan_, "multibody")])
    sweep = run_sweep(tasks, store, workers=workers, progress=progress)
    records = sweep.records
    points = tuple(Point(part, s, b, ice, v, start, r)
                   for (part, s, b, ice, v, start), r in zip(coords, records))
    by_scene = {tuple(sorted(p.record.scene.items(), key=lambda kv: kv[0])): p for p in points}
    cross = []
    for (s, b, v), r in zip(checks, records[len(coords):]):
        twin = by_scene.get(tuple(sorted(r.scene.items(), key=lambda kv: kv[0])))
        ref = twin.metric("jump_at_reporting_station_m") if twin else math.nan
        mb = float(r.metrics.get("jump_at_reporting_station_m") or math.nan)
        cross.append((s, b, v, ref, mb))
    fits = tuple(fit_line(s, [p for p in points if p.part == "delta-f" and p.support == s])
                 for s in plan_.supports)
    return SheddingResult(plan_, points, fits, judge(points, fits, plan_), tuple(cross),
                          sweep.n_run, sweep.n_cached, sweep.wall_time_s,
                          instant_overstatement(points, plan_))
