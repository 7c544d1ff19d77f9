"""Which kernels a span run uses: the compiled ones where numba is installed.

Found without importing numba (0.5 s) or any solver, so that the store can key a record by it
(:func:`comparison.store.code_version`) and a lumped run pays nothing for it.
"""

from __future__ import annotations

import importlib.util

KERNELS = ("compiled", "numpy")
COMPILED_AVAILABLE = importlib.util.find_spec("numba") is not None
"""Whether the compiled span kernels (:mod:`reference.span_kernel` and
:mod:`reference.span_radau`, numba: the ``fast`` extra) can run here."""
DEFAULT_KERNEL = "compiled" if COMPILED_AVAILABLE else "numpy"
"""The kernels a span run uses unless told: compiled where numba is installed (the right-hand
side, Jacobian entries, banded solve and Radau's Newton iteration; quad 30 mm, N = 20, 20 s:
0.38 of the numpy run's CPU, 0.37 with modal damping; docs/performance.md), else the pure-numpy
:func:`reference.span_ode.rhs` and :mod:`reference.span_banded` under scipy's own Radau, which
give the same numbers to within the integration tolerance."""
