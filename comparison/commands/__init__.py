"""The CLI's commands, one module each with ``register(subparsers)``.

:data:`COMMANDS` maps each command's name to its module's name, in the order ``--help`` lists
them; :func:`load` imports a module only when its command is wanted, so that ``simulate``
does not pay for the studies', the plots' and the cluster's imports.
"""

from __future__ import annotations

import importlib
from types import ModuleType

COMMANDS = {"simulate": "simulate", "explain": "explain", "compare": "compare",
            "reproduce": "reproduce", "work-precision": "work_precision",
            "stability": "stability", "sweep": "sweep", "readings": "readings",
            "adequacy": "adequacy", "shedding": "shedding", "frame": "frame", "keys": "keys"}
"""Command name -> module name in this package."""


def load(name: str) -> ModuleType:
    """The module of command ``name`` (imported now if it was not yet)."""
    return importlib.import_module(f"{__name__}.{COMMANDS[name]}")
