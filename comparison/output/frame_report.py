"""The frame study (:mod:`comparison.studies.frame_adequacy`) as files: frame.csv (every run),
frame.png (the grid and the hinge sweep), frame.md / frame.html (verdicts, tables) and
frame_summary.json (what the reproduction report quotes)."""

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
    from comparison.studies.frame_adequacy import FrameResult

FIGURE = "frame.png"
SUMMARY_FILE = "frame_summary.json"
CAPTION = ("Top: the frame against the bars on the paper's grid, default hinge: peak clamp force "
           "frame / bars (left) and max rotation frame − bars (right; the grey band is the 2° "
           "bar); filled markers where an arm reached its stop. Bottom: peak clamp force of the frame over "
           "the published hinges at 30 mm, per block angle, against K_θ (filled: an arm reached "
           "its stop); the dashed line is the bars' peak")
COLUMNS = ("part", "model", "bundle", "ice_mm", "hinge_stiffness_Nm_rad", "block_angle_deg",
           "status", "max_rotation_deg", "static_rotation_deg", "max_clamp_force_N",
           "max_hinge_rotation_deg", "time_blocked_s", "wall_time_s")
LABELS = {"max_rotation_deg": "max rotation", "static_rotation_deg": "static rotation",
          "max_clamp_force_N": "peak clamp force"}
MARKERS = {"twin": "o", "triple": "^", "quad": "D"}
COLOURS = {"twin": "tab:blue", "triple": "tab:orange", "quad": "tab:green"}


def _hinge(value: float, unit: str = "") -> str:
    return "default" if math.isnan(value) else f"{value:g}{unit}"


