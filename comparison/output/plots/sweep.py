"""Figure of a parameter study (matplotlib through :mod:`comparison.output.plots.style`)."""

from __future__ import annotations

import math
from pathlib import Path

from typing import TYPE_CHECKING

from matplotlib.lines import Line2D

from comparison.design import rotation_limit_deg
from comparison.metrics import JUMP_KEY, METRIC_KEYS, OVERSHOOT, bare_overshoot_m
from comparison.output.document import format_value
from comparison.output.study_files import DISPLAY_UNITS, where_text
from comparison.output.plots.style import BUNDLE_COLORS, plt, save_figure, tight_layout
from reference.conductors import line_label
from reference.scene import PARAMETERS

if TYPE_CHECKING:  # annotations only
    from comparison.studies.parameter_study import StudyResult

DPI = 120
MAX_LEGEND_GROUPS = 12
"""Beyond this many combinations of the other varied keys the legend names none (colours cycle)."""
_KEY_UNITS = {p.key: p.unit for p in PARAMETERS}
FIGURE_KEYS = tuple(JUMP_KEY if k == "max_vertical_amplitude_m" else k for k in METRIC_KEYS
                    if k != "sag_difference_m") + (OVERSHOOT,)
"""The panels: the §8 metrics with the jump (rise above the iced static position) instead of
the vertical amplitude (in the lumped model the start offset Delta f), and the overshoot above
the bare equilibrium instead of Delta f itself (a line statics value, in the report)."""
_PANEL_LABELS = {JUMP_KEY: "jump: rise above iced static position [m]",
                 OVERSHOOT: "overshoot above bare equilibrium [m] (< 0: below it)"}
_METHOD_STYLES = (dict(marker="o", linestyle="none", markerfacecolor="none", markeredgewidth=1.5),
                  dict(linestyle="-"), dict(linestyle="--"), dict(linestyle=":"),
                  dict(linestyle="-."))


def _ylabel(key: str) -> str:
    if key in _PANEL_LABELS:
        return _PANEL_LABELS[key]
    name, _, unit = key.rpartition("_")
    return f"{name.replace('_', ' ')} [{unit}]"


def x_axis_index(study: StudyResult) -> int:
    """The axis drawn along x: the first varied key other than ``bundle`` (bundles are colours)."""
    for i, a in enumerate(study.axes):
        if a.key != "bundle":
            return i
    return 0


def _value(metrics, key: str) -> float:
    """A panel's value of one run (NaN where a record has no jump)."""
    if key == OVERSHOOT:
        return bare_overshoot_m(metrics)
    return metrics.get(key, math.nan)


def plot_study_metrics(study: StudyResult, path: str | Path) -> None:
    """Each of :data:`FIGURE_KEYS` against the first varied key (not ``bundle``), one panel each.

    One colour per combination of the other varied keys' values (one per bundle, in the
    bundles' own colours, when the bundle is the only other key), one line style per method
    (the baseline as open markers, so agreeing methods show markers on lines).  Only runs that
    reached ``t_end`` are drawn; a failed static solve leaves a gap (NaN).  A key whose values
    are names (``model.cable_law``) is drawn as evenly spaced categories.  The rotation panel
    draws each bundle's rotation limit, the force panels the rated load when one is set.
    """
    xi = x_axis_index(study)
    first = study.axes[xi]
    others = [a for i, a in enumerate(study.axes) if i != xi]
    rest = [i for i in range(len(study.axes)) if i != xi]
    numeric = all(isinstance(v, (int, float)) for v in first.values)
    unit, factor = DISPLAY_UNITS.get(first.key, (_KEY_UNITS.get(first.key, ""), 1.0))
    position = {v: (v * factor if numeric else i) for i, v in enumerate(first.values)}
    group_of = [tuple(p.values[i] for i in rest) for p in study.points]
    groups = list(dict.fromkeys(group_of))
    by_bundle = [a.key for a in others] == ["bundle"]
    palette = plt.get_cmap("tab10" if len(groups) <= 10 else "tab20").colors
    colors = ([BUNDLE_COLORS[g[0]] for g in groups] if by_bundle
              else [palette[g % len(palette)] for g in range(len(groups))])
    labels = [s.label for s in study.specs]
    m_specs = len(study.specs)

    ncols = 3
    nrows = math.ceil(len(FIGURE_KEYS) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 3.6 * nrows), squeeze=False)
    for ax, key in zip(axes.flat, FIGURE_KEYS):
        for g, group in enumerate(groups):
            for m, label in enumerate(labels):
                rows = sorted((position[study.point_of(i).values[xi]], _value(r.metrics, key))
                              for i, r in enumerate(study.records)
                              if r.label == label and r.status == "success"
                              and group_of[i // m_specs] == group)
                ax.plot([x for x, _ in rows], [y for _, y in rows],
                        color=colors[g], **_METHOD_STYLES[m % len(_METHOD_STYLES)])
        _design_lines(ax, key, study)
        ax.set_xlabel(f"{first.key} [{unit}]" if unit and unit != "-" else first.key)
        ax.set_ylabel(_ylabel(key), fontsize=9)
        ax.grid(alpha=0.3)
        if not numeric:
            ax.set_xticks(range(len(first.values)), [format_value(v) for v in first.values])
    for ax in list(axes.flat)[len(FIGURE_KEYS):]:
        ax.axis("off")

    handles = [Line2D([], [], color="0.2", label=label, **_METHOD_STYLES[m % len(_METHOD_STYLES)])
               for m, label in enumerate(labels)]
    if others and len(groups) <= MAX_LEGEND_GROUPS:
        handles += [Line2D([], [], color=colors[g], linewidth=5,
                           label=where_text([a.key for a in others], group))
                    for g, group in enumerate(groups)]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 4), fontsize=8,
               bbox_to_anchor=(0.5, 0.0))
    bundles = list(dict.fromkeys(p.scene.bundle for p in study.points))
    line = line_label(study.points[0].scene)
    title = (f"{line}, {'/'.join(bundles)} bundle: docs/model.md §8 metrics and the jump "
             f"against {first.key}")
    if others and len(groups) > MAX_LEGEND_GROUPS:
        names = ", ".join(a.key for a in others)
        title += f" ({len(groups)} combinations of {names}; colours cycle)"
    fig.suptitle(title)
    n_legend_rows = math.ceil(len(handles) / 4)
    tight_layout(fig, rect=(0, 0.03 + 0.025 * n_legend_rows, 1, 0.97))
    save_figure(fig, path, dpi=DPI)


def _design_lines(ax, key: str, study: StudyResult) -> None:
    """Rotation limits on the rotation panels (transient and permanent roll-over), the rated
    load on the force panels, the bare equilibrium on the overshoot panel (dashed)."""
    scenes = [p.scene.to_dict() for p in study.points]
    if key == OVERSHOOT:
        values, text, unit = [0.0], "bare equilibrium", " m"
    elif key in ("max_rotation_deg", "static_rotation_deg"):
        values = sorted({rotation_limit_deg(s) for s in scenes})
        text, unit = "rotation limit", "°"
    elif key in ("max_spacer_force_N", "static_max_spacer_force_N"):
        values = sorted({s["spacer.rated_load"] for s in scenes
                         if s.get("spacer.rated_load") is not None})
        text, unit = "rated load", " N"
    else:
        return
    for v in values:
        ax.axhline(v, color="0.45", linestyle=(0, (6, 3)), linewidth=1.0)
        ax.annotate(f"{text} {v:g}{unit}", (0.01, v), xycoords=("axes fraction", "data"),
                    xytext=(0, 3), textcoords="offset points", fontsize=8, color="0.3")
