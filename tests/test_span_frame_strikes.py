"""Strike-resolved stepping of the Exudyn span with frames (docs/model.md §15.4).

Independent routes: the kink test and the window arithmetic against values worked out by hand;
the watches driven by a hand-made hinge history (a fake system that hands them coordinates);
on a small span, the redone run against the unrefined one (same sample instants, the history
continuous across every window) and against the reference engine.
"""

import numpy as np
import pytest

from multibody.strike_watch import ContactWatch, StrikeWatch, crosses_kink, strike_window

PSI_B = 0.08      # [rad]


def test_a_kink_is_crossed_onto_the_stop_and_off_it_but_not_beside_it():
    assert crosses_kink(np.array([0.07, 0.0]), np.array([0.09, 0.0]), PSI_B)     # onto
    assert crosses_kink(np.array([0.0, -0.09]), np.array([0.0, -0.07]), PSI_B)   # off
    assert not crosses_kink(np.array([0.07, -0.07]), np.array([0.079, 0.06]), PSI_B)
    assert not crosses_kink(np.array([0.09, 0.0]), np.array([0.1, 0.0]), PSI_B)  # resting on it
    assert not crosses_kink(np.array([0.07]), np.array([-0.07]), PSI_B)          # through zero


def test_the_window_starts_at_a_kept_state_and_ends_on_the_sensor_grid():
    saved = [1.0, 1.0002, 1.0004, 1.0006]        # states kept every 2e-4 s from 1.0 s
    # crossing step [1.00061, 1.00063], margin 4e-5: start <= 1.00057 -> 1.0004;
    # end >= 1.00067 -> 1.0008 (the next grid point).
    w0, w1 = strike_window(1.00061, 1.00063, saved, 2e-4, 1.0, 2.5, 4e-5)
    assert w0 == 1.0004 and w1 == pytest.approx(1.0008, abs=1e-12)
    # Near the piece's start only its start is kept; near the phase's end the window stops there.
    assert strike_window(1.00001, 1.00003, saved[:1], 2e-4, 1.0, 2.5, 4e-5)[0] == 1.0
    assert strike_window(2.49991, 2.49993, [2.4996, 2.4998], 2e-4, 1.0, 2.5, 4e-5)[1] == 2.5


class _FakeSystem:
    """What the watches read of an Exudyn model: ODE2 coordinates (arm, frame) and a state."""

    def __init__(self, psi0: float) -> None:
        self.q = np.array([psi0, 0.0])

    def GetODE2Coordinates(self, configuration=None):
        return self.q.copy()

    def GetSystemState(self, configuration=None):
        return [self.q.copy()]


class _FakeMbs:
    def __init__(self, psi0: float) -> None:
        self.systemData = _FakeSystem(psi0)


WHERE = (np.array([0]), np.array([1]), np.array([0.0]))


def _drive(watch, mbs, times, psi):
    """Call the watch as Exudyn does (once at the start, then after each step) until it stops."""
    for t, value in zip(times, psi):
        mbs.systemData.q[0] = value
        if not watch(mbs, t):
            return t
    return None


def test_the_strike_watch_stops_at_the_step_onto_the_stop_and_keeps_the_grid_states():
    h, grid = 1e-5, 4e-5
    times = 0.3 + h * np.arange(30)
    ramp = 0.07 + 1e-4 * np.arange(30)                          # each state tells its step
    psi = np.where(times < 0.3 + 17.5 * h, ramp, 0.081)      # meets the stop in step 18
    mbs = _FakeMbs(psi[0])
    watch = StrikeWatch(mbs, WHERE, PSI_B, 0.3, h, grid, keep_s=2 * h)
    stopped = _drive(watch, mbs, times, psi)
    assert stopped == pytest.approx(0.3 + 18 * h)
    assert watch.crossing == pytest.approx((0.3 + 17 * h, 0.3 + 18 * h))
    kept = [t for t, _ in watch.states]
    assert kept == pytest.approx([0.3 + 8 * h, 0.3 + 12 * h, 0.3 + 16 * h])   # every 4 steps
    # Each kept state is the one at its time (Exudyn's first call, at the start, is no step).
    assert [state[0][0] for _, state in watch.states] == pytest.approx(list(ramp[[8, 12, 16]]))


def test_the_strike_watch_lets_a_quiet_piece_run_to_its_end():
    h = 1e-5
    times = 0.3 + h * np.arange(30)
    mbs = _FakeMbs(0.07)
    watch = StrikeWatch(mbs, WHERE, PSI_B, 0.3, h, 4e-5, keep_s=2 * h)
    assert _drive(watch, mbs, times, np.full(30, 0.07)) is None and watch.crossing is None


def test_the_contact_watch_ends_the_window_after_the_arm_has_settled_off_its_stop():
    h, grid, settle = 1e-6, 1e-5, 2e-5
    times = 0.1 + h * np.arange(200)
    psi = np.where((times > 0.1 + 20.5 * h) & (times < 0.1 + 60.5 * h), 0.09, 0.07)
    mbs = _FakeMbs(psi[0])
    watch = ContactWatch(mbs, WHERE, PSI_B, 0.1, h, grid, earliest=0.1 + 30 * h, settle=settle)
    stopped = _drive(watch, mbs, times, psi)
    # off the stop after step 60; settled 20 steps later (step 80), a grid point (every 10).
    assert stopped == pytest.approx(0.1 + 80 * h) and watch.end == pytest.approx(stopped)


def _small(bundle, ice_m):
    from reference.scene import preset
    from reference.span_frame_system import build_span_frame
    return build_span_frame(preset(bundle).with_({"model.formulation": "span",
                                                  "spacer.model": "frame", "span.segments": 6,
                                                  "ice.thickness": ice_m}))


