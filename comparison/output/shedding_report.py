"""The shedding study (:mod:`comparison.studies.shedding`) as files: shedding.csv (every run),
shedding.png (the two parts), and shedding.md / shedding.html (fits, verdicts, tables)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

from comparison.files import write_atomic
from comparison.output.document import write_document
from comparison.output.study_summary import not_yet_produced, read_summary, write_summary

if TYPE_CHECKING:  # annotations only
    from comparison.studies.shedding import SheddingResult

FIGURE = "shedding.png"
SUMMARY_FILE = "shedding_summary.json"
"""The fits and verdicts, read by the reproduction report (:func:`reproduction_section`)."""
CAPTION = ("Left: jump at mid-span against the sag difference, single conductor, instant, per "
           "support, with the least-squares lines (Δf of docs/model.md §2: the shedding span's "
           "chain between fixed points, also in the section). Right: jump of a propagating shed over the "
           "instant one against the speed, per bundle and support (solid: from mid-span, "
           "dashed: from one end)")
COLUMNS = ("part", "support", "bundle", "ice_mm", "speed_m_s", "start", "status",
           "sag_difference_m", "jump_at_reporting_station_m", "max_jump_m", "jump_station",
           "max_rotation_deg", "max_spacer_force_N", "max_support_tension_N",
           "min_link_tension_N", "time_slack_s", "wall_time_s")


def _speed(v: float) -> str:
    return "instant" if math.isinf(v) else f"{v:g}"


def _number(value: float, spec: str) -> str:
    """A table cell; NaN (a single conductor's rotation or spacer force) as ``—``."""
    return "—" if math.isnan(value) else format(value, spec)


def _ratios(values) -> str:
    """``0.93/0.90``; a ratio that does not exist (no rotation, no spacer) as ``—``."""
    return "/".join("—" if math.isnan(x) else f"{x:.2f}" for x in values) or "—"


def write_csv(result: SheddingResult, path: Path) -> None:
    """Every run, one row, :data:`COLUMNS`."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for p in result.points:
        writer.writerow([p.part, p.support, p.bundle, f"{p.ice_mm:g}", _speed(p.speed),
                         f"{p.start:g}", p.record.status,
                         *(f"{p.metric(k):.6g}" for k in COLUMNS[7:16]),
                         f"{p.record.wall_time_s:.2f}"])
    write_atomic(path, buffer.getvalue().encode("utf-8"))


def plot(result: SheddingResult, path: Path) -> None:
    """The two panels of :data:`CAPTION`."""
    from comparison.output.plots.style import plt, save_figure, tight_layout

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = {"fixed": "tab:blue", "section": "tab:red"}
    for fit in result.fits:
        c = colours.get(fit.support, "k")
        left.plot(fit.sag_m, fit.jump_m, "o", color=c, label=f"{fit.support} (R² {fit.r2:.4f})")
        if fit.sag_m and not math.isnan(fit.slope):
            xs = [min(fit.sag_m), max(fit.sag_m)]
            left.plot(xs, [fit.slope * x + fit.intercept for x in xs], "-", color=c, lw=1)
    left.set_xlabel("sag difference Δf [m]")
    left.set_ylabel("jump at mid-span [m]")
    left.legend(loc="upper left")
    left.grid(alpha=0.3)
    markers = {"single": "o", "twin": "s", "triple": "^", "quad": "D"}
    for support in result.plan.supports:
        for bundle in result.plan.bundles:
            for start, style in ((0.5, "-"), (0.0, "--")):
                rows = [p for p in result.wave(support, bundle, start) if p.ok]
                instant = [p for p in rows if math.isinf(p.speed)]
                wave = [p for p in rows if not math.isinf(p.speed)]
                if not instant or not wave:
                    continue
                base = instant[0].metric("jump_at_reporting_station_m")
                right.plot([p.speed for p in wave],
                           [p.metric("jump_at_reporting_station_m") / base for p in wave],
                           style, marker=markers.get(bundle, "o"), color=colours.get(support),
                           label=f"{support}, {bundle}" if start == 0.5 else None)
    right.axhline(1.0, color="k", lw=0.8)
    right.axhline(0.5, color="k", lw=0.5, ls=":")
    right.set_xscale("log")
    right.set_xlabel("propagation speed [m/s]")
    right.set_ylabel("jump / instant jump [-]")
    right.legend(loc="best", fontsize=8)
    right.grid(alpha=0.3)
    tight_layout(fig)
    save_figure(fig, path, tight=False, dpi=110)


def blocks(result: SheddingResult, *, level: int = 1) -> list[tuple]:
    """Fits, verdicts, the instant shed's over- or understatement, cross-checks and runs."""
    plan = result.plan
    out = [
        ("h", level, "Jump height, the wave and the supports (docs/model.md §16)"),
        ("p", f"{len(result.points)} runs of the span formulation (reference engine, N = "
              f"{plan.segments} links per span, t_end = {plan.t_end:g} s; {result.n_run} "
              f"computed, {result.n_cached} from the store). Supports: fixed (one span between "
              "fixed supports) and section (3 spans on 3 m strings, shedding in the middle one). "
              "Jumps are the shedding subconductor's largest rise at mid-span of the shedding "
              "span."),
        ("h", level + 1, "Jump against Δf (single conductor, instant)"),
        ("table", ["support", "slope [-]", "intercept [m]", "R²", "largest residual [m]"],
         [[f.support, f"{f.slope:.4f}", f"{f.intercept:.4f}", f"{f.r2:.5f}",
           f"{f.max_residual_m:.4f}"] for f in result.fits]),
        ("h", level + 1, "The published trends, per support"),
        ("table", ["trend", "support", "verdict", "deciding numbers"],
         [[v.trend, v.support, v.verdict, v.numbers] for v in result.verdicts]),
        ("h", level + 1, "How far instant shedding (and so the lumped model) misstates"),
        ("p", "instant / propagating from mid-span at the slowest and the fastest speed; above "
              "1 the instant shed overstates (— : a single conductor has no bundle to rotate and "
              "no spacer)."),
        ("table", ["support", "bundle", "jump", "rotation", "spacer force", "support tension"],
         [[s, b, *(_ratios(row[k]) for k in row)] for (s, b), row in result.overstatement.items()]),
    ]
    if result.cross_checks:
        out += [("h", level + 1, "Engine cross-check (jump at mid-span)"),
                ("table", ["support", "bundle", "speed [m/s]", "reference [m]", "multibody [m]",
                           "rel. diff"],
                 [[s, b, _speed(v), f"{r:.5f}", f"{m:.5f}", f"{(m - r) / r:+.2e}"]
                  for s, b, v, r, m in result.cross_checks])]
    out += [("img", FIGURE, CAPTION)]
    if result.failed:
        out.append(("p", f"{len(result.failed)} runs did not succeed: " + ", ".join(
            f"{p.support} {p.bundle} {p.ice_mm:g} mm {_speed(p.speed)} ({p.record.status})"
            for p in result.failed)))
    out += [("h", level + 1, "Every run"),
            ("table", ["part", "support", "bundle", "ice [mm]", "speed [m/s]", "start",
                       "jump mid [m]", "max jump [m]", "at", "rotation [deg]", "force [N]",
                       "support [N]", "status"],
             [[p.part, p.support, p.bundle, f"{p.ice_mm:g}", _speed(p.speed), f"{p.start:g}",
               f"{p.metric('jump_at_reporting_station_m'):.3f}", f"{p.metric('max_jump_m'):.3f}",
               f"{p.metric('jump_station'):.2f}", _number(p.metric('max_rotation_deg'), ".1f"),
               _number(p.metric('max_spacer_force_N'), ".0f"),
               f"{p.metric('max_support_tension_N'):.0f}",
               p.record.status] for p in result.points])]
    return out


def _summary(result: SheddingResult) -> dict:
    """What the reproduction report quotes: the fits, the verdicts and the run counts."""
    return {"runs": len(result.points), "failed": len(result.failed),
            "segments": result.plan.segments, "t_end_s": result.plan.t_end,
            "fits": [[f.support, f"{f.slope:.4f}", f"{f.r2:.5f}", f"{f.max_residual_m:.4f}"]
                     for f in result.fits],
            "verdicts": [[v.trend, v.support, v.verdict, v.numbers] for v in result.verdicts]}


def reproduction_section(out_dir: Path) -> list:
    """Blocks for the reproduction report: the shedding study's fits and verdicts if it ran in
    ``out_dir``, else a line saying how to produce them."""
    head = [("h", 2, "Jump height, the wave and the supports (docs/model.md §16)")]
    summary = read_summary(Path(out_dir) / SUMMARY_FILE)
    try:
        fits, verdicts = summary["fits"], summary["verdicts"]
    except (KeyError, TypeError):   # missing, not JSON (None), or not this study's
        return head + [not_yet_produced("shedding", "shedding")]
    out = head + [
        ("p", f"From spacer-xcheck shedding ({summary['runs']} span runs, N = "
              f"{summary['segments']}, t_end = {summary['t_end_s']:g} s; full tables in "
              "shedding.md):"),
        ("table", ["support", "jump/Δf slope [-]", "R²", "largest residual [m]"], fits),
        ("table", ["trend", "support", "verdict", "deciding numbers"], verdicts)]
    if summary.get("failed"):
        out.append(("p", f"{summary['failed']} runs did not succeed (listed in shedding.md)."))
    if (Path(out_dir) / FIGURE).is_file():
        out.append(("img", FIGURE, CAPTION))
    return out


def write_shedding(result: SheddingResult, out_dir: Path) -> list[Path]:
    """shedding.csv, shedding.png, shedding.md, shedding.html and :data:`SUMMARY_FILE`."""
    out_dir = Path(out_dir)
    write_csv(result, out_dir / "shedding.csv")
    plot(result, out_dir / FIGURE)
    documents = write_document(out_dir, "shedding", blocks(result),
                               "Jump height, the wave and the supports")
    write_summary(out_dir / SUMMARY_FILE, _summary(result))
    return [out_dir / "shedding.csv", out_dir / FIGURE, *documents, out_dir / SUMMARY_FILE]
