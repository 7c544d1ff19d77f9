"""Exit codes and the exception types that count as bad input (exit 2)."""

from comparison.engines import EngineError
from reference.result import MethodError
from reference.scene import SceneError



class ArgumentError(ValueError):
    """A command-line flag with a value that breaks its rule."""


EXIT_OK = 0
EXIT_DISAGREE = 1
EXIT_BAD_INPUT = 2
EXIT_SOLVER_FAILURE = 3

BAD_INPUT_ERRORS = (SceneError, MethodError, EngineError, ArgumentError)
"""Raised before any solve; reported as one line, exit 2."""
