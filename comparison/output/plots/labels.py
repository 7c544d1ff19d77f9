"""Text labels beside plotted points that do not cover each other: a small greedy placer.

Each label in turn tries candidate positions on rings around its anchor point, in display
coordinates with the renderer's own text extents, and takes the cheapest one that lies inside
the axes and overlaps no label placed before it (nor a legend).  Among those, the cost prefers
positions near the anchor that cover no plotted marker and cross few drawn lines.  A label
that had to move away from its point gets a thin leader line back to it.

Greedy, so the order of the requests is their priority: earlier labels get the better places.
Placing must come after the layout is final (``tight_layout``), since display coordinates
move with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib import patheffects

RINGS_PT = (5.0, 10.0, 16.0, 24.0, 34.0, 46.0, 60.0, 80.0)
"""Distances [pt] of the candidate positions from the anchor, nearest first; the nearest
clears the anchor's own marker (5 pt markers: 2.5 pt radius, plus :data:`PAD_PT`)."""
DIRECTIONS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)
"""Candidate directions [deg] relative to the preferred one, most preferred first."""
TURN_COST = 8.0
"""Cost [pt] of placing a label opposite to its preferred direction (linear in the angle)."""
LEADER_FROM_PT = 6.0
"""A label farther than this [pt] from its anchor gets a leader line."""
MERGE_PT = 8.0
"""Labels of equal text and colour whose anchors are closer than this [pt] are drawn once
(two lines through the same point with the same step need one step label)."""
PAD_PT = 1.0
"""Margin [pt] kept around every label box."""
MARKER_COST = 60.0
"""Cost of covering one plotted marker, in pt of distance from the anchor."""
LINE_COST = 10.0
"""Cost of crossing one drawn line, in pt of distance from the anchor."""
HALO = (patheffects.withStroke(linewidth=2.0, foreground="white"),)
"""A thin white outline around every label: a line it still crosses does not cut the text."""


@dataclass(frozen=True)
class LabelRequest:
    """One label to place.

    Parameters
    ----------
    text : str
        The label.
    anchor : tuple of float
        The point it belongs to, in data coordinates.
    color : str
        Text (and leader line) colour.
    fontsize : float
        Font size [pt].
    away_from : tuple of float, optional
        A point in data coordinates (the neighbouring point of the anchor's line) the label
        prefers to face away from, so it continues the line beyond its end; without it the
        label prefers the right of its anchor.
    """

    text: str
    anchor: tuple[float, float]
    color: str = "black"
    fontsize: float = 7.0
    away_from: tuple[float, float] | None = None


