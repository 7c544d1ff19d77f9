"""A study's summary file: what it writes beside its tables and the reproduction report quotes.

``adequacy``, ``shedding`` and ``frame`` each write one JSON summary into ``--out``;
``reproduce`` into the same directory reads it back for its report, or says how to produce it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from comparison.files import write_atomic


def write_summary(path: Path, summary: dict[str, Any], *, sort_keys: bool = False) -> None:
    """The summary as indented JSON, written atomically."""
    write_atomic(path, (json.dumps(summary, indent=1, sort_keys=sort_keys) + "\n").encode("utf-8"))


def read_summary(path: Path) -> Any:
    """The summary a study wrote, or None if it is missing or not JSON."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def not_yet_produced(command: str, stem: str) -> tuple[str, str]:
    """The report's paragraph for a study that did not run in this directory."""
    return ("p", f"Not yet produced: run spacer-xcheck {command} --out into this directory "
                 f"(expected as {stem}.md).")
