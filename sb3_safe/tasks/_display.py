"""Display and OpenGL checks shared by the MuJoCo tasks (navigation, Run).

MuJoCo's interactive viewers end the whole Python process when GLFW cannot open a window (MuJoCo's
passive viewer: "could not initialize GLFW"; Gymnasium's viewer: a failed assertion in GLFW), so
:func:`check_human_display` checks for a display first and raises a RuntimeError that says what to
do. :func:`opengl_hint` explains a failed off-screen context (``MUJOCO_GL``).
"""

from __future__ import annotations

import os
import sys
import warnings

HEADLESS_HINT = (
    "On a machine without a display, render off-screen: render_mode='rgb_array' with the environment "
    "variable MUJOCO_GL=egl (GPU) or MUJOCO_GL=osmesa (software, needs libOSMesa), set before Python starts."
)


def check_human_display() -> None:
    """Raise a RuntimeError if MuJoCo's viewer could not open a window (instead of letting it end the process)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError(
            "render_mode='human' opens MuJoCo's interactive viewer, which needs a display, but neither DISPLAY "
            "nor WAYLAND_DISPLAY is set (a headless machine, a container or an SSH session without X forwarding). "
            f"{HEADLESS_HINT} Or provide a display (ssh -X, or a virtual one: xvfb-run -a python ...)."
        )
    try:
        import glfw  # MuJoCo's viewer opens its window through this package's GLFW library
    except ImportError as exc:  # pragma: no cover - glfw is a dependency of mujoco
        raise RuntimeError(f"render_mode='human' needs the glfw package ({exc}). {HEADLESS_HINT}") from exc
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = glfw.init()  # returns False (and warns why) where MuJoCo's viewer would abort the process
    if not ok:
        reason = "; ".join(str(w.message) for w in caught) or "glfw.init() failed"
        raise RuntimeError(f"render_mode='human': GLFW cannot open a window on this display ({reason}). {HEADLESS_HINT}")


def opengl_hint() -> str:
    """What to do when MuJoCo cannot create an OpenGL context for off-screen rendering."""
    backend = os.environ.get("MUJOCO_GL")
    if backend:
        return (
            f"MUJOCO_GL={backend} is set but did not work; try the other off-screen backend (MUJOCO_GL=egl needs a "
            "GPU driver with EGL, MUJOCO_GL=osmesa needs libOSMesa, e.g. apt install libosmesa6)."
        )
    return (
        "MUJOCO_GL is not set, so MuJoCo tried a windowed (GLFW) context, which needs a display. Without one, "
        "set MUJOCO_GL=egl (GPU) or MUJOCO_GL=osmesa (software, needs libOSMesa) before Python starts."
    )
