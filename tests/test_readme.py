"""The README and the docs/ guides: their Python snippets run as written (a newcomer copies
them), the README stays short with a start for each user, and its sentences that state numbers
agree with the tables of docs/findings.md they summarise."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
GUIDES = [README, *sorted((ROOT / "docs").glob("*.md"))]
# A snippet the README shares with a guide runs once.
SNIPPETS = list(dict.fromkeys(
    code for path in GUIDES
    for code in re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), flags=re.S)))


def test_readme_has_snippets():
    assert len(SNIPPETS) >= 2


@pytest.mark.parametrize("code", SNIPPETS, ids=[f"snippet{i}" for i in range(len(SNIPPETS))])
def test_snippet_runs(code, capsys):
    exec(compile(code, str(README), "exec"), {})
    assert capsys.readouterr().out or "print" not in code


FINDINGS = ROOT / "docs" / "findings.md"


def _table(text: str, first_header: str) -> list[dict[str, str]]:
    """The Markdown table whose header row starts with ``| first_header |``, as dicts."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_header} |"))
    header = []
    for cell in (c.strip() for c in lines[start].strip("|").split("|")):
        # A repeated header ("within 2°" for the static, then the max rotation) gets "(2)".
        header.append(cell if cell not in header else f"{cell} ({header.count(cell) + 1})")
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append(dict(zip(header, (c.strip().strip("*") for c in line.strip("|").split("|")))))
    return rows


def _short(text: str) -> str:
    """The README's "What it finds, in short" section, one line."""
    part = text.split("## What it finds, in short", 1)[1].split("\n## ", 1)[0]
    return " ".join(part.split())


def test_readme_is_short_with_a_start_for_each_user():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    for start in ("### Engineer: your own line and its report", "### Lecturer: the examples as a course",
                  "### Researcher: formulations, work-precision, stability, adequacy"):
        assert start in text
    for guide in re.findall(r"\]\((docs/[^)#]+)\)", text):
        assert (ROOT / guide).is_file(), guide


def test_readme_claims_sentence_matches_the_claims_table():
    claims = _table(FINDINGS.read_text(encoding="utf-8"), "#")
    verdicts = {row["#"]: row["verdict"] for row in claims}
    short = _short(README.read_text(encoding="utf-8"))
    m = re.search(r"Of the paper's (\d+) claims .*?finds (\d+) holding \((\d+) of them partly\) "
                  r"and (\d+) failing: (\w+) .*? and (\w+) ", short)
    total, holding, partly, failing, *failed = m.groups()
    assert int(total) == len(verdicts)
    assert int(holding) == sum(v in ("yes", "partly") for v in verdicts.values())
    assert int(partly) == sum(v == "partly" for v in verdicts.values())
    assert int(failing) == sum(v == "no" for v in verdicts.values())
    assert sorted(failed) == sorted(k for k, v in verdicts.items() if v == "no")


def test_readme_and_findings_adequacy_sentences_match_the_per_scene_table():
    text = FINDINGS.read_text(encoding="utf-8")
    rows = _table(text, "bundle")
    assert len(rows) == 18
    n_static = sum(r["within 2°"] == "yes" for r in rows)            # static rotation
    n_max = sum(r["within 2° (2)"] == "yes" for r in rows)           # max rotation
    n_force = sum(r["within 5 %"] == "yes" for r in rows)
    short = _short(README.read_text(encoding="utf-8"))
    assert f"within 2° at {n_static} of 18 scenes" in short
    assert f"within 5 % at {n_force} of 18" in short
    assert f"within 2° at {n_static} of\n  18 scenes" in text and f"within 5 % at {n_force} of 18" in text
    assert f"({n_max} of 18 scenes with lumped-equivalent damping" in text

    def ratios(bundles, light):
        values = [float(r["lumped / span"]) for r in rows
                  if r["bundle"] in bundles and (float(r["ice [mm]"]) < 30) == light]
        return f"{min(values):.1f}-{max(values):.1f}×"

    sentence = " ".join(text.split())
    assert (f"From 30 mm the lumped peak is {ratios(('triple', 'quad'), False)} the span's for "
            f"triple and quad and {ratios(('twin',), False)} for the twin; at 10-20 mm the ratio "
            f"is {ratios(('twin', 'triple', 'quad'), True)}") in sentence


def test_readme_states_the_range_the_study_covered():
    from comparison.studies.adequacy import paper_coverage

    lo, hi = paper_coverage().ranges["Δf"]
    assert f"Δf {lo:.2f}-{hi:.2f} m" in _short(README.read_text(encoding="utf-8"))
