"""The span formulation with the spacer-damper frame: the numbers both engines share (docs/model.md §13, §15).

At every spacer station of the span (:mod:`reference.span_system`) the bars are replaced by the
frame of §15 (:mod:`reference.frame_system`): a rigid frame with one hinged arm per chain, the
station's node of chain i pinned to the clamp end of arm i.  :class:`SpanFrameSystem` holds
numbers only, like the two systems it joins: each engine writes its own equations (the
reference in minimal coordinates, :mod:`reference.span_frame_ode`; the multibody engine as
rigid bodies and joints, :mod:`multibody.span_frame`).

Readings, written once here (docs/model.md §15 says the frame "applies to the lumped and to
the span formulation" and no more):

* **The frame is planar** in the station's cross-section (x, z), as in the lumped model; the
  clamp pins a node's x and z to its arm and leaves its y (along the span) free **[choice]**:
  the bars model ties a station's nodes by 3-D member lengths, which a y offset changes only
  to second order, so both spacer models leave the nodes' longitudinal motion to the chains.
* **Masses like for like** (§15): a clamped node keeps its conductor share mu~ l_0 and loses
  the spacer share m_spacer / n the bars model adds; the frame (½ m_spacer) and the arms
  (½ m_spacer / n each) carry it.
* **Rest configuration**: frame and arms unrotated, each clamp at its node's iced static
  position of the bars model (the spacer's weight hangs on the same nodes in both), so the
  frame's geometry at a station is the lumped frame's, moved to the station's centre; each
  engine's own static solve then finds the all-iced equilibrium with the frame (the arms
  turn a little under their weight).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from reference.frame_system import IMPACT_PHASE_S, FrameSystem, build_frame
from reference.sampling import COARSE_SAMPLE_S, FINE_SAMPLE_S, IMPACT_WINDOW_S
from reference.scene import Scene, SceneError
from reference.span_system import SpanSystem, build_span

CONTACT_SAMPLE_S = 2e-4
"""Sample spacing of a span run with frames from the end of the impact window
(:data:`reference.sampling.IMPACT_WINDOW_S`) to the end of the frame's impact phase
(:data:`reference.frame_system.IMPACT_PHASE_S`) [s]: the arms strike their stops there on a
~1 kHz mode.  Five samples a period do not draw the ringing smoothly, but both engines sample
the same instants (ten of the multibody engine's fine steps), so their histories compare
sample by sample; a span state of a few hundred coordinates every 5e-5 s over 2.5 s would
hold 0.2 GB."""
SPAN_FRAME_FINE_WINDOW_S = IMPACT_PHASE_S
"""Until when the store keeps every sample of a span run with frames [s]."""

GEOMETRY_TOLERANCE_M = 1e-9
"""Largest allowed difference between a station's static cross-section and the lumped frame's
nominal one, once centred [m] (every chain of a span hangs alike, so they are equal to
round-off)."""


@dataclass(frozen=True)
class SpanFrameSystem:
    """A span of chains with a frame at every spacer station (docs/model.md §13, §15).

    It reads as its chains' :class:`SpanSystem` for everything the span's metrics read
    (``n``, ``stations``, ``positions``, ``free_static_positions``, ``sag_difference``...):
    attributes not defined here are the chains'.

    Attributes
    ----------
    chains : SpanSystem
        The chains: no members, the clamped nodes without the spacer share of their mass.
    frame : FrameSystem
        The cross-section's frame (geometry, masses, hinge law) from the lumped build of the
        same scene; its clamps at rest are the nominal X_i, Z_i.
    station_centres : numpy.ndarray, shape (S, 2)
        (x, z) of each station's frame centre C_s in the iced statics [m], z down.
    """

    chains: SpanSystem
    frame: FrameSystem
    station_centres: np.ndarray

    def __getattr__(self, name: str):
        # Only called for names this class does not define: the chains' (a frozen dataclass
        # keeps its fields in __dict__, so this never shadows them).
        chains = self.__dict__.get("chains")
        if name.startswith("__") or chains is None:    # copy and pickle probe before __init__
            raise AttributeError(name)
        return getattr(chains, name)

    @property
    def scene(self) -> Scene:
        return self.chains.scene

    @property
    def n_stations(self) -> int:
        return len(self.chains.stations)

    @property
    def station_force_names(self) -> tuple[str, ...]:
        """What each station's force columns are: the clamp force on each chain's node."""
        return tuple(f"clamp{i + 1}" for i in range(self.chains.n))

    @property
    def block_angle(self) -> float:
        """psi_b [rad] of every hinge."""
        return self.frame.block_angle

    def at(self, t: float) -> "SpanFrameSystem":
        """This system with the chains' node values of time t (docs/model.md §16)."""
        chains = self.chains.at(t)
        return self if chains is self.chains else replace(self, chains=chains)


def build_span_frame(scene: Scene) -> SpanFrameSystem:
    """The span system of a scene with ``spacer.model = "frame"``.

    Raises
    ------
    SceneError
        As :func:`reference.span_system.build_span` and
        :func:`reference.frame_system.build_frame`; or if a station's static cross-section is
        not the lumped frame's (it cannot happen for chains that hang alike: a guard).
    """
    bars = build_span(scene)
    frame = build_frame(scene)
    n, columns = bars.n, np.array(bars.stations) - 1
    share = np.zeros(bars.n_free)
    share[columns] = frame.spacer_mass / n
    g = bars.gravity
    mass, mass_iced = bars.mass - share, bars.mass_iced - share
    chains = replace(bars, mass=mass, mass_iced=mass_iced, weight=mass * g,
                     members=np.zeros((0, 2), dtype=int), rest_length=np.zeros(0),
                     member_scale=np.zeros(0))
    section = bars.free_static_positions[:, columns][..., [0, 2]]      # (n, S, 2)
    centres = section.mean(axis=0)                                       # (S, 2)
    nominal = np.stack([frame.nominal_x, frame.nominal_z], axis=1) - frame.centre
    worst = float(np.max(np.abs(section - centres[None] - nominal[:, None])))
    if worst > GEOMETRY_TOLERANCE_M:
        raise SceneError(f"spacer.model = 'frame' in the span: a station's static cross-section "
                         f"differs from the nominal bundle by {worst:.3g} m (> "
                         f"{GEOMETRY_TOLERANCE_M:g} m); the chains must hang alike")
    return SpanFrameSystem(chains=chains, frame=frame, station_centres=centres)


def span_frame_sample_times(t_end: float) -> np.ndarray:
    """Output grid of a span run with frames [s]: every :data:`reference.sampling.FINE_SAMPLE_S`
    in the impact window, every :data:`CONTACT_SAMPLE_S` to the end of the impact phase, every
    :data:`reference.sampling.COARSE_SAMPLE_S` after, ending at t_end."""
    window, phase = min(IMPACT_WINDOW_S, t_end), min(IMPACT_PHASE_S, t_end)
    # Counted, not np.arange'd, so that the instants are exact multiples of the spacing.
    def grid(start, stop, spacing):
        count = max(0, int(np.ceil((stop - start) / spacing - 1e-9)))
        return start + spacing * np.arange(count)
    return np.concatenate([grid(0.0, window, FINE_SAMPLE_S), grid(window, phase, CONTACT_SAMPLE_S),
                           grid(phase, t_end, COARSE_SAMPLE_S), [t_end]])
