"""The frame study (:mod:`comparison.studies.frame_adequacy`) as files: frame.csv (every run),
frame.png (the grid of each formulation and the hinge sweep), frame.md / frame.html (verdicts,
tables, a section per formulation) and frame_summary.json (what the reproduction report
quotes)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from comparison.files import write_atomic
from comparison.output.document import write_document
from comparison.output.study_summary import not_yet_produced, read_summary, write_summary

if TYPE_CHECKING:  # annotations only
    from comparison.studies.frame_adequacy import FrameResult

FIGURE = "frame.png"
SUMMARY_FILE = "frame_summary.json"
COLUMNS = ("part", "formulation", "model", "bundle", "ice_mm", "hinge_stiffness_Nm_rad",
           "block_angle_deg", "status", "max_rotation_deg", "static_rotation_deg",
           "max_clamp_force_N", "max_hinge_rotation_deg", "time_blocked_s", "wall_time_s")
METRIC_COLUMNS = COLUMNS[8:13]
"""The columns read off each run's metrics."""
TITLES = {"lumped": "Lumped formulation",
          "span": "Span formulation (a frame at every spacer station)"}
LABELS = {"max_rotation_deg": "max rotation", "static_rotation_deg": "static rotation",
          "max_clamp_force_N": "peak clamp force"}
MARKERS = {"twin": "o", "triple": "^", "quad": "D"}
COLOURS = {"twin": "tab:blue", "triple": "tab:orange", "quad": "tab:green"}


def _hinge(value: float, unit: str = "") -> str:
    return "default" if math.isnan(value) else f"{value:g}{unit}"


def caption(formulations: Sequence[str], sweep: bool) -> str:
    """The figure's caption: one row per formulation of the grid, the hinge sweep below."""
    where = "Top" if len(formulations) == 1 else "Rows"
    text = (f"{where} ({', then '.join(formulations)}): the frame against the bars on the paper's "
            "grid, default hinge: peak clamp force frame / bars (left) and max rotation frame − "
            "bars (right; the grey band is the 2° bar); filled markers where an arm reached its "
            "stop")
    if sweep:
        text += (". Bottom: peak clamp force of the lumped frame over the published hinges at "
                 "30 mm, per block angle, against K_θ (filled: an arm reached its stop); the "
                 "dashed line is the bars' peak")
    return text


def write_csv(result: FrameResult, path: Path) -> None:
    """Every run, one row, :data:`COLUMNS` (NaN hinge: the §15 default)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for p in result.points:
        writer.writerow([p.part, p.formulation, p.model, p.bundle, f"{p.ice_mm:g}",
                         _hinge(p.hinge_stiffness), _hinge(p.block_angle_deg), p.record.status,
                         *(f"{p.metric(k):.6g}" for k in METRIC_COLUMNS),
                         f"{p.record.wall_time_s:.2f}"])
    write_atomic(path, buffer.getvalue().encode("utf-8"))


def _grid_panels(result: FrameResult, formulation: str, ratio_ax, rotation_ax, plain,
                 sparse) -> None:
    """One formulation's row: clamp force frame / bars and max rotation frame − bars."""
    for bundle in result.plan.bundles:
        pairs = [(result.grid_point("bars", bundle, t, formulation),
                  result.grid_point("frame", bundle, t, formulation))
                 for t in result.plan.thicknesses_mm]
        pairs = [(b, f) for b, f in pairs if b is not None and f is not None and b.ok and f.ok]
        if not pairs:
            continue
        ice = [f.ice_mm for _, f in pairs]
        ratio = [f.metric("max_clamp_force_N") / b.metric("max_clamp_force_N") for b, f in pairs]
        style = dict(color=COLOURS.get(bundle), marker=MARKERS.get(bundle, "o"))
        ratio_ax.plot(ice, ratio, "-", label=bundle, mfc="none", **style)
        rotation = [f.metric("max_rotation_deg") - b.metric("max_rotation_deg") for b, f in pairs]
        rotation_ax.plot(ice, rotation, "-", label=bundle, mfc="none", **style)
        for ax, values in ((ratio_ax, ratio), (rotation_ax, rotation)):
            stopped = [(t, v) for (_, f), t, v in zip(pairs, ice, values) if f.reached_stop]
            if stopped:
                ax.plot(*zip(*stopped), ls="none", **style)
    ratio_ax.axhline(1.0, color="k", lw=0.8)
    ratio_ax.set_yscale("log")
    ratio_ax.yaxis.set_major_formatter(plain)
    ratio_ax.yaxis.set_minor_formatter(sparse)
    ratio_ax.set_xlabel("radial ice thickness [mm]")
    ratio_ax.set_ylabel("peak clamp force, frame / bars [-]")
    ratio_ax.legend(loc="upper left")
    ratio_ax.grid(alpha=0.3, which="both")
    rotation_ax.axhspan(-2.0, 2.0, color="0.9", zorder=0)
    rotation_ax.axhline(0.0, color="k", lw=0.8)
    rotation_ax.set_xlabel("radial ice thickness [mm]")
    rotation_ax.set_ylabel("max rotation, frame − bars [deg]")
    rotation_ax.legend(loc="lower left")
    rotation_ax.grid(alpha=0.3)
    for ax in (ratio_ax, rotation_ax):
        ax.set_title(f"{formulation} formulation", fontsize=10)


