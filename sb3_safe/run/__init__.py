"""Deprecated alias of :mod:`sb3_safe.main_job` (renamed in 0.2.0, ``docs/changelog.rst``); goes in 0.3.0.

Its submodules are aliases too: ``sb3_safe.run.X`` is ``sb3_safe.main_job.X``.
"""

import importlib

from sb3_safe.common.deprecation import warn_moved

warn_moved(__name__, "sb3_safe.main_job", {__name__})


def __getattr__(name: str) -> object:
    return getattr(importlib.import_module("sb3_safe.main_job"), name)
