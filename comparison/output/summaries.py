"""Every study's summary as document blocks (:mod:`comparison.output.document`), so each one
is written as Markdown and as HTML: the work-precision study, the stability map and a parameter
study.  (The reproduction's report is :mod:`comparison.output.report`.)
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from comparison.design import design_checks
from comparison.studies.observed_order import observed_orders
from comparison.output.assumptions import assumptions_blocks
from comparison.output.document import write_document
from comparison.output.study_files import DISPLAY_UNITS, key_header, shown_value
from comparison.output.tables import write_study_agreement_csv, write_study_results_csv
from comparison.studies.stability_theory import STABILITY_MODELS, region_extents
from comparison.studies.work_precision import STARVED_CPU_SHARE
from reference.conductors import line_label
from reference.scene import PARAMETERS

if TYPE_CHECKING:  # annotations only: summaries read the results they are given
    from comparison.agreement import SceneAgreement
    from comparison.studies.parameter_study import StudyResult
    from comparison.studies.stability import StabilityResult
    from comparison.studies.work_precision import WorkPrecisionResult

ACCURACY_LEVELS = (1e-2, 1e-3, 1e-4)
"""Peak-force accuracy levels of the work-precision summary (1 %, 0.1 %, 0.01 %)."""


def _reference_text(reference) -> str:
    """``LSODA rtol 1e-12``: the converged reference's method and tolerance, from its record."""
    return f"{reference.record.method} rtol {reference.record.settings['rtol']:g}"


# ----------------------------------------------------------------------------- work-precision

def _point_text(p) -> str:
    return f"{p.line.label} {p.line.parameter}={p.value:g}"


def cheapest_rows(results, levels=ACCURACY_LEVELS, measure: str = "peak_force") -> list[list[str]]:
    """Per accuracy level: the cheapest point (by wall time) of each engine, with its CPU time.

    Parameters
    ----------
    results : sequence of WorkPrecisionResult
        One per scene; with more than one, a last block of rows gives the method that reaches
        the level on every scene with the least total time.
    """
    rows = []
    for result in results:
        sc = result.scene
        scene = f"{sc.bundle} {sc['ice.thickness'] * 1000:g} mm"
        for level in levels:
            best = {e: result.cheapest(e, level, measure) for e in ("reference", "multibody")}
            cells = []
            for e in ("reference", "multibody"):
                p = best[e]
                cells += ([_point_text(p), f"{p.time_s:.3g}", f"{p.cpu_s:.3g}"] if p
                          else ["none reached it", "-", "-"])
            ratio = (f"{best['multibody'].time_s / best['reference'].time_s:.2g}"
                     if best["reference"] and best["multibody"] else "-")
            rows.append([scene, f"{level:.0e}", *cells, ratio])
    if len(results) > 1:
        for level in levels:
            cells = []
            for e in ("reference", "multibody"):
                totals = {}
                for result in results:
                    for p in result.points:
                        if p.line.engine == e and p.ok and p.errors[measure] <= level:
                            key = (p.line.label, p.line.parameter, p.value)
                            totals.setdefault(key, []).append(p)
                every = {k: v for k, v in totals.items() if len(v) == len(results)}
                if every:
                    key = min(every, key=lambda k: sum(p.time_s for p in every[k]))
                    cells += [f"{key[0]} {key[1]}={key[2]:g}",
                              f"{sum(p.time_s for p in every[key]):.3g}",
                              f"{sum(p.cpu_s for p in every[key]):.3g}"]
                else:
                    cells += ["none on every scene", "-", "-"]
            rows.append(["all scenes (total)", f"{level:.0e}", *cells, "-"])
    return rows


CHEAPEST_HEADER = ["scene", "peak-force accuracy", "reference engine", "wall [s]", "CPU [s]",
                   "multibody engine", "wall [s]", "CPU [s]", "wall ratio multibody/reference"]


def machine_rows(machine: dict) -> list[list[str]]:
    """The machine at a study's start and end (:func:`comparison.machine.machine_snapshot`)."""
    start, end = machine.get("start", {}), machine.get("end", {})
    rows = [[item, value] for item, value in start.items() if item != "load average (1, 5, 15 min)"
            and item != "time (UTC)"]
    for label, snap in (("start", start), ("end", end)):
        if snap:
            rows.append([f"{label}: time (UTC), load average (1, 5, 15 min)",
                         f"{snap['time (UTC)']}, {snap['load average (1, 5, 15 min)']}"])
    return rows


