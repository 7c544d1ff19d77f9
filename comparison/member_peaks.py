"""Which spacer member peaks, when, and what loads it: the quantities behind docs/model.md §11 claim 3.

:func:`member_peaks` lists every member's largest force with its time and the state there;
:func:`impact_and_swing_peaks` splits the largest force into the impact window after release
and the swing after it; :func:`twin_member_force_split` says what loads the twin's single
member: a rigid link between two masses carries T = mu_r [(F_2/m_2 - F_1/m_1).e + omega^2 l]
(mu_r = m_1 m_2/(m_1 + m_2), F_i the cable forces, e the unit vector from 1 to 2, omega the
link's angular rate), i.e. the cable pull along the link plus the centripetal force of the swing.

:func:`peak_anatomy` reads the same quantities off a *stored* run (its compact histories and
its scene), so the reports can name the mechanism behind a claim from the runs they judge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from comparison.sweep import scene_from_dict
from reference.lumping import LumpedSystem, lump
from reference.ode import (Equations, cable_transverse_law, cable_vertical_law, member_kinematics,
                           spacer_law)
from reference.result import Trajectory
from reference.sampling import IMPACT_WINDOW_S

if TYPE_CHECKING:  # annotations only: the anatomy reads stored records
    from comparison.store import RunRecord


@dataclass(frozen=True)
class MemberPeak:
    """The largest |force| of one spacer member over a run.

    Attributes
    ----------
    pair : tuple of int
        1-based subconductors (i, j).
    force : float
        Member force at the peak [N], tension positive (the engine's own output).
    time : float
        When [s].
    elastic, damping : float
        F_s(Delta l) and d_s dDelta l/dt there [N], from the coordinates (reference laws).
    elongation : float
        Delta l there [m].
    angle : float
        Direction of r_j - r_i there, counter-clockwise from x seen with z up [deg].
    """

    pair: tuple[int, int]
    force: float
    time: float
    elastic: float
    damping: float
    elongation: float
    angle: float


def member_peaks(system: LumpedSystem, trajectory: Trajectory) -> tuple[MemberPeak, ...]:
    """Every member's peak over the sampled history, in the order of ``system.members``."""
    eq = Equations(system)
    ex, ez, _, dl, rate = member_kinematics(eq, trajectory.coordinates, trajectory.velocities)
    elastic, _ = spacer_law(system, dl, system.member_scale)
    forces = trajectory.member_forces
    peaks = []
    for k, (i, j) in enumerate(system.members):
        a = int(np.argmax(np.abs(forces[:, k])))
        peaks.append(MemberPeak((int(i) + 1, int(j) + 1), float(forces[a, k]),
                                float(trajectory.times[a]), float(elastic[a, k]),
                                float(system.spacer_damping * rate[a, k]), float(dl[a, k]),
                                float(np.degrees(np.arctan2(-ez[a, k], ex[a, k])))))
    return tuple(peaks)


def impact_and_swing_peaks(trajectory: Trajectory,
                           window: float = IMPACT_WINDOW_S) -> tuple[float, float]:
    """Largest |member force| before and after ``window`` seconds [N, N] (NaN if none after)."""
    forces = np.abs(trajectory.member_forces)
    early = trajectory.times <= window
    late = forces[~early]
    return float(forces[early].max()), float(late.max()) if late.size else float("nan")


def twin_member_force_split(system: LumpedSystem, q: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """(cable pull along the link, centripetal) parts of the twin's member force at one state [N].

    Their sum equals the member force of a rigid link; the spacer's few-mm elongation and its
    rate make the difference.
    """
    if system.n != 2:
        raise ValueError(f"twin_member_force_split needs a twin (2 subconductors), got n = {system.n}")
    eq = Equations(system)
    ex, ez, length, _, _ = member_kinematics(eq, q, v)
    e = np.array([ex[0], ez[0]])
    load, _ = cable_vertical_law(system, q[2:])
    viscous = system.structural_damping + system.aero_damping * np.abs(v.reshape(2, 2))
    cable = np.stack([-cable_transverse_law(system, q[:2])[0], -load]) - viscous * v.reshape(2, 2)
    m1, m2 = system.mass
    reduced = m1 * m2 / (m1 + m2)
    relative = np.array([v[1] - v[0], v[3] - v[2]])
    omega2 = (relative @ relative - (relative @ e) ** 2) / length[0] ** 2
    return (float(reduced * (cable[:, 1] / m2 - cable[:, 0] / m1) @ e),
            float(reduced * omega2 * length[0]))


@dataclass(frozen=True)
class PeakAnatomy:
    """What the largest member force of one stored run is, and what loads it.

    Attributes
    ----------
    bundle : str
    ice_mm : float
        Radial ice thickness [mm].
    member : str
        1-based pair of the member that carries the run's largest |force|, e.g. ``"3-4"``.
    force : float
        That force [N], tension positive, located on the engine's dense output
        (``max_spacer_force_N`` with the sign of the stored history).
    time : float
        When [s] (``time_of_max_spacer_force_s``).
    window : float
        The impact window [s] (:data:`reference.sampling.IMPACT_WINDOW_S`).
    released_pull : float
        P_0 = P_z,bare(Delta f): the released cable's net upward pull at release [N], from the
        run's own cable law.
    released : int
        1-based subconductor that sheds.
    joins_released : bool
        The peak member ends at the released subconductor.
    partner : int
        1-based subconductor at the member's other end when it joins the released one, else 0.
    partner_side : str
        Where that partner sits at rest seen from the released subconductor: "above", "below"
        or "beside" (the larger of the vertical and horizontal offsets); "" without a partner.
    axis_from_vertical : float
        Angle between the peak member's axis at rest and the vertical, the direction of P_0 [deg].
    rest_stiffness : float
        Tangent stiffness dF_s/dDelta l of the spacer law at Delta l = 0 [N/m].
    n_members : int
    late_peak : float
        Largest |member force| after the impact window [N]: the stored histories (every
        :data:`reference.sampling.STORED_COARSE_STEP_S` there), or the dense-output peak when
        that falls after the window; NaN if the run ends inside it.
    late_member : str
        The member that carries ``late_peak`` ("" if none).
    rotation : float
        Bundle rotation at the stored sample nearest the peak [deg].
    centripetal, pull : float
        For a twin whose peak falls after the window: the rigid-link split
        (:func:`twin_member_force_split`) at the stored sample nearest the peak, velocities
        by finite differences of the stored positions [N]; NaN otherwise.
    """

    bundle: str
    ice_mm: float
    member: str
    force: float
    time: float
    window: float
    released_pull: float
    released: int
    joins_released: bool
    partner: int
    partner_side: str
    axis_from_vertical: float
    rest_stiffness: float
    n_members: int
    late_peak: float
    late_member: str
    rotation: float
    centripetal: float
    pull: float

    @property
    def in_window(self) -> bool:
        """The peak falls inside the impact window."""
        return self.time <= self.window

    @property
    def overshoot(self) -> float:
        """|peak force| / P_0 [-]."""
        return abs(self.force) / self.released_pull


def peak_anatomy(record: RunRecord, window: float = IMPACT_WINDOW_S) -> PeakAnatomy | None:
    """The anatomy of one stored run's largest member force (None if the run cannot show it).

    None when the run did not reach ``t_end``, has no histories, or its histories do not fit
    its scene (another bundle's members).
    """
    h = record.histories
    if record.status != "success" or h is None or not math.isfinite(
            record.metrics.get("max_spacer_force_N", math.nan)):
        return None
    system = lump(scene_from_dict(record.scene))
    if h.member_forces.shape[1] != len(system.members) or h.x.shape[1] != system.n:
        return None
    n, shed = system.n, system.shed_index
    forces = h.member_forces
    t_idx, k = np.unravel_index(int(np.argmax(np.abs(forces))), forces.shape)
    i, j = system.members[k]
    axis = np.array([system.nominal_x[j] - system.nominal_x[i],
                     system.nominal_z[j] - system.nominal_z[i]])
    vertical = abs(axis[1]) / float(np.hypot(*axis))
    partner, side = 0, ""
    if shed in (i, j):
        other = int(j if i == shed else i)
        dx = system.nominal_x[other] - system.nominal_x[shed]
        dz = system.nominal_z[other] - system.nominal_z[shed]   # z down
        partner = other + 1
        side = "beside" if abs(dx) >= abs(dz) else ("above" if dz < 0 else "below")
    load, _ = cable_vertical_law(system, system.q0[n:])
    _, rest_stiffness = spacer_law(system, np.zeros(1))
    peak_time = float(record.metrics["time_of_max_spacer_force_s"])
    peak = math.copysign(float(record.metrics["max_spacer_force_N"]), forces[t_idx, k])

    late = h.times > window
    late_peak, late_member = math.nan, ""
    if late.any():
        late_abs = np.abs(forces[late])
        late_k = int(np.argmax(late_abs.max(axis=0)))
        late_peak, late_member = float(late_abs[:, late_k].max()), h.member_labels[late_k]
        if peak_time > window and abs(peak) >= late_peak:
            late_peak, late_member = abs(peak), h.member_labels[k]

    at = int(np.argmin(np.abs(h.times - peak_time)))
    centripetal = pull = math.nan
    if n == 2 and peak_time > window:
        # Velocities by central differences of the stored positions (every 10 ms there, against
        # a swing of ~1 s): on the paper's twins the split then sums to the engine's force
        # within 1.4 %.
        q = np.hstack([h.x, h.z])
        v = np.gradient(q, h.times, axis=0)
        pull, centripetal = twin_member_force_split(system, q[at], v[at])

    return PeakAnatomy(
        bundle=record.scene["bundle"], ice_mm=1000.0 * record.scene["ice.thickness"],
        member=h.member_labels[k], force=peak, time=peak_time, window=window,
        released_pull=float(load[shed]), released=shed + 1,
        joins_released=bool(shed in (i, j)), partner=partner, partner_side=side,
        axis_from_vertical=float(np.degrees(np.arccos(min(vertical, 1.0)))),
        rest_stiffness=float(rest_stiffness[0]), n_members=len(system.members),
        late_peak=late_peak, late_member=late_member,
        rotation=float(h.rotation_deg[at]), centripetal=centripetal, pull=pull)
