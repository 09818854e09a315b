"""Deprecated alias of :mod:`sb3_safe.benchmarking.suite` (renamed in 0.2.0, ``docs/changelog.rst``); goes in 0.3.0."""

from sb3_safe.common.deprecation import alias_module

alias_module(__name__, "sb3_safe.benchmarking.suite")
