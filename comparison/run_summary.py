"""What ``simulate`` adds to a run's record and text: the line, per-member loads, design checks.

:func:`run_sections` is the part of the ``--json`` object (and of run.json) beyond the metrics:
``line`` (:func:`reference.conductors.line_label`), ``code_version``, ``members`` (per member "i-j" its peak
tension and compression with their times and its static force,
:func:`comparison.output.run_files.member_loads`) and the design checks
(:func:`comparison.design.design_checks`).  A span run's members are those of every spacer,
labelled ``"s<fraction of L>:i-j"``, the reporting station's first.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from comparison.design import DESIGN_COLUMNS, describe_checks, design_checks
from comparison.formulations import outcome_histories, outcome_static_member_forces
from comparison.line_statics import line_statics, statics_sentence
from comparison.output.run_files import member_loads
from reference.conductors import line_label


def run_title(scene) -> str:
    """``"Drake (ACSR 26/7), span 250 m: twin bundle, ice 25 mm, lumped"``: the line of every
    figure, naming the formulation its numbers come from."""
    form = scene["model.formulation"]
    spacer = "frames" if scene["spacer.model"] == "frame" else "spacers"
    if form == "span":
        form = f"span, {scene['span.segments']} links, {spacer} at {_fractions(scene)} L"
    elif scene["spacer.model"] == "frame":
        form = "lumped, frame spacer"
    return (f"{line_label(scene)}: {scene.bundle} bundle, ice "
            f"{scene['ice.thickness'] * 1000:g} mm, {form}")


def _fractions(scene) -> str:
    return ", ".join(f"{p:g}" for p in scene["spacer.positions"])


def run_sections(outcome) -> dict[str, Any]:
    """``line``, ``code_version``, ``line_statics`` (:func:`comparison.line_statics.line_statics`),
    ``members`` and the design-check keys of a run."""
    scene = outcome.scene
    from comparison.store import code_version

    out: dict[str, Any] = {"line": line_label(scene), "code_version": code_version(),
                           "line_statics": line_statics(scene)}
    h = outcome_histories(outcome)
    out["members"] = member_loads(h.times, h.member_forces, h.member_labels,
                                  outcome_static_member_forces(outcome))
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
    """The text lines ``simulate`` prints after the metrics: the line and its statics, the member
    table, the formulation check (or the caveat), the checks."""
    lines = [f"  line: {record['line']}"]
    if record.get("line_statics"):
        lines.append(f"  line statics (docs/model.md §2): {statics_sentence(record['line_statics'])}")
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
    if record.get("formulation_check"):
        lines += formulation_lines(record["formulation_check"])
    elif record.get("formulation_note"):
        lines.append(f"  {record['formulation_note']}")
    checks = {k: record[k] for k in DESIGN_COLUMNS}
    checks = {k: (math.nan if v is None and k != "spacer_rated_load_N" else v)
              for k, v in checks.items()}
    lines += [f"  design check, {line}" for line in describe_checks(checks)]
    return lines


def formulation_lines(check: Mapping[str, Any]) -> list[str]:
    """The run beside its twin: every compared metric in both formulations, the verdict."""
    lumped, span = check["lumped"], check["span"]
    lines = [f"  formulation check: lumped ({lumped['engine']}:{lumped['method']}) against span "
             f"({span['engine']}:{span['method']}), adequacy {check['tolerance']}",
             f"    {'metric':<28} {'lumped':>12} {'span':>12} {'span - lumped':>14}  verdict"]
    for m in check["metrics"]:
        verdict = {"pass": "within", "fail": "OUTSIDE", "info": "reported"}[m["verdict"]]
        lines.append(f"    {m['key']:<28} {_num(m['lumped'], '.6g'):>12} "
                     f"{_num(m['span'], '.6g'):>12} {_num(m['difference'], '+.4g'):>14}  {verdict}")
    for key, why in check["not_compared"].items():
        lines.append(f"    {key}: not compared ({why})")
    lines.append(f"    verdict: the lumped model is {check['verdict']} the adequacy tolerance of "
                 f"the span model here; the design checks below are judged on the "
                 f"{check['design_checks_judged_on']} run")
    lines += [f"    (not judged) {line}" for line in describe_checks(lumped)]
    return lines


def _num(value, fmt: str) -> str:
    """A number, or "-" for None/NaN (no compression, failed static solve)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, fmt)


