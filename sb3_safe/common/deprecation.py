"""Deprecated import paths: an old module path or a moved name keeps working for one release, with a
``DeprecationWarning`` that names its new home (``docs/changelog.rst`` lists every old -> new).

The aliases import their target with :func:`importlib.import_module` when they are used, so an old path adds no
import edge between the package's folders.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Callable
from types import FrameType
from typing import Any

#: the release whose renames the aliases cover, and the release that removes them
RENAMED_IN = "0.2.0"
REMOVED_IN = "0.3.0"


def _is_import_machinery(frame: FrameType) -> bool:
    """A frame of importlib's bootstrap, which ``warnings.warn`` does not count in ``stacklevel``."""
    filename = frame.f_code.co_filename
    return "importlib" in filename and "_bootstrap" in filename


def _stacklevel(skip: set[str]) -> int:
    """The ``stacklevel`` (of :func:`warn_moved`'s ``warnings.warn``) of the first frame outside the import machinery
    and the alias modules in ``skip``, so that the warning points at the user's line (Python's default filters show
    a ``DeprecationWarning`` there). Like ``warnings.warn``, it does not count importlib's frames."""
    level = 2
    frame: FrameType | None = sys._getframe(2)
    while frame is not None and (_is_import_machinery(frame) or frame.f_globals.get("__name__") in skip):
        if not _is_import_machinery(frame):
            level += 1
        frame = frame.f_back
    return level


def warn_moved(old: str, new: str, skip: set[str] | None = None) -> None:
    """Emit the ``DeprecationWarning`` of a renamed path: ``old`` is now ``new``."""
    message = f"{old} is deprecated since sb3-safe {RENAMED_IN}: use {new} (the old path goes in {REMOVED_IN})"
    warnings.warn(message, DeprecationWarning, stacklevel=_stacklevel({__name__, *(skip or set())}))


def alias_module(old: str, new: str) -> None:
    """Make the module being imported as ``old`` the module ``new`` (one module object: its classes, functions and
    private names are the new module's), with a ``DeprecationWarning``. Call it from the old module's body."""
    warn_moved(old, new, {old})
    sys.modules[old] = importlib.import_module(new)


def moved_names(module: str, moved: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` (PEP 562) for names that left ``module``: ``moved`` maps a name to the module that
    holds it now; the name is looked up there, with a ``DeprecationWarning``."""

    def __getattr__(name: str) -> Any:
        if name not in moved:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warn_moved(f"{module}.{name}", f"{moved[name]}.{name}", {module})
        return getattr(importlib.import_module(moved[name]), name)

    return __getattr__
