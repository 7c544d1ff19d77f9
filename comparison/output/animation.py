"""The bundle seen moving: an animation of the cross-section that needs no display.

A run is turned into :class:`SectionFrames` (positions per frame, the member list, member
forces, rotation angles; one or several cross-sections) and :func:`write_animation` draws
them with matplotlib's animation writers: a GIF through Pillow, or an MP4 when the path ends
in ``.mp4`` and ffmpeg is on PATH.  Both formulations use the same drawing:

* lumped (:func:`lumped_frames`): the one cross-section of the lumped model;
* span (:func:`span_frames`): the cross-section at each spacer station, side by side;
* the spacer-damper frame (:func:`frame_frames`, docs/model.md §15): the frame through its
  hinges in grey, each arm coloured by its clamp force, a blocked hinge (past 1.01 psi_b)
  marked by a black square.

Each frame shows the subconductors as circles of their iced or bare diameter (true scale,
numbered 1..n as in docs/model.md, the bare one red), the members as lines coloured by their axial
force (one colour bar, tension positive), and the time and rotation angle.

Frame schedule (:func:`frame_times`): the impact and the first swing are fast (member force
peak 15-55 ms after release, rotation peak within the first second) and the decay is slow, so
the frames are not uniform in time: every :data:`DENSE_FRAME_STEP_S` up to
:data:`DENSE_UNTIL_S`, then :data:`SPARSE_FRAMES` frames spaced geometrically to the end.
Every frame is shown for the same wall time (``fps``), so the first second plays in slow
motion and the decay speeds up; the printed time says where the run is.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from comparison.files import written_privately
from comparison.histories import resample
from comparison.metrics import rotation_deg

DENSE_UNTIL_S = 1.0
"""End of the densely framed start of a run [s]."""
DENSE_FRAME_STEP_S = 0.01
"""Frame interval up to :data:`DENSE_UNTIL_S` [s]: 100 frames for the first second."""
SPARSE_FRAMES = 60
"""Frames after :data:`DENSE_UNTIL_S`, geometrically spaced to the end of the run."""
DEFAULT_FPS = 20
"""Frames per second of playback: the first second of the run lasts 5 s on screen."""


@dataclass(frozen=True)
class SectionFrames:
    """What an animation shows, independent of the formulation.

    Attributes
    ----------
    times : numpy.ndarray, shape (n_f,)
        Run time of each frame [s].
    positions : numpy.ndarray, shape (n_f, n_sections, n, 2)
        Physical (x, z) of every subconductor in every section, z down [m].
    members : numpy.ndarray, shape (m, 2), int
        0-based subconductor pairs.
    forces : numpy.ndarray, shape (n_f, n_sections, m)
        Axial member force, tension positive [N].
    rotation_deg : numpy.ndarray, shape (n_f, n_sections)
        Rotation angle theta of each section [deg] (docs/model.md §8).
    diameters : numpy.ndarray, shape (n,)
        Drawn diameter per subconductor (iced D + 2b, the bare one D) [m].
    shed_index : int
        0-based bare subconductor.
    section_labels : tuple of str
        Title of each section.
    title : str
        Figure title.
    segments : numpy.ndarray or None, shape (n_f, n_sections, k, 2, 2)
        Force-coloured lines drawn instead of the members (the frame's arms, hinge to clamp).
    outline : numpy.ndarray or None, shape (n_f, n_sections, h, 2)
        A closed grey polygon (the frame through its hinges).
    blocked : numpy.ndarray or None, shape (n_f, n_sections, h), bool
        Outline corners marked as blocked.
    force_label : str
        Colour bar label.
    release_times : numpy.ndarray or None, shape (n_sections, n)
        Time from which each drawn subconductor is bare [s] (inf: it keeps its ice): a
        propagating shed (docs/model.md §16) reaches each spacer station at its own time, and
        a circle is drawn iced (blue, D + 2b) until then.  None: ``diameters`` throughout.
    iced_diameter : float
        Drawn diameter of an iced subconductor [m] (with ``release_times``).
    """

    times: np.ndarray
    positions: np.ndarray
    members: np.ndarray
    forces: np.ndarray
    rotation_deg: np.ndarray
    diameters: np.ndarray
    shed_index: int
    section_labels: tuple[str, ...]
    title: str = ""
    segments: np.ndarray | None = None
    outline: np.ndarray | None = None
    blocked: np.ndarray | None = None
    force_label: str = "member force [N] (tension +)"
    release_times: np.ndarray | None = None
    iced_diameter: float = 0.0

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return len(self.times)


def frame_times(t_end: float, *, dense_until: float = DENSE_UNTIL_S,
                dense_step: float = DENSE_FRAME_STEP_S, sparse: int = SPARSE_FRAMES,
                include: tuple[float, ...] = ()) -> np.ndarray:
    """The frame schedule: dense up to ``dense_until``, geometric after, plus given instants.

    Parameters
    ----------
    t_end : float
        End of the run [s].
    dense_until, dense_step : float
        End of the dense part and its frame interval [s].
    sparse : int
        Frames after the dense part (geometrically spaced, the last at ``t_end``).
    include : tuple of float
        Instants that get a frame of their own [s] (the force peak, the largest rotation:
        a 10 ms grid would step over a peak that lasts a few ms); those outside [0, t_end]
        or not finite are left out.

    Returns
    -------
    numpy.ndarray
        Strictly increasing frame times [s], from 0 to ``t_end``.
    """
    dense_end = min(t_end, dense_until)
    dense = np.arange(0.0, dense_end + 0.5 * dense_step, dense_step)
    dense = dense[dense <= dense_end]
    extra = np.array([t for t in include if np.isfinite(t) and 0.0 <= t <= t_end], dtype=float)
    if t_end <= dense_until or sparse < 1:
        return np.unique(np.concatenate([dense, [t_end], extra]))
    late = np.geomspace(dense_until, t_end, sparse + 1)[1:]
    return np.unique(np.concatenate([dense, late, extra]))


def _diameters(scene, n: int, shed_index: int) -> np.ndarray:
    diameter = float(scene["conductor.diameter"])
    out = np.full(n, diameter + 2.0 * float(scene["ice.thickness"]))
    out[shed_index] = diameter
    return out


def _title(scene, engine: str, shed_index: int) -> str:
    return (f"{scene.bundle} bundle, {float(scene['ice.thickness']) * 1e3:g} mm ice, "
            f"{engine}: conductor {int(shed_index) + 1} sheds")


def lumped_frames(system, trajectory, times: np.ndarray | None = None) -> SectionFrames:
    """Frames of a lumped run (one cross-section).

    Parameters
    ----------
    system : reference.lumping.LumpedSystem
    trajectory : reference.result.Trajectory
    times : numpy.ndarray, optional
        Frame times [s] (default :func:`frame_times` of the run's end); the histories are
        interpolated linearly between their samples.
    """
    t = trajectory.times
    times = frame_times(float(t[-1])) if times is None else np.asarray(times, dtype=float)
    n = system.n
    q = resample(times, t, trajectory.coordinates)
    x = system.nominal_x + q[:, :n]
    z = system.nominal_z + system.z_shift + q[:, n:]
    positions = np.stack([x, z], axis=-1)[:, None]                     # (n_f, 1, n, 2)
    forces = resample(times, t, trajectory.member_forces)[:, None]     # (n_f, 1, m)
    theta = resample(times, t, rotation_deg(system, trajectory.coordinates))[:, None]
    return SectionFrames(times, positions, np.asarray(system.members), forces, theta,
                         _diameters(system.scene, n, system.shed_index), int(system.shed_index),
                         ("cross-section",), _title(system.scene, trajectory.engine, system.shed_index))


def span_frames(system, trajectory, times: np.ndarray | None = None) -> SectionFrames:
    """Frames of a span run: the cross-section at every spacer station.

    Parameters
    ----------
    system : reference.span_system.SpanSystem
    trajectory : reference.result.Trajectory
        A span run (coordinates (n_t, 3n(N-1)), member forces station-major).
    times : numpy.ndarray, optional
        Frame times [s] (default :func:`frame_times`).
    """
    from comparison.span_metrics import section_rotation

    t = trajectory.times
    times = frame_times(float(t[-1])) if times is None else np.asarray(times, dtype=float)
    stations = np.asarray(system.stations) - 1                         # free-node indices
    node_xz = system.positions(trajectory.coordinates)[..., [0, 2]]    # (n_t, n, N-1, 2)
    section = np.swapaxes(node_xz[:, :, stations, :], 1, 2)            # (n_t, s, n, 2)
    reference = np.swapaxes(system.free_static_positions[:, stations][..., [0, 2]], 0, 1)
    theta, _ = section_rotation(reference, section)                    # (n_t, s)
    n_t, n_s = len(t), len(stations)
    flat = section.reshape(n_t, -1)
    positions = resample(times, t, flat).reshape(len(times), n_s, system.n, 2)
    forces = resample(times, t, trajectory.member_forces).reshape(len(times), n_s, -1)
    theta = resample(times, t, theta)
    y = system.free_static_positions[0, stations, 1]
    labels = tuple(f"spacer at y = {yk:.0f} m" for yk in y)
    scene = system.scene
    return SectionFrames(times, positions, np.asarray(system.members), forces, theta,
                         _diameters(scene, system.n, system.shed_index),
                         int(system.shed_index), labels,
                         _title(scene, trajectory.engine, system.shed_index),
                         release_times=np.swapaxes(system.release_time[:, stations], 0, 1),
                         iced_diameter=float(scene["conductor.diameter"])
                         + 2.0 * float(scene["ice.thickness"]))


def frame_frames(system, trajectory, times: np.ndarray | None = None) -> SectionFrames:
    """Frames of a spacer-damper frame run (docs/model.md §15): clamps, arms, frame, stops.

    The hinges are placed from what both engines report, the clamp positions and the arm
    rotations beta_i = psi_i + phi: H_i = r_i - a R(beta_i) e_i0.

    Parameters
    ----------
    system : reference.frame_system.FrameSystem
    trajectory : reference.result.Trajectory
        A frame run (extras ``hinge_rotation_deg``, ``frame_rotation_deg``).
    times : numpy.ndarray, optional
        Frame times [s] (default :func:`frame_times`).
    """
    from reference.frame_system import rotation

    base = lumped_frames(system, trajectory, times)
    t = trajectory.times
    psi = resample(base.times, t, np.asarray(trajectory.extras["hinge_rotation_deg"]))
    phi = resample(base.times, t, np.asarray(trajectory.extras["frame_rotation_deg"]))
    beta = np.radians(psi + phi)                                        # (n_f, n)
    clamps = base.positions[:, 0]                                       # (n_f, n, 2)
    arms = np.einsum("fnab,nb->fna", rotation(beta), system.arm_direction)
    hinges = clamps - system.arm_length * arms
    segments = np.stack([hinges, clamps], axis=-2)[:, None]             # (n_f, 1, n, 2, 2)
    blocked = (np.abs(psi) > 1.01 * np.degrees(system.block_angle))[:, None]
    # The outline runs round the frame (by each hinge's angle about the centre at rest), not in
    # subconductor order, which would cross the quad's square.
    around = np.argsort(np.arctan2(system.hinge_offset[:, 1], system.hinge_offset[:, 0]))
    return SectionFrames(base.times, base.positions, np.empty((0, 2), int), base.forces,
                         base.rotation_deg, base.diameters, base.shed_index,
                         ("frame (grey), arms by clamp force; black square: blocked hinge",), base.title, segments,
                         hinges[:, None][:, :, around], blocked[:, :, around],
                         "clamp force [N]")


def frames_of(system, trajectory, times: np.ndarray | None = None) -> SectionFrames:
    """:func:`span_frames` for a span system (it has spacer ``stations``), :func:`frame_frames`
    for a frame system (it has hinges), else :func:`lumped_frames`."""
    if hasattr(system, "stations"):
        return span_frames(system, trajectory, times)
    if hasattr(system, "hinge_offset"):
        return frame_frames(system, trajectory, times)
    return lumped_frames(system, trajectory, times)


def _writer(path: Path, fps: int):
    from matplotlib import animation

    if path.suffix.lower() == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise ValueError(f"animation path {path}: .mp4 needs ffmpeg on PATH, which is "
                             "missing; use a .gif path")
        return animation.FFMpegWriter(fps=fps)
    if path.suffix.lower() != ".gif":
        raise ValueError(f"animation path {path}: must end in .gif or .mp4")
    return animation.PillowWriter(fps=fps)


def default_suffix() -> str:
    """``.mp4`` when ffmpeg is on PATH, else ``.gif``."""
    return ".mp4" if shutil.which("ffmpeg") else ".gif"


def write_animation(frames: SectionFrames, path: str | Path, *, fps: int = DEFAULT_FPS,
                    dpi: int = 80) -> Path:
    """Draw every frame and write the animation (no display needed).

    Parameters
    ----------
    frames : SectionFrames
    path : path-like
        ``.gif`` (Pillow) or ``.mp4`` (ffmpeg, which must be on PATH).
    fps : int
        Playback frames per second.
    dpi : int
        Resolution of each frame [dots per inch].

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import matplotlib
    matplotlib.use("Agg")               # never a window: this runs headless
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    path = Path(path)
    writer = _writer(path, fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    n_s = frames.positions.shape[1]
    cols = min(n_s, 3)
    rows = -(-n_s // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols + 1.0, 4.4 * rows), squeeze=False)
    fmax = float(np.nanmax(np.abs(frames.forces))) or 1.0
    if np.nanmin(frames.forces) >= 0.0:       # magnitudes (clamp forces): a sequential scale
        norm, cmap = matplotlib.colors.Normalize(0.0, fmax), matplotlib.colormaps["Reds"]
    else:                                     # signed member forces: tension red, compression blue
        norm, cmap = matplotlib.colors.Normalize(-fmax, fmax), matplotlib.colormaps["coolwarm"]
    # Fixed limits over the whole run, equal aspect and one scale for every section (the
    # rotation reads true); each section centred on its own range (spacers along a span hang
    # at different heights).
    xz = frames.positions
    pad = 0.15 + 0.5 * float(np.max(frames.diameters))
    lo, hi = np.nanmin(xz, axis=(0, 2)) - pad, np.nanmax(xz, axis=(0, 2)) + pad   # (s, 2)
    half = 0.5 * float(np.max(hi - lo))
    centres = 0.5 * (lo + hi)
    artists: list[dict[str, Any]] = []
    for k in range(rows * cols):
        ax = axes[k // cols][k % cols]
        if k >= n_s:
            ax.set_axis_off()
            continue
        centre = centres[k]
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] + half, centre[1] - half)         # z down: larger z lower
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m] (down)")
        ax.set_title(frames.section_labels[k], fontsize=9)
        lines = LineCollection([], linewidths=3.0, cmap=cmap, norm=norm, zorder=1)
        ax.add_collection(lines)
        outline = ax.plot([], [], color="0.45", linewidth=2.0, zorder=1)[0]
        stops = ax.plot([], [], "s", color="black", markersize=6, zorder=3,
                        label="blocked hinge")[0]
        circles, labels = [], []
        for i, d in enumerate(frames.diameters):
            colour = "tab:red" if i == frames.shed_index else "tab:blue"
            circle = Circle((0.0, 0.0), 0.5 * d, color=colour, zorder=2)
            ax.add_patch(circle)
            circles.append(circle)
            labels.append(ax.text(0.0, 0.0, str(i + 1), fontsize=10, fontweight="bold",
                                  zorder=3))
        info = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9,
                       family="monospace", zorder=4,
                       bbox={"facecolor": "white", "alpha": 0.75, "edgecolor": "none"})
        artists.append({"lines": lines, "circles": circles, "labels": labels, "info": info,
                        "outline": outline, "stops": stops})
    bar = fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap),
                       ax=axes.ravel().tolist(), shrink=0.8)
    bar.set_label(frames.force_label)
    if frames.title:
        fig.suptitle(frames.title, fontsize=10)
    offset = 0.6 * float(np.max(frames.diameters)) + 0.02

    def draw(f: int) -> None:
        for k, art in enumerate(artists):
            p = frames.positions[f, k]
            segments = (list(frames.segments[f, k]) if frames.segments is not None
                        else [p[[i, j]] for i, j in frames.members])
            art["lines"].set_segments(segments)
            if frames.outline is not None:
                corners = np.vstack([frames.outline[f, k], frames.outline[f, k][:1]])
                art["outline"].set_data(corners[:, 0], corners[:, 1])
                hit = frames.outline[f, k][frames.blocked[f, k]]
                art["stops"].set_data(hit[:, 0], hit[:, 1])
            art["lines"].set_array(frames.forces[f, k])
            bare = (None if frames.release_times is None
                    else frames.times[f] >= frames.release_times[k])
            for i, (circle, label) in enumerate(zip(art["circles"], art["labels"])):
                circle.center = (p[i, 0], p[i, 1])
                if bare is not None:   # the wave: iced until it reaches this station
                    circle.set_radius(0.5 * (frames.diameters[i] if bare[i]
                                             else frames.iced_diameter))
                    circle.set_color("tab:red" if bare[i] else "tab:blue")
                label.set_position((p[i, 0] + offset, p[i, 1] - offset))
            waiting = (bare is not None and not bare[frames.shed_index]
                       and np.isfinite(frames.release_times[k, frames.shed_index]))
            art["info"].set_text(f"t = {frames.times[f]:7.3f} s\n"
                                 f"theta = {frames.rotation_deg[f, k]:7.1f} deg\n"
                                 f"|F|max = {np.max(np.abs(frames.forces[f, k])):6.0f} N"
                                 + ("\nice still on" if waiting else ""))

    try:
        # Drawn privately, then renamed over the target: a link there is replaced, never
        # followed, and a run stopped mid-drawing leaves the old animation whole.
        with written_privately(path) as scratch, writer.saving(fig, str(scratch), dpi):
            for f in range(frames.n_frames):
                draw(f)
                writer.grab_frame()
    finally:
        plt.close(fig)
    return path


def animation_name(scene, engine: str) -> str:
    """``<bundle>_<ice>mm_<engine>_section.gif`` (``.mp4`` when ffmpeg is on PATH)."""
    return (f"{scene.bundle}_{float(scene['ice.thickness']) * 1e3:g}mm_{engine}"
            f"_section{default_suffix()}")


def write_run_animation(outcome, out_dir: str | Path, *, fps: int = DEFAULT_FPS) -> Path:
    """Animate one run (a :class:`comparison.engines.RunOutcome`) into ``out_dir``.

    The file is ``<bundle>_<ice>mm_<engine>_section.gif`` (``.mp4`` when ffmpeg is on PATH);
    frames follow :func:`frame_times`, with one more at the force peak and one at the largest
    rotation (the metrics' times).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    name = animation_name(outcome.scene, outcome.spec.engine)
    traj = outcome.trajectory
    peaks = tuple(float(outcome.metrics.get(key, np.nan))
                  for key in ("time_of_max_spacer_force_s", "time_of_max_rotation_s"))
    frames = frames_of(outcome.system, traj, frame_times(float(traj.times[-1]), include=peaks))
    return write_animation(frames, Path(out_dir) / name, fps=fps)
