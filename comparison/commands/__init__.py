"""The CLI's commands, one module each with ``register(subparsers)``."""

from comparison.commands import compare, explain, reproduce, simulate

COMMANDS = (simulate, explain, compare, reproduce)
