"""The jump and link outputs of docs/model.md §16, for every bundle and both formulations.

``max_jump_m``
    The largest rise above its iced static position of any node of the shedding subconductor
    over the run [m] (lumped: of its one mass, which starts Delta f below its bare equilibrium,
    so its rise is Delta f - z).
``jump_station``
    Where that node sits, as a fraction of the shedding span from its first end [-] (lumped:
    0.5, its mass is mid-span; in a line section a node of another span lies outside [0, 1]).
``jump_at_reporting_station_m``
    The largest rise of the shedding subconductor's node at the reporting station [m].
``max_support_tension_N`` (span)
    The largest magnitude of a support force after release [N], from the engine's own support
    connectors (docs/model.md §16).
``min_link_tension_N`` (span)
    The smallest axial link force over the run, spring plus dashpot [N]: negative with linear
    links means a link pushed; with tension-only links only a taut link's dashpot can make it
    negative.
``time_slack_s`` (span)
    How long at least one link was shorter than l_0 [s] (slack if tension-only, pushing if
    linear), from the link lengths of the sampled states: the sum of the sample intervals at
    whose both ends a link was short, plus half of those with a short link at one end.
"""

from __future__ import annotations

import numpy as np

from reference.result import Trajectory

JUMP_KEYS = ("max_jump_m", "jump_station", "jump_at_reporting_station_m")
"""docs/model.md §16 outputs both formulations define."""
SPAN_LINK_KEYS = ("max_support_tension_N", "min_link_tension_N", "time_slack_s")
"""docs/model.md §16 outputs only the span formulation defines."""


def lumped_jump_metrics(system, trajectory: Trajectory) -> dict[str, float]:
    """:data:`JUMP_KEYS` of a lumped run (z of the shed mass is from its bare equilibrium)."""
    rise = system.sag_difference - trajectory.coordinates[:, system.n + system.shed_index]
    jump = float(np.max(rise))
    return {"max_jump_m": jump, "jump_station": 0.5, "jump_at_reporting_station_m": jump}


def span_jump_metrics(system, trajectory: Trajectory) -> dict[str, float]:
    """:data:`JUMP_KEYS` and :data:`SPAN_LINK_KEYS` of a span run."""
    n_t = len(trajectory.times)
    q = trajectory.coordinates.reshape(n_t, system.n, system.n_free, 3)
    rise = -q[:, system.shed_index, :, 2]  # z points down
    node = int(np.unravel_index(np.argmax(rise), rise.shape)[1])
    report = system.stations[system.reporting_station] - 1
    y = system.free_static_positions[system.shed_index, :, 1]
    reactions = np.linalg.norm(trajectory.extras["support_reactions_N"], axis=-1)
    return {
        "max_jump_m": float(np.max(rise)),
        "jump_station": float(y[node] / system.span - system.shed_span),
        "jump_at_reporting_station_m": float(np.max(rise[:, report])),
        "max_support_tension_N": float(np.max(reactions)),
        "min_link_tension_N": float(np.min(trajectory.extras["min_link_tension_N"])),
        "time_slack_s": slack_time(system, trajectory),
    }


def slack_time(system, trajectory: Trajectory, chunk: int = 2000) -> float:
    """Time during which at least one link is shorter than l_0 [s] (module docstring)."""
    short = []
    for lo in range(0, len(trajectory.times), chunk):
        pos = system.positions(trajectory.coordinates[lo:lo + chunk])
        support = np.broadcast_to(system.static_positions[:, [0, -1]][None],
                                  (len(pos), system.n, 2, 3))
        full = np.concatenate([support[:, :, :1], pos, support[:, :, 1:]], axis=2)
        length = np.linalg.norm(np.diff(full, axis=2), axis=-1)
        short.append(np.any(length < system.link_length, axis=(1, 2)))
    flags = np.concatenate(short).astype(float)
    return float(np.sum(np.diff(trajectory.times) * 0.5 * (flags[1:] + flags[:-1])))
