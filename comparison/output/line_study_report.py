"""A work-precision study by method lines (:mod:`comparison.studies.line_study`: the frame's,
the span's) as files: a CSV of every point, the error-against-CPU-time chart, and a
Markdown/HTML summary."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

from comparison.files import write_atomic
from comparison.output.document import write_document

if TYPE_CHECKING:  # annotations only
    from comparison.studies.line_study import LineStudy

COLUMNS = ("line", "engine", "method", "parameter", "value", "status", "cpu_s", "wall_s",
           "steps")
"""The CSV's first columns; one ``<measure>_err`` column per measure of the design follows."""


def stem(result: LineStudy) -> str:
    """File stem of one scene's study, e.g. ``work_precision_frame_quad_30mm``."""
    return (f"work_precision_{result.design.name}_{result.scene.bundle}_"
            f"{result.scene['ice.thickness'] * 1000:g}mm")


def write_csv(result: LineStudy, path: Path) -> None:
    """Every point, one row: :data:`COLUMNS`, then the relative error of every measure (NaN for
    a failed point)."""
    measures = list(result.design.measures)
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow([*COLUMNS, *(f"{m}_err" for m in measures)])
    for p in result.points:
        writer.writerow([p.line.label, p.line.engine, p.line.method, p.line.parameter,
                         f"{p.value:g}", p.record.status, f"{p.cpu_s:.3f}",
                         f"{p.record.wall_time_s:.3f}", p.record.solver_stats.get("steps", ""),
                         *(f"{p.errors[m]:.3e}" for m in measures)])
    write_atomic(path, buffer.getvalue().encode("utf-8"))


def plot(result: LineStudy, path: Path) -> None:
    """One panel per measure: relative error against CPU time, one line per method line; the
    reference's noise floor dashed, the engine bar dotted."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    from comparison.output.plots.style import plt, save_figure, tight_layout
    design = result.design
    lines = list(dict.fromkeys(p.line.label for p in result.points))
    colours = dict(zip(lines, plt.get_cmap("tab10").colors))
    fig, axes = plt.subplots(1, len(design.measures), figsize=(13, 4.3), sharex=True)
    floor = 1e-12
    for ax, measure in zip(axes, design.measures):
        for label in lines:
            pts = [p for p in result.points if p.line.label == label and p.record.ok]
            if not pts:
                continue
            marker = "o" if pts[0].line.engine == "reference" else "s"
            ax.plot([p.cpu_s for p in pts], [max(p.errors[measure], floor) for p in pts],
                    "-", marker=marker, ms=4, color=colours[label], label=label)
        noise = result.noise[measure]
        if math.isfinite(noise) and noise > 0:
            ax.axhline(noise, color="k", ls="--", lw=0.8, label="reference noise floor")
        ax.axhline(design.bar(measure, result.reference.metrics), color="tab:red", ls=":", lw=1.0, label="engine bar")
        ax.set_xscale("log")
        ax.set_yscale("log")
        # 1, 2, 5, 10 s on the time axis, not 2 x 10^0 ... overprinted.
        ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(
            lambda value, _: f"{value:g}" if f"{value:.0e}"[0] in "25" else ""))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("CPU time per run [s]")
        ax.set_ylabel(f"relative error, {design.label(measure)} [-]")
        ax.grid(alpha=0.3, which="both")
    axes[-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
    scene = result.scene
    fig.suptitle(f"{design.title.capitalize()}, {scene.bundle} {scene['ice.thickness'] * 1000:g} mm, "
                 f"t_end {result.t_end:g} s: error against CPU time", fontsize=11)
    tight_layout(fig)
    save_figure(fig, path, tight=False, dpi=110)


def blocks(result: LineStudy) -> list[tuple]:
    """The reference, then per line its points and its cheapest point inside the engine bar."""
    from comparison.studies.line_study import cheapest_within_bar

    design = result.design
    measures = list(design.measures)
    scene = result.scene
    ref = result.reference
    lines = []
    for p in result.points:  # the lines in study order (a Line holds a dict: not hashable)
        if p.line not in lines:
            lines.append(p.line)
    rows = []
    for line in lines:
        best = cheapest_within_bar(result, line)
        failed = [p for p in result.line_points(line) if not p.record.ok]
        rows.append([line.label, line.parameter,
                     "none" if best is None else f"{best.value:g}",
                     "" if best is None else f"{best.cpu_s:.2f}",
                     ", ".join(f"{p.value:g}: {p.record.status}" for p in failed) or "—"])
    labels = [design.label(m) for m in measures]

    def value(measure: str) -> str:
        key = design.metric(measure)
        number = ref.metrics[key]
        return f"{number:.4f}°" if key.endswith("_deg") else f"{number:.1f} N"

    return [
        ("h", 1, f"Work-precision on the {design.title}, {scene.bundle} "
                 f"{scene['ice.thickness'] * 1000:g} mm (docs/model.md {design.section})"),
        ("p", f"{len(result.points)} points ({result.n_run} runs computed, {result.n_cached} from "
              f"the store), t_end = {result.t_end:g} s. Reference: {design.reference_method} at "
              f"rtol {ref.settings.get('rtol', math.nan):g}: "
              + ", ".join(f"{design.label(m)} {value(m)}" for m in measures)
              + "; its check one decade looser differs by "
              + ", ".join(f"{result.noise[m]:.1e} ({design.label(m)})" for m in measures)
              + " (the noise floor). Time: the worker's CPU time of the whole run."),
        ("h", 2, "The cheapest point inside the engine bar (0.05°, 0.5 %), per line"),
        ("table", ["line", "swept", "setting", "CPU [s]", "failed points"], rows),
        ("h", 2, "Every point"),
        ("table", ["line", "setting", "status", "CPU [s]", "steps", *labels],
         [[p.line.label, f"{p.value:g}", p.record.status, f"{p.cpu_s:.2f}",
           str(p.record.solver_stats.get("steps", "")),
           *(f"{p.errors[m]:.1e}" for m in measures)] for p in result.points]),
        ("img", f"{stem(result)}.png",
         "Relative error of the " + ", the ".join(labels[:-1]) + f" and the {labels[-1]} "
         f"against CPU time per run; {design.markers}. Dashed: the reference's noise floor; "
         "dotted: the engine bar. An error of zero (the same static equilibrium to round-off) "
         "is drawn at 1e-12"),
    ]


def write_line_study(result: LineStudy, out_dir: Path) -> list[Path]:
    """``<stem>.csv``, ``<stem>.png``, ``<stem>.md`` and ``<stem>.html``."""
    out_dir = Path(out_dir)
    name = stem(result)
    write_csv(result, out_dir / f"{name}.csv")
    plot(result, out_dir / f"{name}.png")
    documents = write_document(out_dir, name, blocks(result),
                               f"Work-precision, {result.design.name}, {result.scene.bundle}")
    return [out_dir / f"{name}.csv", out_dir / f"{name}.png", *documents]
