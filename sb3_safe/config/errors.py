"""Errors of the zoo glue, and how the ``train``/``enjoy`` commands report them (a line, not a traceback)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence


class ConfigError(ValueError):
    """A zoo config entry (YAML or ``-params``) with an unknown key or a value of the wrong type."""


#: exceptions that mean bad input to a zoo command (rl-zoo3 reports bad paths with assertions, e.g. "The logs/p3o
#: folder was not found"); they are printed as one line
USER_ERRORS: tuple[type[BaseException], ...] = (ImportError, FileNotFoundError, ValueError, AssertionError)


def run_reporting_errors(command: str, main: Callable[[Sequence[str]], int], argv: Sequence[str]) -> int:
    """``main(argv)``, with bad input reported as ``sb3-safe <command>: error: ...`` on stderr (exit code 1)."""
    try:
        return int(main(argv))
    except USER_ERRORS as error:
        print(f"sb3-safe {command}: error: {error}", file=sys.stderr)
        return 1
