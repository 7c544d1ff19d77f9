"""The "Assumptions and scope" section of every report, computed from the scenes it reports.

Each line states a modelling assumption and, where the scenes choose it, the choice they made
(formulation, cable law, cable damping reading with the equivalent damping ratios of the
lumped masses, :func:`reference.lumping_summary.damping_ratios`), so a report of a sweep over
``model.cable_law`` says both laws, not a fixed paragraph.  The lumped lines (cubic fit,
damping ratios of the lumped masses) are stated for the lumped scenes only, the chain's for
the span scenes.  The section also says what is not modelled (wind, the supports, whose spacer
it is) and gives the line statics of every reported line (:mod:`comparison.line_statics`).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from comparison.line_statics import line_statics
from reference.conductors import line_label
from reference.lumping import lump
from reference.lumping_summary import damping_ratios
from reference.scene import Scene, SceneError, preset

_CABLE_LAWS = {
    "polynomial": "the paper's cubic fit of the parabolic cable's vertical law (docs/model.md §3)",
    "exact": "the exact inverse of the parabolic cable's vertical law (docs/model.md §14)",
    "catenary": "the elastic catenary's vertical law (docs/model.md §14)",
}
_FORMULATIONS = {
    "lumped": "a single cross-section at mid-span: each subconductor is one lumped mass on "
              "springs for the cable (docs/model.md §2)",
    "span": "the span formulation: each subconductor is a chain of links along the span with "
            "spacers at their stations (docs/model.md §13)",
}
_DAMPINGS = {
    "paper": "the paper's dashpots d_1, d_2 (docs/model.md §6)",
    "modal": "dashpots of the first span mode (docs/model.md §14)",
}


def _values(scenes: Sequence[Mapping[str, Any]], key: str) -> list:
    return list(dict.fromkeys(s.get(key) for s in scenes))


def _ratio_text(scenes: Sequence[Mapping[str, Any]]) -> str:
    """Range of the lumped masses' damping ratios over the scenes, x and z directions."""
    xs, zs = [], []
    for d in scenes:
        try:
            system = lump(Scene(d["bundle"], {k: v for k, v in d.items() if k != "bundle"}))
        except (SceneError, KeyError):
            continue  # a record of an older key set: its ratios are not recomputed
        x, z = damping_ratios(system)
        xs.extend(x)
        zs.extend(z)
    if not xs:
        return "equivalent damping ratios not available"

    def span(v):
        lo, hi = 100 * np.min(v), 100 * np.max(v)
        return f"{lo:.2f} %" if np.isclose(lo, hi) else f"{lo:.2f}-{hi:.2f} %"

    return (f"equivalent damping ratios d_1/(2 sqrt(k m)) of the lumped masses {span(xs)} "
            f"transverse (k = c_x), {span(zs)} vertical (k = k_z0)")


def _formulation(scene: Mapping[str, Any]) -> str:
    return scene.get("model.formulation") or "lumped"


def _spacer_source(scenes: Sequence[Mapping[str, Any]]) -> str:
    """Whose spacer: the paper's properties, and which of them the scenes changed."""
    changed = sorted({k for s in scenes for k, v in s.items()
                      if k.startswith("spacer.") and k not in ("spacer.positions",
                                                               "spacer.rated_load")
                      and v != preset(s["bundle"])[k]})
    text = ("Spacer: the source paper's spacer (docs/model.md §9: arm length, section, density, "
            "modulus, damping ratio, arm blocking), not a product's data sheet")
    if changed:
        text += "; these scenes change " + ", ".join(changed)
    rated = [v for v in _values(scenes, "spacer.rated_load") if v is not None]
    if rated:
        text += ("; the rated load (" + ", ".join(f"{v:g} N" for v in rated) + ") is the "
                 "user's, judged against the paper's spacer's forces")
    return text + "."


def _support_text(forms: Sequence[str]) -> str:
    parts = []
    if "lumped" in forms:
        parts.append("lumped: the span's ends are fixed points at equal height, seen only "
                     "through the cable statics of the one mid-span mass")
    if "span" in forms:
        parts.append("span: each chain ends at fixed supports at equal height")
    return ("Supports: " + "; ".join(parts) + "; no insulator strings, no neighbouring spans, "
            "no tower or dead-end motion, no tension change from the spans beside.")


