"""The spacer model as an Exudyn multibody system (2-D mass points and connectors).

``build`` sets the model up (read :mod:`multibody.build` as a tutorial), ``solve`` integrates
it with any Exudyn dynamic solver and returns a :class:`reference.result.Trajectory`,
``static_equilibrium`` and ``eigenvalues`` use Exudyn's static solver and linearisation.
Only ``reference.scene``, ``reference.cable``, ``reference.lumping`` and ``reference.result``
are imported from the reference side: the forces are assembled here, independently.
"""

from multibody.build import UF_MODES, BuildError, Model, build
from multibody.solve import METHODS, MethodError, solve
from multibody.statics import (StaticSolveError, eigenvalues, linearized_system,
                               static_equilibrium, static_residual)

__all__ = ["UF_MODES", "BuildError", "Model", "build", "METHODS", "MethodError", "solve",
           "StaticSolveError", "eigenvalues", "linearized_system", "static_equilibrium",
           "static_residual"]
