"""Where the frame's stop contacts ring: the fine sampling, stepping and storing after the
impact phase (reference.frame_rings, docs/frame.md).

Synthetic histories with a known ring, so every test is fast and its expected answer is known
without a solver: a clamp-force-like signal with a 1.5 kHz ring in one span, hinge rotations that
pass the block angle at known times.
"""

from __future__ import annotations

import numpy as np
import pytest

from comparison.frame_metrics import compact_frame_histories
from comparison.histories import Histories
from multibody.frame_solve import APPROACH_RATE, _struck
from reference.frame_rings import RING_TOLERANCE, ringing, strikes
from reference.frame_solve import _integrate_pieces
from reference.frame_system import IMPACT_PHASE_S, build_frame
from reference.result import Status
from reference.sampling import (COARSE_SAMPLE_S, FINE_SAMPLE_S, STORED_COARSE_STEP_S,
                                unresolved_samples)
from reference.scene import preset

RING = (3.30, 3.40)
"""The span of the synthetic ring [s]."""


@pytest.fixture(scope="module")
def system():
    return build_frame(preset("triple").with_({"ice.thickness": 0.03, "spacer.model": "frame"}))


def _ring(t: np.ndarray, amplitude: float) -> np.ndarray:
    """A slow swing plus a 1.5 kHz ring of ``amplitude`` inside :data:`RING` only."""
    inside = (t >= RING[0]) & (t <= RING[1])
    return 1000.0 * np.sin(2 * np.pi * 0.5 * t) + inside * amplitude * np.sin(2 * np.pi * 1500 * t)


def test_unresolved_samples_are_exactly_the_ringing_cells_and_their_neighbours():
    t = np.arange(3.0, 3.6, FINE_SAMPLE_S)
    keep = unresolved_samples(t, _ring(t, 50.0), COARSE_SAMPLE_S, tolerance=1.0)
    # The ring's cells and one cell either side, nothing of the smooth swing (its straight-line
    # miss over 2 ms is 1000 (pi 2 ms)^2 / 8 = 5e-3 of the tolerance).
    assert keep[(t > RING[0] + 1e-4) & (t < RING[1] - 1e-4)].all()
    assert not keep[(t < RING[0] - 2 * COARSE_SAMPLE_S) | (t > RING[1] + 2 * COARSE_SAMPLE_S)].any()
    # A ring below the tolerance is carried by the coarse grid: nothing kept.
    assert not unresolved_samples(t, _ring(t, 0.4), COARSE_SAMPLE_S, tolerance=1.0).any()
    # An event keeps its cell whatever the miss.
    events = np.zeros(len(t), bool)
    events[np.searchsorted(t, 3.5)] = True
    kept = unresolved_samples(t, _ring(t, 0.0), COARSE_SAMPLE_S, 1.0, events=events)
    assert kept[np.searchsorted(t, 3.5)] and kept.sum() <= 3 * COARSE_SAMPLE_S / FINE_SAMPLE_S + 3


def test_strikes_are_outward_passes_of_the_block_angle_only():
    b = 0.1
    psi = np.array([[0.05, 0.0], [0.11, 0.0], [0.12, 0.0], [0.09, -0.05], [0.09, -0.11]])
    # Into contact at sample 1 (hinge 0, positive) and 4 (hinge 1, negative); resting past the
    # stop (sample 2) and leaving it (sample 3) are no strikes.
    assert strikes(psi, b).tolist() == [False, True, False, False, True]
    # A piece that starts in contact: no strike at its first sample, unless the sample before
    # (the previous piece's last) was clear of the stop.
    assert not strikes(psi[2:3], b).any()
    assert strikes(psi[2:3], b, before=np.array([0.05, 0.0])).tolist() == [True]


def _fake_run(system, ring_torque: float):
    """An integrator returning known states: hinge 0 strikes its stop at 3.30 s and rings on it
    until 3.40 s (ring torque amplitude ``ring_torque``); smooth elsewhere."""
    k = system.n_minimal
    b = system.block_angle

    def integrate(y_start, grid, left):
        y = np.zeros((len(grid), 2 * k))
        inside = (grid >= RING[0]) & (grid <= RING[1])
        beta = 0.5 * b * np.sin(2 * np.pi * 0.5 * grid)
        ring = ring_torque / system.stop_stiffness
        beta = np.where(inside, b + ring * (1.5 + np.sin(2 * np.pi * 1500 * grid)), beta)
        y[:, 3] = beta
        y[0] = y_start
        stats = {"steps": len(grid), "rhs_calls": len(grid)}
        return grid, y, None, Status.SUCCESS, "reached t_end", stats, 0.0

    return integrate


def test_reference_keeps_fine_samples_of_a_late_contact_only(system):
    y0 = np.zeros(2 * system.n_minimal)
    times, y, dense, status, _, stats, _ = _integrate_pieces(
        system, None, _fake_run(system, ring_torque=50.0), y0, 14.0, None)
    assert status is Status.SUCCESS and dense is None
    assert np.all(np.diff(times) > 0) and times[-1] == 14.0
    spacing = np.diff(times)
    mid = times[1:]
    # The impact phase keeps every fine sample, the late ring too; a long quiet stretch and the
    # second piece (12.5-14 s) only the coarse grid.
    assert np.allclose(spacing[mid < IMPACT_PHASE_S], FINE_SAMPLE_S)
    assert np.allclose(spacing[(mid > RING[0] + 1e-3) & (mid < RING[1])], FINE_SAMPLE_S)
    quiet = (mid > 4.0) & (mid < 14.0)
    assert np.allclose(spacing[quiet], COARSE_SAMPLE_S)
    assert stats["steps"] > 0