def test_a_strike_is_redone_finely_and_the_history_keeps_its_instants():
    pytest.importorskip("exudyn")
    from multibody.span_frame import solve_span_frame
    system = _small("quad", 0.06)          # an arm meets its stop at 27.7 ms
    fine = solve_span_frame(system, t_end=0.034, strike_step=5e-6)
    plain = solve_span_frame(system, t_end=0.034, strike_step=2e-5)   # windows at the phase step
    assert fine.status.ok and plain.status.ok
    windows = fine.extras["strike_windows_s"]
    assert len(windows) >= 1 and fine.stats["strike_steps"] > 0
    # The first window holds the first step onto a stop of the unrefined history.
    past = np.abs(np.radians(plain.extras["hinge_rotation_deg"])) > system.block_angle
    first = plain.times[np.argmax(np.any(past, axis=1))]
    assert windows[0, 0] < first <= windows[0, 1]
    assert fine.stats["strike_steps"] == pytest.approx(np.sum(np.diff(windows)) / 5e-6, abs=2)
    # Same sample instants (every 2e-5 s step of the impact window), strictly increasing: a
    # redo neither drops nor repeats a row.
    assert fine.times.shape == plain.times.shape and np.all(np.diff(fine.times) > 0)
    assert np.allclose(fine.times, plain.times, rtol=0.0, atol=1e-10)
    assert np.allclose(np.diff(fine.times), 2e-5, rtol=0.0, atol=1e-10)
    # The redo leaves the history before the window as it was, goes on from the state at the
    # window's start (continuous: the positions move on by far less than one 2e-5 s step's
    # ~2e-5 m), and its rows, not the stopped solve's, make the strike.
    before = fine.times < windows[0, 0]
    assert np.array_equal(fine.member_forces[before], plain.member_forces[before])
    after = (fine.times > windows[0, 0]) & (fine.times <= windows[0, 0] + 6.5e-5)
    assert after.sum() == 3
    assert np.max(np.abs(fine.coordinates[after] - plain.coordinates[after])) < 1e-7
    strike = (fine.times > windows[0, 0]) & (fine.times <= first)
    assert np.all(np.any(fine.member_forces[strike] != plain.member_forces[strike], axis=1))


def test_a_run_without_strikes_is_not_redone():
    pytest.importorskip("exudyn")
    from multibody.span_frame import solve_span_frame
    system = _small("twin", 0.01)          # the arms stay clear of their stops
    run = solve_span_frame(system, t_end=0.03, strike_step=5e-6)
    assert run.status.ok
    assert np.abs(run.extras["hinge_rotation_deg"]).max() < np.degrees(system.block_angle)
    assert run.stats["strike_windows"] == 0 and run.stats["strike_steps"] == 0
    # One solve, no redo (Exudyn counts one step more than it takes per solve: the old
    # phase loop reported 25002 for the 25000 steps of 0.5 s in two phases).
    assert run.stats["steps"] == round(0.03 / 2e-5) + 1


@pytest.mark.parametrize("value, rule", [(3e-6, "whole number"), (4e-5, "whole number"),
                                         (-1e-6, "> 0")])
def test_a_bad_strike_step_is_refused_in_one_line(value, rule):
    pytest.importorskip("exudyn")
    from multibody.span_frame import check_strike_step
    from reference.result import MethodError
    with pytest.raises(MethodError, match=rule) as err:
        check_strike_step(value, 2e-5)
    assert "strike_step" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.slow
def test_triple_60_mm_clamp_forces_agree_with_the_reference_through_the_strikes():
    # The scene the unrefined steps failed (0-0.5 s: 1943 N off, 1018 N outside the tube);
    # measured with the strike windows: 414 N off, inside (about 2.5 min CPU in all).
    pytest.importorskip("exudyn")
    from comparison.api import compare
    changes = {"model.formulation": "span", "spacer.model": "frame"}
    result = compare(methods=["reference:Radau", "multibody:GeneralizedAlpha"], bundle="triple",
                     ice_mm=60, changes=changes, t_end=0.5)
    clamp = [h for h in result.pairs[0].histories if ":clamp" in h.name]
    assert len(clamp) == 3 and all(h.passed for h in clamp)
    assert result.passed


def test_a_window_starts_from_the_kept_state_at_its_start(monkeypatch):
    # The stopped solve ends a few steps past the window's start; the window must go on from
    # the state kept at its start, not from where the stopped solve ended (a time shift of a
    # few steps that the positions alone hardly show).
    pytest.importorskip("exudyn")
    import multibody.span_frame as span_frame

    kept, started = [], []

    class KeepingWatch(span_frame.StrikeWatch):
        def __call__(self, mbs, t):
            going_on = super().__call__(mbs, t)
            if not going_on:
                kept.append(dict(self.states))
            return going_on

    class StartingWatch(span_frame.ContactWatch):
        def __call__(self, mbs, t):
            if not started or started[-1][0] != self.start:
                sd = mbs.systemData
                started.append((self.start, np.array(sd.GetODE2Coordinates()),
                                np.array(sd.GetODE2Coordinates_t())))
            return super().__call__(mbs, t)

    monkeypatch.setattr(span_frame, "StrikeWatch", KeepingWatch)
    monkeypatch.setattr(span_frame, "ContactWatch", StartingWatch)
    run = span_frame.solve_span_frame(_small("quad", 0.06), t_end=0.034, strike_step=5e-6)
    assert run.status.ok and len(started) >= 1 and len(kept) == len(started)
    for states, (w0, q, v) in zip(kept, started):
        q_kept, v_kept = (np.asarray(part) for part in states[w0][:2])
        assert np.array_equal(q, q_kept) and np.array_equal(v, v_kept), w0
