"""The label placer of the study charts: labels apart, inside the axes, at their anchor when
there is room; and the chart labels that name an engine only where two engines share a name."""

import itertools
from types import SimpleNamespace

import numpy as np
from matplotlib.text import Text

from comparison.output.plots.labels import (MERGE_PT, RINGS_PT, LabelRequest, choose_boxes,
                                            place_labels)
from comparison.output.plots.studies import _shared_methods, _short_label, _step_note
from comparison.output.plots.style import plt


def _disjoint(a, b) -> bool:
    return a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]


def test_labels_at_one_point_get_disjoint_boxes_inside_the_bounds():
    bounds = (0.0, 0.0, 400.0, 300.0)
    sizes = [(60.0, 10.0), (35.0, 10.0), (80.0, 12.0), (20.0, 9.0), (50.0, 10.0), (45.0, 11.0)]
    chosen = choose_boxes([(200.0, 150.0)] * len(sizes), sizes, bounds)
    for (box, _, clear), (w, h) in zip(chosen, sizes):
        assert clear
        assert np.allclose([box[2] - box[0], box[3] - box[1]], [w, h])
        assert box[0] >= 0 and box[1] >= 0 and box[2] <= 400 and box[3] <= 300
    for (a, _, _), (b, _, _) in itertools.combinations(chosen, 2):
        assert _disjoint(a, b)


def test_a_label_with_room_stays_right_of_its_anchor():
    ((box, r_pt, clear),) = choose_boxes([(100.0, 100.0)], [(40.0, 10.0)], (0, 0, 400, 300),
                                         px_per_pt=2.0)
    assert clear and r_pt == RINGS_PT[0]
    # Nearest ring, preferred direction (right): left edge one ring from the anchor, centred.
    assert np.allclose(box, [100 + 2 * RINGS_PT[0], 95, 140 + 2 * RINGS_PT[0], 105])


def test_a_label_turns_away_from_a_marker_and_keeps_inside_the_axes():
    # A big marker just right of the anchor: the label leaves the right side.
    ((box, _, _),) = choose_boxes([(100.0, 100.0)], [(40.0, 10.0)], (0, 0, 400, 300),
                                  markers=[(125.0, 100.0, 6.0)])
    assert not (box[0] < 131 and box[2] > 119 and box[1] < 106 and box[3] > 94)
    # At the right edge of the axes the label moves in (above or left) instead of out.
    ((box, _, clear),) = choose_boxes([(395.0, 100.0)], [(40.0, 10.0)], (0, 0, 400, 300))
    assert clear and box[2] <= 400 and box[0] < 395 - 20


def _axes():
    fig, ax = plt.subplots(figsize=(4, 3), dpi=100)
    ax.plot([1, 10], [1, 10], "o")
    ax.set_xscale("log")
    ax.set_yscale("log")
    return fig, ax


def test_place_labels_keeps_a_lone_label_at_its_anchor_without_a_leader():
    fig, ax = _axes()
    (note,) = place_labels(ax, [LabelRequest("RK45", (3.0, 3.0))])
    fig.canvas.draw()
    assert note.arrow_patch is None
    ext = Text.get_window_extent(note)
    x, y = ax.transData.transform((3.0, 3.0))
    gap = ext.x0 - x  # [px]; 1 pt = 100/72 px
    assert RINGS_PT[0] * 100 / 72 * 0.8 < gap < RINGS_PT[0] * 100 / 72 * 1.2
    assert abs((ext.y0 + ext.y1) / 2 - y) < 2
    plt.close(fig)


def test_place_labels_at_one_point_do_not_overlap_and_get_leaders_when_moved():
    fig, ax = _axes()
    texts = ["ExplicitMidpoint", "GeneralizedAlpha", "TrapezoidalIndex2", "RK33", "0.002"]
    notes = place_labels(ax, [LabelRequest(t, (3.0, 3.0)) for t in texts])
    fig.canvas.draw()
    # The text's own box (an annotation's box would include its leader line).
    boxes = [Text.get_window_extent(n).extents for n in notes]
    frame = ax.get_window_extent().extents
    for b in boxes:
        assert b[0] >= frame[0] and b[1] >= frame[1] and b[2] <= frame[2] and b[3] <= frame[3]
    for a, b in itertools.combinations(boxes, 2):
        assert _disjoint(a, b)
    assert any(n.arrow_patch is not None for n in notes[1:])
    plt.close(fig)


def test_equal_labels_at_one_point_are_drawn_once():
    fig, ax = _axes()
    near = 3.0 * 10 ** (MERGE_PT / 4 / 72 * 100 / ax.get_window_extent().width)  # < MERGE_PT
    notes = place_labels(ax, [LabelRequest("0.001", (3.0, 3.0), "b"),
                              LabelRequest("0.001", (near, 3.0), "b"),
                              LabelRequest("0.001", (3.0, 3.0), "r"),
                              LabelRequest("0.001", (8.0, 8.0), "b")])
    assert [(n.get_text(), n.get_color()) for n in notes] == [("0.001", "b"), ("0.001", "r"),
                                                              ("0.001", "b")]
    plt.close(fig)


def _line(engine, method, tag="", role="main", variant=""):
    return SimpleNamespace(engine=engine, method=method, tag=tag, role=role, variant=variant)


def test_labels_name_the_engine_only_for_a_method_both_engines_draw():
    lines = [_line("reference", "ExplicitEuler"), _line("multibody", "ExplicitEuler"),
             _line("reference", "RK45"), _line("multibody", "DOPRI5", tag="default fine phase"),
             _line("multibody", "RK44", role="implementation", variant="python")]
    shared = _shared_methods(lines)
    assert shared == {"ExplicitEuler"}
    assert [_short_label(line, shared) for line in lines] == [
        "ExplicitEuler (ref)", "ExplicitEuler (mb)", "RK45", "DOPRI5 + fine phase",
        "RK44 (python)"]


def test_the_step_note_says_what_the_unlabelled_points_are():
    def result(*step_lists):
        lines = [SimpleNamespace(parameter="step", n=k) for k in range(len(step_lists))]
        points = [SimpleNamespace(line=line, value=h, ok=True)
                  for line, steps in zip(lines, step_lists) for h in steps]
        return SimpleNamespace(points=points), lines

    halving = _step_note(*result([0.004, 0.002, 0.001], [0.01, 0.005, 0.0025]))
    assert "largest and the smallest step" in halving
    assert halving.endswith("the step divides by 2 from point to point.")
    assert _step_note(*result([0.004, 0.002, 0.001], [0.01, 0.001])).endswith(
        "the steps between are in the table.")
    assert _step_note(*result([0.004])) == ""
