"""The bundle seen moving: frame schedule, GIF files, the solution file Exudyn writes.

The frame positions are checked against an independent route (the trajectory's own samples
plus the nominal and shifted equilibrium), the GIF's frame count with Pillow, and the
solution file with Exudyn's own loader (what SolutionViewer reads)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

from comparison.cli import main
from comparison.engines import MethodSpec, run
from comparison.output.animation import (DENSE_FRAME_STEP_S, SPARSE_FRAMES, frame_times,
                                         lumped_frames, span_frames, write_animation)
from reference.lumping import lump
from reference.scene import preset


def test_frame_schedule_is_dense_then_geometric():
    t = frame_times(60.0, include=(0.0225, 2.29, -1.0, float("nan")))
    assert np.all(np.diff(t) > 0) and t[0] == 0.0 and t[-1] == 60.0
    first = t[t <= 1.0]
    # 0, 0.01, ..., 1.0 (101) plus the force-peak instant.
    assert len(first) == 102 and 0.0225 in first and 2.29 in t
    late = np.diff(t[t >= 1.0])
    assert len(t[t > 1.0]) == SPARSE_FRAMES + 1            # the geometric frames + 2.29 s
    assert late.max() > 100 * DENSE_FRAME_STEP_S             # sparse at the end
    short = frame_times(0.25)
    assert short[-1] == 0.25 and np.allclose(np.diff(short), DENSE_FRAME_STEP_S)


@pytest.fixture(scope="module")
def quad_run():
    return run(preset("quad").with_({"ice.thickness": 0.04}),
               MethodSpec("reference", "LSODA", {"t_end": 0.3}))


def test_lumped_frames_are_physical_positions(quad_run):
    system, traj = quad_run.system, quad_run.trajectory
    k = len(traj.times) // 2
    frames = lumped_frames(system, traj, traj.times[[0, k]])
    n = system.n
    expected_x = system.nominal_x + traj.coordinates[k, :n]
    expected_z = system.nominal_z + system.z_shift + traj.coordinates[k, n:]
    assert np.allclose(frames.positions[1, 0, :, 0], expected_x, rtol=0, atol=1e-12)
    assert np.allclose(frames.positions[1, 0, :, 1], expected_z, rtol=0, atol=1e-12)
    # At release every subconductor is at its nominal place (the bare one too, docs/model.md §7).
    assert np.allclose(frames.positions[0, 0, :, 0], system.nominal_x, atol=1e-12)
    assert np.allclose(frames.positions[0, 0, :, 1], system.nominal_z, atol=1e-12)
    assert np.allclose(frames.forces[1, 0], traj.member_forces[k], atol=1e-9)
    d = system.scene["conductor.diameter"]
    assert frames.diameters[system.shed_index] == d
    assert np.all(np.delete(frames.diameters, system.shed_index) > d)


def test_gif_is_written_with_every_frame(quad_run, tmp_path):
    times = frame_times(0.3, dense_step=0.02)
    frames = lumped_frames(quad_run.system, quad_run.trajectory, times)
    path = write_animation(frames, tmp_path / "quad.gif", dpi=40)
    with Image.open(path) as gif:
        # Pillow may merge identical frames; the first frames (bundle still at rest) are
        # distinct by their printed time, so every frame must be there.
        assert gif.n_frames == len(times) > 10
    with pytest.raises(ValueError, match="must end in .gif or .mp4"):
        write_animation(frames, tmp_path / "quad.avi")


def test_span_frames_show_each_spacer_section(tmp_path):
    from reference.span_solve import solve_span
    from reference.span_system import build_span

    system = build_span(preset("quad").with_({"span.segments": 6,
                                              "spacer.positions": (1 / 3, 2 / 3)}))
    traj = solve_span(system, t_end=0.05)
    frames = span_frames(system, traj, frame_times(0.05))
    assert frames.positions.shape[1:] == (2, 4, 2)              # 2 spacers, 4 subconductors
    assert frames.forces.shape[1:] == (2, len(system.members))
    # Section k is the free node at the k-th station of every chain (independent route:
    # static positions + q).
    q = traj.coordinates[0].reshape(system.n, system.n_free, 3)
    node = system.stations[1] - 1
    expected = system.free_static_positions[:, node, [0, 2]] + q[:, node, [0, 2]]
    assert np.allclose(frames.positions[0, 1], expected, atol=1e-12)
    assert np.allclose(frames.rotation_deg[0], 0.0, atol=1e-9)  # at rest at release
    path = write_animation(frames, tmp_path / "span.gif", dpi=30)
    with Image.open(path) as gif:
        assert gif.n_frames == len(frames.times)


def test_simulate_animate_and_solution_file(tmp_path, capsys):
    import exudyn.utilities as eu

    solution = tmp_path / "sol.txt"
    code = main(["simulate", "--bundle", "twin", "--ice-mm", "30", "--engine", "multibody",
                 "--t-end", "0.15", "--out", str(tmp_path), "--animate",
                 "--solution-file", str(solution), "--json"])
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["settings"]["solution_file"] == str(solution)
    gifs = list(tmp_path.glob("twin_30mm_multibody_section.*"))
    assert len(gifs) == 1
    with Image.open(gifs[0]) as gif:
        assert gif.n_frames >= 16                     # 0..0.15 s every 10 ms, + the peak
    loaded = eu.LoadSolutionFile(str(solution), verbose=False)
    # twin: 2 nodes x 2 coordinates, written with their velocities.
    assert loaded["columnsExported"][:2] == [4, 4]
    times = loaded["data"][:, 0]
    assert times[0] == 0.0 and abs(times[-1] - 0.15) < 1e-9
    # One file across both solver phases (the fine one ends at 0.1 s), a row per 0.01 s at
    # least, none written twice at the boundary.
    assert np.all(np.diff(times) > 0) and np.any(times > 0.11)
    assert loaded["nRows"] >= 15
    # The first row is the release state: the bare conductor (2) at +Delta f below its
    # equilibrium, i.e. Exudyn y = -Delta f.
    system = lump(preset("twin").with_({"ice.thickness": 0.03}))
    assert loaded["data"][0, 1 + 2 * system.shed_index + 1] == pytest.approx(
        -system.q0[system.n + system.shed_index], abs=1e-9)   # 10 digits written


def test_animate_needs_out(capsys):
    assert main(["simulate", "--bundle", "twin", "--animate"]) == 2
    assert "--animate: needs --out" in capsys.readouterr().err
    assert main(["simulate", "--bundle", "twin", "--solution-file", os.devnull]) == 2


def test_solution_file_rows_are_the_models_coordinates(tmp_path):
    # What SolutionViewer does with a row: write it into the model's ODE2 coordinates.  The
    # last row, put into a fresh model, must be the run's final state (same node order).
    import exudyn as exu
    import exudyn.utilities as eu
    from multibody.build import build
    from multibody.solve import solve

    system = lump(preset("quad").with_({"ice.thickness": 0.04}))
    path = tmp_path / "quad.txt"
    traj = solve(system, "DOPRI5", t_end=0.5, solution_file=str(path), solution_period=0.05)
    loaded = eu.LoadSolutionFile(str(path), verbose=False)
    model = build(system)
    n_ode2 = loaded["columnsExported"][0]
    assert n_ode2 == model.n_ode2 == 8
    last = loaded["data"][-1]
    assert last[0] == pytest.approx(0.5, abs=1e-12)
    model.mbs.systemData.SetODE2Coordinates(last[1:1 + n_ode2].tolist(),
                                            configuration=exu.ConfigurationType.Current)
    assert np.allclose(model.current_coordinates(), traj.final_coordinates, rtol=0, atol=1e-8)


def test_a_wave_reaches_each_spacer_section_at_its_own_time(tmp_path):
    """docs/model.md §16: a shed from mid-span at v_s reaches the station at y at
    |y - L/2| / v_s; the frames draw that subconductor iced until then."""
    from reference.span_solve import solve_span
    from reference.span_system import build_span

    speed, span = 100.0, 200.0
    system = build_span(preset("twin").with_({
        "model.formulation": "span", "span.segments": 12, "spacer.positions": (1 / 6, 1 / 2),
        "shedding.mode": "propagating", "shedding.speed": speed, "shedding.start": 0.5}))
    traj = solve_span(system, t_end=0.6)
    frames = span_frames(system, traj, np.array([0.0, 0.3, 0.6]))   # few frames: GIFs cost
    shed = system.shed_index
    y = system.free_static_positions[shed, np.asarray(system.stations) - 1, 1]
    expected = np.abs(y - 0.5 * span) / speed                  # 0.667 s and 0 s
    assert np.allclose(frames.release_times[:, shed], expected, rtol=0, atol=1e-9)
    assert np.all(np.isinf(np.delete(frames.release_times, shed, axis=1)))   # iced ones keep it
    assert frames.iced_diameter == pytest.approx(float(frames.diameters[1 - shed])
                                                 if shed == 0 else frames.diameters[0])
    assert frames.diameters[shed] < frames.iced_diameter
    path = write_animation(frames, tmp_path / "wave.gif", dpi=30)
    with Image.open(path) as gif:
        assert gif.n_frames == len(frames.times)


def test_the_history_shows_the_share_of_the_span_already_bare():
    from comparison.output.plots.run import bare_share

    assert bare_share(np.zeros(9)) is None                    # instant: all bare at t = 0
    times, share = bare_share([0.3, np.inf, 0.1, 0.2, np.inf])  # inf: another span's node
    assert times.tolist() == [0.1, 0.2, 0.3]
    assert np.allclose(share, [100 / 3, 200 / 3, 100.0])
