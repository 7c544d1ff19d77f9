"""Figures of one run (``simulate --out``, a sweep's history point): its time history and its
static picture (matplotlib through :mod:`comparison.output.plots.style`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from comparison.design import rotation_limit_deg
from comparison.output.plots.paper import plot_static_positions
from comparison.output.plots.style import placeholder, plt, save_figure, tight_layout
from reference.sampling import IMPACT_WINDOW_S

if TYPE_CHECKING:  # annotations only
    from comparison.histories import Histories
    from comparison.store import RunRecord

SETTLED_FRACTION = 0.05
"""A signal has settled once it stays within this fraction of its largest excursion from its
final value."""
SETTLE_MARGIN = 1.3
"""The whole-run panels end at this multiple of the settling time (the decay stays visible)."""
LIMIT_SHOWN_FRACTION = 0.25
"""A limit line is drawn when the signal reaches this fraction of it; else it is named only
(a 90 deg line would flatten a 3 deg swing)."""


def settling_time(times: np.ndarray, values: np.ndarray,
                  fraction: float = SETTLED_FRACTION) -> float:
    """Last time a signal is farther than ``fraction`` of its largest excursion from its end [s].

    Parameters
    ----------
    times : numpy.ndarray, shape (n_t,)
    values : numpy.ndarray, shape (n_t,) or (n_t, k)
        Every column counts (the latest column to settle sets the time).
    """
    v = values.reshape(len(times), -1)
    excursion = np.abs(v - v[-1])
    outside = excursion > fraction * np.maximum(excursion.max(axis=0), 1e-300)
    rows = np.nonzero(outside.any(axis=1))[0]
    return float(times[rows[-1]]) if rows.size else float(times[0])


def whole_run_end(h: Histories) -> float:
    """End of the whole-run panels [s]: past the decay of θ and the forces, at most t_end."""
    settle = max(settling_time(h.times, h.rotation_deg), settling_time(h.times, h.member_forces))
    return float(min(h.times[-1], max(SETTLE_MARGIN * settle, 2 * IMPACT_WINDOW_S)))


def _limit_lines(ax, value: float, shown: np.ndarray, text: str) -> None:
    """Dashed lines at +-``value`` on the sides the shown signal reaches a fair part of; if it
    reaches neither, the limit is named in a corner instead."""
    drawn = False
    for sign in (1.0, -1.0):
        reach = shown.max(initial=0.0) if sign > 0 else -shown.min(initial=0.0)
        if reach >= LIMIT_SHOWN_FRACTION * value:
            ax.axhline(sign * value, color="tab:red", linestyle=(0, (6, 3)), linewidth=1.0)
            ax.annotate(text, (0.01, sign * value), xycoords=("axes fraction", "data"),
                        xytext=(0, 3 if sign > 0 else -10), textcoords="offset points",
                        fontsize=8, color="tab:red")
            drawn = True
    if not drawn:
        ax.text(0.99, 0.02, f"{text} (off scale)", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=8, color="tab:red")


def bare_share(release_times) -> tuple[np.ndarray, np.ndarray] | None:
    """The shedding wave as a step curve: (times [s], share of the shedding span's nodes bare
    from each time on [%]), or None for an instant shed (every node bare at t = 0).

    Parameters
    ----------
    release_times : array_like, shape (nodes,)
        Release time t_j of each free node of the shedding subconductor [s] (docs/model.md §16;
        inf for a node that keeps its ice, in the other spans of a section).
    """
    times = np.asarray(release_times, dtype=float).ravel()
    times = np.sort(times[np.isfinite(times)])
    if not len(times) or times[-1] <= 0.0:
        return None
    return times, 100.0 * np.arange(1, len(times) + 1) / len(times)


def _draw_wave(ax, wave: tuple[np.ndarray, np.ndarray], t_max: float) -> None:
    """The bare share on a right-hand axis: which part of the conductor has shed at t."""
    times, share = wave
    twin = ax.twinx()
    t = np.concatenate([[0.0], times, [max(t_max, times[-1])]])
    y = np.concatenate([[0.0], share, [share[-1]]])
    # Purple: red is the rotation limit's colour on the same panels.
    twin.step(t, y, where="post", color="tab:purple", linewidth=1.0, alpha=0.8)
    twin.set_ylim(0.0, 105.0)
    twin.set_ylabel("shedding span bare [%] (purple)", color="tab:purple", fontsize=8)
    twin.tick_params(axis="y", colors="tab:purple", labelsize=8)


def plot_run_history(h: Histories, path: Path, *, title: str, scene: Mapping[str, Any],
                     wave: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Rotation and every member force: the impact window and the run up to its decay.

    The left panels show the first :data:`reference.sampling.IMPACT_WINDOW_S`; the right ones
    run to :func:`whole_run_end` (the decay, not a 60 s axis on which the impact is a vertical
    line).  The rotation limit and the rated load (when given) are drawn as dashed lines.
    ``wave`` (:func:`bare_share`, a propagating shed) adds the share of the shedding
    conductor's nodes already bare to the rotation panels, and the right panels run at least
    until the wave has passed.
    """
    end = whole_run_end(h)
    if wave is not None:
        end = min(max(end, float(wave[0][-1]) * 1.05), float(h.times[-1]))
    limit = rotation_limit_deg(scene)
    rated = scene.get("spacer.rated_load")
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.4))
    colors = plt.get_cmap("tab10").colors
    # The frame's force columns are the pins' forces on the conductors, magnitudes (§15).
    clamps = all("clamp" in lab for lab in h.member_labels) and bool(h.member_labels)
    for col, t_max in enumerate((IMPACT_WINDOW_S, end)):
        shown = h.times <= t_max
        t = h.times[shown]
        ax = axes[0, col]
        ax.plot(t, h.rotation_deg[shown], color="black", linewidth=1.3)
        _limit_lines(ax, limit, h.rotation_deg[shown], f"rotation limit ±{limit:g}°")
        ax.set_ylabel("rotation θ [deg] (ccw, z up)")
        if wave is not None:
            _draw_wave(ax, wave, t_max)
        ax = axes[1, col]
        for k, lab in enumerate(h.member_labels):
            ax.plot(t, h.member_forces[shown, k] / 1000.0, color=colors[k % len(colors)],
                    linewidth=1.1, label=lab if clamps else f"member {lab}")
        if rated is not None:
            _limit_lines(ax, rated / 1000.0, h.member_forces[shown] / 1000.0,
                         f"rated load ±{rated / 1000:g} kN")
        ax.set_ylabel("clamp force |F_pin| [kN]" if clamps else "member force [kN] (tension +)")
        span = (f"impact window, 0-{IMPACT_WINDOW_S:g} s" if col == 0 else
                f"0-{end:.3g} s (until the decay; run ends at {h.times[-1]:g} s)")
        axes[0, col].set_title(f"rotation, {span}", fontsize=10)
        axes[1, col].set_title(f"{'clamp' if clamps else 'member'} forces, {span}", fontsize=10)
        for row in range(2):
            axes[row, col].set_xlabel("time t [s]")
            axes[row, col].set_xlim(0.0, t_max)
            axes[row, col].grid(alpha=0.3)
    axes[1, 1].legend(loc="upper right", fontsize=8, ncol=2)
    fig.suptitle(title)
    tight_layout(fig)
    save_figure(fig, path)


def plot_run_static(record: RunRecord, path: Path, *, title: str) -> None:
    """The Fig. 5-style static picture of one run (numbered subconductors), titled; a single
    conductor (docs/model.md §16) has no bundle to draw, and the file says so."""
    if record.bundle == "single":
        placeholder(path, "single conductor: no bundle cross-section to draw")
        return
    plot_static_positions([record], path, title=title)
