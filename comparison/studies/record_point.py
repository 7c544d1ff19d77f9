"""What every study point reads off its run record: whether it succeeded and its metrics."""

from __future__ import annotations

import math


class RecordPoint:
    """Mixin of a study's frozen point dataclass that holds its run as ``record``."""

    @property
    def ok(self) -> bool:
        """The run succeeded (and its static solve converged)."""
        return self.record.ok

    def metric(self, key: str) -> float:
        """A metric of the run as a float; NaN where the run has none (missing or None)."""
        value = self.record.metrics.get(key, math.nan)
        return math.nan if value is None else float(value)
