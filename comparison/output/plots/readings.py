"""Figure of the readings study: max rotation and peak spacer force against ice thickness, one
colour per reading (matplotlib through :mod:`comparison.output.plots.style`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from comparison.bundles import BUNDLE_ORDER, ROTATION_LIMIT_DEG
from comparison.output.plots.style import plt, save_figure, tight_layout

if TYPE_CHECKING:  # annotations only
    from comparison.studies.readings import ReadingsResult

_PANELS = (("max_rotation_deg", "max rotation during vibration [deg]", 1.0),
           ("max_spacer_force_N", "peak spacer member force [kN]", 1000.0))
"""(metric, y label, divisor) of each row of panels."""
_MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*", "h", "<")


def plot_readings(result: ReadingsResult, path: str | Path) -> None:
    """One column per bundle, rows: max rotation (with its 90°/120° limit) and peak force.

    docs/model.md's reading is drawn black, thick and underneath; every other reading has its own
    colour and marker.  Only runs that reached ``t_end`` are drawn.
    """
    bundles = [b for b in BUNDLE_ORDER if any(g[0] == b for g in result.grid)]
    colors = plt.get_cmap("tab10").colors
    fig, axes = plt.subplots(len(_PANELS), len(bundles), figsize=(4.6 * len(bundles), 7.4),
                             squeeze=False)
    for col, bundle in enumerate(bundles):
        for row, (key, label, scale) in enumerate(_PANELS):
            ax = axes[row][col]
            for i, reading in enumerate(result.readings):
                points = sorted((r.ice_mm, r.metrics[key] / scale)
                                for r in result.records_of(reading)
                                if r.bundle == bundle and r.status == "success"
                                and math.isfinite(r.metrics[key]))
                # docs/model.md's reading thick and underneath: a reading that coincides with it
                # shows as a thin coloured line on the black one instead of vanishing.
                style = (dict(color="black", linewidth=3.0, zorder=1) if i == 0 else
                         dict(color=colors[(i - 1) % len(colors)], linewidth=1.3, zorder=2))
                ax.plot([t for t, _ in points], [y for _, y in points],
                        marker=_MARKERS[i % len(_MARKERS)], markersize=5, label=reading.name,
                        **style)
            if key == "max_rotation_deg":
                limit = ROTATION_LIMIT_DEG[bundle]
                ax.axhline(limit, color="0.5", linestyle="--", linewidth=1)
                ax.text(0.02, limit, f" {limit:g}° limit", color="0.4", fontsize=8,
                        va="bottom", transform=ax.get_yaxis_transform())
            ax.set_title(f"{bundle}" if row == 0 else "", fontsize=11)
            ax.set_xlabel("radial ice thickness [mm]" if row == len(_PANELS) - 1 else "")
            ax.set_ylabel(label if col == 0 else "", fontsize=9)
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=9,
               bbox_to_anchor=(0.5, 0.0), title="reading (one changed from docs/model.md)",
               title_fontsize=9)
    fig.suptitle(f"The paper's sweep under each reading ({result.spec.label})")
    rows = math.ceil(len(labels) / 4)
    tight_layout(fig, rect=(0, 0.05 + 0.035 * rows, 1, 0.97))
    save_figure(fig, path)
