"""Cost tasks on gymnasium-robotics (docs/tasks/robotics.rst): SafePointMaze / SafeAntMaze with hazard discs on
the maze floor, SafeFetchReach / SafeFetchPush with a forbidden box.

The ids are registered with the others on ``import sb3_safe`` whether or not gymnasium-robotics is installed;
this package imports nothing heavy, and the env modules (``maze``, ``fetch``) raise
:func:`missing_extra_error` when ``gym.make`` imports them without the extra.
"""

from __future__ import annotations

from gymnasium.error import DependencyNotInstalled
from packaging.specifiers import SpecifierSet

#: the gymnasium-robotics versions the subclasses are written against (the ``robotics`` extra's pin)
SUPPORTED_VERSIONS = ">=1.4.2,<1.5"


def missing_extra_error(reason: str = "gymnasium-robotics is not installed") -> DependencyNotInstalled:
    """The error the robotics ids raise when their dependency is missing or of an unsupported version."""
    return DependencyNotInstalled(
        f"The sb3-safe robotics tasks (SafePointMaze_*, SafeAntMaze_*, SafeFetchReach*, SafeFetchPush*) need "
        f"gymnasium-robotics{SUPPORTED_VERSIONS}, but {reason}. Install the extra: pip install 'sb3-safe[robotics]' "
        f"(from a checkout: pip install -e '.[robotics]')."
    )


def check_gymnasium_robotics_version(version: str) -> None:
    """Raise :func:`missing_extra_error` unless ``version`` is in :data:`SUPPORTED_VERSIONS`.

    :param version: ``gymnasium_robotics.__version__``.
    """
    if version not in SpecifierSet(SUPPORTED_VERSIONS):
        raise missing_extra_error(f"gymnasium-robotics {version} is installed")
