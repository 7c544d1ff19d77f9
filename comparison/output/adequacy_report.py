"""The adequacy study's outputs: ``adequacy.csv``, its figures, ``adequacy.md`` / ``.html``, and
the short section the reproduction report shows when the study ran in the same directory.

Numbers come from :class:`comparison.studies.adequacy.Adequacy`; every sentence about where the
lumped model holds comes from :func:`comparison.studies.adequacy.findings`; the §11 claims are
judged per model variant by :func:`comparison.studies.claims.claims`.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from comparison.files import atomic_text
from comparison.output.assumptions import assumptions_blocks
from comparison.output.document import write_document
from comparison.output.study_summary import not_yet_produced, read_summary, write_summary
from comparison.output.plots import adequacy as plots
from comparison.studies.adequacy import (JUDGED, LUMPED, SPAN_T_END_S, VARIANTS, Adequacy,
                                         findings, paper_coverage)
from comparison.studies.claims import claims

METRICS = (
    ("max_rotation_deg", "max rotation during vibration", "deg", 1.0),
    ("static_rotation_deg", "static rotation after decay", "deg", 1.0),
    ("max_spacer_force_N", "peak spacer member force", "kN", 1000.0),
    ("static_max_spacer_force_N", "largest static member force", "kN", 1000.0),
)
"""Tabulated metrics: key, title, unit shown, divisor."""

FIGURES = (
    ("adequacy_max_rotation.png", "max_rotation_deg", "max rotation |θ| during vibration [deg]",
     "Max rotation against ice thickness, lumped and span models", 1.0, True),
    ("adequacy_static_rotation.png", "static_rotation_deg", "static rotation |θ| [deg]",
     "Static rotation after decay against ice thickness, lumped and span models", 1.0, True),
    ("adequacy_peak_force.png", "max_spacer_force_N", "peak member force max |F_s + F_ds| [kN]",
     "Peak spacer member force against ice thickness, lumped and span models", 1000.0, False),
)
HISTORY_FIGURE = "adequacy_histories_30mm.png"
THETA_FIGURE = "adequacy_theta_along_span.png"
SUMMARY_FILE = "adequacy_summary.json"
"""Read by the reproduction report (:func:`reproduction_section`)."""
OVERLAY_SCENES = (("quad", 30.0), ("twin", 30.0))
"""The overlay's scenes; a study with neither (a user's line) overlays its first two scenes."""


def overlay_scenes(result: Adequacy) -> tuple[tuple[str, float], ...]:
    """:data:`OVERLAY_SCENES` that are in the grid, else the grid's first two scenes."""
    inside = tuple(s for s in OVERLAY_SCENES if s in result.grid)
    return inside or tuple(result.grid[:2])


def coverage_blocks(result: Adequacy) -> list:
    """What the study covered, and where it lies outside the paper's study (the range the
    project's published findings come from)."""
    mine, paper = result.coverage(), paper_coverage()
    beyond = paper.beyond(mine)
    if beyond:
        verdict = ("These scenes lie outside the range of the paper's study, where the "
                   "project's published findings come from, in " + "; ".join(beyond)
                   + ": read the findings below, not those, for this line.")
    else:
        verdict = "These scenes lie inside the range of the paper's study (" \
                  + paper.describe() + ")."
    return [("h", 2, "What this study covered"),
            ("p", f"Scenes: {mine.describe()}. {verdict} Each finding speaks for these scenes "
                  "only; a line, bundle or ice thickness outside them needs its own run "
                  "(spacer-xcheck adequacy --scenario FILE [--set KEY=VALUE] [--thicknesses ...]).")]


def _fmt(value: float, scale: float) -> str:
    return "–" if not math.isfinite(value) else f"{value / scale:.3g}" if abs(value / scale) >= 100 \
        else f"{value / scale:.2f}"


def metric_table(result: Adequacy, key: str, scale: float) -> tuple[list, list]:
    """Header and rows: per scene the lumped value, then per span variant its value and, where
    the N check ran, |N - N_check| beside it."""
    header = ["bundle", "ice [mm]", "lumped"]
    for v in VARIANTS[1:]:
        header += [v.name, f"|N{result.segments}−N{result.check_segments}|"]
    rows = []
    for b, t in result.grid:
        row = [b, f"{t:g}", _fmt(result.value(LUMPED.name, b, t, key), scale)]
        for v in VARIANTS[1:]:
            value = _fmt(result.value(v.name, b, t, key), scale)
            pair = result.pairs.get((v.name, b, t))
            if pair is not None and key in JUDGED:
                verdict = next(m.verdict for m in pair.pair.metrics if m.key == key)
                value += " ✓" if verdict == "pass" else " ✗"
            err = result.discretisation_error(v.name, b, t, key)
            row += [value, "" if math.isnan(err) else _fmt(err, scale)]
        rows.append(row)
    return header, rows


def write_adequacy_csv(result: Adequacy, path: Path) -> None:
    """One row per run: variant, scene, N, the judged metrics, their difference from the lumped
    run and its verdict, wall time, status."""
    with atomic_text(path) as f:
        w = csv.writer(f, lineterminator="\n")
        header = ["variant", "bundle", "ice_mm", "segments"]
        for k in JUDGED:
            header += [k, f"{k}_minus_lumped", f"{k}_verdict"]
        w.writerow(header + ["wall_time_s", "status"])
        for (name, b, t, n), r in result.runs.items():
            pair = result.pairs.get((name, b, t)) if n == result.segments else None
            diffs = {m.key: m for m in pair.pair.metrics} if pair else {}
            row = [name, b, f"{t:g}", n or ""]
            for k in JUDGED:
                d = diffs.get(k)
                row += [r.metrics.get(k, ""), d.abs_diff if d else "", d.verdict if d else ""]
            w.writerow(row + [f"{r.wall_time_s:.3f}", r.status])