def plot(result: FrameResult, path: Path) -> None:
    """The panels of :func:`caption`."""
    from matplotlib.ticker import FuncFormatter

    from comparison.output.plots.style import plt, save_figure, tight_layout

    plain = FuncFormatter(lambda value, _: f"{value:g}")  # 20, not 2 x 10^1, on the log axes
    # Minor ticks labelled at 2, 3 and 5 of each decade only: all nine overlap.
    sparse = FuncFormatter(lambda value, _: f"{value:g}" if f"{value:.0e}"[0] in "235" else "")

    sweep = [b for b in result.plan.sweep_bundles if any(r.bundle == b for r in result.spike)]
    formulations = result.plan.formulations
    rows = len(formulations) + math.ceil(len(sweep) / 2)   # two sweep panels a row
    fig = plt.figure(figsize=(11, 4.0 * rows + 0.2))
    first: tuple = (None, None)
    for k, formulation in enumerate(formulations):
        # One y scale down each column, so the rows compare the formulations at a glance.
        ratio_ax = fig.add_subplot(rows, 2, 2 * k + 1, sharey=first[0])
        rotation_ax = fig.add_subplot(rows, 2, 2 * k + 2, sharey=first[1])
        first = first if k else (ratio_ax, rotation_ax)
        _grid_panels(result, formulation, ratio_ax, rotation_ax, plain, sparse)
    cmap = plt.get_cmap("viridis")
    angles = result.plan.block_angles_deg
    for k, bundle in enumerate(sweep):
        ax = fig.add_subplot(rows, 2, 2 * len(formulations) + 1 + k)
        mine = [r for r in result.spike if r.bundle == bundle]
        for a, angle in enumerate(angles):
            rs = sorted((r for r in mine if r.block_angle_deg == angle),
                        key=lambda r: r.hinge_stiffness)
            if not rs:
                continue
            colour = cmap(0.85 * a / max(1, len(angles) - 1))  # viridis' yellow end is unreadable
            ax.plot([r.hinge_stiffness for r in rs], [r.clamp_force_N / 1e3 for r in rs], "-o",
                    color=colour, mfc="none", label=f"ψ_b = {angle:g}°")
            hit = [(r.hinge_stiffness, r.clamp_force_N / 1e3) for r in rs if r.reached_stop]
            if hit:
                ax.plot(*zip(*hit), "o", color=colour)
        ax.axhline(mine[0].bars_clamp_force_N / 1e3, color="k", ls="--", lw=1,
                   label="bars")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(sparse)
        ax.set_xlabel("hinge stiffness K_θ [N m/rad]")
        ax.set_ylabel("peak clamp force [kN]")
        ax.set_title(f"{bundle}, {result.plan.sweep_ice_mm:g} mm (lumped)", fontsize=10)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    tight_layout(fig)
    save_figure(fig, path, tight=False, dpi=110)


def _sufficiency_rows(result: FrameResult, formulation: str) -> list[list[str]]:
    rows = []
    for s in result.suffices[formulation]:
        unit = "°" if "rotation" in s.metric else ""
        bar = f"{s.tolerance:g}°" if unit else f"{100 * s.tolerance:g} %"
        largest = f"{s.largest:.2f}°" if unit else f"{100 * s.largest:.0f} %"
        where = ", ".join(f"{b} {t:g} mm ({d:+.2f}°)" if unit else f"{b} {t:g} mm ({d:+.0%})"
                          for b, t, d in s.outside) or "none"
        rows.append([LABELS.get(s.metric, s.metric), bar, f"{len(s.within)} of {s.total}",
                     largest, where])
    return rows


