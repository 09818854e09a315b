"""PyBullet client bookkeeping for the Circle tasks.

PyBullet is an optional extra (``pip install -e ".[bullet]"`` in the clone). This module imports it lazily,
hands out one ``p.DIRECT`` physics client per environment and keeps a process-wide record of the
clients it opened, so tests (and users) can check that closing environments really disconnects
them. We use raw client ids with ``physicsClientId=...`` instead of
``pybullet_utils.bullet_client.BulletClient``: the latter builds a ``functools.partial`` on every
attribute access, which is measurable overhead in ``env.step``.
"""

from __future__ import annotations

import os
import sys
import threading
from types import ModuleType

BULLET_INSTALL_HINT = 'pip install -e ".[bullet]" in the sb3-safe clone'

# PyBullet's compile-time limit on simultaneously connected clients (MAX_PHYSICS_CLIENTS in pybullet.c).
MAX_PHYSICS_CLIENTS = 1024

_lock = threading.Lock()
_open_clients: set[int] = set()


def _import_quietly() -> ModuleType:
    """``import pybullet`` without the "pybullet build time: ..." line its C module writes to stderr on import (once
    per process: ``sb3-safe run`` would print it for itself and for every worker)."""
    if sys.modules.get("pybullet") is not None:  # imported already (None: blocked, the import below raises)
        return sys.modules["pybullet"]
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2 to silence: import as it is
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


def import_pybullet() -> ModuleType:
    """Return the ``pybullet`` module, or raise an ImportError that says how to install it."""
    try:
        pybullet = _import_quietly()
    except ImportError as exc:  # pragma: no cover - exercised in a subprocess test
        raise ImportError(
            f"The Circle tasks (SafeBallCircle-*, SafeCarCircle-*) need PyBullet, which is not installed. "
            f"Install it with `{BULLET_INSTALL_HINT}` (or `pip install pybullet`)."
        ) from exc
    return pybullet


def import_pybullet_data_path() -> str:
    """Directory of the ``pybullet_data`` assets shipped with the PyBullet wheel (racecar, sphere2, ...)."""
    import_pybullet()
    import pybullet_data

    return pybullet_data.getDataPath()


def connect_direct() -> int:
    """Open a new headless (``p.DIRECT``) physics client and record it; returns its client id."""
    p = import_pybullet()
    client_id = p.connect(p.DIRECT)
    if client_id < 0:
        raise RuntimeError(
            f"PyBullet could not open a DIRECT physics client (got id {client_id}); "
            f"{len(_open_clients)} clients are open in this process — close unused environments."
        )
    with _lock:
        _open_clients.add(client_id)
    return client_id


def disconnect(client_id: int) -> None:
    """Disconnect a client opened by :func:`connect_direct`; unknown or already closed ids are ignored."""
    with _lock:
        if client_id not in _open_clients:
            return
        _open_clients.discard(client_id)
    p = import_pybullet()
    if p.getConnectionInfo(physicsClientId=client_id)["isConnected"]:
        p.disconnect(physicsClientId=client_id)


def open_client_ids() -> frozenset[int]:
    """Client ids opened by sb3-safe in this process and not yet closed (our own record)."""
    with _lock:
        return frozenset(_open_clients)


def connected_client_ids() -> frozenset[int]:
    """Client ids that PyBullet itself reports as connected in this process (independent of our record)."""
    p = import_pybullet()
    return frozenset(i for i in range(MAX_PHYSICS_CLIENTS) if p.getConnectionInfo(physicsClientId=i)["isConnected"])
