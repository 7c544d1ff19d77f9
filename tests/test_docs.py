"""The model description ships with the project: every § cited resolves, README names the paper,
LICENSE and CITATION.cff are there, the schematic regenerates, `keys` lists every key."""

import json
import re
import subprocess
import sys
from pathlib import Path

from reference.scene import PARAMETERS

from conftest import cpu_limited, run_cli

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "docs" / "model.md"
SCANNED = ["reference", "comparison", "multibody", "README.md"]


def _cited_sections() -> dict[int, list[str]]:
    """§N (N = 1..14) cited anywhere in the scanned code and README -> where."""
    cited: dict[int, list[str]] = {}
    files = []
    for name in SCANNED:
        path = ROOT / name
        files += [path] if path.is_file() else sorted(path.rglob("*.py"))
    for path in files:
        for match in re.finditer(r"§\s?(\d+)(?:\s?[-–]\s?§?\s?(\d+))?", path.read_text(encoding="utf-8")):
            first = int(match[1])
            last = int(match[2]) if match[2] else first
            for n in range(first, last + 1):
                cited.setdefault(n, []).append(str(path.relative_to(ROOT)))
    return cited


def _headings() -> set[int]:
    return {int(m[1]) for m in re.finditer(r"^## (\d+)\. ", MODEL.read_text(encoding="utf-8"), re.M)}


def test_every_cited_section_has_a_heading():
    cited = _cited_sections()
    assert cited, "the scan found no § at all: the pattern is broken"
    missing = {n: where[:3] for n, where in cited.items() if n not in _headings()}
    assert not missing, f"§ cited but not in docs/model.md: {missing}"


def test_model_has_its_sections_in_order():
    numbers = [int(m[1]) for m in re.finditer(r"^## (\d+)\. ", MODEL.read_text(encoding="utf-8"), re.M)]
    assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) >= 16


def test_every_choice_says_why():
    # a [choice] in running text gives its reason in the same paragraph (the ones in the §9 table
    # are explained in the list right below it, each again marked [choice])
    text = MODEL.read_text(encoding="utf-8")
    line_start = lambda i: text.rfind("\n", 0, i) + 1  # noqa: E731
    choices = [m.start() for m in re.finditer(r"\[choice", text) if text[line_start(m.start())] != "|"]
    assert len(choices) >= 12
    for start in choices:
        paragraph = text[start:text.find("\n\n", start)]
        assert re.search(r"\b(because|since|so that|why|keeps|reason)\b", paragraph, re.I), paragraph[:120]


def test_readme_names_the_paper_and_links_the_model():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/model.md" in readme
    assert "Kollár" in readme and "Farzaneh" in readme
    assert "not confirmed" in readme  # the exact title, venue and year are not invented


def test_license_is_mit():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License") and "2026 the spacer-xcheck authors" in text
    assert 'license = { text = "MIT" }' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")


def test_citation_cff_has_the_required_fields():
    # CFF 1.2.0 requires cff-version, message, title, authors; parsed by hand (no YAML dependency).
    text = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    top = dict(re.findall(r"^([a-z-]+): *(.*)$", text, re.M))
    assert top["cff-version"] == "1.2.0" and top["version"] == "0.1.0" and top["license"] == "MIT"
    assert top["title"] and top["message"]
    assert re.search(r"^authors:\n  - name: .+$", text, re.M)
    references = text[text.index("\nreferences:"):]
    assert "type: article" in references
    assert "family-names: Kollár" in references and "family-names: Farzaneh" in references
    assert "unconfirmed" in references
    assert "\t" not in text  # YAML forbids tabs


def test_schematic_regenerates(tmp_path):
    out = tmp_path / "bundles.png"
    subprocess.run([sys.executable, str(ROOT / "docs" / "make_figures.py"), "--out", str(out)],
                   check=True, capture_output=True, preexec_fn=cpu_limited(120))
    assert out.stat().st_size > 20_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (ROOT / "docs" / "bundles.png").exists() and "bundles.png" in MODEL.read_text(encoding="utf-8")


def test_keys_lists_every_key_with_unit_default_rule_meaning(capsys):
    code, out, err = run_cli(capsys, "keys")
    assert code == 0, err
    for p in PARAMETERS:
        assert re.search(rf"^{re.escape(p.key)}\s", out, re.M), p.key
    assert "plausible in [0.005, 0.08] m" in out and "Drake" not in out.split("\n")[0]
    code, out, err = run_cli(capsys, "keys", "--json")
    rows = json.loads(out)
    assert [r["key"] for r in rows] == [p.key for p in PARAMETERS]
    assert all(set(r) == {"key", "unit", "default", "rule", "meaning"} for r in rows)
    diameter = rows[[p.key for p in PARAMETERS].index("conductor.diameter")]
    assert diameter == {"key": "conductor.diameter", "unit": "m", "default": "0.0356",
                        "rule": "must be > 0; plausible in [0.005, 0.08] m",
                        "meaning": "bare conductor diameter D"}


def test_keys_table_documents_every_range_in_the_model():
    # the plausibility ranges are written down in docs/model.md too
    text = MODEL.read_text(encoding="utf-8")
    for p in PARAMETERS:
        if p.plausible is not None:
            assert p.key in text, p.key
