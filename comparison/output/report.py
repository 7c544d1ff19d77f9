"""The reproduction's report: ``results.csv``, ``agreement.csv``, ``report.md`` and ``report.html``.

The §11 claims are judged in :mod:`comparison.studies.claims`, the scenes' agreement in
:mod:`comparison.agreement`; this module lays both out with the figures and the run table as
document blocks, rendered twice (:mod:`comparison.output.document`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from comparison.output.adequacy_report import reproduction_section
from comparison.output.frame_report import reproduction_section as frame_section
from comparison.output.shedding_report import reproduction_section as shedding_section
from comparison.output.assumptions import assumptions_blocks
from comparison.output.document import write_document
from comparison.output.plots import paper as plots
from comparison.output.plots.readings import plot_readings
from comparison.output.readings import FIGURE as READINGS_FIGURE
from comparison.output.readings import readings_blocks
from comparison.output.tables import write_agreement_csv, write_results_csv
from comparison.studies.claims import ABOUT_MARGIN_MM, NEAR_LIMIT_FRACTION, Claim, claims
from comparison.studies.readings import stored_readings
from reference.sampling import IMPACT_WINDOW_S

if TYPE_CHECKING:  # annotations only: the report lays out the results it is given
    from comparison.agreement import SceneAgreement, Tolerances
    from comparison.store import RunRecord
    from comparison.studies.readings import ReadingsResult
    from comparison.studies.reproduction import Reproduction

FIGURES = (
    ("fig5_static_positions.png", "Fig. 5: subconductor positions in static equilibrium "
                                  "(height = −z, up); circles iced, squares bare, faint = nominal"),
    ("fig6_rotation.png", "Fig. 6: max rotation during vibration and static rotation vs ice "
                          "thickness, with the 90°/120° limits"),
    ("fig7_peak_spacer_force.png", "Fig. 7: peak spacer member force vs ice thickness"),
)
"""The paper's figures, as (file name, caption)."""

OPTIONAL_FIGURES = {
    "work_precision_quad_40mm.png": "Work-precision chart, quad 40 mm",
    "stability_quad.png": "Stability map of the quad bundle",
}
"""Figures another command may have written into the output directory."""


def _blocks(records, scene_agreements, claim_list, figures, optional, tolerances, info,
            readings=None):
    """The report as blocks: ("h", level, text), ("p", text), ("table", header, rows), ("img", file, caption)."""
    labels = list(dict.fromkeys(r.label for r in records))
    n_agree = sum(s.verdict == "agree" for s in scene_agreements)
    b = [("h", 1, "Spacer dynamics after ice shedding: reproduction of the paper's sweep"),
         ("p", f"{len(records)} runs ({', '.join(labels)}) of {len(scene_agreements)} scenes; "
               f"engines agree on {n_agree} of {len(scene_agreements)} scenes. "
               f"Sweep wall time {info['sweep_wall_time_s']:.1f} s "
               f"({info['n_run']} runs computed, {info['n_cached']} taken from the store)."),
         ("h", 2, "The paper's claims (docs/model.md §11)"),
         ("p", f"Verdicts are computed from the runs. Choices: a static rotation \"nears\" its "
               f"limit at ≥ {NEAR_LIMIT_FRACTION:.0%} of it; \"about 20-30 mm\" accepts a 90° "
               f"crossing (linear between runs) within {ABOUT_MARGIN_MM:g} mm of that range."),
         ("table", ["#", "paper", "this run", "verdict"],
          [[c.number, c.paper, c.result, c.verdict] for c in claim_list]),
         *_mechanism_blocks(claim_list),
         *_readings_blocks(readings),
         ("h", 2, "Engine agreement per scene"),
         ("p", tolerances.describe() + f". Baseline: {labels[0]}."),
         ("table", ["bundle", "ice [mm]", "compared", "Δ max rotation [deg]",
                    "Δ static rotation [deg]", "Δ peak force [%]", "histories", "verdict"],
          _agreement_rows(scene_agreements)),
         ("h", 2, "Figures")]
    for file, caption in figures:
        b.append(("img", file, caption))
    b.append(("h", 2, "Work-precision and stability (quad 40 mm)"))
    for file, caption in OPTIONAL_FIGURES.items():
        if file in optional:
            b.append(("img", file, caption))
        else:
            b.append(("p", f"{caption}: not yet produced (expected as {file} in this directory)."))
    b += [("h", 2, "Metrics of every run"),
          ("table", ["bundle", "ice [mm]", "method", "max rotation [deg]", "static rotation [deg]",
                     "peak force [N]", "t peak force [s]", "status", "wall [s]"],
           [[r.bundle, f"{r.ice_mm:g}", r.label, f"{r.metrics['max_rotation_deg']:.3f}",
             f"{r.metrics['static_rotation_deg']:.3f}", f"{r.metrics['max_spacer_force_N']:.1f}",
             f"{r.metrics['time_of_max_spacer_force_s']:.4f}", r.status,
             f"{r.wall_time_s:.2f}"] for r in records]),
          *assumptions_blocks([r.scene for r in records]),
          ("h", 2, "Settings and versions"),
          ("table", ["item", "value"], [[k, v] for k, v in _settings_rows(records, info)])]
    return b


