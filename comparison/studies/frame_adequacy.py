"""Where do the paper's bars suffice?  The bars (docs/model.md §5) against the frame with hinged
arms (§15), on the paper's grid and over the published range of hinges.

::

    from comparison.studies.frame_adequacy import FramePlan, grid_spike_rows, run_frame_study
    result = run_frame_study(FramePlan(formulations=("lumped", "span")), Store("out/store"))
    result.suffices["span"]     # per judged metric: where the bars are within the bar of the frame
    grid_spike_rows(result.points, "span")   # the frame's peak clamp force over the bars', per scene
    result.spike                # the quad's peak clamp force, frame over bars, per hinge (lumped)

Two parts, with the reference engine at its default method of each formulation and end time
(the lumped bars runs are ``reproduce``'s own, so a shared store serves them):

* **the grid**: every bundle at every ice thickness of the paper, bars and frame (the default
  hinge of §15: K_θ 1000 N m/rad, ψ_b = Δl_0/a = 4.77°), in each formulation of the plan: the
  lumped one (the default) and the span (§13, a frame at every spacer station, §15.4 of
  docs/model.md), whose frame runs take about a minute of CPU each (10 s runs; lumped, seconds);
* **the hinge sweep**: the triple and the quad at 30 mm, frame, over the published range of
  hinges (K_θ 1e2-1e4 N m/rad, block angle 3-10°), one hinge per run, the rest of §15 at
  default; lumped only (the 40 hinges in the span would cost most of an hour of CPU).

The bars *suffice* for a metric where they are within :data:`comparison.agreement.
ADEQUACY_TOLERANCES` of the frame (2° on a rotation, 5 % on a force): the same bar as the
adequacy study's lumped-against-span, judged per formulation (bars against frame of the same
formulation).  The clamp force is the largest pin force on a subconductor, in the span over
every station (the bars' is |Σ_j F_ij e_ij|, :mod:`comparison.span_bars_metrics` in the span,
the frame's the clamp's own force).  The paper's force claims 3a, 3b and 4 are judged on the
frame's runs as on the bars', per formulation (on ``max_spacer_force_N``, the clamp force in the
frame model; in the span the §8 rotation is the reporting station's, the force every station's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from comparison.agreement import ADEQUACY_TOLERANCES, Tolerances
from comparison.engines import ENGINES, MethodSpec
from comparison.formulations import formulation_of
from comparison.store import RunRecord, Store
from comparison.studies.record_point import RecordPoint
from comparison.studies.claims import Judgement, judge, metric_table
from comparison.studies.reproduction import PAPER_BUNDLES, PAPER_THICKNESSES_MM, paper_grid
from comparison.sweep import plan, run_sweep
from reference.scene import Scene, preset

HINGE_STIFFNESSES = (100.0, 300.0, 1000.0, 3000.0, 10000.0)
"""K_θ of the sweep [N m/rad]: the published range 1e2-1e4 (docs/model.md §15)."""
BLOCK_ANGLES_DEG = (3.0, 5.0, 7.0, 10.0)
"""ψ_b of the sweep [deg]: the published range 3-10°."""

JUDGED = (("max_rotation_deg", "rotation"), ("static_rotation_deg", "rotation"),
          ("max_clamp_force_N", "force"))
"""(metric, kind) the bars are judged on: a rotation within 2°, a force within 5 %."""

CLAIMS_JUDGED = ("3a", "3b", "4")
"""The paper's claims on the spacer force (docs/model.md §11), judged under both spacer models."""

FORMULATIONS = ("lumped", "span")
"""The formulations the grid runs in (``model.formulation``)."""


