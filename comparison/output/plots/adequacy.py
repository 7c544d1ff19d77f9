"""Figures of the adequacy study (lumped vs span, :mod:`comparison.studies.adequacy`).

Every function takes the finished :class:`comparison.studies.adequacy.Adequacy` and a path and
writes one PNG.  One colour per model variant (the lumped model black), the same in every
figure; bundles get one panel each.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from comparison.bundles import BUNDLE_ORDER, ROTATION_LIMIT_DEG
from comparison.output.plots.style import placeholder, plt, save_figure, tight_layout

if TYPE_CHECKING:  # annotations only
    from comparison.studies.adequacy import Adequacy

VARIANT_STYLES = (
    dict(color="black", marker="o", linestyle="-", linewidth=2.0),
    dict(color="tab:blue", marker="s", linestyle="--", linewidth=1.5),
    dict(color="tab:cyan", marker="s", linestyle=":", linewidth=1.5),
    dict(color="tab:red", marker="^", linestyle="--", linewidth=1.5),
    dict(color="tab:orange", marker="^", linestyle=":", linewidth=1.5),
)
"""Style of each variant, in :data:`comparison.studies.adequacy.VARIANTS` order."""

HISTORY_WINDOW_S = 3.0
"""Time shown by the history overlay [s]: the impact and the first swing."""


def _variants():
    from comparison.studies.adequacy import VARIANTS  # the study imports nothing of plots
    return VARIANTS


def _bundles(result: Adequacy) -> list[str]:
    present = {b for b, _ in result.grid}
    return [b for b in BUNDLE_ORDER if b in present]


def plot_metric(result: Adequacy, path: Path, key: str, ylabel: str, title: str,
                scale: float = 1.0, limits: bool = False) -> None:
    """One metric against ice thickness: a panel per bundle, a line per model variant."""
    bundles = _bundles(result)
    fig, axes = plt.subplots(1, len(bundles), figsize=(4.6 * len(bundles), 4.0), squeeze=False,
                             sharey=True)
    for ax, bundle in zip(axes[0], bundles):
        ts = [t for b, t in result.grid if b == bundle]
        for variant, style in zip(_variants(), VARIANT_STYLES):
            ys = np.array([result.value(variant.name, bundle, t, key) for t in ts]) / scale
            ax.plot(ts, ys, label=variant.name, markersize=5, **style)
        if limits:
            ax.axhline(ROTATION_LIMIT_DEG[bundle], color="0.5", linewidth=0.9,
                       linestyle=(0, (6, 3)))
            ax.annotate(f"{ROTATION_LIMIT_DEG[bundle]:g}° limit", (0.02, ROTATION_LIMIT_DEG[bundle]),
                        xycoords=("axes fraction", "data"), xytext=(0, 3),
                        textcoords="offset points", fontsize=8, color="0.35")
        ax.set_title(f"{bundle} bundle")
        ax.set_xlabel("radial ice thickness b [mm]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylim(bottom=0)   # after every panel is drawn: the shared axis holds them all
    axes[0, 0].set_ylabel(ylabel)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9,
               bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(title)
    tight_layout(fig, rect=(0, 0.08, 1, 1))
    save_figure(fig, path)


def plot_history_overlay(result: Adequacy, path: Path, scenes: Sequence[tuple[str, float]]) -> None:
    """Rotation and the most loaded member's force over the first :data:`HISTORY_WINDOW_S`,
    one row per scene, every variant (span: at the reporting station)."""
    rows = [s for s in scenes if result.record("lumped", *s) is not None]
    if not rows:
        placeholder(path, "none of the overlay scenes is in the study")
        return
    fig, axes = plt.subplots(len(rows), 2, figsize=(11.5, 3.6 * len(rows)), squeeze=False)
    for row, (bundle, mm) in enumerate(rows):
        for variant, style in zip(_variants(), VARIANT_STYLES):
            r = result.record(variant.name, bundle, mm)
            if r is None or r.status != "success":
                continue
            h = r.histories
            shown = h.times <= HISTORY_WINDOW_S
            line = dict(color=style["color"], linestyle=style["linestyle"],
                        linewidth=style["linewidth"])
            axes[row, 0].plot(h.times[shown], h.rotation_deg[shown], label=variant.name, **line)
            members = _reporting_members(h)
            k = int(np.argmax(np.abs(h.member_forces[:, :members]).max(axis=0)))
            axes[row, 1].plot(h.times[shown], h.member_forces[shown, k] / 1000.0,
                              label=f"{variant.name}: member {h.member_labels[k].split(':')[-1]}",
                              **line)
        axes[row, 0].set_ylabel("rotation θ [deg] (ccw, z up)")
        axes[row, 1].set_ylabel("most loaded member force [kN] (tension +)")
        axes[row, 0].set_title(f"{bundle} {mm:g} mm: rotation at the (reporting) spacer")
        axes[row, 1].set_title(f"{bundle} {mm:g} mm: most loaded member of that spacer")
        for ax in axes[row]:
            ax.set_xlabel("time t [s]")
            ax.grid(alpha=0.3)
        axes[row, 1].legend(fontsize=7.5, loc="best")
    axes[0, 0].legend(fontsize=8, loc="lower right")
    tight_layout(fig)
    save_figure(fig, path)


def _reporting_members(h) -> int:
    labels = h.member_labels
    if not labels or ":" not in labels[0]:
        return len(labels)
    prefix = labels[0].split(":")[0] + ":"
    return sum(lab.startswith(prefix) for lab in labels)


def plot_theta_along_span(result: Adequacy, path: Path, scenes: Sequence[tuple[str, float]]) -> None:
    """Max |θ| of every cross-section along the span, per span variant, spacers marked."""
    rows = [s for s in scenes if result.record("lumped", *s) is not None]
    if not rows:
        placeholder(path, "none of the scenes is in the study")
        return
    fig, axes = plt.subplots(1, len(rows), figsize=(5.8 * len(rows), 4.2), squeeze=False,
                             sharey=True)
    for ax, (bundle, mm) in zip(axes[0], rows):
        lumped = result.value("lumped", bundle, mm, "max_rotation_deg")
        ax.axhline(lumped, color="black", linewidth=2.0, label="lumped (one mass per cable)")
        for variant, style in zip(_variants()[1:], VARIANT_STYLES[1:]):
            r = result.record(variant.name, bundle, mm)
            if r is None or r.status != "success":
                continue
            y = np.array(r.metrics["span_node_y_m"])
            theta = np.array(r.metrics["theta_along_span_max_deg"])
            ax.plot(y, theta, color=style["color"], linestyle=style["linestyle"],
                    linewidth=style["linewidth"], label=variant.name)
            at = np.round(np.array(variant.positions) * r.scene["span.segments"]).astype(int) - 1
            ax.plot(y[at], theta[at], style["marker"], color=style["color"], markersize=8,
                    markerfacecolor="none", markeredgewidth=1.5)
        ax.set_title(f"{bundle} {mm:g} mm (markers: spacer stations)")
        ax.set_xlabel("position along the span y [m]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylim(bottom=0)   # after every panel is drawn: the shared axis holds them all
    axes[0, 0].set_ylabel("max over time of |θ| of the cross-section [deg]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9, bbox_to_anchor=(0.5, 0.0))
    fig.suptitle("Cross-sections along the span (between spacers a section is untied: its angle "
                 "is a best fit)", fontsize=11)
    tight_layout(fig, rect=(0, 0.1, 1, 1))
    save_figure(fig, path)