def statics_rows(scenes: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    """One row per distinct line and ice thickness: H iced / bare [kN] and [% RTS], sags and
    Delta f [m] (:func:`comparison.line_statics.line_statics`)."""
    rows: dict[tuple, list[str]] = {}
    for d in scenes:
        try:
            scene = Scene(d["bundle"], {k: v for k, v in d.items() if k != "bundle"})
            v = line_statics(scene)
        except (SceneError, KeyError):
            continue  # a record of an older key set: its statics are not recomputed
        row = [line_label(scene), f"{1000 * scene['ice.thickness']:g}",
               f"{v['iced_tension_N'] / 1000:.2f}", f"{v['iced_tension_rts_percent']:.1f}",
               f"{v['bare_tension_N'] / 1000:.2f}", f"{v['bare_tension_rts_percent']:.1f}",
               f"{v['iced_sag_m']:.3f}", f"{v['bare_sag_m']:.3f}", f"{v['sag_difference_m']:.3f}"]
        rows.setdefault(tuple(row), row)
    return list(rows.values())


def _adequacy_text(lumped: Sequence[Mapping[str, Any]]) -> str:
    """Which formulation the lumped scenes' numbers come from, and how far the adequacy study's
    range reaches to them (:func:`comparison.studies.adequacy.paper_coverage`)."""
    from comparison.agreement import ADEQUACY_TOLERANCES as tol
    from comparison.studies.adequacy import coverage, paper_coverage

    try:
        mine = coverage([Scene(d["bundle"], {k: v for k, v in d.items() if k != "bundle"})
                         for d in lumped])
    except (SceneError, KeyError):
        return "Formulation of the numbers: lumped."
    covered = paper_coverage()
    beyond = covered.beyond(mine)
    where = ("these scenes reach beyond it in " + "; ".join(beyond) if beyond
             else "these scenes lie inside it")
    return ("Formulation of the numbers: lumped, for every run of a lumped scene. The adequacy "
            "study (spacer-xcheck adequacy) found the lumped max rotation and peak spacer force "
            f"outside {tol.rotation_deg:g}° / {100 * tol.force_rel:g} % of the span model at most "
            "scenes it covered ("
            + covered.describe() + "); " + where + ". Check one scene with spacer-xcheck "
            "simulate --check-formulation, or run the study on the line with spacer-xcheck "
            "adequacy --scenario FILE.")


STATICS_HEADER = ["line", "ice [mm]", "H iced [kN]", "iced [% RTS]", "H bare [kN]",
                  "bare [% RTS]", "sag iced [m]", "sag bare [m]", "Δf [m]"]


def assumptions_blocks(scenes: Sequence[Mapping[str, Any]]) -> list[tuple]:
    """The section as document blocks, from the reported scenes (``Scene.to_dict()`` each)."""
    scenes = [s for s in scenes if s]
    if not scenes:
        return [("h", 2, "Assumptions and scope"), ("p", "No scene to describe.")]
    form_names = [_formulation(s) for s in scenes]
    forms = [_FORMULATIONS.get(f, str(f)) for f in dict.fromkeys(form_names)]
    lumped = [s for s in scenes if _formulation(s) == "lumped"]
    span = [s for s in scenes if _formulation(s) == "span"]
    shed = sorted({(s["bundle"], s["ice.shedding_subconductor"]) for s in scenes})
    items = [
        "Model: " + "; ".join(forms) + ".",
        "No conductor torsion: a subconductor moves in the cross-section plane only "
        "(x transverse, z vertical); its rotation about its own axis is not modelled.",
        "Complete, instantaneous shedding of all ice from one subconductor ("
        + ", ".join(f"{b}: subconductor {k}" for b, k in shed) + "); the others keep "
        "their ice.",
        "The spacer as axial bars between subconductor centres (elastic law with arm blocking "
        "and a dashpot, docs/model.md §5); no clamp slip, no bending of the arms.",
        _spacer_source(scenes),
    ]
    if lumped:
        laws = [_CABLE_LAWS.get(v, str(v)) for v in _values(lumped, "model.cable_law")]
        damps = [_DAMPINGS.get(v, str(v)) for v in _values(lumped, "model.cable_damping")]
        prefix = "Lumped scenes' cable" if span else "Cable"
        items += [f"{prefix} law: " + "; ".join(laws) + ".",
                  f"{prefix} damping: " + "; ".join(damps) + "; " + _ratio_text(lumped) + "."]
    if span:
        segments = ", ".join(map(str, _values(span, "span.segments")))
        items += [f"Span scenes' cable: each subconductor a chain of {segments} elastic links "
                  "hanging as the discrete elastic catenary (docs/model.md §13); the lumped "
                  "cubic fit and the lumped masses' damping ratios do not apply to it.",
                  "Span scenes' chain damping: "
                  + ", ".join(map(str, _values(span, "model.span_damping")))
                  + " (docs/model.md §13)."]
    items += [
        "Not modelled: wind (no wind load, no galloping or aeolian vibration; the air enters "
        "only as the velocity-squared damping d_2 of the cable motion), temperature and creep "
        "(the tensions are the given ones).",
        _support_text(list(dict.fromkeys(form_names))),
    ]
    if lumped:
        items.append(_adequacy_text(lumped))
    return [("h", 2, "Assumptions and scope"), ("list", items),
            ("h", 3, "Line statics (docs/model.md §2)"),
            ("p", "Horizontal tension H, iced and after the shedding (bare), in kN and % of "
                  "the conductor's rated tensile strength; mid-span sags and their difference "
                  "Δf, the height the shed cable starts below its new equilibrium."),
            ("table", STATICS_HEADER, statics_rows(scenes))]