@dataclass(frozen=True)
class FramePlan:
    """What the study runs.

    Attributes
    ----------
    bundles, thicknesses_mm : tuple
        The grid (default the paper's: twin, triple, quad at 10-60 mm).
    sweep_bundles : tuple of str
        Bundles of the hinge sweep (the twin's hinges hardly turn: its rotation is a rigid turn
        of the whole spacer).
    sweep_ice_mm : float
        Ice of the hinge sweep [mm].
    hinge_stiffnesses : tuple of float
        K_θ [N m/rad].
    block_angles_deg : tuple of float
        ψ_b [deg].
    t_end : float or None
        End time [s]; None: the engine's default (60 s, reproduce's runs).
    formulations : tuple of str
        Formulations of the grid, of :data:`FORMULATIONS` (default the lumped one only: a span
        grid costs minutes of CPU per scene).
    span_segments : int or None
        Links per chain of the span runs (``span.segments``); None: the scene's default (20).
    """

    bundles: tuple[str, ...] = PAPER_BUNDLES
    thicknesses_mm: tuple[float, ...] = PAPER_THICKNESSES_MM
    sweep_bundles: tuple[str, ...] = ("triple", "quad")
    sweep_ice_mm: float = 30.0
    hinge_stiffnesses: tuple[float, ...] = HINGE_STIFFNESSES
    block_angles_deg: tuple[float, ...] = BLOCK_ANGLES_DEG
    t_end: float | None = None
    formulations: tuple[str, ...] = ("lumped",)
    span_segments: int | None = None


@dataclass(frozen=True)
class Point(RecordPoint):
    """One run: its part ("grid" or "hinge"), scene coordinates, hinge (NaN: default), record
    and formulation ("lumped" or "span"; the hinge sweep is lumped)."""

    part: str
    model: str                # "bars" or "frame"
    bundle: str
    ice_mm: float
    hinge_stiffness: float    # K_θ [N m/rad], NaN for the bars and the default hinge
    block_angle_deg: float    # ψ_b [deg], NaN likewise
    record: RunRecord
    formulation: str = "lumped"

    @property
    def reached_stop(self) -> bool:
        """Some arm turned past its block angle during the run (a frame run only).

        Not ``time_blocked_s > 0``: that counts only time past 1.01 ψ_b (docs/model.md §15),
        and a strike that just reaches the stop (K_θ 100 N m/rad, ψ_b 10°: 10.05°) is an impact
        all the same.
        """
        scene = self.record.scene
        block = scene.get("spacer.block_angle_deg")
        if block is None:  # §15's default: the clamp travels Δl_0 before the arm blocks
            block = math.degrees(scene["spacer.critical_elongation"] / scene["spacer.arm_length"])
        return self.metric("max_hinge_rotation_deg") > block


@dataclass(frozen=True)
class Sufficiency:
    """One judged metric: the scenes where the bars are within the bar of the frame."""

    metric: str
    within: tuple[tuple[str, float], ...]
    outside: tuple[tuple[str, float, float], ...]   # (bundle, ice mm, frame - bars or ratio - 1)
    largest: float                                   # the largest |difference| (deg, or relative)
    tolerance: float

    @property
    def total(self) -> int:
        return len(self.within) + len(self.outside)


@dataclass(frozen=True)
class SpikeRow:
    """The peak clamp force of one frame run against the bars' of its scene: a hinge of the
    sweep, or (:func:`grid_spike_rows`) a scene of the grid with the default hinge."""

    bundle: str
    hinge_stiffness: float
    block_angle_deg: float
    clamp_force_N: float
    bars_clamp_force_N: float
    max_hinge_rotation_deg: float
    reached_stop: bool
    max_rotation_deg: float
    ice_mm: float = math.nan      # the scene's ice [mm] (a grid row; the sweep's is the plan's)

    @property
    def ratio(self) -> float:
        return self.clamp_force_N / self.bars_clamp_force_N


@dataclass(frozen=True)
class FrameResult:
    """The study's runs and what they show, the grid's judgements per formulation."""

    plan: FramePlan
    points: tuple[Point, ...]
    suffices: dict[str, tuple[Sufficiency, ...]]           # formulation -> judged metrics
    spike: tuple[SpikeRow, ...]
    claims: dict[str, dict[str, dict[str, Judgement]]]     # formulation -> model -> claim
    n_run: int
    n_cached: int
    wall_time_s: float

    @property
    def failed(self) -> tuple[Point, ...]:
        return tuple(p for p in self.points if not p.ok)

    def grid_point(self, model: str, bundle: str, ice_mm: float,
                   formulation: str = "lumped") -> Point | None:
        """The grid run of a spacer model, scene and formulation, or None."""
        return next((p for p in self.points if p.part == "grid" and p.model == model
                     and p.bundle == bundle and p.ice_mm == ice_mm
                     and p.formulation == formulation), None)