def _grid_rows(result: FrameResult, formulation: str) -> list[list[str]]:
    rows = []
    for bundle in result.plan.bundles:
        for t in result.plan.thicknesses_mm:
            bars = result.grid_point("bars", bundle, t, formulation)
            frame = result.grid_point("frame", bundle, t, formulation)
            if bars is None or frame is None:
                continue
            force_bars, force_frame = (bars.metric("max_clamp_force_N"),
                                       frame.metric("max_clamp_force_N"))
            rows.append([bundle, f"{t:g}", f"{force_bars:.0f}", f"{force_frame:.0f}",
                         f"{force_frame / force_bars:.2f}",
                         f"{bars.metric('max_rotation_deg'):.2f} / {frame.metric('max_rotation_deg'):.2f}",
                         f"{bars.metric('static_rotation_deg'):.2f} / "
                         f"{frame.metric('static_rotation_deg'):.2f}",
                         f"{frame.metric('max_hinge_rotation_deg'):.2f}"
                         + (" (stop)" if frame.reached_stop else "")])
    return rows


GRID_HEADER = ["bundle", "ice [mm]", "clamp force bars [N]", "clamp force frame [N]",
               "frame / bars", "max rotation bars / frame [deg]",
               "static rotation bars / frame [deg]", "max hinge rotation [deg]"]
SUFFICIENCY_HEADER = ["metric", "bar", "bars suffice at", "largest difference", "where not"]
CLAIMS_HEADER = ["claim", "bars", "frame", "frame: deciding numbers"]


def _claim_rows(result: FrameResult, formulation: str) -> list[list[str]]:
    claims = result.claims[formulation]
    bars, frame = claims.get("bars", {}), claims.get("frame", {})
    return [[number, bars[number].verdict if number in bars else "—",
             frame[number].verdict if number in frame else "—",
             frame[number].brief if number in frame else ""]
            for number in sorted(set(bars) | set(frame))]


def _grid_spike(result: FrameResult, formulation: str) -> list[list[str]]:
    """(bundle, the sentence of :func:`spike_verdict` over the grid's thicknesses)."""
    from comparison.studies.frame_adequacy import grid_spike_rows, spike_verdict

    rows = grid_spike_rows(result.points, formulation)
    return [[b, spike_verdict(rows, b, "thicknesses")] for b in result.plan.bundles
            if any(r.bundle == b for r in rows)]


_READING = {
    "lumped": "",
    "span": (" In the span the rotations are the reporting station's (the spacer nearest "
             "mid-span) and the clamp force is the largest over every station: the bars' the "
             "net 3-D member force on a clamped node, the frame's its planar pin force "
             "(docs/model.md §15.4)."),
}


def _formulation_blocks(result: FrameResult, formulation: str, level: int) -> list[tuple]:
    out = [("h", level + 1, TITLES[formulation]),
           ("table", SUFFICIENCY_HEADER, _sufficiency_rows(result, formulation))]
    spike = _grid_spike(result, formulation)
    if spike:
        out.append(("p", "The frame's peak clamp force against the bars' on the grid: " + "; ".join(
            f"{b}: {text}" for b, text in spike) + "." + _READING[formulation]))
    out.append(("table", GRID_HEADER, _grid_rows(result, formulation)))
    if result.claims[formulation].get("frame"):
        out += [("p", f"The paper's force claims under each spacer model ({formulation}):"),
                ("table", CLAIMS_HEADER, _claim_rows(result, formulation))]
    return out


