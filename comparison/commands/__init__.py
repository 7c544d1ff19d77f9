"""The CLI's commands, one module each with ``register(subparsers)``."""

from comparison.commands import (adequacy, compare, explain, keys, readings, reproduce, shedding,
                                 simulate, stability, sweep, work_precision)

COMMANDS = (simulate, explain, compare, reproduce, work_precision, stability, sweep, readings,
            adequacy, shedding, keys)
