"""The "Assumptions and scope" of every report: right per formulation, what is not modelled,
whose spacer, and the line statics."""

from comparison.output.assumptions import STATICS_HEADER, assumptions_blocks
from comparison.line_statics import line_statics
from reference.scene import from_toml, preset

DRAKE = "docs/examples/drake_line.toml"


def _items(scenes):
    blocks = assumptions_blocks([s.to_dict() for s in scenes])
    (items,) = [b[1] for b in blocks if b[0] == "list"]
    (table,) = [b for b in blocks if b[0] == "table"]
    return items, table


def test_lumped_scenes_get_the_lumped_lines_and_the_adequacy_range():
    items, _ = _items([from_toml(DRAKE)])
    text = " ".join(items)
    assert "cubic fit" in text and "equivalent damping ratios d_1/(2 sqrt(k m))" in text
    assert "Not modelled: wind" in text and "Supports: lumped:" in text
    assert "the source paper's spacer" in text and "10000 N) is the user's" in text
    assert "Formulation of the numbers: lumped" in text
    assert "span length 400 m (covered 200 m)" in text


def test_span_scenes_drop_the_cubic_fit_and_the_lumped_damping_ratios():
    span = preset("quad").with_({"model.formulation": "span"})
    items, _ = _items([span])
    text = " ".join(items)
    assert "chain of 20 elastic links" in text and "do not apply" in text
    assert "Cable law: the paper's cubic fit" not in text and "of the lumped masses 3" not in text
    assert "Supports: span: each chain ends at fixed supports" in text
    assert "Formulation of the numbers: lumped" not in text
    # A changed spacer property is named: the model is no longer the paper's spacer alone.
    items, _ = _items([span.with_({"spacer.youngs_modulus": 2e11})])
    assert any("these scenes change spacer.youngs_modulus" in i for i in items)


def test_line_statics_table_is_the_line_statics():
    drake = from_toml(DRAKE)
    _, (_, header, rows) = _items([drake, drake.with_({"model.formulation": "span"}),
                                   drake.with_({"ice.thickness": 0.01})])
    assert header == STATICS_HEADER
    assert len(rows) == 2                                  # one row per line and ice thickness
    v = line_statics(drake)
    assert rows[0] == ["Drake (ACSR 26/7), span 400 m", "25", f"{v['iced_tension_N'] / 1e3:.2f}",
                       f"{v['iced_tension_rts_percent']:.1f}", "27.76", "20.0",
                       f"{v['iced_sag_m']:.3f}", f"{v['bare_sag_m']:.3f}",
                       f"{v['sag_difference_m']:.3f}"]