def work_precision_blocks(result: WorkPrecisionResult) -> list[tuple]:
    """Reference convergence proof, cheapest method per accuracy level and engine, failures,
    the machine."""
    sc = result.scene
    ref = result.reference
    labels, noise = result.measures, result.noise_factor
    ratios = {m: result.convergence_ratio(m) for m in labels}
    bad = [labels[m] for m, r in ratios.items() if r > 1.0 / noise]
    flat = [labels[m] for m, r in ratios.items() if math.isnan(r)]
    verdict = ("The reference is converged: its uncertainty is at most "
               f"1/{noise:g} of every resolved error; smaller errors are drawn at the "
               "noise floor as open markers (\"at or below\")." if not bad else
               "**Not proven converged** for: " + ", ".join(bad) + ".")
    verdict += (" Every point agrees to round-off on: " + ", ".join(flat) + "." if flat else "")
    verdict += (f" Against the tightest summary level ({min(ACCURACY_LEVELS):g}) the largest "
                f"uncertainty is {max(ref.uncertainty.values()) / min(ACCURACY_LEVELS):.1g} of it.")
    static = [p.errors["static_rotation"] for p in result.points
              if p.ok and math.isfinite(p.errors["static_rotation"])]
    failed = [p for p in result.points if not p.ok]
    kinds = {}
    for p in failed:
        kinds[p.status] = kinds.get(p.status, 0) + 1
    reruns = [p for p in result.points if p.rerun_serially]
    stem = f"{sc.bundle}_{sc['ice.thickness'] * 1000:g}mm"
    timeout = "none" if result.timeout_s is None else f"{result.timeout_s:g} s"
    return [
        ("h", 1, f"Work-precision: {sc.bundle}, {sc['ice.thickness'] * 1000:g} mm ice, "
                 f"t_end = {result.t_end:g} s"),
        ("p", f"Reference: {ref.record.label} rtol {ref.record.settings['rtol']:g}; check run "
              f"rtol {ref.check.settings['rtol']:g}.  Time = min of up to {result.n_timings} "
              f"integrations after a warm-up (wall: the engine's integration clock; CPU: the "
              f"worker's process time of the whole run, build and static solve included); "
              f"timeout per run {timeout} (a point that timed out with under "
              f"{STARVED_CPU_SHARE:.0%} of a CPU is re-run once on its own); "
              f"study wall time {result.wall_time_s:.0f} s."),
        ("p", "Every engine's peak force, peak time and max rotation are read the same way: on "
              "a cubic Hermite interpolant of the run's own states (positions and velocities) "
              "refined between samples (comparison/peaks.py), so the sampling error is far "
              "below the integration error.  The multibody adaptive methods are swept over "
              "their tolerance with the fine phase off; the engine's default fine phase "
              "(first 0.1 s at steps <= 1e-4 s) is a separate dotted line."),
        ("img", f"work_precision_{stem}.png", "CPU time (wall time for records without one) "
                "against relative error, one panel per error measure; colour = method family, "
                "marker = engine, star = default; the machine and its load under the legend"),
        ("img", f"convergence_{stem}.png", "Error against requested rtol, adaptive methods"),
        ("img", f"implementations_{stem}.png", "Implementation comparison (Jacobian, user "
                "functions)"),
        ("table", ["measure", "reference uncertainty (check vs reference)",
                   f"noise floor ({noise:g} x uncertainty)",
                   "smallest resolved error plotted", "ratio"],
         [[label, f"{ref.uncertainty[m]:.2e}", f"{result.noise_floor(m):.2e}",
           f"{result.smallest_error(m):.2e}", f"{result.convergence_ratio(m):.2g}"]
          for m, label in labels.items()]),
        ("p", verdict + (f" Static rotation is not charted: over all {len(static)} successful "
                         f"points its largest error is {max(static):.1e} (round-off agreement)."
                         if static else "")),
        *order_blocks(result),
        ("h", 2, "Cheapest method per peak-force accuracy"),
        ("table", CHEAPEST_HEADER, cheapest_rows([result])),
        ("h", 2, f"Failed points ({len(failed)} of {len(result.points)}; kept with NaN errors)"),
        ("p", "By kind: " + (", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) or "none")
         + (f"; re-run serially after a timeout: {len(reruns)}" if reruns else "")),
        ("list", [f"{_point_text(p)}: {p.status}: "
                  f"{p.message.splitlines()[0] if p.message else ''}" for p in failed] or ["none"]),
        *assumptions_blocks([sc.to_dict()]),
        ("h", 2, "Machine"),
        ("table", ["item", "value"], machine_rows(result.machine)),
    ]


def _orders(values) -> str:
    return ", ".join("–" if math.isnan(v) else f"{v:.1f}" for v in values)


def order_blocks(result: WorkPrecisionResult) -> list[tuple]:
    """Each fixed-step method's observed order per measure, and why a peak-force error stalls
    (:mod:`comparison.studies.observed_order`)."""
    rows = observed_orders(result)
    if not rows:
        return []
    labels = result.measures
    table = [[r.label, labels[r.measure], ", ".join(f"{h:g}" for h in r.steps),
              ", ".join(f"{e:.2g}" for e in r.errors), _orders(r.pair_orders),
              "–" if math.isnan(r.fitted_order) else f"{r.fitted_order:.2f}",
              "; ".join(f"{a:g} → {b:g}" for a, b in r.sign_changes) or "none"]
             for r in rows]
    stalls = [f"{r.label}: the signed {labels[r.measure]} error changes sign between h = "
              + " and ".join(f"{a:g} and {b:g} s" for a, b in r.sign_changes)
              for r in rows if r.sign_changes]
    why = ("Why a peak-force error can stall while the RMS error keeps falling: the peak force "
           "is one value of a short impact spike, and its error is signed (the run's peak minus "
           "the reference's). Where it changes sign between two steps (last column), its "
           "magnitude passes through zero in between: the step nearer the crossing is accurate "
           "by cancellation, so the next halving seems to stall or even to grow although the "
           "method converges (the pair orders past the crossing show it). Below the "
           "noise floor the converged reference, not the method, limits the error (those pairs "
           "are –). The RMS state error integrates over the whole run and has no such crossing.")
    unexplained = [f"{r.label}, {labels[r.measure]}: pair order {p:.1f} between h = {a:g} and "
                   f"{b:g} s with no sign change"
                   for r in rows if r.measure == "peak_force"
                   for p, a, b in zip(r.pair_orders, r.steps, r.steps[1:])
                   if p < 0.5 and (a, b) not in r.sign_changes]
    return [("h", 2, "Observed order of the fixed-step methods"),
            ("p", "Order between neighbouring steps p = log(e_1/e_2) / log(h_1/h_2); fitted: "
                  "slope of log e against log h over the resolved points (error above the "
                  "noise floor). Steps and errors from the largest step down."),
            ("table", ["method", "measure", "steps h [s]", "relative errors", "pair orders",
                       "fitted order", "signed error changes sign"], table),
            ("p", why),
            ("list", stalls or ["No signed error changes sign between neighbouring steps."]),
            ("p", "Stalls of the peak-force error (pair order below 0.5) that no sign change "
                  "explains, so something else limits them (not found here): "
                  + ("; ".join(unexplained) if unexplained else "none") + ".")]


def work_precision_overall_blocks(results) -> list[tuple]:
    """Several scenes: the cheapest method per accuracy level on each and over all."""
    scenes = ", ".join(f"{r.scene.bundle} {r.scene['ice.thickness'] * 1000:g} mm" for r in results)
    return [
        ("h", 1, f"Work-precision across scenes: {scenes}"),
        ("p", "Per scene, the fastest point (wall time, min of runs) of each engine whose "
              "peak-force error is within the level; \"all scenes\": the method and setting "
              "that reaches the level on every scene with the least total time."),
        ("table", CHEAPEST_HEADER, cheapest_rows(results)),
        ("h", 2, "Machine (first study's start, last study's end)"),
        ("table", ["item", "value"], machine_rows({"start": results[0].machine.get("start", {}),
                                                   "end": results[-1].machine.get("end", {})})),
    ]


# ----------------------------------------------------------------------------- stability

def _fmt(h: float) -> str:
    return "none" if math.isinf(h) else ("-" if math.isnan(h) else f"{h:.3g}")


def _bracket(lo: float, hi: float) -> str:
    return "-" if math.isnan(lo) else f"[{lo:.4g}, {hi:.4g}]"


def _ratio(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{value:.3f}"


def _poly_text(coefficients) -> str:
    terms = []
    for k, c in enumerate(coefficients):
        if k == 0:
            terms.append(f"{c:g}")
        else:
            inv = 1.0 / c
            terms.append(f"z^{k}/{inv:.0f}" if abs(inv - round(inv)) < 1e-6 and c > 0
                         else f"({c:.4g}) z^{k}")
    return " + ".join(terms).replace("z^1/1", "z")


def stability_blocks(result: StabilityResult) -> list[tuple]:
    """Stability extents per method and the predicted vs observed limit table."""
    extents = []
    for engine, method in result.methods:
        model = STABILITY_MODELS[(engine, method)]
        if model.kind == "polynomial":
            re_, im_ = region_extents(model)
            extents.append([f"{engine}:{method}", f"R(z) = {_poly_text(model.coefficients)}",
                            f"{re_:.3f}", f"{im_:.3f}"])
        elif model.kind == "verlet":
            extents.append([f"{engine}:{method}", "Verlet-type, omega h <= 2", "-", "2 (omega h)"])
        else:
            extents.append([f"{engine}:{method}", "A-stable (implicit)", "inf", "inf"])
    lam = {t.ice_mm: float(np.max(t.max_magnitude)) for t in result.tracks}
    located = [[f"{lim.engine}:{lim.method}", f"{lim.ice_mm:g}", _fmt(lim.predicted_peak),
                _fmt(lim.predicted_end), _bracket(lim.stable_located, lim.diverged_located),
                _ratio(lim.ratio_peak), _ratio(lim.ratio_end),
                _bracket(lim.accurate_located, lim.inaccurate_located), str(lim.probes),
                lim.note] for lim in result.limits]
    n_grid = sum(not r.probe for r in result.runs)
    limits = [[f"{lim.engine}:{lim.method}", f"{lim.ice_mm:g}", f"{lam[lim.ice_mm]:.3g}",
               _fmt(lim.predicted_peak), _fmt(lim.predicted_end), _fmt(lim.stable_max),
               _fmt(lim.diverged_min), _fmt(lim.accurate_max)] for lim in result.limits]
    return [
        ("h", 1, f"Stability of fixed-step methods: {result.bundle} bundle"),
        ("p", f"Runs of t_end = {result.t_end:g} s (shortened: a blow-up shows within it), each "
              f"against a converged reference ({_reference_text(result.references[0])}) over "
              f"the same t_end; accurate = peak force, max rotation and RMS state within "
              f"{result.tol:g} relative.  Study wall time {result.wall_time_s:.0f} s."),
        ("h", 2, "Stability-region extents (|R(z)| <= 1)"),
        ("table", ["method", "model", "real-axis extent", "imaginary-axis extent"], extents),
        ("h", 2, "Located step limits against the prediction"),
        ("p", f"The coarse grid ({len(result.steps)} steps x {len(result.ice_mm)} thicknesses x "
              f"{len(result.methods)} methods = {n_grid} runs) brackets each limit; a search "
              f"then narrows it to 2 % in h ({len(result.runs) - n_grid} more runs): the stable "
              "limit from the eigenvalue predictions, the accurate limit by the secant method on the "
              "error (comparison/studies/step_limits.py).  Brackets are [yes, no] [s]; ratio = "
              "located stable limit / predicted limit."),
        ("table", ["method", "ice [mm]", "h_pred_peak", "h_pred_end", "stable [s]",
                   "ratio to peak prediction", "ratio to end prediction", "accurate [s]",
                   "runs", "note"], located),
        ("h", 2, "Predicted vs coarse-grid step limits [s]"),
        ("p", "h_pred_peak: from the eigenvalues at the stiffest instant (impact peak); "
              "h_pred_end: at the end state.  Observed: largest step not diverged (all smaller "
              "ones fine) and smallest step diverged; accurate: largest accurate step."),
        ("table", ["method", "ice [mm]", "max abs(lambda) [1/s]", "h_pred_peak", "h_pred_end",
                   "observed stable <=", "observed diverged >=", "accurate <="], limits),
        ("p", "Run classes (grid and search runs): "
              + ", ".join(f"{c} {n}" for c, n in result.class_counts().items())
              + (f"; timeout per run {result.timeout_s:g} s." if result.timeout_s else ".")),
        ("img", f"stability_{result.bundle}.png", "Run classes of the coarse grid with the "
                "predicted (lines) and located (markers) limits"),
        *assumptions_blocks([ref.record.scene for ref in result.references]),
        ("h", 2, "Machine"),
        ("table", ["item", "value"], machine_rows(result.machine)),
    ]


# ----------------------------------------------------------------------------- parameter study

_UNITS = {p.key: p.unit for p in PARAMETERS}
_DOCS = {p.key: p.doc for p in PARAMETERS}


def _scenario_rows(study: StudyResult) -> list[list[str]]:
    """Every key of the base scene: key, value, unit, meaning; varied keys say so."""
    base = study.base_scene.to_dict()
    varied = {a.key: a for a in study.axes}
    rows = []
    for key, value in base.items():
        shown = ("varied: " + ", ".join(shown_value(key, v) for v in varied[key].values)
                 if key in varied else ("not given" if value is None else shown_value(key, value)))
        unit = DISPLAY_UNITS[key][0] if key in DISPLAY_UNITS else _UNITS.get(key, "")
        rows.append([key, shown, unit, _DOCS.get(key, "bundle preset")])
    return rows


def _check_cell(r) -> tuple[str, str, str]:
    """(transient roll-over, permanent roll-over, spacer check) cells of one run."""
    c = design_checks(r.scene, r.metrics)
    rot = (f"{100 * c['rotation_utilisation']:.0f} % of {c['rotation_limit_deg']:g}°"
           + (" ROLLS OVER" if c["rolls_over"] == "yes" else ""))
    stays = (f"{100 * c['static_rotation_utilisation']:.0f} % of {c['rotation_limit_deg']:g}°"
             + (" STAYS OVER" if c["stays_over"] == "yes" else ""))
    spacer = (c["spacer_check"] if c["spacer_rated_load_N"] is None else
              f"{100 * c['spacer_utilisation']:.0f} % {c['spacer_check']}")
    return rot, stays, spacer


def study_blocks(study: StudyResult, figure: str | None, info: dict[str, str],
                 figures: Sequence[tuple[str, str]] = ()) -> list:
    """The parameter study's report as blocks (:mod:`comparison.output.document`).

    ``figures`` are further (file, caption) pairs: the static positions, the history point.
    """
    keys = [a.key for a in study.axes]
    heads = [key_header(k) for k in keys]

    def shown(values):
        return [shown_value(k, v) for k, v in zip(keys, values)]

    verdicts = [s.verdict for s in study.scene_agreements]
    counts = ", ".join(f"{verdicts.count(v)} {v}" for v in dict.fromkeys(verdicts))
    labels = [s.label for s in study.specs]
    base = study.base_scene
    blocks = [
        ("h", 1, "Parameter study: " + " x ".join(keys)),
        ("p", f"Line: {line_label(base)}. {len(study.points)} scenes x {len(labels)} method(s) ({', '.join(labels)}) = "
              f"{len(study.records)} runs ({study.n_run} computed, {study.n_cached} from the "
              f"store) in {study.wall_time_s:.1f} s. Verdicts per scene: {counts}."),
        ("table", ["varied key", "values"],
         [[key_header(a.key), ", ".join(shown_value(a.key, v) for v in a.values)]
          for a in study.axes]),
        ("h", 2, "Scenario"),
        ("p", f"Line: {line_label(base)}. Every key of the base scene (SI units, ice in mm; "
              f"the varied keys take the values listed)."),
        ("table", ["key", "value", "unit", "meaning"], _scenario_rows(study)),
    ]
    if study.failed:
        blocks += [("h", 2, f"Failed runs ({len(study.failed)})"),
                   ("table", [*heads, "method", "status", "message", "static solve"],
                    [[*shown(study.point_of(i).values), r.label, r.status,
                      r.message.splitlines()[0] if r.message else "", r.static_message]
                     for i, r in enumerate(study.records) if not r.ok])]
    blocks += [("h", 2, "Agreement per scene"),
               ("p", f"Baseline {labels[0]}; every other method is compared with it."),
               ("table", [*heads, "verdict", "details"],
                [[*shown(p.values), s.verdict, _details(s)]
                 for p, s in zip(study.points, study.scene_agreements)])]
    blocks += [("h", 2, "Metrics and design checks per scene"),
               ("p", "Transient roll-over: max rotation during the vibration as a share of the "
                     "rotation limit (model.rotation_limit_deg, or 90° twin/quad, 120° triple; "
                     "the bundle may swing back); permanent roll-over: static rotation after "
                     "the decay as a share of the same limit (the bundle stays over); spacer "
                     "check: peak |member force| as a share of spacer.rated_load, if given. "
                     "Each is judged on the scene's formulation (model.formulation in the Scenario "
                     "table above)."),
               ("table", [*heads, "method", "max rotation [deg]", "static rotation [deg]",
                          "peak force [N]", "t peak force [s]", "roll-over, transient",
                          "roll-over, permanent", "spacer check", "status", "wall [s]"],
                [[*shown(study.point_of(i).values), r.label,
                  f"{r.metrics['max_rotation_deg']:.3f}", f"{r.metrics['static_rotation_deg']:.3f}",
                  f"{r.metrics['max_spacer_force_N']:.1f}",
                  f"{r.metrics['time_of_max_spacer_force_s']:.4f}", *_check_cell(r), r.status,
                  f"{r.wall_time_s:.2f}"] for i, r in enumerate(study.records)])]
    if figure or figures:
        blocks.append(("h", 2, "Figures"))
    if figure:
        blocks.append(("img", figure, f"docs/model.md §8 metrics against {keys[0]} ({line_label(base)}): "
                                      "one line per method and per value of the other varied keys"))
    blocks += [("img", f, c) for f, c in figures]
    blocks += assumptions_blocks([r.scene for r in study.records])
    blocks += [("h", 2, "Settings and versions"),
               ("table", ["item", "value"], _study_settings_rows(study, info))]
    return blocks


def _details(s: SceneAgreement) -> str:
    parts = [f"failed: {', '.join(s.failed)}"] if s.failed else []
    parts += [f"{p.other}: " + ", ".join(p.failures()) for p in s.pairs if not p.passed]
    return "; ".join(parts)


def _study_settings_rows(study: StudyResult, info: dict[str, str]) -> list[list[str]]:
    rows = []
    for s in study.specs:
        done = next((r for r in study.records if r.label == s.label and r.effective_settings),
                    None)
        used = done.effective_settings if done else s.settings
        rows.append([f"{s.label} settings (effective)", json.dumps(used, sort_keys=True)])
    base = study.records[0]
    rows += [[name, v] for name, v in base.versions.items()]
    rows.append(["code version", base.code_version])
    rows += [[k, v] for k, v in info.items()]
    return rows


def write_study_outputs(study: StudyResult, out: Path, figure: str | None,
                        info: dict[str, str], figures: Sequence[tuple[str, str]] = ()) -> None:
    """results.csv, agreement.csv (two or more methods), report.md and report.html into ``out``.

    Parameters
    ----------
    study : StudyResult
    out : Path
        Existing directory; holds the figure already if ``figure`` is given.
    figure : str or None
        File name of the metrics figure, linked from the report.
    info : dict
        Extra "item -> value" rows for the report's settings table (the command line's options).
    figures : sequence of (file name, caption)
        Further figures already in ``out`` (static positions, the history point).
    """
    write_study_results_csv(study, out / "results.csv")
    if len(study.specs) > 1:
        write_study_agreement_csv(study, out / "agreement.csv")
    elif (out / "agreement.csv").is_file():
        # One method has no agreement: a table left by an earlier sweep into this directory
        # would read as this one's.
        (out / "agreement.csv").unlink()
    write_document(out, "report", study_blocks(study, figure, info, figures),
                   "Parameter study: " + " x ".join(a.key for a in study.axes))
