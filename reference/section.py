"""A line section of the span formulation: equal spans on suspension strings (docs/model.md §16).

Every subconductor is ONE chain through the whole section: S = ``section.spans`` spans of N =
``span.segments`` links each, S N links in all, dead-ended at both ends (nodes 0 and S N are the
fixed supports, at y = 0 and y = S L).  Between spans k-1 and k the chain's node k N (a
*junction*) hangs from its tower point (X_i, k L, Z_i) on a suspension string: one more link,
tension-only, of length ``section.insulator_length`` and stiffness ``section.insulator_stiffness``,
whose mass ``section.insulator_mass`` sits at the junction.  With one span there is no junction
and the scene is the §13 one.

This module lays the section out (junctions, spacer stations in every span, which nodes shed)
and solves its iced statics; :func:`reference.span_system.build_span` uses both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference.span_statics import hang


@dataclass(frozen=True)
class SectionLayout:
    """Where things sit along one chain of a section; node indices 0..S N (0, S N: dead ends).

    Attributes
    ----------
    spans, segments : int
        S and N (links per span).
    shed_span : int
        0-based span where the ice sheds.
    junctions : tuple of int
        Node indices k N, k = 1..S-1, that hang on strings.
    stations : tuple of int
        Node indices with a spacer, every span, increasing.
    shed_nodes : numpy.ndarray of bool, shape (S N - 1,)
        Free nodes inside the shedding span: they lose all their ice.
    half_shed_nodes : numpy.ndarray of bool, shape (S N - 1,)
        Junctions at the ends of the shedding span: they lose the shedding span's half of the
        ice they carry (docs/model.md §16 [choice]: a node carries half of each link beside it).
    """

    spans: int
    segments: int
    shed_span: int
    junctions: tuple[int, ...]
    stations: tuple[int, ...]
    shed_nodes: np.ndarray
    half_shed_nodes: np.ndarray


def layout(spans: int, segments: int, shed_span: int,
           span_stations: tuple[int, ...]) -> SectionLayout:
    """The layout of a section whose every span has spacers at the node offsets ``span_stations``
    (1..N-1) and whose span ``shed_span`` (0-based) sheds."""
    free = spans * segments - 1
    junctions = tuple(k * segments for k in range(1, spans))
    stations = tuple(k * segments + s for k in range(spans) for s in span_stations)
    node = np.arange(1, free + 1)
    first, last = shed_span * segments, (shed_span + 1) * segments
    shed = (node > first) & (node < last)
    half = np.isin(node, junctions) & ((node == first) | (node == last))
    return SectionLayout(spans, segments, shed_span, junctions, stations, shed, half)


def guess_shape(weights: np.ndarray, link_length: float, ea: float, span: float,
                guess_tension: float, layout_: SectionLayout, string_length: float,
                string_stiffness: float) -> tuple[np.ndarray, np.ndarray]:
    """A start for the section's static solve: each span hung alone between its ends, the
    junctions ``string_length`` plus the stretch of the string under one span's weight below
    their tower points.

    Returns
    -------
    y, z : numpy.ndarray, shape (S N + 1,)
        Node positions along the section and down from the towers' attachment height [m].
    """
    n_links = layout_.segments
    per_span = [weights[k * n_links:(k + 1) * n_links - 1] for k in range(layout_.spans)]
    hanging = string_length + (per_span[0].sum() + weights[n_links - 1]) / string_stiffness
    ends = [0.0] + [hanging] * (layout_.spans - 1) + [0.0]
    y, z = [0.0], [0.0]
    for k, w in enumerate(per_span):
        shape = hang(w, link_length, ea, span, guess_tension, drop=ends[k + 1] - ends[k])
        y.extend(k * span + shape.y[1:])
        z.extend(ends[k] + shape.z[1:])
    return np.array(y), np.array(z)
