"""Where does the lumped model hold?  The paper's sweep in the lumped and in the span model.

Every scene of the paper's grid (docs/model.md §11: twin, triple, quad at 10-60 mm) runs in

* the lumped formulation (§2-§7), reference engine, its default method (LSODA, 60 s: the
  very runs of ``reproduce``, so a shared store serves them), and
* the span formulation (§13) in four *variants*: one mid-span spacer or three (0.25, 0.5,
  0.75 L), each with both damping readings (``model.span_damping``), at N = 20 links, reference
  engine at its span default (Radau), to :data:`SPAN_T_END_S`;
* the span variants again at N = 40 on the scenes of :data:`CHECK_THICKNESS_MM`: the
  discretisation error |N20 - N40| printed beside every span value there.

One engine per formulation: the study asks what the lumping costs, not whether the codes agree
(``compare`` and the span tests cross-check the Exudyn span chain against this engine to
~1e-5).  Runs go through :func:`comparison.sweep.run_sweep`: same store, resume, process pool
and ``--scheduler`` as every other sweep.  Each span variant is judged against the lumped run
of its scene by :func:`comparison.formulation_agreement.compare_formulations` with
:data:`comparison.agreement.ADEQUACY_TOLERANCES`; :func:`findings` turns the verdicts into
sentences, :mod:`comparison.output.adequacy_report` lays them out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from comparison.agreement import ADEQUACY_TOLERANCES, Tolerances
from comparison.bounds import check_output_size, check_t_end, named
from comparison.engines import ENGINES, MethodSpec
from comparison.formulation_agreement import FormulationPair, compare_formulations
from comparison.store import RunRecord, Store
from comparison.sweep import SweepResult, plan, run_sweep
from comparison.line_statics import line_statics
from comparison.studies.reproduction import PAPER_BUNDLES, PAPER_THICKNESSES_MM, paper_grid
from comparison.errors import ArgumentError
from reference.common import check_positive, short_repr
from reference.conductors import line_label
from reference.sampling import IMPACT_PEAK_END_S
from reference.scene import Scene, preset

SPAN_T_END_S = 20.0
"""End time of the span runs [s], where the static solve starts.  The max rotation comes at
0.5-2.5 s; by 20 s the swing has decayed so far that the static solve from there and from 40 s
give the same equilibrium (static rotation within 1e-6 deg on quad 30 mm, twin 60 mm and triple
60 mm with three spacers: README, span section)."""

SEGMENTS = 20
CHECK_SEGMENTS = 40
CHECK_THICKNESS_MM = (30.0,)
"""N of the study, and the N and ice thicknesses [mm] of the discretisation check."""

LAYOUTS = {"1 spacer": (0.5,), "3 spacers": (0.25, 0.5, 0.75)}
"""Spacer stations (fractions of L) of the span variants."""
DAMPINGS = ("lumped-equivalent", "modal")
"""``model.span_damping`` readings (docs/model.md §13)."""

JUDGED = ("max_rotation_deg", "static_rotation_deg", "max_spacer_force_N",
          "static_max_spacer_force_N")
"""The metrics the adequacy tolerance judges (the comparable ones with a tolerance)."""


@dataclass(frozen=True)
class Variant:
    """One model of the study: the lumped one or a span layout with a damping reading."""

    name: str
    formulation: str
    positions: tuple[float, ...] = ()
    damping: str = ""

    def scene(self, bundle: str, ice_mm: float, segments: int, base: Scene | None = None) -> Scene:
        """The variant's scene of (bundle, ice thickness) at ``segments`` links.

        ``base`` is the line (a scenario with its ``--set`` changes; default the bundle's
        preset, the paper's line); a bundle other than its own takes that bundle's bottom
        subconductor as the shedding one (:meth:`reference.scene.Scene.with_`).
        """
        if base is None:
            scene = preset(bundle)
        else:
            scene = base if base.bundle == bundle else base.with_(bundle=bundle)
        scene = scene.with_({"ice.thickness": ice_mm / 1000.0})
        if self.formulation == "lumped":
            return scene.with_({"model.formulation": "lumped"})
        return scene.with_({"model.formulation": "span", "span.segments": segments,
                            "spacer.positions": self.positions, "model.span_damping": self.damping})


LUMPED = Variant("lumped", "lumped")
VARIANTS = (LUMPED,) + tuple(Variant(f"span, {layout}, {damping}", "span", positions, damping)
                             for layout, positions in LAYOUTS.items() for damping in DAMPINGS)
"""Every model of the study; the first span one (one spacer, lumped-equivalent damping)
isolates the lumping itself."""


# ----------------------------------------------------------------------------- coverage

@dataclass(frozen=True)
class Coverage:
    """What a set of the study's scenes spans: the range its findings can speak for.

    Attributes
    ----------
    lines : tuple of str
        The lines (:func:`reference.conductors.line_label`: conductor and span).
    bundles : tuple of str
    ranges : dict
        Quantity in words -> (lowest, highest) over the scenes: ice thickness [mm], span
        length [m], Delta f [m], bare tension [% RTS].
    """

    lines: tuple[str, ...]
    bundles: tuple[str, ...]
    ranges: dict

    def describe(self) -> str:
        """``"Bersfort (...), span 200 m; twin, triple, quad; ice thickness 10-60 mm, ..."``."""
        parts = [f"{name} {_range(name, lo, hi)}" for name, (lo, hi) in self.ranges.items()]
        return f"{'; '.join(self.lines)}; {', '.join(self.bundles)}; " + ", ".join(parts)

    def beyond(self, other: "Coverage") -> list[str]:
        """Where the scenes of ``other`` reach beyond this coverage: one phrase per quantity,
        ``"Δf 1.05-3.69 m (covered 0.23-2.00 m)"``, then the bundles and lines it lacks."""
        out = []
        for name, (lo, hi) in other.ranges.items():
            a, b = self.ranges[name]
            if lo < a * 0.995 or hi > b * 1.005:
                out.append(f"{name} {_range(name, lo, hi)} (covered {_range(name, a, b)})")
        extra = [b for b in other.bundles if b not in self.bundles]
        if extra:
            out.append(f"bundle {', '.join(extra)} (covered {', '.join(self.bundles)})")
        lines = [line for line in other.lines if line not in self.lines]
        if lines:
            out.append(f"line {'; '.join(lines)} (covered {'; '.join(self.lines)})")
        return out

    def outside(self, scene: Scene) -> list[str]:
        """Where ``scene`` lies outside: one phrase per quantity, ``"Δf 3.00 m (covered
        0.23-2.06 m)"``; the bundle and the conductor when the study had neither."""
        out = []
        for name, value in _quantities(scene).items():
            lo, hi = self.ranges[name]
            # 0.5 % slack: a scene of the study's own grid must never lie "outside" it.
            if not lo * 0.995 <= value <= hi * 1.005:
                out.append(f"{name} {_number(name, value)} (covered {_range(name, lo, hi)})")
        if scene.bundle not in self.bundles:
            out.append(f"bundle {scene.bundle} (covered {', '.join(self.bundles)})")
        conductor = line_label(scene).rsplit(", span", 1)[0]
        if not any(line.startswith(conductor + ", span") for line in self.lines):
            out.append(f"conductor {conductor} (covered {'; '.join(self.lines)})")
        return out