def _mechanism_blocks(claim_list):
    """One paragraph per failing claim: what in the model makes it fail (computed from the runs,
    :mod:`comparison.studies.mechanism`)."""
    failing = [c for c in claim_list if c.mechanism]
    if not failing:
        return []
    return [("h", 3, "Why a claim fails (from the runs' member forces)"),
            ("list", [f"Claim {c.number} ({c.verdict}): {c.mechanism}" for c in failing])]


def _readings_blocks(readings):
    """The claims under every reading, when their runs are in the store (else how to get them)."""
    if readings is None:
        return [("h", 2, "The paper's claims under every reading (docs/model.md §14)"),
                ("p", "Not yet produced: run spacer-xcheck readings with the same --out (and "
                      "the same --t-end) to add the claim x reading table and its figure.")]
    return readings_blocks(readings, level=2, runs_table=False)


def _agreement_rows(scene_agreements):
    rows = []
    for s in scene_agreements:
        if s.failed and not s.pairs:
            rows.append([s.bundle, f"{s.ice_mm:g}", "", "", "", "", "",
                         f"run failed ({', '.join(s.failed)})"])
        for p in s.pairs:
            m = {d.key: d for d in p.metrics}
            bad = [h.name for h in p.histories if not h.passed]
            rows.append([s.bundle, f"{s.ice_mm:g}", f"{p.other} vs {p.baseline}",
                         f"{m['max_rotation_deg'].abs_diff:+.2g}",
                         f"{m['static_rotation_deg'].abs_diff:+.2g}",
                         f"{100 * m['max_spacer_force_N'].rel_diff:+.2g}",
                         "pass" if not bad else "fail: " + " ".join(bad),
                         (f"run failed ({', '.join(s.failed)}); " if s.failed else "")
                         + ("agree" if p.passed else "disagree: " + ", ".join(p.failures()))])
    return rows


def _settings_rows(records, info):
    rows = []
    for lab in dict.fromkeys(r.label for r in records):
        r = next(r for r in records if r.label == lab)
        rows.append((f"{lab} settings", json.dumps(r.effective_settings, sort_keys=True)))
    versions = records[0].versions if records else {}
    rows += [(name, v) for name, v in versions.items()]
    rows.append(("code version", records[0].code_version if records else ""))
    rows += [(k, v) for k, v in info.items() if k.startswith("option ")]
    return rows


