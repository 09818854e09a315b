"""What importing ``sb3_safe`` does besides exporting names: register the task ids, make them visible to SB3's
``SubprocVecEnv`` workers, and read the version.

Gymnasium 1.x has no plugin mechanism, so the ids exist in a process once ``sb3_safe`` is imported there.
``SubprocVecEnv`` starts its workers with the forkserver method by default; the server process does not inherit
this interpreter's imports, so the public ``multiprocessing.set_forkserver_preload`` asks it to import
``sb3_safe`` (besides ``__main__``, the default). A program that sets its own preload list should include
``"sb3_safe"``; with ``start_method="spawn"``, or wherever ``sb3_safe`` is not imported, write the ids with
gymnasium's module prefix, ``"sb3_safe:SafeToySpeed-v0"`` (``docs/guide/quickstart.rst``).
"""

import multiprocessing
import os

from sb3_safe.tasks.registration import register_tasks

register_tasks()
multiprocessing.set_forkserver_preload(["__main__", "sb3_safe"])

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as _file_handler:
    __version__ = _file_handler.read().strip()