def _quantities(scene: Scene) -> dict[str, float]:
    statics = line_statics(scene)
    return {"ice thickness": 1000.0 * scene["ice.thickness"],
            "span length": float(scene["span.length"]),
            "Δf": statics["sag_difference_m"],
            "bare tension": statics["bare_tension_rts_percent"]}


_FORMATS = {"ice thickness": ("{:.0f}", " mm"), "span length": ("{:.0f}", " m"),
            "Δf": ("{:.2f}", " m"), "bare tension": ("{:.1f}", " % RTS")}


def _number(name: str, value: float, unit: bool = True) -> str:
    fmt, suffix = _FORMATS[name]
    return fmt.format(value) + (suffix if unit else "")


def _range(name: str, lo: float, hi: float) -> str:
    a, b = _number(name, lo, unit=False), _number(name, hi)
    return b if _number(name, lo) == b else f"{a}-{b}"


def coverage(scenes: Sequence[Scene]) -> Coverage:
    """The :class:`Coverage` of the scenes (each lumped for its statics: milliseconds)."""
    values = [_quantities(s) for s in scenes]
    ranges = {name: (min(v[name] for v in values), max(v[name] for v in values))
              for name in values[0]}
    return Coverage(tuple(dict.fromkeys(line_label(s) for s in scenes)),
                    tuple(dict.fromkeys(s.bundle for s in scenes)), ranges)


