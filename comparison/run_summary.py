"""What ``simulate`` adds to a run's record and text: the line, per-member loads, design checks.

:func:`run_sections` is the part of the ``--json`` object (and of run.json) beyond the metrics:
``line`` (:func:`reference.conductors.line_label`), ``code_version``, ``members`` (per member "i-j" its peak
tension and compression with their times and its static force,
:func:`comparison.output.run_files.member_loads`) and the design checks
(:func:`comparison.design.design_checks`).  Per-member loads need the lumped formulation's
member list; another formulation gets ``members: null`` and a ``members_note`` saying why.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from comparison.design import DESIGN_COLUMNS, describe_checks, design_checks
from comparison.output.run_files import member_loads
from reference.conductors import line_label


def run_title(scene) -> str:
    """``"Drake (ACSR 26/7), span 250 m: twin bundle, ice 25 mm"``: the line of every figure."""
    return f"{line_label(scene)}: {scene.bundle} bundle, ice {scene['ice.thickness'] * 1000:g} mm"


def run_sections(outcome) -> dict[str, Any]:
    """``line``, ``members`` (or None and ``members_note``) and the design-check keys of a run."""
    scene = outcome.scene
    from comparison.store import code_version

    out: dict[str, Any] = {"line": line_label(scene), "code_version": code_version()}
    if scene["model.formulation"] == "lumped":
        from comparison.formulations import outcome_histories  # the registry imports us

        # The formulation's own force labels: members "1-2" of the bars, "clamp1" of the frame.
        labels = list(outcome_histories(outcome).member_labels)
        traj = outcome.trajectory
        out["members"] = member_loads(traj.times, traj.member_forces, labels,
                                      outcome.static_forces)
    else:
        out["members"] = None
        out["members_note"] = (f"per-member loads are written for the lumped formulation only "
                               f"(this run: {scene['model.formulation']})")
    if hasattr(outcome.system, "hinge_offset"):
        out["spacer_frame"] = frame_constants(outcome.system)
    out.update(design_checks(scene.to_dict(), outcome.metrics))
    return out


def frame_constants(system) -> dict[str, float]:
    """The spacer-damper frame's constants as the run used them, derived defaults worked out
    (docs/model.md §15; the scene keeps None for "derive it")."""
    return {"frame_mass_kg": system.frame_mass, "frame_inertia_kg_m2": system.frame_inertia,
            "arm_length_m": system.arm_length, "arm_mass_kg": system.arm_mass,
            "hinge_stiffness_Nm_per_rad": system.hinge_stiffness,
            "block_angle_deg": math.degrees(system.block_angle),
            "stop_stiffness_Nm_per_rad": system.stop_stiffness,
            "hinge_damping_Nms_per_rad": system.hinge_damping}


def design_lines(record: Mapping[str, Any]) -> list[str]:
    """The text lines ``simulate`` prints after the metrics: the member table, the checks."""
    lines = [f"  line: {record['line']}"]
    members = record.get("members")
    if members and all(label.startswith("clamp") for label in members):
        # The frame's clamp forces are magnitudes (docs/model.md §15): no sign to split.
        lines.append("  clamp    peak |pin force| [N]  at [s]   static [N]")
        for label, m in members.items():
            lines.append(f"  {label:<7} {_num(m['peak_tension_N'], '.6g'):>20}  "
                         f"{_num(m['time_of_peak_tension_s'], '.4f'):>7}   "
                         f"{_num(m['static_force_N'], '.6g'):>10}")
    elif members:
        lines.append("  member   peak tension [N]  at [s]   peak compression [N]  at [s]   "
                     "static [N]")
        for label, m in members.items():
            lines.append(f"  {label:<7} {_num(m['peak_tension_N'], '.6g'):>16}  "
                         f"{_num(m['time_of_peak_tension_s'], '.4f'):>7}   "
                         f"{_num(m['peak_compression_N'], '.6g'):>20}  "
                         f"{_num(m['time_of_peak_compression_s'], '.4f'):>7}   "
                         f"{_num(m['static_force_N'], '.6g'):>10}")
    elif "members_note" in record:
        lines.append(f"  members: {record['members_note']}")
    checks = {k: record[k] for k in DESIGN_COLUMNS}
    checks = {k: (math.nan if v is None and k != "spacer_rated_load_N" else v)
              for k, v in checks.items()}
    lines += [f"  design check, {line}" for line in describe_checks(checks)]
    return lines


def _num(value, fmt: str) -> str:
    """A number, or "-" for None/NaN (no compression, failed static solve)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, fmt)


