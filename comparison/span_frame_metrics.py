"""Outputs of the span with frames (docs/model.md §13, §15), the same for every engine.

The span's outputs (:mod:`comparison.span_metrics`, :mod:`comparison.jump_metrics`: §8 at
the reporting station, the §13 extras, the jumps and link forces), with the clamp forces in
place of the member forces (a station's force columns are its chains' clamps,
``SpanFrameSystem.station_force_names``), plus the frame's §15 keys over every station
(:mod:`comparison.frame_metrics`): ``max_clamp_force_N``, ``max_hinge_torque_Nm``,
``max_hinge_rotation_deg`` and ``time_blocked_s``.
"""

from __future__ import annotations

import numpy as np

from comparison.frame_metrics import FRAME_EXTRA_KEYS, frame_extra_metrics
from comparison.histories import Histories
from comparison.jump_metrics import JUMP_KEYS, SPAN_LINK_KEYS, span_jump_metrics
from comparison.metrics import METRIC_KEYS
from comparison.span_metrics import SPAN_EXTRA_KEYS, compute_span_metrics, span_histories
from reference.result import StaticResult, Trajectory

SPAN_FRAME_KEYS = METRIC_KEYS + SPAN_EXTRA_KEYS + JUMP_KEYS + SPAN_LINK_KEYS + FRAME_EXTRA_KEYS
"""The span-with-frames metrics, in table order."""


def span_frame_metrics(system, trajectory: Trajectory, static: StaticResult) -> dict:
    """The span's metrics of one run with frames, and the §15 keys over all its hinges."""
    out = {**compute_span_metrics(system, trajectory, static.coordinates, static.forces),
           **span_jump_metrics(system, trajectory)}
    out.update(frame_extra_metrics(system, trajectory, out["max_spacer_force_N"]))
    return out


def span_frame_histories(system, trajectory: Trajectory) -> Histories:
    """The span's histories (clamp forces as the member forces, ``s<fraction>:clamp<i>``) with
    the hinges' rotations and torques as extras (stored, not compared)."""
    h = span_histories(system, trajectory)
    extras = {**h.extras, **{key: np.asarray(trajectory.extras[key])
                             for key in ("hinge_rotation_deg", "hinge_torque_Nm")}}
    return Histories(h.times, h.rotation_deg, h.x, h.z, h.member_forces, h.member_labels,
                     extras)
