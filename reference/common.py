"""Checks both engines share, written once (in the manner of scipy's ``_ivp/common.py``).

* :func:`check_positive` and :func:`check_choice` validate a setting and return the cleaned
  value; every refusal has one form: ``name = value: must be ...``;
* :func:`runaway_reason` is the one rule for a blown-up state (non-finite, or a displacement
  beyond :data:`RUNAWAY_DISPLACEMENT_M`), used during the step loops and on whole histories.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

RUNAWAY_DISPLACEMENT_M = 50.0
"""|coordinate| above which a state counts as blown up [m]: a 200 m span cannot move 50 m at mid-span."""


def check_positive(name: str, value: Any, *, unit: str = "", error: type[Exception] = ValueError) -> float:
    """Return ``value`` as a float, or raise ``error`` unless it is a finite number > 0.

    Parameters
    ----------
    name : str
        How the input is named in the message (a setting, or a flag such as ``--t-end``).
    value : object
        The input.
    unit : str
        Unit shown in the message, e.g. ``"s"``.
    error : type
        Exception raised (the caller's own: MethodError, SceneError, ArgumentError...).
    """
    suffix = f" [{unit}]" if unit else ""
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):   # OverflowError: an int beyond 1e308
        raise error(f"{name} = {short_repr(value)}: must be a finite number > 0{suffix}") from None
    if isinstance(value, bool) or not (math.isfinite(number) and number > 0.0):
        raise error(f"{name} = {short_repr(value)}: must be a finite number > 0{suffix}")
    return number


def short_repr(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters; an integer too long to print
    (Python refuses over 4300 digits) is named by its number of digits."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def check_choice(name: str, value: Any, choices: Sequence[str], *,
                 error: type[Exception] = ValueError) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ``error`` naming them."""
    if value not in choices:
        raise error(f"{name} = {value!r}: must be one of {', '.join(choices)}")
    return value


def runaway_reason(coordinates: np.ndarray, t: float | None = None, *,
                   limit: float = RUNAWAY_DISPLACEMENT_M) -> str | None:
    """Why a state (or a history of states) is blown up, or None if it looks physical.

    Parameters
    ----------
    coordinates : numpy.ndarray, shape (2n,) or (n_t, 2n)
        Displacements [m] of one state, or of a history (time-major).
    t : float, optional
        Time of a single state [s], named in the message.
    limit : float
        Largest plausible |coordinate| [m].
    """
    q = np.asarray(coordinates)
    finite = np.isfinite(q)
    if not np.all(finite):
        if q.ndim == 2:
            first = int(np.argmax(~np.all(finite, axis=1)))
            return f"non-finite state at sample {first}"
        return f"non-finite state at t = {t:.6g} s"
    peak = float(np.max(np.abs(q))) if q.size else 0.0
    if peak > limit:
        at = f" at t = {t:.6g} s" if t is not None else ""
        return f"runaway state{at}: |q| reached {peak:.3g} m (> {limit:g} m)"
    return None