def write_report(records: Sequence[RunRecord], scene_agreements: Sequence[SceneAgreement],
                 out_dir: Path, figures: Sequence[tuple[str, str]], tolerances: Tolerances,
                 info: dict, readings: ReadingsResult | None = None) -> list[Claim]:
    """Write results.csv, agreement.csv, report.md and report.html into ``out_dir``.

    Parameters
    ----------
    records : sequence of RunRecord
    scene_agreements : sequence of SceneAgreement
    out_dir : Path
        Holds the figures already; optional figures found there are linked.
    figures : sequence of (file name, caption)
    tolerances : Tolerances
    info : dict
        ``sweep_wall_time_s``, ``n_run``, ``n_cached`` and ``"option <name>"`` entries.
    readings : ReadingsResult, optional
        The claims under every reading (its figure already in ``out_dir``); None: the report
        says how to produce it.

    Returns
    -------
    list of Claim
        The judged §11 claims (as in the report).
    """
    write_results_csv(records, out_dir / "results.csv")
    write_agreement_csv(scene_agreements, out_dir / "agreement.csv",
                        records[0].code_version if records else "")
    claim_list = claims(records)
    optional = {f for f in OPTIONAL_FIGURES if (out_dir / f).is_file()}
    blocks = _blocks(records, scene_agreements, claim_list, figures, optional, tolerances, info,
                     readings)
    at = blocks.index(("h", 2, "Metrics of every run"))
    # The adequacy, frame and shedding studies, if they ran here (else how to produce them).
    blocks[at:at] = (reproduction_section(out_dir) + frame_section(out_dir)
                     + shedding_section(out_dir))
    write_document(out_dir, "report", blocks, "Spacer reproduction report")
    return claim_list


def write_reproduction(result: Reproduction, out_dir: Path, tolerances: Tolerances,
                       info: dict) -> list[Claim]:
    """Figures 5-7, the time-history overlay, the CSVs and the report into ``out_dir``.

    Parameters
    ----------
    result : Reproduction
    out_dir : Path
        Existing directory.
    tolerances : Tolerances
    info : dict
        ``"option <name>"`` entries for the settings table (the sweep's counts are added).

    Returns
    -------
    list of Claim
    """
    records = result.records
    # Plots take every run that reached t_end; a failed static solve only leaves gaps (NaN).
    ok = [r for r in records if r.status == "success"]
    plots.plot_static_positions(ok, out_dir / FIGURES[0][0])
    plots.plot_metric_vs_ice(ok, out_dir / FIGURES[1][0], ("max_rotation_deg", "static_rotation_deg"),
                             ("max rotation during vibration", "static rotation after decay"),
                             "rotation |θ| [deg]", limits=True)
    plots.plot_metric_vs_ice(ok, out_dir / FIGURES[2][0], ("max_spacer_force_N",),
                             ("peak spacer member force (axial, damping included)",),
                             "max |F_s + F_ds| [kN]", scale=1000.0, rated_load=True)
    figures = list(FIGURES)
    bundle, mm = result.history_scene
    hist = [r for r in ok if (r.bundle, r.ice_mm) == (bundle, mm)]
    if hist:
        name = f"history_{bundle}_{mm:g}mm.png"
        plots.plot_histories(hist, out_dir / name)
        figures.append((name, f"Time histories, {bundle} {mm:g} mm: rotation and the most "
                              f"loaded member, first {IMPACT_WINDOW_S:g} s and whole run"))
    sweep = result.sweep
    info = {"sweep_wall_time_s": sweep.wall_time_s, "n_run": sweep.n_run,
            "n_cached": sweep.n_cached, **info, "option store": str(result.store.root)}
    # The readings study joins the report when its runs (this grid, one of these specs) are all
    # in the store: looked up, never run here.
    readings = stored_readings(result.grid, result.specs, result.store)
    if readings is not None:
        plot_readings(readings, out_dir / READINGS_FIGURE)
    return write_report(records, result.scene_agreements, out_dir, figures, tolerances, info,
                        readings)