def _overlaps(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Which of ``boxes`` (n x 4: x0, y0, x1, y1) intersect ``box``."""
    if len(boxes) == 0:
        return np.zeros(0, dtype=bool)
    return ((boxes[:, 0] < box[2]) & (boxes[:, 2] > box[0])
            & (boxes[:, 1] < box[3]) & (boxes[:, 3] > box[1]))


def candidate_boxes(anchor: tuple[float, float], size: tuple[float, float], px_per_pt: float,
                    preferred_deg: float = 0.0) -> list[tuple[float, float, np.ndarray]]:
    """Candidate boxes of one label, in order of preference.

    Parameters
    ----------
    anchor : tuple of float
        Anchor point [px, display coordinates].
    size : tuple of float
        Width and height of the text [px].
    px_per_pt : float
        Display pixels per point (dpi / 72).
    preferred_deg : float
        Preferred direction [deg, counter-clockwise from +x]; the others turn away from it.

    Returns
    -------
    list of (float, float, ndarray)
        (distance from the anchor [pt], turn from the preferred direction [deg], box x0, y0,
        x1, y1 [px]).  The box lies beyond the
        ring in its direction: on the side facing the anchor its nearest edge (or corner)
        is at the ring's distance, so no candidate covers the anchor.
    """
    w, h = size
    out = []
    for r_pt in RINGS_PT:
        r = r_pt * px_per_pt
        for turn in DIRECTIONS_DEG:
            a = math.radians(preferred_deg + turn)
            ux, uy = math.cos(a), math.sin(a)
            # Pushing the centre out by half the box (clipped to +-1 per axis) puts the
            # box's near edge, not its centre, on the ring.
            sx = max(-1.0, min(1.0, ux * math.sqrt(2.0)))
            sy = max(-1.0, min(1.0, uy * math.sqrt(2.0)))
            cx, cy = anchor[0] + r * ux + sx * w / 2, anchor[1] + r * uy + sy * h / 2
            box = np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])
            out.append((r_pt, abs(turn), box))
    return out


def choose_boxes(anchors, sizes, bounds, *, px_per_pt: float = 1.0, preferred_deg=None,
                 markers=None, line_samples=None,
                 blocked=None) -> list[tuple[np.ndarray, float, bool]]:
    """Greedy choice of one box per label, in display coordinates (the placer's core).

    Parameters
    ----------
    anchors : sequence of (float, float)
        Anchor of each label [px].
    sizes : sequence of (float, float)
        Text width and height of each label [px].
    bounds : tuple of float
        x0, y0, x1, y1 [px] that every box must lie inside (the axes).
    px_per_pt : float
        Display pixels per point.
    preferred_deg : sequence of float, optional
        Preferred direction of each label [deg]; 0 (right of the anchor) without it.
    markers : ndarray, optional
        m x 3: x, y [px] and half size [px] of every plotted marker.
    line_samples : ndarray, optional
        k x 3: x, y [px] of points sampled along the drawn lines and the index of their line.
    blocked : ndarray, optional
        b x 4 boxes no label may overlap (legends).

    Returns
    -------
    list of (ndarray, float, bool)
        Per label: its box, its distance from the anchor [pt], and whether it is clear
        (inside the bounds, overlapping no earlier label or blocked box).  A label with no
        clear candidate takes the inside candidate that overlaps the others least.
    """
    pad = PAD_PT * px_per_pt
    markers = np.zeros((0, 3)) if markers is None else np.asarray(markers, dtype=float)
    samples = np.zeros((0, 3)) if line_samples is None else np.asarray(line_samples, dtype=float)
    taken = np.zeros((0, 4)) if blocked is None else np.asarray(blocked, dtype=float).reshape(-1, 4)
    x0, y0, x1, y1 = bounds
    preferred_deg = [0.0] * len(anchors) if preferred_deg is None else preferred_deg
    chosen = []
    for anchor, size, towards in zip(anchors, sizes, preferred_deg):
        candidates = candidate_boxes(anchor, size, px_per_pt, towards)
        best = None  # (clear, cost, box, r)
        for k, (r_pt, turn, box) in enumerate(candidates):
            if box[0] < x0 or box[1] < y0 or box[2] > x1 or box[3] > y1:
                continue
            grown = box + np.array([-pad, -pad, pad, pad])
            hit = _overlaps(grown, taken)
            clear = not hit.any()
            covered = np.sum((np.abs(markers[:, 0] - (box[0] + box[2]) / 2)
                              < (box[2] - box[0]) / 2 + markers[:, 2] + pad)
                             & (np.abs(markers[:, 1] - (box[1] + box[3]) / 2)
                                < (box[3] - box[1]) / 2 + markers[:, 2] + pad))
            inside = ((samples[:, 0] > grown[0]) & (samples[:, 0] < grown[2])
                      & (samples[:, 1] > grown[1]) & (samples[:, 1] < grown[3]))
            crossed = len(np.unique(samples[inside, 2]))
            cost = (r_pt + TURN_COST * turn / 180.0 + MARKER_COST * covered
                    + LINE_COST * crossed + 0.01 * k)
            if not clear:
                # Only a fallback: the overlap area with earlier labels dominates its cost.
                ov = taken[hit]
                area = np.sum((np.minimum(ov[:, 2], grown[2]) - np.maximum(ov[:, 0], grown[0]))
                              * (np.minimum(ov[:, 3], grown[3]) - np.maximum(ov[:, 1], grown[1])))
                cost += 1e3 * area / (px_per_pt ** 2)
            if best is None or (clear, -cost) > (best[0], -best[1]):
                best = (clear, cost, box, r_pt)
        if best is None:  # no candidate inside the axes: the label is bigger than the room
            r_pt, _, box = candidates[0]
            best = (False, 0.0, box, r_pt)
        clear, _, box, r_pt = best
        chosen.append((box, r_pt, clear))
        taken = np.vstack([taken, box + np.array([-pad, -pad, pad, pad])])
    return chosen


def _drawn_obstacles(ax, renderer) -> tuple[np.ndarray, np.ndarray]:
    """Markers (x, y, half size) and line samples (x, y, line index) of what ``ax`` draws [px]."""
    px_per_pt = renderer.dpi / 72.0
    markers, samples = [], []
    for i, line in enumerate(ax.get_lines()):
        if not line.get_visible():
            continue
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if line.get_marker() not in (None, "None", "none", "", " "):
            half = line.get_markersize() * px_per_pt / 2
            markers += [(x, y, half) for x, y in xy]
        if line.get_linestyle() not in ("None", "none", "", " ") and len(xy) > 1:
            for (xa, ya), (xb, yb) in zip(xy[:-1], xy[1:]):
                n = max(2, int(math.hypot(xb - xa, yb - ya) / (2 * px_per_pt)))
                t = np.linspace(0.0, 1.0, n)
                samples += [(xa + s * (xb - xa), ya + s * (yb - ya), i) for s in t]
    return np.array(markers).reshape(-1, 3), np.array(samples).reshape(-1, 3)


def place_labels(ax, requests) -> list:
    """Place labels in ``ax`` without overlapping each other; returns their annotations.

    Call it once per axes after everything else is drawn and the layout is final.  What the
    axes draws (markers, lines) and its legend are obstacles; labels placed by an earlier
    call on the same axes are not, so pass every label of an axes in one call, most
    important first.  A request equal in text and colour to an earlier one whose anchor is
    within :data:`MERGE_PT` of it is drawn once (the earlier one).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes, with its data and limits final.
    requests : sequence of LabelRequest
        The labels, most important first.

    Returns
    -------
    list of matplotlib.text.Annotation
        One per drawn request, in order.
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    px_per_pt = renderer.dpi / 72.0
    kept = []
    for req in requests:
        at = ax.transData.transform(req.anchor)
        if not any(k.text == req.text and k.color == req.color
                   and math.dist(at, ax.transData.transform(k.anchor)) < MERGE_PT * px_per_pt
                   for k in kept):
            kept.append(req)
    requests = kept
    markers, samples = _drawn_obstacles(ax, renderer)
    blocked = [ax.get_legend().get_window_extent(renderer).extents] if ax.get_legend() else []
    anchors, sizes, preferred = [], [], []
    for req in requests:
        anchors.append(tuple(ax.transData.transform(req.anchor)))
        if req.away_from is None:
            preferred.append(0.0)
        else:
            bx, by = ax.transData.transform(req.away_from)
            dx, dy = anchors[-1][0] - bx, anchors[-1][1] - by
            preferred.append(math.degrees(math.atan2(dy, dx)) if (dx or dy) else 0.0)
        probe = ax.text(0, 0, req.text, fontsize=req.fontsize)
        ext = probe.get_window_extent(renderer)
        probe.remove()
        sizes.append((ext.width, ext.height))
    bb = ax.get_window_extent(renderer)
    margin = 2 * px_per_pt
    chosen = choose_boxes(anchors, sizes, (bb.x0 + margin, bb.y0 + margin, bb.x1 - margin,
                                           bb.y1 - margin), px_per_pt=px_per_pt,
                          preferred_deg=preferred,
                          markers=markers, line_samples=samples, blocked=blocked)
    out = []
    for req, anchor, (box, r_pt, _) in zip(requests, anchors, chosen):
        offset = (((box[0] + box[2]) / 2 - anchor[0]) / px_per_pt,
                  ((box[1] + box[3]) / 2 - anchor[1]) / px_per_pt)
        leader = (dict(arrowstyle="-", color=req.color, linewidth=0.5, shrinkA=0.5, shrinkB=2.0)
                  if r_pt > LEADER_FROM_PT else None)
        out.append(ax.annotate(req.text, req.anchor, xytext=offset, textcoords="offset points",
                               ha="center", va="center", fontsize=req.fontsize, color=req.color,
                               arrowprops=leader, path_effects=HALO))
    return out