def scene_of(bundle: str, ice_mm: float, model: str, hinge_stiffness: float = math.nan,
             block_angle_deg: float = math.nan, formulation: str = "lumped",
             span_segments: int | None = None) -> Scene:
    """The paper's scene of (bundle, ice) with the spacer model, the formulation (and in the
    span its links per chain, None: the default) and, if given, the hinge."""
    values = {"ice.thickness": ice_mm / 1000.0}
    if formulation == "span":
        values["model.formulation"] = "span"
        if span_segments is not None:
            values["span.segments"] = span_segments
    if model == "frame":
        values["spacer.model"] = "frame"
        if not math.isnan(hinge_stiffness):
            values["spacer.hinge_stiffness"] = hinge_stiffness
        if not math.isnan(block_angle_deg):
            values["spacer.block_angle_deg"] = block_angle_deg
    return preset(bundle).with_(values)


def coordinates(plan_: FramePlan) -> list[tuple]:
    """Every (part, formulation, model, bundle, ice mm, K_θ, ψ_b) of the plan (NaN: the default
    hinge): the grid in each formulation of the plan, then the hinge sweep (lumped)."""
    nan = math.nan
    grid = paper_grid(plan_.bundles, plan_.thicknesses_mm)
    out = [("grid", f, m, b, t, nan, nan) for f in plan_.formulations for b, t in grid
           for m in ("bars", "frame")]
    for b in plan_.sweep_bundles:
        out.append(("hinge", "lumped", "bars", b, plan_.sweep_ice_mm, nan, nan))
        out += [("hinge", "lumped", "frame", b, plan_.sweep_ice_mm, k, psi)
                for k in plan_.hinge_stiffnesses for psi in plan_.block_angles_deg]
    return out


def method_spec(plan_: FramePlan, scene: Scene) -> MethodSpec:
    """The reference engine's default method in the scene's formulation (lumped, lumped-frame,
    span or span-frame: asked per scene, as the shedding study learnt, not the engine's lumped
    default)."""
    settings = {} if plan_.t_end is None else {"t_end": plan_.t_end}
    return MethodSpec("reference", ENGINES["reference"].default_for(formulation_of(scene)),
                      settings)


def _grid(points: Sequence[Point], model: str, formulation: str) -> list[Point]:
    return [p for p in points if p.part == "grid" and p.model == model
            and p.formulation == formulation]


def sufficiency(points: Sequence[Point], key: str, kind: str,
                tolerances: Tolerances = ADEQUACY_TOLERANCES,
                formulation: str = "lumped") -> Sufficiency:
    """Where the bars' ``key`` is within the tolerance of the frame's, over the grid of one
    formulation."""
    tolerance = tolerances.rotation_deg if kind == "rotation" else tolerances.force_rel
    frames = {(p.bundle, p.ice_mm): p for p in _grid(points, "frame", formulation) if p.ok}
    within, outside, largest = [], [], 0.0
    for p in _grid(points, "bars", formulation):
        if not p.ok or (p.bundle, p.ice_mm) not in frames:
            continue
        bars, frame = p.metric(key), frames[(p.bundle, p.ice_mm)].metric(key)
        diff = frame - bars if kind == "rotation" else frame / bars - 1.0
        largest = max(largest, abs(diff))
        if abs(diff) <= tolerance:
            within.append((p.bundle, p.ice_mm))
        else:
            outside.append((p.bundle, p.ice_mm, diff))
    return Sufficiency(key, tuple(within), tuple(outside), largest, tolerance)


def spike_rows(points: Sequence[Point]) -> tuple[SpikeRow, ...]:
    """Every successful hinge-sweep run against the bars' run of its scene."""
    bars = {p.bundle: p for p in points if p.part == "hinge" and p.model == "bars" and p.ok}
    return tuple(
        SpikeRow(p.bundle, p.hinge_stiffness, p.block_angle_deg, p.metric("max_clamp_force_N"),
                 bars[p.bundle].metric("max_clamp_force_N"), p.metric("max_hinge_rotation_deg"),
                 p.reached_stop, p.metric("max_rotation_deg"))
        for p in points if p.part == "hinge" and p.model == "frame" and p.ok and p.bundle in bars)


