"""The frame's stability study (:mod:`comparison.studies.frame_stability`) as files: a CSV of every
probe, the map of predicted limits and probes against the stop stiffness, and a summary."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

from comparison.files import write_atomic
from comparison.output.document import write_document

if TYPE_CHECKING:  # annotations only
    from comparison.studies.frame_stability import FrameStability

COLUMNS = ("stop_factor", "stop_stiffness_Nm_rad", "max_eigenvalue_1_s", "method",
           "predicted_step_s", "probe_factor", "probe_step_s", "class", "verdict")
KIND_STYLE = {"accurate": ("o", "tab:green"), "inaccurate": ("o", "tab:orange"),
              "diverged": ("x", "tab:red")}


def stem(result: FrameStability) -> str:
    return f"stability_frame_{result.bundle}_{result.ice_mm:g}mm"


def write_csv(result: FrameStability, path: Path) -> None:
    """One row per probe (a method not probed: one row without a probe)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(COLUMNS)
    for row in result.rows:
        head = [f"{row.stop_factor:g}", f"{row.stop_stiffness:.6g}", f"{row.max_eigenvalue:.6g}",
                row.method, f"{row.predicted_step:.6g}"]
        for p in row.probes or [None]:
            writer.writerow(head + (["", "", "", row.verdict] if p is None else
                                    [f"{p.factor:g}", f"{p.step:.6g}", p.kind, row.verdict]))
    write_atomic(path, buffer.getvalue().encode("utf-8"))


def plot(result: FrameStability, path: Path) -> None:
    """Predicted h* against K_stop per method (lines), the probes as markers by class."""
    from comparison.output.plots.style import plt, save_figure, tight_layout

    methods = list(dict.fromkeys(r.method for r in result.rows))
    fig, axes = plt.subplots(1, len(methods), figsize=(4.2 * len(methods), 4.0), sharey=True,
                             squeeze=False)
    for ax, method in zip(axes[0], methods):
        rows = sorted((r for r in result.rows if r.method == method),
                      key=lambda r: r.stop_stiffness)
        ax.plot([r.stop_stiffness for r in rows], [r.predicted_step for r in rows], "k-",
                label="predicted h*")
        seen = set()
        for r in rows:
            for p in r.probes:
                marker, colour = KIND_STYLE.get(p.kind, ("s", "tab:grey"))
                ax.plot(r.stop_stiffness, p.step, marker, color=colour, ms=6,
                        label=None if p.kind in seen else p.kind)
                seen.add(p.kind)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(method, fontsize=10)
        ax.set_xlabel("stop stiffness K_stop [N m/rad]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="lower left", fontsize=8)
    axes[0][0].set_ylabel("step h [s]")
    fig.suptitle(f"Frame model, {result.bundle} {result.ice_mm:g} mm: the stop's stiffness and "
                 "the fixed-step reference methods", fontsize=11)
    tight_layout(fig)
    save_figure(fig, path, tight=False, dpi=110)


def blocks(result: FrameStability) -> list[tuple]:
    """The prediction per stop stiffness and method, its probes and the verdict."""
    factors = list(dict.fromkeys(r.stop_factor for r in result.rows))
    firsts = [next(r for r in result.rows if r.stop_factor == f) for f in factors]
    setting = [f"K_stop {r.stop_stiffness:.3g} N m/rad: max |λ| {r.max_eigenvalue:.4g} 1/s along "
               f"the run against {r.rest_eigenvalue:.4g} 1/s at rest, "
               + ("the stop sets h*" if r.stop_sets_limit else
                  "a mode of the free hinges sets h*, not the stop")
               + (" (a ringing mode)" if r.stiffest_oscillates else " (a damped, real mode)")
               for r in firsts]
    return [
        ("h", 1, f"The stop's stiffness and the fixed-step methods, frame model, {result.bundle} "
                 f"{result.ice_mm:g} mm (docs/model.md §15)"),
        ("p", f"Predicted limit h* from the eigenvalues of the frame's Jacobian along a tight "
              f"reference run (the stiffest sample), probed at 0.5, 0.8, 1.25 and 2 h* "
              f"(t_end = {result.t_end:g} s; {result.n_run} runs computed, {result.n_cached} "
              "from the store). Accurate: max rotation and peak clamp force within 1 % of the "
              "tight run."),
        ("list", setting),
        ("table", ["K_stop [N m/rad]", "max |λ| run / rest [1/s]", "arm mode (closed form) [1/s]",
                   "method", "h* [s]", "probes (factor: class)", "verdict"],
         [[f"{r.stop_stiffness:.3g}", f"{r.max_eigenvalue:.4g} / {r.rest_eigenvalue:.4g}",
           f"{2 * math.pi * r.blocked_frequency_hz:.4g}", r.method, f"{r.predicted_step:.3g}",
           ", ".join(f"{p.factor:g}: {p.kind}" for p in r.probes) or "—", r.verdict]
          for r in result.rows]),
        ("img", f"{stem(result)}.png",
         "Predicted largest stable step h* against the stop stiffness (line) and the probes "
         "(green: accurate, orange: ran but inaccurate, red x: diverged), per method"),
    ]


def write_frame_stability(result: FrameStability, out_dir: Path) -> list[Path]:
    """``<stem>.csv``, ``<stem>.png``, ``<stem>.md`` and ``<stem>.html``."""
    out_dir = Path(out_dir)
    name = stem(result)
    write_csv(result, out_dir / f"{name}.csv")
    plot(result, out_dir / f"{name}.png")
    documents = write_document(out_dir, name, blocks(result), f"Stability, frame, {result.bundle}")
    return [out_dir / f"{name}.csv", out_dir / f"{name}.png", *documents]