def _claims_table(result: Adequacy):
    per_variant = {v.name: claims(result.records_of(v.name)) for v in VARIANTS}
    first = per_variant[LUMPED.name]
    header = ["#", "paper"] + [v.name for v in VARIANTS]
    rows = [[c.number, c.paper] + [per_variant[v.name][i].verdict for v in VARIANTS]
            for i, c in enumerate(first)]
    detail = [f"{v.name}, claim {c.number}: {c.result}" for v in VARIANTS for c in per_variant[v.name]]
    return header, rows, detail


def _costs(result: Adequacy) -> list[list[str]]:
    rows = []
    for v in VARIANTS:
        for n in sorted({key[3] for key in result.runs if key[0] == v.name}):
            times = [r.wall_time_s for key, r in result.runs.items()
                     if key[0] == v.name and key[3] == n and r.status == "success"]
            if times:
                rows.append([v.name, str(n or "–"), str(len(times)),
                             f"{sorted(times)[len(times) // 2]:.2f}", f"{max(times):.2f}"])
    return rows


def write_adequacy(result: Adequacy, out_dir: Path, info: dict) -> list[str]:
    """Figures, adequacy.csv, adequacy.md/.html and the summary the reproduction report reads.

    Returns
    -------
    list of str
        The findings (as in the report).
    """
    for file, key, ylabel, title, scale, limits in FIGURES:
        plots.plot_metric(result, out_dir / file, key, ylabel, title, scale, limits)
    overlay = overlay_scenes(result)
    plots.plot_history_overlay(result, out_dir / HISTORY_FIGURE, overlay)
    plots.plot_theta_along_span(result, out_dir / THETA_FIGURE, overlay)
    write_adequacy_csv(result, out_dir / "adequacy.csv")
    words = findings(result)
    tol = result.tolerances
    sweep = result.sweep
    b = [("h", 1, "Where does the lumped model hold? Lumped against span (docs/model.md §13)"),
         ("p", f"{len(sweep.records)} runs ({sweep.n_run} computed, {sweep.n_cached} from the "
               f"store), sweep wall time {sweep.wall_time_s:.1f} s. Lumped: reference engine, "
               f"its default method (LSODA), 60 s. Span: reference engine, Radau, "
               f"N = {result.segments} links per chain, t_end = {SPAN_T_END_S:g} s unless the "
               f"command said otherwise; N = {result.check_segments} at "
               f"{', '.join(f'{t:g}' for t in result.check_thicknesses) or 'no'} mm for the "
               "discretisation error. One engine per formulation: the engine cross-check of the "
               "span chain is separate (compare, tests)."),
         ("p", f"Adequacy tolerance: {tol.rotation_deg:g}° on max and static rotation, "
               f"{tol.force_rel:.0%} on peak and static member force (✓ within, ✗ outside, "
               "against the lumped run of the scene). Amplitudes are not compared: the lumped "
               "model measures them from each cable's own equilibrium, the span from the iced "
               "statics of the clamped nodes."),
         *coverage_blocks(result),
         ("h", 2, "Findings"), ("list", words)]
    for key, title, unit, scale in METRICS:
        header, rows = metric_table(result, key, scale)
        b += [("h", 2, f"{title} [{unit}]"), ("table", header, rows)]
    b.append(("h", 2, "The paper's claims (docs/model.md §11) in each model"))
    if result.base is None:
        header, rows, detail = _claims_table(result)
        b += [("table", header, rows), ("list", detail)]
    else:   # the claims are about the paper's line and grid, not about a user's line
        b.append(("p", "Judged on the paper's sweep only (spacer-xcheck adequacy without "
                       "--scenario): the claims are about the paper's line."))
    b.append(("h", 2, "Figures"))
    for file, *_rest, title, _scale, _limits in FIGURES:
        b.append(("img", file, title))
    at = ", ".join(f"{bundle} {mm:g} mm" for bundle, mm in overlay)
    b += [("img", HISTORY_FIGURE, f"Time histories ({at}), first 3 s: rotation at the "
                                  "(reporting) spacer and its most loaded member"),
          ("img", THETA_FIGURE, f"Max |θ| of every cross-section along the span ({at}; a "
                                "section without a spacer is untied: see the fit residual in "
                                "the store)"),
          ("h", 2, "Cost per run (wall time, this sweep's processes)"),
          ("table", ["variant", "N", "runs", "median [s]", "max [s]"], _costs(result)),
          *assumptions_blocks([r.scene for r in result.runs.values()]),
          ("h", 2, "Settings"), ("table", ["item", "value"], [[k, v] for k, v in info.items()])]
    write_document(out_dir, "adequacy", b, "Adequacy of the lumped model")
    summary = {"findings": words, "figures": [f[0] for f in FIGURES] + [HISTORY_FIGURE, THETA_FIGURE]}
    write_summary(out_dir / SUMMARY_FILE, summary, sort_keys=True)
    return words


def reproduction_section(out_dir: Path) -> list:
    """Blocks for the reproduction report: the adequacy findings and figures if the study ran
    in ``out_dir``, else a line saying how to produce them."""
    blocks = [("h", 2, "Adequacy of the lumped model (lumped against span)")]
    summary = read_summary(out_dir / SUMMARY_FILE)
    if summary is None:
        return blocks + [not_yet_produced("adequacy", "adequacy")]
    blocks += [("p", "From spacer-xcheck adequacy (full tables in adequacy.md):"),
               ("list", summary["findings"])]
    return blocks + [("img", f, f.removesuffix(".png").replace("_", " "))
                     for f in summary["figures"][:1] if (out_dir / f).is_file()]
