"""scipy's Radau on the span ODE with its Newton iteration compiled (docs/model.md §13).

With the right-hand side and the banded solve compiled (:mod:`reference.span_kernel`), most of
what a span run costs is scipy's Radau itself: its simplified Newton iteration
(``solve_collocation_system``) makes a dozen small numpy operations per iteration around three
right-hand sides and two solves, each a Python call. :class:`CompiledRadau` runs that iteration
as one compiled call (:func:`reference.span_kernel._collocation`, the same operations in the
same order) and leaves the rest of the step (the error estimate, the step-size and Jacobian
decisions) to scipy's code; its dense output is scipy's with less overhead
(:class:`LeanDenseOutput`), and its Jacobian entries are compiled too.

scipy's ``Radau._step_impl`` calls the iteration as a module function, so
:meth:`CompiledRadau._step_impl` is that method (scipy 1.17.1, ``scipy/integrate/_ivp/radau.py``,
BSD-3-Clause, Copyright (c) 2001-2002 Enthought, Inc. and 2003- SciPy Developers) with the one
call made through :meth:`CompiledRadau.collocation`. ``tests/test_span_radau.py`` checks that
the copy steps exactly as scipy's (bit for bit, the iteration in Python) and that the compiled
iteration returns scipy's answer to round-off.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate._ivp.common import norm
from scipy.integrate._ivp.radau import (C, E, MAX_FACTOR, MIN_FACTOR, MU_COMPLEX, MU_REAL,
                                        NEWTON_MAXITER, TI_COMPLEX, TI_REAL, TI, T, P,
                                        RadauDenseOutput, predict_factor)

from reference.span_banded import BandedRadau
from reference.span_kernel import (_collocation, banded_solve, jacobian_entries, rhs_arguments,
                                   solve_arguments)


class CompiledRadau(BandedRadau):
    """:class:`reference.span_banded.BandedRadau` with the compiled Jacobian entries, solve
    and Newton iteration.

    Parameters
    ----------
    fun, t0, y0, t_bound
        As :class:`scipy.integrate.Radau`; ``fun`` the span right-hand side of ``equations``
        (:func:`reference.span_kernel.span_rhs`: the iteration evaluates the same one compiled).
    equations : SpanEquations
        The system of this phase.
    **options
        rtol, atol, max_step, first_step as for Radau.
    """

    def __init__(self, fun, t0, y0, t_bound, *, equations, **options) -> None:
        super().__init__(fun, t0, y0, t_bound, equations=equations, banded_solve=banded_solve,
                         jacobian_entries=jacobian_entries(equations), **options)
        self._rhs_arguments = rhs_arguments(equations)

    def collocation(self, t, y, h, Z0, scale, LU_real, LU_complex):
        """scipy's ``solve_collocation_system(self.fun, t, y, h, Z0, scale, self.newton_tol,
        LU_real, LU_complex, self.solve_lu)``, compiled; counts its right-hand sides in nfev.

        Returns
        -------
        tuple
            (converged, iterations, Z (3, n), rate or None).
        """
        # Z0 is F-ordered after a step (scipy's ``sol(...).T - y``) and C-ordered before the
        # first, and a phase's first y is a row of the history before it: one layout each, so
        # numba compiles the iteration once (7.5 s), not once per layout.
        converged, iterations, Z, rate, evaluations = _collocation(
            np.ascontiguousarray(y), h, np.ascontiguousarray(Z0), scale, self.newton_tol,
            T, TI, TI_REAL, TI_COMPLEX, MU_REAL, MU_COMPLEX, NEWTON_MAXITER,
            self._rhs_arguments, solve_arguments(LU_real), solve_arguments(LU_complex))
        self.nfev += evaluations
        return converged, iterations, Z, None if np.isnan(rate) else rate

    def _compute_dense_output(self):
        """scipy's, as :class:`LeanDenseOutput` (the same interpolant)."""
        return LeanDenseOutput(self.t_old, self.t, self.y_old, np.dot(self.Z.T, P))

    # scipy's Radau._step_impl, unchanged but for the one call marked below (module doc).
    def _step_impl(self):
        t = self.t
        y = self.y
        f = self.f

        max_step = self.max_step
        atol = self.atol
        rtol = self.rtol

        min_step = 10 * np.abs(np.nextafter(t, self.direction * np.inf) - t)
        if self.h_abs > max_step:
            h_abs = max_step
            h_abs_old = None
            error_norm_old = None
        elif self.h_abs < min_step:
            h_abs = min_step
            h_abs_old = None
            error_norm_old = None
        else:
            h_abs = self.h_abs
            h_abs_old = self.h_abs_old
            error_norm_old = self.error_norm_old

        J = self.J
        LU_real = self.LU_real
        LU_complex = self.LU_complex

        current_jac = self.current_jac
        jac = self.jac

        rejected = False
        step_accepted = False
        message = None
        while not step_accepted:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP

            h = h_abs * self.direction
            t_new = t + h

            if self.direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound

            h = t_new - t
            h_abs = np.abs(h)

            if self.sol is None:
                Z0 = np.zeros((3, y.shape[0]))
            else:
                Z0 = self.sol(t + h * C).T - y

            scale = atol + np.abs(y) * rtol

            converged = False
            while not converged:
                if LU_real is None or LU_complex is None:
                    LU_real = self.lu(MU_REAL / h * self.I - J)
                    LU_complex = self.lu(MU_COMPLEX / h * self.I - J)

                # The one change: the iteration through self.collocation.
                converged, n_iter, Z, rate = self.collocation(t, y, h, Z0, scale, LU_real,
                                                              LU_complex)

                if not converged:
                    if current_jac:
                        break

                    J = self.jac(t, y, f)
                    current_jac = True
                    LU_real = None
                    LU_complex = None

            if not converged:
                h_abs *= 0.5
                LU_real = None
                LU_complex = None
                continue

            y_new = y + Z[-1]
            ZE = Z.T.dot(E) / h
            error = self.solve_lu(LU_real, f + ZE)
            scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
            error_norm = norm(error / scale)
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)

            if rejected and error_norm > 1:
                error = self.solve_lu(LU_real, self.fun(t, y + error) + ZE)
                error_norm = norm(error / scale)

            if error_norm > 1:
                factor = predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
                h_abs *= max(MIN_FACTOR, safety * factor)

                LU_real = None
                LU_complex = None
                rejected = True
            else:
                step_accepted = True

        recompute_jac = jac is not None and n_iter > 2 and rate > 1e-3

        factor = predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
        factor = min(MAX_FACTOR, safety * factor)

        if not recompute_jac and factor < 1.2:
            factor = 1
        else:
            LU_real = None
            LU_complex = None

        f_new = self.fun(t_new, y_new)
        if recompute_jac:
            J = jac(t_new, y_new, f_new)
            current_jac = True
        elif jac is not None:
            current_jac = False

        self.h_abs_old = self.h_abs
        self.error_norm_old = error_norm

        self.h_abs = h_abs * factor

        self.y_old = y

        self.t = t_new
        self.y = y_new
        self.f = f_new

        self.Z = Z

        self.LU_real = LU_real
        self.LU_complex = LU_complex
        self.current_jac = current_jac
        self.J = J

        self.t_old = t
        self.sol = self._compute_dense_output()

        return step_accepted, message


class LeanDenseOutput(RadauDenseOutput):
    """scipy's ``RadauDenseOutput`` with the powers of x made by multiplication.

    A run calls its interpolants twice a step (the next step's first guess, the output samples),
    and scipy's builds the powers x, x^2, x^3 with ``np.tile`` and ``np.cumprod``: 46 µs a call
    of which the arithmetic is a small part. Multiplying in the same order gives the same
    numbers bit for bit (``tests/test_span_radau.py``).
    """

    def _call_impl(self, t):
        x = (t - self.t_old) / self.h
        p = np.empty((self.order + 1,) + x.shape)
        p[0] = x
        for k in range(1, self.order + 1):
            p[k] = p[k - 1] * x  # as cumprod: ((x x) x)
        # Here we don't multiply by h, not a mistake (scipy's comment: Q holds it).
        y = np.dot(self.Q, p)
        if y.ndim == 2:
            y += self.y_old[:, None]
        else:
            y += self.y_old
        return y
