"""Figures of the reproduction (matplotlib through :mod:`comparison.output.plots.style`).

Every function takes stored :class:`comparison.store.RunRecord` objects and a path, writes one
PNG and returns nothing.  Runs of the first method label are drawn as markers, the others as
lines, so two engines that agree show markers sitting on lines.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
from matplotlib.lines import Line2D

from comparison.bundles import BUNDLE_ORDER, ROTATION_LIMIT_DEG
from comparison.output.plots.style import BUNDLE_COLORS, placeholder, plt, save_figure, tight_layout
from reference.sampling import IMPACT_WINDOW_S

if TYPE_CHECKING:  # annotations only
    from comparison.store import RunRecord

_LINESTYLES = ("-", "--", ":", "-.")


def _labels(records: Sequence[RunRecord]) -> list[str]:
    return list(dict.fromkeys(r.label for r in records))


def _style(index: int, color: str) -> dict:
    """Marker style for the first method, line styles for the others."""
    if index == 0:
        return dict(color=color, marker="o", linestyle="none", markersize=7, markerfacecolor="none",
                    markeredgewidth=1.6)
    return dict(color=color, linestyle=_LINESTYLES[(index - 1) % len(_LINESTYLES)], linewidth=1.6)


def _series(records: Sequence[RunRecord], label: str, bundle: str, key: str):
    rows = sorted((r.ice_mm, r.metrics[key]) for r in records
                  if r.label == label and r.bundle == bundle and r.histories is not None)
    return np.array([x for x, _ in rows]), np.array([y for _, y in rows])


def _method_legend(labels: Sequence[str]) -> list[Line2D]:
    return [Line2D([], [], label=lab, **_style(i, "0.2")) for i, lab in enumerate(labels)]


def _bundles(records: Sequence[RunRecord]) -> list[str]:
    present = {r.bundle for r in records}
    return [b for b in BUNDLE_ORDER if b in present]


def plot_metric_vs_ice(records: Sequence[RunRecord], path: Path, keys: Sequence[str],
                       titles: Sequence[str], ylabel: str, limits: bool = False,
                       scale: float = 1.0, rated_load: bool = False) -> None:
    """One panel per metric key: the metric against ice thickness, one colour per bundle.

    Parameters
    ----------
    records : sequence of RunRecord
    path : Path
        PNG to write.
    keys, titles : sequence of str
        Metric keys (docs/model.md §8) and their panel titles.
    ylabel : str
        With unit.
    limits : bool
        Draw each bundle's rotation limit (90 deg twin/quad, 120 deg triple).
    scale : float
        Values are divided by it (1000 to draw N as kN; say so in ``ylabel``).
    rated_load : bool
        Draw every ``spacer.rated_load`` the runs carry (none by default: nothing drawn).
    """
    if not records:
        placeholder(path, "no run reached t_end: nothing to plot")
        return
    labels, bundles = _labels(records), _bundles(records)
    fig, axes = plt.subplots(1, len(keys), figsize=(5.6 * len(keys), 4.4), squeeze=False)
    for ax, key, title in zip(axes[0], keys, titles):
        for b in bundles:
            for i, lab in enumerate(labels):
                x, y = _series(records, lab, b, key)
                ax.plot(x, y / scale, **_style(i, BUNDLE_COLORS[b]))
        if limits:
            for value, names in ((90.0, "twin, quad"), (120.0, "triple")):
                if any(ROTATION_LIMIT_DEG[b] == value for b in bundles):
                    ax.axhline(value, color="0.45", linestyle=(0, (6, 3)), linewidth=1.0)
                    ax.annotate(f"{value:g}° limit ({names})", (0.01, value),
                                xycoords=("axes fraction", "data"), xytext=(0, 3),
                                textcoords="offset points", ha="left", fontsize=9, color="0.3")
        if rated_load:
            for value in sorted({r.scene.get("spacer.rated_load") for r in records} - {None}):
                ax.axhline(value / scale, color="tab:red", linestyle=(0, (6, 3)), linewidth=1.0)
                ax.annotate(f"rated load {value / scale:g}", (0.01, value / scale),
                            xycoords=("axes fraction", "data"), xytext=(0, 3),
                            textcoords="offset points", ha="left", fontsize=9, color="tab:red")
        ax.set_title(title)
        ax.set_xlabel("radial ice thickness b [mm]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    handles = [Line2D([], [], color=BUNDLE_COLORS[b], linewidth=6, label=b) for b in bundles]
    handles += _method_legend(labels)
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9,
               bbox_to_anchor=(0.5, 0.0))
    tight_layout(fig, rect=(0, 0.07, 1, 1))
    save_figure(fig, path)


def plot_static_positions(records: Sequence[RunRecord], path: Path, *,
                          title: str | None = None) -> None:
    """Fig. 5: subconductor positions in static equilibrium, one panel per bundle and ice thickness.

    Heights are drawn as -z (up), z being the model's downward coordinate; panels of one bundle
    share their scale.  The nominal all-iced bundle is drawn faintly; iced subconductors are
    circles, the bare one a square (first method, markers), each numbered as in docs/model.md §1;
    the other methods are drawn as spacer outlines.  ``title`` replaces the default suptitle.
    """
    if not records:
        placeholder(path, "no run reached t_end: nothing to plot")
        return
    labels, bundles = _labels(records), _bundles(records)
    thicknesses = sorted({r.ice_mm for r in records})
    fig, axes = plt.subplots(len(bundles), len(thicknesses), squeeze=False, sharex="row",
                             sharey="row", figsize=(max(2.1 * len(thicknesses) + 1.0, 5.0),
                                                    max(2.3 * len(bundles) + 1.0, 4.6)))
    for row, bundle in enumerate(bundles):
        for col, mm in enumerate(thicknesses):
            ax = axes[row, col]
            runs = [r for r in records if r.bundle == bundle and r.ice_mm == mm]
            if runs:
                _draw_bundle(ax, runs, labels, BUNDLE_COLORS[bundle])
            else:
                ax.text(0.5, 0.5, "no run", transform=ax.transAxes, ha="center", color="0.5")
            ax.set_aspect("equal", adjustable="box")
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=8)
            if row == 0:
                ax.set_title(f"b = {mm:g} mm", fontsize=10)
            if row == len(bundles) - 1:
                ax.set_xlabel("x [m]", fontsize=9)
            if col == 0:
                ax.set_ylabel(f"{bundle}\nheight −z [m] (up)", fontsize=9)
        _square_limits(axes[row, 0], [r for r in records if r.bundle == bundle])
    handles = [Line2D([], [], color="0.6", linestyle=":", marker=".", label="nominal (all iced)"),
               Line2D([], [], color="0.2", marker="o", linestyle="none", markerfacecolor="none",
                      label=f"iced subconductor ({labels[0]})"),
               Line2D([], [], color="0.2", marker="s", linestyle="none", markerfacecolor="none",
                      label=f"bare subconductor ({labels[0]})")]
    handles += [Line2D([], [], color="0.2", linestyle=_LINESTYLES[(i - 1) % len(_LINESTYLES)],
                       label=f"members at {lab}'s equilibrium (on the markers: engines agree)")
                for i, lab in enumerate(labels) if i > 0]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9,
               bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(title or "Static equilibrium after ice shedding: positions at mid-span, seen "
                          "along the span")
    tight_layout(fig, rect=(0, 0.05 if len(bundles) > 1 else 0.1, 1, 1))
    save_figure(fig, path)


def _square_limits(ax, runs: Sequence[RunRecord], margin: float = 0.12) -> None:
    """Equal x and z ranges covering every nominal and static position of the runs [m]."""
    xs = [v for r in runs for v in (*r.nominal_x, *(r.static_x or ()))]
    zs = [-v for r in runs for v in (*r.nominal_z, *(r.static_z or ()))]
    if not xs:
        return
    half = max(max(xs) - min(xs), max(zs) - min(zs)) / 2 + margin
    cx, cz = (max(xs) + min(xs)) / 2, (max(zs) + min(zs)) / 2
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cz - half, cz + half)


def _draw_bundle(ax, runs: Sequence[RunRecord], labels: Sequence[str], color: str) -> None:
    """Nominal bundle, then each method's static positions, in one panel."""
    nx, nz = np.array(runs[0].nominal_x), -np.array(runs[0].nominal_z)
    _outline(ax, nx, nz, color="0.6", linewidth=0.8, linestyle=":")
    ax.plot(nx, nz, ".", color="0.6")
    missing = [r.label for r in runs if r.static_x is None]
    if missing:
        ax.text(0.5, 0.02, "no static solution:\n" + "\n".join(missing), transform=ax.transAxes,
                ha="center", va="bottom", fontsize=7, color="tab:red")
    for r in runs:
        if r.static_x is None:
            continue
        px, pz = np.array(r.static_x), -np.array(r.static_z)
        i = labels.index(r.label)
        if i == 0:
            iced = np.arange(len(px)) != r.shed_index
            for mask, marker in ((iced, "o"), (~iced, "s")):
                ax.plot(px[mask], pz[mask], marker, color=color, markersize=7,
                        markerfacecolor="none", markeredgewidth=1.5)
            _outline(ax, px, pz, color=color, linewidth=0.9, alpha=0.6)
            _number(ax, px, pz)
        else:
            _outline(ax, px, pz, color="0.15", linewidth=1.0,
                     linestyle=_LINESTYLES[(i - 1) % len(_LINESTYLES)])


