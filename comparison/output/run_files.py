"""Everything about one run, as files: ``simulate --out DIR`` (and a sweep's chosen grid point).

* ``history.csv``: per sample time ``t_s``, ``theta_deg``, ``x1_m`` ..., ``z1_m`` ... (z down,
  docs/model.md §8) and every member force ``F1-2_N`` ... (tension positive), plus ``code_version``;
  a span run's are those of its reporting station (the spacer nearest mid-span: rotation and
  the clamped nodes' displacements from the iced statics) and the members of every spacer,
  ``Fs0.5:1-2_N`` ... (station first, reporting station's members first);
* ``members.csv``: per member its peak tension and peak compression with their times and its
  static force (:func:`member_loads`);
* ``history.png``: rotation and every member force, the impact window and the run up to the
  decay (:func:`comparison.output.plots.run.plot_run_history`);
* ``static_positions.png``: the Fig. 5-style static picture with numbered subconductors;
* ``run.json``: what ``simulate --json`` prints.

Every formulation writes every file: the histories are its own
(:func:`comparison.formulations.outcome_histories`).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from comparison.formulations import outcome_histories, outcome_static_member_forces
from comparison.files import atomic_text, write_atomic
from comparison.histories import Histories

RUN_FILES = ("history.csv", "members.csv", "history.png", "static_positions.png", "run.json")
"""Every file ``simulate --out`` writes for a run, in the order it writes them."""


def member_loads(times: np.ndarray, member_forces: np.ndarray, labels: Sequence[str],
                 static_forces: np.ndarray | None) -> dict[str, dict[str, float]]:
    """Per member ``"i-j"``: its peak tension and peak compression with their times, static force.

    Parameters
    ----------
    times : numpy.ndarray, shape (n_t,)
        [s].
    member_forces : numpy.ndarray, shape (n_t, n_members)
        Axial force, tension positive [N].
    labels : sequence of str
        ``"1-2"`` ... in the column order of ``member_forces``.
    static_forces : numpy.ndarray or None
        Static member forces [N]; None (static solve failed) gives NaN.

    Returns
    -------
    dict
        ``peak_tension_N`` (largest force, > 0, else 0 at no time: NaN time),
        ``time_of_peak_tension_s``, ``peak_compression_N`` (most negative force reported as a
        positive magnitude, 0 and NaN time if the member never compresses),
        ``time_of_peak_compression_s``, ``static_force_N`` (tension positive).
    """
    out = {}
    for k, label in enumerate(labels):
        f = member_forces[:, k]
        a, b = int(np.argmax(f)), int(np.argmin(f))
        tension, compression = max(0.0, float(f[a])), max(0.0, -float(f[b]))
        out[label] = {
            "peak_tension_N": tension,
            "time_of_peak_tension_s": float(times[a]) if tension > 0 else float("nan"),
            "peak_compression_N": compression,
            "time_of_peak_compression_s": float(times[b]) if compression > 0 else float("nan"),
            "static_force_N": (float(static_forces[k]) if static_forces is not None
                               else float("nan")),
        }
    return out


def history_columns(h: Histories) -> list[tuple[str, np.ndarray]]:
    """``(column name with unit, values)`` of every history channel: t_s, theta_deg, x1_m, ..."""
    n = h.x.shape[1]
    cols = [("t_s", h.times), ("theta_deg", h.rotation_deg)]
    cols += [(f"x{i + 1}_m", h.x[:, i]) for i in range(n)]
    cols += [(f"z{i + 1}_m", h.z[:, i]) for i in range(n)]
    cols += [(f"F{lab}_N", h.member_forces[:, k]) for k, lab in enumerate(h.member_labels)]
    return cols


def write_history_csv(h: Histories, path: Path, code_version: str) -> None:
    """history.csv: one row per sample, the code version as the last column of every row.

    A column, not a ``# code_version`` comment line: every CSV reader (pandas, Excel, R, csv)
    reads a column, while a comment line needs an option (``comment="#"``) in some and breaks
    others.
    """
    cols = history_columns(h)
    with atomic_text(path) as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([name for name, _ in cols] + ["code_version"])
        for row in np.column_stack([v for _, v in cols]):
            w.writerow([f"{v:.10g}" for v in row] + [code_version])


MEMBER_COLUMNS = ("peak_tension_N", "time_of_peak_tension_s", "peak_compression_N",
                  "time_of_peak_compression_s", "static_force_N")


def write_members_csv(loads: Mapping[str, Mapping[str, float]], path: Path,
                      code_version: str) -> None:
    """members.csv: one row per member (``member`` = "i-j"), :data:`MEMBER_COLUMNS`, code version."""
    with atomic_text(path) as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["member", *MEMBER_COLUMNS, "code_version"])
        for label, row in loads.items():
            w.writerow([label, *(f"{row[c]:.10g}" for c in MEMBER_COLUMNS), code_version])


def strict_json(value: Any) -> Any:
    """NaN and inf become null: the output is strict JSON that jq and JSON.parse accept."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def write_json(record: Mapping[str, Any], path: Path) -> None:
    """run.json: the record as strict JSON (NaN and inf as null)."""
    text = json.dumps(strict_json(record), indent=1, allow_nan=False)
    write_atomic(Path(path), (text + "\n").encode())


def write_run_files(outcome, record: Mapping[str, Any], out: Path, *, title: str) -> list[str]:
    """Every file of one run into ``out`` (existing, writable); returns what was written.

    Parameters
    ----------
    outcome : comparison.engines.RunOutcome
    record : mapping
        The strict-JSON record (``simulate --json``), written as run.json.
    out : Path
    title : str
        The figures' title (line, bundle, ice).

    Returns
    -------
    list of str
        File names written (:data:`RUN_FILES`).
    """
    from comparison.output.plots.run import bare_share, plot_run_history, plot_run_static
    from comparison.store import code_version, record_from_outcome

    h = outcome_histories(outcome)
    version = code_version()
    write_history_csv(h, out / "history.csv", version)
    write_members_csv(member_loads(h.times, h.member_forces, h.member_labels,
                                   outcome_static_member_forces(outcome)),
                      out / "members.csv", version)
    release = getattr(outcome.system, "release_time", None)   # span formulations (§16)
    wave = None if release is None else bare_share(release[outcome.system.shed_index])
    plot_run_history(h, out / "history.png", title=title, scene=outcome.scene.to_dict(),
                     wave=wave)
    plot_run_static(record_from_outcome(outcome, key=""), out / "static_positions.png",
                    title=title)
    write_json(record, out / "run.json")
    return list(RUN_FILES)