def write_csv(result: FrameResult, path: Path) -> None:
    """Every run, one row, :data:`COLUMNS` (NaN hinge: the §15 default)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for p in result.points:
        writer.writerow([p.part, p.model, p.bundle, f"{p.ice_mm:g}", _hinge(p.hinge_stiffness),
                         _hinge(p.block_angle_deg), p.record.status,
                         *(f"{p.metric(k):.6g}" for k in COLUMNS[7:12]),
                         f"{p.record.wall_time_s:.2f}"])
    write_atomic(path, buffer.getvalue().encode("utf-8"))


def plot(result: FrameResult, path: Path) -> None:
    """The panels of :data:`CAPTION`."""
    from matplotlib.ticker import FuncFormatter

    from comparison.output.plots.style import plt, save_figure, tight_layout

    plain = FuncFormatter(lambda value, _: f"{value:g}")  # 20, not 2 x 10^1, on the log axes
    # Minor ticks labelled at 2, 3 and 5 of each decade only: all nine overlap.
    sparse = FuncFormatter(lambda value, _: f"{value:g}" if f"{value:.0e}"[0] in "235" else "")

    sweep = [b for b in result.plan.sweep_bundles if any(r.bundle == b for r in result.spike)]
    fig = plt.figure(figsize=(11, 8.0 if sweep else 4.2))
    rows = 2 if sweep else 1
    ratio_ax, rotation_ax = fig.add_subplot(rows, 2, 1), fig.add_subplot(rows, 2, 2)
    for bundle in result.plan.bundles:
        pairs = [(result.grid_point("bars", bundle, t), result.grid_point("frame", bundle, t))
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
    cmap = plt.get_cmap("viridis")
    angles = result.plan.block_angles_deg
    for k, bundle in enumerate(sweep):
        ax = fig.add_subplot(2, 2, 3 + k)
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
        ax.set_title(f"{bundle}, {result.plan.sweep_ice_mm:g} mm", fontsize=10)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    tight_layout(fig)
    save_figure(fig, path, tight=False, dpi=110)


def _sufficiency_rows(result: FrameResult) -> list[list[str]]:
    rows = []
    for s in result.suffices:
        unit = "°" if "rotation" in s.metric else ""
        bar = f"{s.tolerance:g}°" if unit else f"{100 * s.tolerance:g} %"
        largest = f"{s.largest:.2f}°" if unit else f"{100 * s.largest:.0f} %"
        where = ", ".join(f"{b} {t:g} mm ({d:+.2f}°)" if unit else f"{b} {t:g} mm ({d:+.0%})"
                          for b, t, d in s.outside) or "none"
        rows.append([LABELS.get(s.metric, s.metric), bar, f"{len(s.within)} of {s.total}",
                     largest, where])
    return rows


def _grid_rows(result: FrameResult) -> list[list[str]]:
    rows = []
    for bundle in result.plan.bundles:
        for t in result.plan.thicknesses_mm:
            bars, frame = result.grid_point("bars", bundle, t), result.grid_point("frame", bundle, t)
            if bars is None or frame is None:
                continue
            rows.append([bundle, f"{t:g}", f"{bars.metric('max_clamp_force_N'):.0f}",
                         f"{frame.metric('max_clamp_force_N'):.0f}",
                         f"{bars.metric('max_rotation_deg'):.2f} / {frame.metric('max_rotation_deg'):.2f}",
                         f"{bars.metric('static_rotation_deg'):.2f} / "
                         f"{frame.metric('static_rotation_deg'):.2f}",
                         f"{frame.metric('max_hinge_rotation_deg'):.2f}"
                         + (" (stop)" if frame.reached_stop else "")])
    return rows


def _claim_rows(result: FrameResult) -> list[list[str]]:
    bars, frame = result.claims.get("bars", {}), result.claims.get("frame", {})
    return [[number, bars[number].verdict if number in bars else "—",
             frame[number].verdict if number in frame else "—",
             frame[number].brief if number in frame else ""]
            for number in sorted(set(bars) | set(frame))]


def blocks(result: FrameResult, *, level: int = 1) -> list[tuple]:
    """Verdicts, the grid table, the spike over the hinges, the claims and every run."""
    from comparison.studies.frame_adequacy import spike_verdict

    plan = result.plan
    t_end = "the engine's default end time (60 s)" if plan.t_end is None else \
        f"t_end = {plan.t_end:g} s"
    out = [
        ("h", level, "Where the bars suffice: the bars against the frame (docs/model.md §15)"),
        ("p", f"{len(result.points)} points, lumped formulation, reference engine at its default "
              f"method and {t_end} ({result.n_run} runs computed, {result.n_cached} from the "
              "store). The bars suffice for a metric where they are within 2° (a rotation) or "
              "5 % (a force) of the frame with the default hinge (K_θ 1000 N m/rad, ψ_b = Δl_0/a "
              "= 4.77°). The clamp force is the largest pin force on a subconductor. The frame "
              "in the span formulation is not built: this compares the lumped models only."),
        ("table", ["metric", "bar", "bars suffice at", "largest difference", "where not"],
         _sufficiency_rows(result)),
        ("h", level + 1, "The paper's grid"),
        ("table", ["bundle", "ice [mm]", "clamp force bars [N]", "clamp force frame [N]",
                   "max rotation bars / frame [deg]", "static rotation bars / frame [deg]",
                   "max hinge rotation [deg]"], _grid_rows(result)),
    ]
    if result.spike:
        out.append(("h", level + 1, "The impact spike over the published hinges"))
        out += [("p", f"{b}, {plan.sweep_ice_mm:g} mm: the spike "
                      f"{spike_verdict(result.spike, b)}.")
                for b in plan.sweep_bundles if any(r.bundle == b for r in result.spike)]
        out += [("table", ["bundle", "K_θ [N m/rad]", "ψ_b [deg]", "peak clamp force [N]",
                           "frame / bars", "max hinge rotation [deg]", "max rotation [deg]"],
                 [[r.bundle, f"{r.hinge_stiffness:g}", f"{r.block_angle_deg:g}",
                   f"{r.clamp_force_N:.0f}", f"{r.ratio:.2f}",
                   f"{r.max_hinge_rotation_deg:.2f}" + (" (stop)" if r.reached_stop else ""),
                   f"{r.max_rotation_deg:.2f}"] for r in result.spike])]
    if result.claims.get("frame"):
        out += [("h", level + 1, "The paper's force claims under each spacer model"),
                ("table", ["claim", "bars", "frame", "frame: deciding numbers"],
                 _claim_rows(result))]
    out.append(("img", FIGURE, CAPTION))
    if result.failed:
        out.append(("p", f"{len(result.failed)} runs did not succeed: " + ", ".join(
            f"{p.model} {p.bundle} {p.ice_mm:g} mm K_θ {_hinge(p.hinge_stiffness)} ψ_b "
            f"{_hinge(p.block_angle_deg)} ({p.record.status})" for p in result.failed)))
    return out


def _summary(result: FrameResult) -> dict:
    """What the reproduction report quotes: the verdict rows, the spike, the claims."""
    from comparison.studies.frame_adequacy import spike_verdict

    return {"runs": len(result.points), "failed": len(result.failed),
            "sufficiency": _sufficiency_rows(result),
            "spike": [[b, spike_verdict(result.spike, b)] for b in result.plan.sweep_bundles],
            "claims": _claim_rows(result)}


def reproduction_section(out_dir: Path) -> list:
    """Blocks for the reproduction report: the frame study's verdicts if it ran in ``out_dir``,
    else a line saying how to produce them."""
    head = [("h", 2, "Where the bars suffice: the frame with hinged arms (docs/model.md §15)")]
    summary = read_summary(Path(out_dir) / SUMMARY_FILE)
    try:
        rows, spike, claims = summary["sufficiency"], summary["spike"], summary["claims"]
    except (KeyError, TypeError):   # missing, not JSON (None), or not this study's
        return head + [not_yet_produced("frame", "frame")]
    out = head + [
        ("p", f"From spacer-xcheck frame ({summary['runs']} points; full tables in frame.md):"),
        ("table", ["metric", "bar", "bars suffice at", "largest difference", "where not"], rows)]
    out += [("p", f"{b}: the impact spike {text}.") for b, text in spike]
    if claims:
        out.append(("table", ["claim", "bars", "frame", "frame: deciding numbers"], claims))
    if summary.get("failed"):
        out.append(("p", f"{summary['failed']} runs did not succeed (listed in frame.md)."))
    if (Path(out_dir) / FIGURE).is_file():
        out.append(("img", FIGURE, CAPTION))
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
