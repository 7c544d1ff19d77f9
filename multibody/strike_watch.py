"""Where a span frame's arms strike their stops while Exudyn steps (docs/model.md §15.4).

The hinge law has a kink at the block angle: its stiffness jumps from K_theta to
K_theta + K_stop when |psi| passes psi_b (an arm meets its stop) and back when it leaves.  At
the impact phase's fixed 2e-5 s step the span's clamp-force history is off the reference by
1.9 kN at triple 60 mm (0-0.5 s; 1e-5 s: 0.97 kN).  Redoing only the steps across a kink
finely does not cure it (1.5 kN at any strike step from 5e-6 to 5e-7 s), nor do windows
that end at the next kink while an arm is still ringing on its stop (10 ms windows at 5e-6 s:
1.27 kN): the error is made while an arm is on its stop, where it rings on the stiff stop with
the arm's small inertia.  So a strike window reaches from just before an arm meets its stop
until every arm has been off its stop for :data:`STRIKE_SETTLE_S` (at 5e-6 s: 414 N, inside
the engine bar's tube).  :class:`StrikeWatch` stops a solve at the first step across a kink
and keeps the states at the sensors' grid points; :func:`strike_window` says where the redo
starts; :class:`ContactWatch` ends it, on the sensors' grid, so that both engines still
sample the same instants.  The watch runs in the impact phase only: past it the arms of the
triple at 60 mm hover across their stops' kink (3.54-3.61 s, within 4e-5 rad of psi_b), where
windows in the coarse phase would not suffice (docs/model.md §15.4: the coarse steps before
such a window already decide the history there).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import exudyn as exu

STRIKE_MARGIN_STEPS = 2
"""Steps of the piece's own size that a strike window reaches before the step that crossed a
kink, and after every arm has left its stop [-]: the redo at the strike step moves the
crossing by a fraction of a step, so it stays inside (and the window is widened to the
sensors' grid anyway)."""
STRIKE_SETTLE_S = 1e-3
"""How long every hinge must have been off its stop before a strike window ends [s]."""


def hinge_coordinates(mbs, frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where to read each hinge's rotation psi = beta - phi in the ODE2 coordinates.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        The assembled model.
    frames : sequence of multibody.frame_build.FrameItems
        One per station.

    Returns
    -------
    arm, frame : numpy.ndarray of int, shape (S n,)
        ODE2 index of each arm's rotation and of its station's frame rotation.
    rest : numpy.ndarray, shape (S n,)
        beta - phi of the reference configuration [rad] (the coordinates are measured from it).
    """
    arm, frame, rest = [], [], []
    for spacer in frames:
        phi_index = int(mbs.GetNodeODE2Index(spacer.frame_node)) + 2
        phi_ref = float(mbs.GetNodeParameter(spacer.frame_node, "referenceCoordinates")[2])
        for node in spacer.arm_nodes:
            arm.append(int(mbs.GetNodeODE2Index(node)) + 2)
            frame.append(phi_index)
            rest.append(float(mbs.GetNodeParameter(node, "referenceCoordinates")[2]) - phi_ref)
    return np.array(arm), np.array(frame), np.array(rest)


def crosses_kink(psi_before: np.ndarray, psi_after: np.ndarray, block_angle: float) -> bool:
    """Did some hinge pass its block angle, onto its stop or off it, within one step?"""
    return bool(np.any((np.abs(psi_before) > block_angle) != (np.abs(psi_after) > block_angle)))


def strike_window(t_before: float, t_after: float, saved: list[float], grid: float,
                  start: float, end: float, margin: float) -> tuple[float, float]:
    """The span to redo at the strike step around a step [t_before, t_after] across a kink [s].

    Parameters
    ----------
    t_before, t_after : float
        The step that crossed [s].
    saved : list of float
        Times of the states kept in the piece (its start first) [s].
    grid : float
        The sensors' spacing in this piece [s]: the window's ends lie on it.
    start, end : float
        The piece's start (a grid point) and the end of its phase [s].
    margin : float
        How far the window reaches past the crossing step on either side, before widening to
        the grid [s].

    Returns
    -------
    (w0, w1) : tuple of float
        w0 the latest kept state at or before ``t_before - margin`` (else the piece's start);
        w1 the first grid point at or after ``t_after + margin``, at most ``end``.
    """
    before = [t for t in saved if t <= t_before - margin + 1e-9 * grid]
    w0 = max(before) if before else start
    count = math.ceil((t_after + margin - start) / grid - 1e-9)
    return w0, min(start + count * grid, end)


def _psi(q: np.ndarray, where) -> np.ndarray:
    arm, frame, rest = where
    return q[arm] - q[frame] + rest


class StrikeWatch:
    """Post-step function of one normal piece: keeps the state at every grid point and stops
    the solve at the first step across a kink of the hinge law.

    Parameters
    ----------
    mbs : exudyn.MainSystem
    where : tuple
        :func:`hinge_coordinates` of the model.
    block_angle : float
        psi_b [rad].
    start : float
        The piece's start time [s] (its state, the initial configuration, is kept first).
    step, grid : float
        The piece's step and its sensors' spacing [s]; ``grid`` a whole number of steps.
    keep_s : float
        How far back the kept states must reach [s] (older ones are dropped).

    Attributes
    ----------
    crossing : tuple of float or None
        (t_before, t_after) of the step that crossed, once it happened [s].
    states : collections.deque of (float, list)
        (time [s], Exudyn system state) at the kept grid points.
    """

    def __init__(self, mbs, where, block_angle: float, start: float, step: float, grid: float,
                 keep_s: float) -> None:
        self.where = where
        self.block_angle, self.start, self.step = block_angle, start, step
        self.every = max(1, int(round(grid / step)))
        self.keep = int(math.ceil(keep_s / grid)) + 2
        sd = mbs.systemData
        initial = exu.ConfigurationType.Initial
        self.psi = _psi(np.asarray(sd.GetODE2Coordinates(configuration=initial)), where)
        self.states = deque([(start, sd.GetSystemState(configuration=initial))],
                            maxlen=self.keep)
        self.crossing: tuple[float, float] | None = None

    def __call__(self, mbs, t: float) -> bool:
        # Exudyn calls it once at the start too (t = start, the initial state): no step yet.
        steps = int(round((t - self.start) / self.step))
        if steps == 0:
            return True
        sd = mbs.systemData
        psi = _psi(np.asarray(sd.GetODE2Coordinates()), self.where)
        crossed = crosses_kink(self.psi, psi, self.block_angle)
        self.psi = psi
        if crossed:
            self.crossing = (t - self.step, t)
            return False
        if steps % self.every == 0:
            # The grid point by count, not by Exudyn's summed time: the sensors' instants.
            self.states.append((self.start + steps * self.step, sd.GetSystemState()))
        return True


class ContactWatch:
    """Post-step function of a strike window: ends it at the first grid point at or after
    ``earliest`` at which every hinge has been off its stop for ``settle``.

    Parameters
    ----------
    mbs : exudyn.MainSystem
    where : tuple
        :func:`hinge_coordinates` of the model.
    block_angle : float
        psi_b [rad].
    start, step, grid : float
        The window's start and step, the sensors' spacing [s] (a whole number of steps).
    earliest : float
        The window's end at the soonest (:func:`strike_window`) [s].
    settle : float
        [s], :data:`STRIKE_SETTLE_S`.

    Attributes
    ----------
    end : float or None
        Where it ended the window (a grid point by count) [s]; None if it ran to the end.
    """

    def __init__(self, mbs, where, block_angle: float, start: float, step: float, grid: float,
                 earliest: float, settle: float) -> None:
        self.where, self.block_angle = where, block_angle
        self.start, self.step, self.every = start, step, max(1, int(round(grid / step)))
        self.earliest, self.settle = earliest, settle
        self.last_on = start
        self.end: float | None = None

    def __call__(self, mbs, t: float) -> bool:
        steps = int(round((t - self.start) / self.step))
        now = self.start + steps * self.step
        if np.any(np.abs(_psi(np.asarray(mbs.systemData.GetODE2Coordinates()), self.where))
                  > self.block_angle):
            self.last_on = now
        if steps == 0 or steps % self.every:
            return True
        slack = 1e-6 * self.step                  # times summed from counted steps
        if now >= self.earliest - slack and now - self.last_on >= self.settle - slack:
            self.end = now
            return False
        return True
