"""Facts of the three bundle presets that studies, reports and figures share."""

from __future__ import annotations

BUNDLE_ORDER = ("twin", "triple", "quad")


ROTATION_LIMIT_DEG = {"single": float("nan"), "twin": 90.0, "triple": 120.0, "quad": 90.0}
"""Rotation at which the bundle geometry repeats or a subconductor passes another (docs/model.md §11);
NaN for the single conductor of docs/model.md §16, which has no bundle to roll over."""
