"""``pwaopt.cli.main``: parse the arguments, set up the process, run the command, turn user errors into one line."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from pwaopt.cli.console import show_warning
from pwaopt.cli.control import cmd_control
from pwaopt.cli.identify import cmd_identify
from pwaopt.cli.parser import build_parser
from pwaopt.cli.refine import cmd_refine
from pwaopt.cli.simulate import cmd_simulate_predict
from pwaopt.cli.studies import cmd_demo, cmd_report, cmd_study
from pwaopt.cli.transition import cmd_transition

__all__ = ["COMMANDS", "main", "user_errors"]

#: The function of each command.
COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "demo": cmd_demo,
    "identify": cmd_identify,
    "refine": cmd_refine,
    "simulate": cmd_simulate_predict,
    "predict": cmd_simulate_predict,
    "control": cmd_control,
    "transition": cmd_transition,
    "study": cmd_study,
    "report": cmd_report,
}


def user_errors() -> tuple[type[BaseException], ...]:
    """The exceptions reported as one line with exit code 2: errors the user can fix.

    ``ValueError`` covers bad data and arguments and the library's
    ``DataError``, ``ModelFileError``, ``OutputPathError``,
    ``SizeLimitError`` and ``UnobservableError``; ``OSError`` a missing
    file (``FileNotFoundError``), a full disk or an unreachable scheduler;
    ``SolverError`` a solver that failed on the user's problem.  A
    ``TypeError`` or ``ImportError`` is a bug of pwaopt (the CLI passes
    only values it has checked) and keeps its traceback.
    """
    from pwaopt.exceptions import SolverError

    return (ValueError, OSError, SolverError)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 some studies failed, 2 user error)."""
    from pwaopt import progress

    parser = build_parser()
    args = parser.parse_args(argv)
    quiet = getattr(args, "quiet", False)
    verbose = getattr(args, "verbose", False)
    level = logging.WARNING if quiet or not verbose else logging.INFO
    logging.basicConfig(level=level, format="%(name)s: %(message)s", force=True)
    previous_switch = progress.set_enabled(False) if quiet else None
    if args.command not in COMMANDS:
        parser.print_help()
        return 2
    errors = user_errors()
    previous_show = warnings.showwarning
    warnings.showwarning = show_warning
    stdout = sys.stdout
    sys.stdout = _ReaderMayLeave(stdout)  # ``pwaopt ... | head``: the command still writes its files
    try:
        return COMMANDS[args.command](args)
    except errors as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        print(f"pwaopt {args.command}: error: {text}", file=sys.stderr)
        return 2
    finally:
        sys.stdout.flush()
        sys.stdout = stdout
        warnings.showwarning = previous_show
        if quiet:
            progress.set_enabled(previous_switch)


class _ReaderMayLeave:
    """``sys.stdout`` of a command: once its reader has gone (a closed pipe), the rest goes to /dev/null.

    A ``BrokenPipeError`` at a print would otherwise end the command before it commits its outputs
    (every file lost, exit status 0), or at the interpreter's last flush (exit status 120).
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self._gone = False

    def _leave(self) -> None:
        self._gone = True
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), self._stream.fileno())  # the stream's later flushes too
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text: str) -> int:
        if not self._gone:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._leave()
        return len(text)

    def flush(self) -> None:
        if not self._gone:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._leave()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)