def paper_coverage() -> Coverage:
    """The coverage of the study's default grid: the paper's line, its 18 scenes."""
    return coverage([LUMPED.scene(b, t, 0) for b, t in paper_grid(PAPER_BUNDLES,
                                                                    PAPER_THICKNESSES_MM)])


def spec_for(variant: Variant, t_end: float | None) -> MethodSpec:
    """The reference engine at its default method in the variant's formulation."""
    settings = {} if t_end is None else {"t_end": t_end}
    return MethodSpec("reference", ENGINES["reference"].default_for(variant.formulation), settings)


@dataclass(frozen=True)
class Adequacy:
    """A finished adequacy study.

    Attributes
    ----------
    grid : tuple of (str, float)
        (bundle, ice mm), bundle-major.
    segments, check_segments : int
    check_thicknesses : tuple of float
    runs : dict
        (variant name, bundle, ice mm, N) -> RunRecord (N = 0 for the lumped runs).
    pairs : dict
        (variant name, bundle, ice mm) -> FormulationPair of the N = ``segments`` span run
        against the lumped run (both successful).
    sweep : SweepResult
    tolerances : Tolerances
    """

    grid: tuple[tuple[str, float], ...]
    segments: int
    check_segments: int
    check_thicknesses: tuple[float, ...]
    runs: dict
    pairs: dict
    sweep: SweepResult
    tolerances: Tolerances
    base: Scene | None = None

    def coverage(self) -> Coverage:
        """What this study's scenes span (its lumped scenes: the line, bundles, ranges)."""
        return coverage([LUMPED.scene(b, t, 0, self.base) for b, t in self.grid])

    def record(self, variant: str, bundle: str, ice_mm: float, check: bool = False):
        """The run of a variant and scene (the N check if ``check``), or None."""
        n = 0 if variant == LUMPED.name else (self.check_segments if check else self.segments)
        return self.runs.get((variant, bundle, float(ice_mm), n))

    def value(self, variant: str, bundle: str, ice_mm: float, key: str,
              check: bool = False) -> float:
        """A metric of a successful run, NaN if there is none."""
        r = self.record(variant, bundle, ice_mm, check)
        return float(r.metrics[key]) if r is not None and r.status == "success" else math.nan

    def discretisation_error(self, variant: str, bundle: str, ice_mm: float, key: str) -> float:
        """|N - N_check| of a span metric (NaN without the check run)."""
        return abs(self.value(variant, bundle, ice_mm, key)
                   - self.value(variant, bundle, ice_mm, key, check=True))

    def records_of(self, variant: str) -> list[RunRecord]:
        """The variant's runs at the study's N, in grid order."""
        return [r for b, t in self.grid if (r := self.record(variant, b, t)) is not None]


