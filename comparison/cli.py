"""Command line: ``spacer-xcheck <command> ...`` (also ``python -m comparison``).

Exit codes: 0 success, 1 the engines disagree (compare/reproduce), 2 bad input
(one line on stderr naming the input, the value and the rule), 3 solver failure;
141 (quietly) when the reader of stdout goes away, as in ``... | head``.
No numerics live here: each command module parses, calls the library, prints.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings

from comparison import __version__
from comparison import commands
from comparison.errors import EXIT_BAD_INPUT, BAD_INPUT_ERRORS


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit code 2."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse hook
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every command registered, or only the command ``only``.

    One command's parser imports one command's module: the others' imports (studies, plots,
    the cluster) are not paid for by a run that does not use them.
    """
    parser = _Parser(prog="spacer-xcheck", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"spacer-xcheck {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in [only] if only else commands.COMMANDS:
        commands.load(name).register(sub)
    return parser


def _command_named(argv: list[str]) -> str | None:
    # The top-level options (--help, --version) take no value, so the first word that is not
    # an option is the command; anything else (none, a typo) gets the full parser and its
    # list of commands.
    word = next((a for a in argv if not a.startswith("-")), None)
    return word if word in commands.COMMANDS else None


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    # A library warning (an ignored option, say) is one line for a person, not a source excerpt.
    (file or sys.stderr).write(f"spacer-xcheck: warning: {message}\n")


def _tolerant_console() -> None:
    # A console that cannot encode a character (LANG=C, PYTHONIOENCODING=latin-1 or ascii)
    # gets an escape (\xa7) instead of a UnicodeEncodeError traceback mid-output.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")


def _first_interrupt(signum, frame):
    # The first Ctrl-C stops the command (KeyboardInterrupt, its cleanup runs); from then on
    # SIGINT has its default action, so a second one ends the process whatever the cleanup is
    # waiting for (a pool's shutdown, the interpreter's exit hooks joining its threads).
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    raise KeyboardInterrupt


def _arm_interrupts():
    """Install :func:`_first_interrupt` for SIGINT; the handler it replaced (None where signals
    cannot be set: not the main thread, or SIGINT ignored by the caller)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    previous = signal.getsignal(signal.SIGINT)
    if previous is not signal.default_int_handler:
        return None   # ignored (nohup, a background job) or a caller's own handler: kept
    signal.signal(signal.SIGINT, _first_interrupt)
    return previous


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (also used by the console script).

    Without ``argv`` this is the process's own command line: after a Ctrl-C, SIGINT keeps its
    default action through the interpreter's exit.  With ``argv`` (an in-process caller) the
    caller's SIGINT handler is back when main returns.
    """
    warnings.showwarning = _one_line_warning
    _tolerant_console()
    own_process = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_named(argv))
    args = parser.parse_args(argv)
    previous = _arm_interrupts()
    try:
        return _run(args)
    finally:
        interrupted = signal.getsignal(signal.SIGINT) is not _first_interrupt
        if previous is not None and not (interrupted and own_process):
            signal.signal(signal.SIGINT, previous)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args) or 0)
    except BAD_INPUT_ERRORS as exc:
        sys.stderr.write(f"spacer-xcheck {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader went away (``... | head``): stop quietly, as shell tools do (128 + SIGPIPE),
        # and keep Python from complaining again when it flushes stdout at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:  # an output or store path that cannot be created or written
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"spacer-xcheck {args.command}: error: {where}{exc.strerror or exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        # A second Ctrl-C ends the process at once, whatever is still being cleaned up
        # (already so since the first one, where main armed _first_interrupt).
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        sys.stderr.write("spacer-xcheck: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
