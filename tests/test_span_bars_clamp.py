"""The bars span's clamp force (comparison.span_bars_metrics): closed forms of a rigid bundle
section placed anywhere in 3-D, and a run's metric against its one-member twin."""

import math

import numpy as np
import pytest

from comparison.api import simulate
from comparison.span_bars_metrics import span_bars_clamp_forces
from reference.scene import preset
from reference.span_system import build_span

SPAN = {"model.formulation": "span", "span.segments": 4}


def _placed(system, section_xz, station_forces):
    """Coordinates putting every station's nodes on ``section_xz`` (n, 2) [m], turned out of
    the x-z plane (so a member has a y component), and the member forces, one time step."""
    a, b = math.radians(35.0), math.radians(-20.0)
    turn = (np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
            @ np.array([[math.cos(b), -math.sin(b), 0], [math.sin(b), math.cos(b), 0],
                        [0, 0, 1]]))
    local = np.column_stack([section_xz[:, 0], np.zeros(len(section_xz)), section_xz[:, 1]])
    target = system.free_static_positions.copy()
    for s in system.stations:
        target[:, s - 1] = local @ turn.T + [1.0, 50.0 * s, 12.0]
    q = (target - system.free_static_positions).reshape(1, -1)
    forces = np.tile(station_forces, len(system.stations))[None]
    return q, forces


def _square_members(system, side):
    """Which members of the quad are sides and which diagonals, from the nominal section."""
    i, j = system.members[:, 0], system.members[:, 1]
    length = np.hypot(system.nominal_x[j] - system.nominal_x[i],
                      system.nominal_z[j] - system.nominal_z[i])
    return np.isclose(length, side * math.sqrt(2.0), rtol=1e-6)


def test_the_triangle_s_clamp_force_is_root_3_times_its_member_force():
    # Two members of force F at 60 degrees: |F e_1 + F e_2| = 2 F cos 30 deg = sqrt(3) F.
    system = build_span(preset("triple").with_(SPAN))
    side = 0.4
    section = np.array([[0.0, 0.0], [side, 0.0], [side / 2, side * math.sqrt(3) / 2]])
    for force in (1500.0, -800.0):
        q, f = _placed(system, section, np.full(3, force))
        clamp = span_bars_clamp_forces(system, q, f)
        assert clamp.shape == (1, len(system.stations), 3)
        np.testing.assert_allclose(clamp, math.sqrt(3.0) * abs(force), rtol=1e-12)


def test_the_square_s_clamp_force_is_root_2_sides_plus_the_diagonal():
    # At a corner the two sides (90 degrees apart) and the diagonal all pull along the
    # diagonal: sqrt(2) F_side + F_diagonal, signs included.
    system = build_span(preset("quad").with_(SPAN))
    side = 0.457
    nominal = np.column_stack([system.nominal_x, system.nominal_z])
    centre = nominal.mean(axis=0)
    # The nominal square scaled to the chosen side about its centre (node order kept).
    lengths = np.hypot(*(nominal[system.members[:, 1]] - nominal[system.members[:, 0]]).T)
    section = centre + (nominal - centre) * side / lengths.min()
    diagonal = _square_members(system, lengths.min())
    assert diagonal.sum() == 2 and len(diagonal) == 6
    f_side, f_diag = 1000.0, -300.0
    q, f = _placed(system, section, np.where(diagonal, f_diag, f_side))
    clamp = span_bars_clamp_forces(system, q, f)
    np.testing.assert_allclose(clamp, math.sqrt(2.0) * f_side + f_diag, rtol=1e-12)


def test_a_twin_run_s_clamp_force_is_its_one_member_s_force():
    # One member per station: the net force on each clamped node is that member's |F|, so the
    # peak clamp force over the stations is the peak spacer force (an independent route: the
    # engine's member-force history alone).
    run = simulate(bundle="twin", ice_mm=30, changes=SPAN, t_end=0.3)
    assert run.metrics["max_clamp_force_N"] == pytest.approx(
        run.metrics["max_spacer_force_N"], rel=1e-12)
    assert run.metrics["max_clamp_force_N"] > 100.0