def grid_spike_rows(points: Sequence[Point], formulation: str = "lumped") -> tuple[SpikeRow, ...]:
    """Every successful frame run of one formulation's grid against the bars' run of its scene."""
    bars = {(p.bundle, p.ice_mm): p for p in _grid(points, "bars", formulation) if p.ok}
    return tuple(
        SpikeRow(p.bundle, p.hinge_stiffness, p.block_angle_deg, p.metric("max_clamp_force_N"),
                 bars[(p.bundle, p.ice_mm)].metric("max_clamp_force_N"),
                 p.metric("max_hinge_rotation_deg"), p.reached_stop, p.metric("max_rotation_deg"),
                 p.ice_mm)
        for p in _grid(points, "frame", formulation) if p.ok and (p.bundle, p.ice_mm) in bars)


def spike_verdict(rows: Sequence[SpikeRow], bundle: str = "quad", counted: str = "hinges") -> str:
    """Does the bundle's impact spike survive a real hinge?  The sentence with its numbers
    (``counted``: what the rows are, "hinges" of the sweep or "thicknesses" of the grid, where
    a mixed answer depends on the ice).  A run keeps the spike where its peak clamp force is at
    least 1 − 5 % of the bars' (the study's force bar)."""
    mine = [r for r in rows if r.bundle == bundle]
    if not mine:
        return f"not evaluable: no frame run of the {bundle}"
    blocked = [r for r in mine if r.reached_stop]
    held = [r for r in mine if not r.reached_stop]

    def span(rs):
        low, high = f"{min(r.ratio for r in rs):.2f}", f"{max(r.ratio for r in rs):.2f}"
        return low if low == high else f"{low}-{high}"
    # The spike survives where the frame's peak is not below the bars' by more than the force
    # bar of the study (5 %): 0.99 times is the same peak, not a softened one.
    kept = 1.0 - ADEQUACY_TOLERANCES.force_rel
    parts = []
    if blocked:
        parts.append(f"where an arm reaches its stop ({len(blocked)} of {len(mine)} {counted}) the "
                     f"peak clamp force is {span(blocked)} times the bars'")
    if held:
        parts.append(f"where the hinge holds ({len(held)} of {len(mine)}) it is {span(held)} "
                     f"times")
    survives = ("survives" if all(r.ratio >= kept for r in mine) else
                "does not survive" if all(r.ratio < kept for r in mine) else
                "survives only where the arm blocks" if all(r.ratio >= kept for r in blocked)
                and all(r.ratio < kept for r in held) else
                "depends on the hinge" if counted == "hinges" else "depends on the ice")
    return f"{survives}: " + "; ".join(parts)


def _scene_key(scene: Scene) -> tuple:
    return (scene.bundle, tuple(sorted(scene.to_dict().items())))


def run_frame_study(plan_: FramePlan, store: Store, *, workers: int | None = None,
                    progress: bool | None = None) -> FrameResult:
    """Run (or read from the store) every point; judge the bars and the claims per formulation."""
    coords = coordinates(plan_)
    scenes = [scene_of(b, t, m, k, psi, f, plan_.span_segments)
              for _, f, m, b, t, k, psi in coords]
    # One task per distinct scene: the sweep's bars run at 30 mm is the lumped grid's own.  The
    # scene holds model.formulation, so a lumped and a span run never share a key (nor a
    # stored record: the store's key is the scene's and the method's).
    keys = [_scene_key(s) for s in scenes]
    first = {key: scene for key, scene in zip(keys, scenes)}
    tasks = [task for scene in first.values() for task in plan([scene], [method_spec(plan_, scene)])]
    sweep = run_sweep(tasks, store, workers=workers, progress=progress)
    by_key = dict(zip(first, sweep.records))
    points = tuple(Point(part, m, b, t, k, psi, by_key[key], f)
                   for (part, f, m, b, t, k, psi), key in zip(coords, keys))
    suffices = {f: tuple(sufficiency(points, key, kind, formulation=f) for key, kind in JUDGED)
                for f in plan_.formulations}
    claims = {f: {model: _claims(_grid(points, model, f)) for model in ("bars", "frame")}
              for f in plan_.formulations}
    return FrameResult(plan_, points, suffices, spike_rows(points), claims, sweep.n_run,
                       sweep.n_cached, sweep.wall_time_s)


def _claims(points: Sequence[Point]) -> dict[str, Judgement]:
    """Claims 3a, 3b and 4 on the grid runs of one spacer model and formulation (none where
    the runs do not share one method label)."""
    labels = {p.record.label for p in points}
    if len(labels) != 1:
        return {}
    judged = judge(metric_table([p.record for p in points], labels.pop()))
    return {c: judged[c] for c in CLAIMS_JUDGED if c in judged}
