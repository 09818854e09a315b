"""What importing ``sb3_safe`` does besides exporting names: register the task ids, make them visible to SB3's
``SubprocVecEnv`` workers, and read the version.

Gymnasium 1.x has no plugin mechanism, so the ids exist in a process once ``sb3_safe`` is imported there.
``SubprocVecEnv`` starts its workers with the forkserver method by default; the server process does not inherit
this interpreter's imports, so the public ``multiprocessing.set_forkserver_preload`` asks it to import
``sb3_safe``. That list is process-wide: importing ``sb3_safe`` *adds* ``"__main__"`` and ``"sb3_safe"`` to it
and keeps any module a program put there before (:func:`add_forkserver_preload`; a program that sets its own
list *after* importing ``sb3_safe`` should include ``"sb3_safe"``). Set the environment variable
``SB3_SAFE_FORKSERVER_PRELOAD=0`` to leave the list alone. With ``start_method="spawn"``, or wherever ``sb3_safe``
is not imported, write the ids with gymnasium's module prefix, ``"sb3_safe:SafeToySpeed-v0"``
(``docs/guide/quickstart.rst``, "Subprocess envs and the forkserver preload").
"""

import multiprocessing
import multiprocessing.forkserver
import os

from sb3_safe.tasks.registration import register_tasks
from sb3_safe.version import __version__

#: the environment variable that turns the preload off (``0``, ``false``, ``no``, ``off``)
PRELOAD_VARIABLE = "SB3_SAFE_FORKSERVER_PRELOAD"
#: the modules the forkserver imports so that its workers know the task ids
PRELOAD_MODULES = ("__main__", "sb3_safe")


def current_forkserver_preload() -> list[str]:
    """The modules the forkserver will import now (``multiprocessing`` has a setter but no getter: this reads
    the setter's target, the default forkserver's list; empty if a Python version stores it elsewhere)."""
    server = getattr(multiprocessing.forkserver, "_forkserver", None)
    return list(getattr(server, "_preload_modules", None) or [])


def add_forkserver_preload() -> list[str]:
    """Add :data:`PRELOAD_MODULES` to the forkserver preload, keeping what is there; a no-op when
    ``SB3_SAFE_FORKSERVER_PRELOAD`` is ``0``/``false``/``no``/``off``. Returns the list now in force."""
    if os.environ.get(PRELOAD_VARIABLE, "1").strip().lower() in {"0", "false", "no", "off"}:
        return current_forkserver_preload()
    current = current_forkserver_preload()
    preload = current + [name for name in PRELOAD_MODULES if name not in current]
    multiprocessing.set_forkserver_preload(preload)
    return preload


register_tasks()
add_forkserver_preload()

__all__ = ["__version__", "add_forkserver_preload", "register_tasks"]