def _number(ax, x: np.ndarray, z: np.ndarray) -> None:
    """The 1-based subconductor number beside each marker, pushed away from the centroid."""
    cx, cz = x.mean(), z.mean()
    for k, (px, pz) in enumerate(zip(x, z)):
        dx, dz = px - cx, pz - cz
        norm = max(np.hypot(dx, dz), 1e-12)
        ax.annotate(str(k + 1), (px, pz), xytext=(9 * dx / norm, 9 * dz / norm),
                    textcoords="offset points", ha="center", va="center", fontsize=8,
                    fontweight="bold")


def _outline(ax, x: np.ndarray, z: np.ndarray, **style) -> None:
    """Every member of the bundle as a line between its two subconductors."""
    n = len(x)
    for i in range(n):
        for j in range(i + 1, n):
            ax.plot([x[i], x[j]], [z[i], z[j]], **style)


def plot_histories(records: Sequence[RunRecord], path: Path) -> None:
    """Rotation and the largest member force of one scene: first 0.2 s and whole run.

    The member is the one with the largest peak |force| in the first record's run.
    """
    base = records[0]
    h0 = base.histories
    member = int(np.argmax(np.abs(h0.member_forces).max(axis=0)))
    name = h0.member_labels[member]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.2))
    for k, r in enumerate(records):
        h = r.histories
        style = (dict(color="tab:blue", linewidth=3.2, alpha=0.45) if k == 0
                 else dict(color="black", linewidth=1.0,
                           linestyle=_LINESTYLES[(k - 1) % len(_LINESTYLES)]))
        early = h.times <= IMPACT_WINDOW_S
        for row, values in enumerate((h.rotation_deg, h.member_forces[:, member] / 1000.0)):
            axes[row, 0].plot(h.times[early], values[early], label=r.label, **style)
            axes[row, 1].plot(h.times, values, label=r.label, **style)
    for col, span in enumerate(("first 0.2 s (impact)", "whole run")):
        axes[0, col].set_ylabel("rotation θ [deg] (ccw, z up)")
        axes[1, col].set_ylabel(f"force in member {name} [kN] (tension +)")
        axes[0, col].set_title(f"rotation, {span}")
        axes[1, col].set_title(f"member {name} force, {span}")
        for row in range(2):
            axes[row, col].set_xlabel("time t [s]")
            axes[row, col].grid(alpha=0.3)
    axes[0, 1].legend(loc="lower right", fontsize=9)
    fig.suptitle(f"{base.bundle} bundle, ice {base.ice_mm:g} mm: time histories of both engines")
    tight_layout(fig)
    save_figure(fig, path)