def blocks(result: FrameResult, *, level: int = 1) -> list[tuple]:
    """Verdicts, the grid table and the claims per formulation, the spike over the hinges, every
    run."""
    from comparison.studies.frame_adequacy import spike_verdict

    plan = result.plan
    t_end = "the engine's default end time (60 s)" if plan.t_end is None else \
        f"t_end = {plan.t_end:g} s"
    out = [
        ("h", level, "Where the bars suffice: the bars against the frame (docs/model.md §15)"),
        ("p", f"{len(result.points)} points, {' and '.join(plan.formulations)} formulation"
              f"{'s' if len(plan.formulations) > 1 else ''}, reference engine at its default "
              f"method of each formulation and {t_end} ({result.n_run} runs computed, "
              f"{result.n_cached} from the store). The bars suffice for a metric where they are "
              "within 2° (a rotation) or 5 % (a force) of the frame with the default hinge "
              "(K_θ 1000 N m/rad, ψ_b = Δl_0/a = 4.77°), bars against frame of the same "
              "formulation. The clamp force is the largest pin force on a subconductor."
              + ("" if "span" in plan.formulations else
                 " The span formulation runs with --formulations lumped,span.")),
    ]
    for formulation in plan.formulations:
        out += _formulation_blocks(result, formulation, level)
    if result.spike:
        out.append(("h", level + 1, "The impact spike over the published hinges (lumped)"))
        out += [("p", f"{b}, {plan.sweep_ice_mm:g} mm: the spike "
                      f"{spike_verdict(result.spike, b)}.")
                for b in plan.sweep_bundles if any(r.bundle == b for r in result.spike)]
        out += [("table", ["bundle", "K_θ [N m/rad]", "ψ_b [deg]", "peak clamp force [N]",
                           "frame / bars", "max hinge rotation [deg]", "max rotation [deg]"],
                 [[r.bundle, f"{r.hinge_stiffness:g}", f"{r.block_angle_deg:g}",
                   f"{r.clamp_force_N:.0f}", f"{r.ratio:.2f}",
                   f"{r.max_hinge_rotation_deg:.2f}" + (" (stop)" if r.reached_stop else ""),
                   f"{r.max_rotation_deg:.2f}"] for r in result.spike])]
    out.append(("img", FIGURE, caption(plan.formulations, bool(result.spike))))
    if result.failed:
        out.append(("p", f"{len(result.failed)} runs did not succeed: " + ", ".join(
            f"{p.formulation} {p.model} {p.bundle} {p.ice_mm:g} mm K_θ "
            f"{_hinge(p.hinge_stiffness)} ψ_b {_hinge(p.block_angle_deg)} ({p.record.status})"
            for p in result.failed)))
    return out


def _summary(result: FrameResult) -> dict:
    """What the reproduction report quotes: per formulation the verdict rows, the grid's spike
    and the claims; the hinge sweep's spike; the caption."""
    from comparison.studies.frame_adequacy import spike_verdict

    return {"runs": len(result.points), "failed": len(result.failed),
            "formulations": {f: {"sufficiency": _sufficiency_rows(result, f),
                                 "grid_spike": _grid_spike(result, f),
                                 "claims": _claim_rows(result, f)}
                             for f in result.plan.formulations},
            "spike": [[b, spike_verdict(result.spike, b)] for b in result.plan.sweep_bundles],
            "caption": caption(result.plan.formulations, bool(result.spike))}


def reproduction_section(out_dir: Path) -> list:
    """Blocks for the reproduction report: the frame study's verdicts if it ran in ``out_dir``,
    else a line saying how to produce them."""
    head = [("h", 2, "Where the bars suffice: the frame with hinged arms (docs/model.md §15)")]
    summary = read_summary(Path(out_dir) / SUMMARY_FILE)
    try:
        parts, spike = summary["formulations"], summary["spike"]
        tables = {f: (part["sufficiency"], part["grid_spike"], part["claims"])
                  for f, part in parts.items()}
    except (KeyError, TypeError, AttributeError):   # missing, not JSON, or not this study's
        return head + [not_yet_produced("frame", "frame")]
    out = head + [("p", f"From spacer-xcheck frame ({summary['runs']} points; full tables in "
                        "frame.md):")]
    for formulation, (rows, grid_spike, claims) in tables.items():
        out += [("p", f"{TITLES.get(formulation, formulation)}:"),
                ("table", SUFFICIENCY_HEADER, rows)]
        out += [("p", f"{b}, the frame's clamp force on the grid: {text}.")
                for b, text in grid_spike]
        if claims:
            out.append(("table", CLAIMS_HEADER, claims))
    out += [("p", f"{b} (lumped, over the hinges): the impact spike {text}.") for b, text in spike]
    if summary.get("failed"):
        out.append(("p", f"{summary['failed']} runs did not succeed (listed in frame.md)."))
    if (Path(out_dir) / FIGURE).is_file():
        out.append(("img", FIGURE, summary.get("caption", "")))
    return out


def write_frame(result: FrameResult, out_dir: Path) -> list[Path]:
    """frame.csv, frame.png, frame.md, frame.html and :data:`SUMMARY_FILE`."""
    out_dir = Path(out_dir)
    write_csv(result, out_dir / "frame.csv")
    plot(result, out_dir / FIGURE)
    documents = write_document(out_dir, "frame", blocks(result),
                               "Where the bars suffice: the frame with hinged arms")
    write_summary(out_dir / SUMMARY_FILE, _summary(result))
    return [out_dir / "frame.csv", out_dir / FIGURE, *documents, out_dir / SUMMARY_FILE]
