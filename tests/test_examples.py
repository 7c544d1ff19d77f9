"""Every example runs headless as a script, prints its check and exits 0.

Each example asserts its own check value (it exits non-zero when the check fails); this test
runs each in a fresh interpreter, as a user would (``python examples/NAME.py``), with a
short end time (``SPACER_EXAMPLE_T_END``) and no display, and looks for the printed check.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import cpu_limited

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("[0-9][0-9]_*.py"))
T_END_S = "2"
"""End time of every example here [s] (lesson 1 runs at least three periods regardless)."""


def test_the_course_is_complete():
    # In course order, one lesson each, as issue 14 lists them (07, rigid bodies and joints: issue 19).
    assert [p.name[:2] for p in EXAMPLES] == ["01", "02", "03", "04", "05", "06", "07"]
    for path in EXAMPLES:
        text = path.read_text(encoding="utf-8")
        assert text.startswith("# %% [markdown]")      # Jupytext percent cells
        assert "SPACER_EXAMPLE_T_END" in text and "raise SystemExit" in text


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_and_passes_its_check(path, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SPACER_EXAMPLE_T_END": T_END_S,
           "MPLBACKEND": "Agg"}
    env.pop("DISPLAY", None)
    done = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, preexec_fn=cpu_limited(300))
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    checks = [line for line in done.stdout.splitlines() if line.startswith("check: ")]
    assert len(checks) == 1 and checks[0].endswith(" OK"), done.stdout
    assert not list(tmp_path.iterdir()), "an example wrote files into its working directory"


def test_a_lesson_runs_as_a_notebook(monkeypatch):
    # The README's notebook line (the `notebooks` extra): jupytext makes the notebook, nbclient
    # runs it on the ipykernel kernel; skipped where the extra is not installed.
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    monkeypatch.setenv("SPACER_EXAMPLE_T_END", "2")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    notebook = jupytext.read(ROOT / "examples" / "01_one_mass_cable_spring.py")
    nbclient.NotebookClient(notebook, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}}).execute()
    printed = "".join(o.get("text", "") for c in notebook.cells for o in c.get("outputs", []))
    assert "check: small-amplitude frequency" in printed and printed.rstrip().endswith("OK")