def test_ringing_tolerance_is_relative_to_the_peak_torque(system):
    t = np.arange(3.0, 3.6, FINE_SAMPLE_S)
    psi = np.zeros((len(t), system.n))
    torque = np.column_stack([_ring(t, 1.0)] + [np.zeros(len(t))] * (system.n - 1))
    # A 1 N m ring against a 1e3 N m peak is 1e-3 of it: above RING_TOLERANCE, kept; against a
    # 1e6 N m peak it is not.
    assert 1.0 / 1e3 > RING_TOLERANCE > 1.0 / 1e6
    assert ringing(t, psi, torque, system.block_angle, 1e3).any()
    assert not ringing(t, psi, torque, system.block_angle, 1e6).any()


def test_store_keeps_a_late_ring_and_thins_the_rest(system):
    t = np.concatenate([np.arange(0.0, 10.0, FINE_SAMPLE_S), [10.0]])
    n = system.n
    forces = np.column_stack([_ring(t, 200.0) + 2000.0] * n)
    psi_deg = np.zeros((len(t), n))
    h = Histories(t, np.zeros(len(t)), np.zeros((len(t), n)), np.zeros((len(t), n)), forces,
                  tuple(f"clamp{i + 1}" for i in range(n)),
                  {"hinge_rotation_deg": psi_deg, "hinge_torque_Nm": np.zeros((len(t), n))})
    c = compact_frame_histories(system, h)
    mid, spacing = c.times[1:], np.diff(c.times)
    # (The shared late grid's points fall between fine samples: spacings up to the fine one.)
    assert np.allclose(spacing[mid < IMPACT_PHASE_S], FINE_SAMPLE_S)
    assert spacing[(mid > RING[0] + 1e-3) & (mid < RING[1])].max() <= 1.001 * FINE_SAMPLE_S
    assert np.allclose(spacing[(mid > 4.0) & (mid < 10.0)], STORED_COARSE_STEP_S)
    # What it keeps is the history itself: the ring's peaks survive.
    ring = (c.times > RING[0]) & (c.times < RING[1])
    assert c.member_forces[ring].max() > forces[(t > RING[0]) & (t < RING[1])].max() - 1.0


def test_a_coarse_piece_counts_as_struck_on_a_pass_or_a_fast_approach():
    b = 0.1
    t = np.arange(0.0, 0.1, 1e-3)
    resting = np.full((len(t), 1), 1.0001 * b)
    assert not _struck(t, resting, b)
    passing = np.linspace(0.09, 0.11, len(t))[:, None]
    assert _struck(t, passing, b)
    # Within 1 % of the stop, never past it at a step end: a bounce between step ends if it
    # moves outwards fast enough.
    fast = (0.995 * b + 0.004 * b * np.sin(np.pi * t / 0.1))[:, None]
    slow = (0.995 * b + 1e-3 * APPROACH_RATE * t)[:, None]
    assert _struck(t, fast, b)
    assert not _struck(t, slow, b)


# --- the real engines on a late strike: the quad at 30 mm rests from ~1.5 s and one arm
# strikes its stop again at 2.127 s (reference, rtol 1e-9), after the (here shortened) impact
# phase.

LATE_STRIKE_S = 2.127


@pytest.fixture(scope="module")
def quad30():
    return build_frame(preset("quad").with_({"ice.thickness": 0.03, "spacer.model": "frame"}))


def _spacing_near(times, at, half):
    near = (times[1:] > at - half) & (times[1:] < at + half)
    return np.diff(times)[near]


def test_reference_samples_a_late_strike_finely(quad30, monkeypatch):
    import reference.frame_solve as frame_solve
    monkeypatch.setattr(frame_solve, "IMPACT_PHASE_S", 0.5)
    run = frame_solve.solve_frame(quad30, t_end=3.0)
    assert run.status is Status.SUCCESS
    # Coarse while the arms rest, fine where one strikes again.
    assert np.allclose(_spacing_near(run.times, 1.75, 0.2), COARSE_SAMPLE_S)
    assert _spacing_near(run.times, LATE_STRIKE_S + 0.003, 0.002).max() <= 1.001 * FINE_SAMPLE_S


def test_multibody_undoes_a_coarse_piece_with_a_strike_and_steps_it_finely(quad30):
    from multibody.frame_solve import solve_frame
    # A fine step of 1e-4 s keeps the test fast; the switching is the same.
    run = solve_frame(quad30, fine_step=1e-4, impact_phase_end=0.5, t_end=3.0)
    assert run.status is Status.SUCCESS
    assert np.allclose(_spacing_near(run.times, 1.8, 0.15), 1e-3)          # coarse, resting
    assert np.allclose(_spacing_near(run.times, LATE_STRIKE_S, 0.02), 1e-4)  # fine, striking
    # The undone coarse piece's steps are counted, its samples are not kept.
    assert run.stats["steps"] > len(run.times) - 1