def check_arguments(*, segments: Any, check_segments: Any, span_t_end: Any,
                    lumped_t_end: Any = None, timeout: Any = None) -> None:
    """Raise ArgumentError (a ValueError) for an argument of :func:`run_adequacy` that breaks
    its rule: the same check, and text, for the library caller and the ``adequacy`` command.

    ``segments`` and ``check_segments`` must be multiples of 4 (the three-spacer layout puts
    spacers at 0.25, 0.5 and 0.75 L, each on a node), the end times [s] in the run bounds
    (:data:`comparison.bounds.T_END_RANGE_S`), ``timeout`` [s] a finite number > 0.
    """
    for name, n in (("segments", segments), ("check_segments", check_segments)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 4 or n % 4:
            raise ArgumentError(f"{named(name)} = {short_repr(n)}: must be a multiple of 4 "
                                "(>= 4): the three-spacer layout puts spacers at 0.25, 0.5 and "
                                "0.75 L, each on a node")
    check_t_end(span_t_end, name="span_t_end")
    if lumped_t_end is not None:
        check_t_end(lumped_t_end, name="lumped_t_end")
    if timeout is not None:
        check_positive(named("timeout"), timeout, error=ArgumentError)


def run_adequacy(bundles: Sequence[str] = PAPER_BUNDLES,
                 thicknesses_mm: Sequence[float] = PAPER_THICKNESSES_MM, *, store: Store,
                 segments: int = SEGMENTS, check_segments: int = CHECK_SEGMENTS,
                 check_thicknesses_mm: Sequence[float] = CHECK_THICKNESS_MM,
                 span_t_end: float = SPAN_T_END_S, lumped_t_end: float | None = None,
                 timeout: float | None = None, workers: int | None = None,
                 progress: bool | None = None,
                 tolerances: Tolerances = ADEQUACY_TOLERANCES,
                 base: Scene | None = None) -> Adequacy:
    """Run every variant on the grid (and the N check), judge each span variant against lumped.

    Parameters
    ----------
    bundles, thicknesses_mm : sequence
        The grid (default the paper's).
    store : Store
    segments, check_segments : int
        Links per chain of the study and of the check (even; multiples of 4 for 3 spacers).
    check_thicknesses_mm : sequence of float
        Ice thicknesses [mm] of the N check (those in the grid are run).
    span_t_end : float
        End time of the span runs [s].
    lumped_t_end : float, optional
        End time of the lumped runs [s] (default: the engine's, 60 s).
    timeout : float, optional
        Wall-clock limit per run [s].
    base : Scene, optional
        The line to study (a scenario file's scene); default the paper's (the bundle presets).
    """
    check_arguments(segments=segments, check_segments=check_segments, span_t_end=span_t_end,
                    lumped_t_end=lumped_t_end, timeout=timeout)
    grid = tuple(paper_grid(bundles, thicknesses_mm))
    checks = tuple(float(t) for t in check_thicknesses_mm if float(t) in {t for _, t in grid})
    extra = {} if timeout is None else {"timeout": timeout}
    jobs, tasks = [], []
    for variant in VARIANTS:
        t_end = lumped_t_end if variant is LUMPED else span_t_end
        spec = spec_for(variant, t_end)
        spec = MethodSpec(spec.engine, spec.method, {**spec.settings, **extra})
        sizes = [0] if variant is LUMPED else [segments, check_segments]
        for b, t in grid:
            for n in sizes:
                if n == check_segments and t not in checks:
                    continue
                scene = variant.scene(b, t, n, base)
                # Named by this study's own argument (run_sweep would say t_end).
                check_output_size([scene], [spec], "lumped_t_end" if n == 0 else "span_t_end")
                jobs.append((variant.name, b, t, n))
                tasks += plan([scene], [spec])
    sweep = run_sweep(tasks, store, workers=workers, progress=progress)
    runs = dict(zip(jobs, sweep.records))
    pairs = {}
    for variant in VARIANTS[1:]:
        for b, t in grid:
            lumped, other = runs[(LUMPED.name, b, t, 0)], runs[(variant.name, b, t, segments)]
            if lumped.status == "success" and other.status == "success":
                pairs[(variant.name, b, t)] = compare_formulations(
                    (lumped.label, "lumped", lumped.metrics, lumped.histories),
                    (other.label, "span", other.metrics, other.histories), tolerances)
    return Adequacy(grid, segments, check_segments, checks, runs, pairs, sweep, tolerances, base)


# ----------------------------------------------------------------------------- findings

def _diff(pair: FormulationPair, key: str):
    return next(m for m in pair.pair.metrics if m.key == key)


def _scene(b: str, t: float) -> str:
    return f"{b} {t:g} mm"


def within(result: Adequacy, variant: str, key: str) -> tuple[list, list]:
    """Scenes where ``variant`` is within / outside the tolerance of lumped for ``key``."""
    inside, outside = [], []
    for b, t in result.grid:
        pair = result.pairs.get((variant, b, t))
        if pair is None:
            continue
        (inside if _diff(pair, key).verdict == "pass" else outside).append((b, t))
    return inside, outside


def _why(result: Adequacy, variant: Variant, key: str, outside: list) -> str:
    """The assumption that breaks, read from the numbers of the scenes outside."""
    if key == "max_spacer_force_N":
        spikes = [(b, t) for b, t in outside
                  if result.value(LUMPED.name, b, t, "time_of_max_spacer_force_s") <= IMPACT_PEAK_END_S
                  and result.value(variant.name, b, t, key) < result.value(LUMPED.name, b, t, key)]
        if spikes:
            b, t = spikes[-1]
            return (f"at {len(spikes)} of them the lumped peak is the impact spike "
                    f"({result.value(LUMPED.name, b, t, key) / 1000:.2f} kN at "
                    f"{1000 * result.value(LUMPED.name, b, t, 'time_of_max_spacer_force_s'):.0f} ms "
                    f"at {_scene(b, t)}) of a released mass that hits the nearly rigid spacer at "
                    f"once; in the span the load change reaches the spacer through the cable "
                    f"({result.value(variant.name, b, t, key) / 1000:.2f} kN at "
                    f"{1000 * result.value(variant.name, b, t, 'time_of_max_spacer_force_s'):.0f} ms)")
    if len(variant.positions) > 1:
        _, alone = within(result, variant.name.replace("3 spacers", "1 spacer"), key)
        extra = [s for s in outside if s not in alone]
        if extra:
            return (f"{_them(len(extra))} within the tolerance with one spacer: several "
                    "spacers per span tie the cross-sections together along the span, which one "
                    "mid-span mass per subconductor cannot represent")
    if variant.damping == "modal":
        twin_name = variant.name.replace("modal", DAMPINGS[0])
        _, equivalent = within(result, twin_name, key)
        extra = [s for s in outside if s not in equivalent]
        if extra:
            higher = sum(result.value(variant.name, b, t, key) > result.value(twin_name, b, t, key)
                         for b, t in extra)
            side = (f"larger at {higher}" if 2 * higher >= len(extra)
                    else f"smaller at {len(extra) - higher}")
            return (f"{_them(len(extra))} within the tolerance with the lumped-equivalent "
                    f"damping (the modal value is {side} of them): a damping reading (ξ_c on "
                    "the first mode and the real drag against the paper's d_1, d_2), not the "
                    "lumping")
    if key.startswith("static"):
        return ("the static equilibria differ: the lumped cable law (a point-load spring at one "
                "mass) against the span's catenary chains loaded by the spacer at its station")
    return ("the lumped mass swings as one rigid first mode; the span's cross-section at the "
            "spacer is carried by the cable on both sides, with higher modes")


def findings(result: Adequacy) -> list[str]:
    """Sentences, computed from the verdicts, one per span variant and judged metric: where the
    lumped model is within the adequacy tolerance of that span model and, where not, why."""
    tol = result.tolerances
    out = []
    for variant in VARIANTS[1:]:
        for key in JUDGED:
            inside, outside = within(result, variant.name, key)
            total = len(inside) + len(outside)
            if not total:
                continue
            limit = f"{tol.rotation_deg:g}°" if key.endswith("deg") else f"{tol.force_rel:.0%}"
            text = (f"Lumped vs {variant.name}, {key}: within {limit} at {len(inside)} of "
                    f"{total} scenes")
            if inside and outside:
                text += f" ({', '.join(_scene(*s) for s in inside)})"
            if outside:
                text += (f"; outside at {', '.join(_scene(*s) for s in outside)}: "
                         + _why(result, variant, key, outside))
            out.append(text + ".")
    return out or ["No pair of successful lumped and span runs."]


def _them(count: int) -> str:
    return f"{count} of them {'is' if count == 1 else 'are'}"
