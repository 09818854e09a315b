"""Small helpers for command lines: argparse value types, flag look-ups in raw argv lists, ``KEY:VALUE`` items.

A leaf module (it imports nothing of sb3_safe at import time), shared by ``sb3_safe.cli``, the zoo wrappers and
the subcommands.
"""

from __future__ import annotations

import argparse
import ast
import json
from collections.abc import Sequence
from typing import Any

from sb3_safe.common.resume import parse_period


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def checkpoint_period(text: str) -> str:
    """argparse type: a resume-checkpoint period (``10min``, ``600s``, ``1h``, ``50000`` env steps, ``off``),
    checked and kept as the text (run dicts are JSON)."""

    try:
        parse_period(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


#: the help of ``--checkpoint-every`` (sweep, benchmark; train has its own copy of the flag)
CHECKPOINT_EVERY_HELP = (
    "write a resume checkpoint of every run every PERIOD of training: 10min (default), 600s, 1h, or a number of env "
    "steps (50000); off for none. A killed or interrupted run continues from its newest checkpoint when the same "
    "command runs again"
)


def json_dict(text: str) -> dict:
    """argparse type: a JSON object."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not valid JSON: {error}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object, e.g. '{\"render_mode\": null}'")
    return value


def flag_value(argv: Sequence[str], *names: str) -> str | None:
    """The value of the last ``--name VALUE`` or ``--name=VALUE`` in ``argv``."""
    value = None
    for index, arg in enumerate(argv):
        for name in names:
            if arg == name and index + 1 < len(argv):
                value = argv[index + 1]
            elif arg.startswith(name + "="):
                value = arg.split("=", 1)[1]
    return value


def has_flag(argv: Sequence[str], *names: str) -> bool:
    """Whether any of ``names`` is given (as ``--name value`` or ``--name=value``)."""
    return any(arg in names or arg.split("=", 1)[0] in names for arg in argv)


def parse_key_values(items: Sequence[str], flag: str = "-params") -> dict[str, Any]:
    """``["cost_limit:10", "policy_kwargs:dict(net_arch=[32])"]`` as a dict of hyperparameters.

    Each value is read as a Python literal (``10`` an int, ``0.001`` a float, ``True``, ``None``, ``'text'``,
    lists and dicts); anything else stays a string, as a YAML config would hold it (``lin_3e-4``,
    ``dict(net_arch=[32])``), and is checked like a config entry afterwards.

    :raises ValueError: for an item without ``KEY:``
    """
    params: dict[str, Any] = {}
    for item in items:
        key, colon, value = item.partition(":")
        if not colon or not key:
            raise ValueError(f"{flag} {item!r}: expected KEY:VALUE items, e.g. {flag} cost_limit:10.0 n_epochs:5.")
        try:
            params[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            params[key] = value
    return params
