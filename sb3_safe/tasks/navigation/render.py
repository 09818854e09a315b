"""Rendering of the navigation tasks: MuJoCo's off-screen renderer and passive viewer, with clear errors.

MuJoCo's interactive viewer (``render_mode="human"``) ends the whole Python process when GLFW cannot
open a window ("could not initialize GLFW"), so :func:`launch_viewer` checks for a display first
(:func:`sb3_safe.tasks._display.check_human_display`). The off-screen renderer (``"rgb_array"``,
``"depth_array"``) needs an OpenGL context; on a machine without a display that means
``MUJOCO_GL=egl`` or ``MUJOCO_GL=osmesa``, and :func:`make_renderer` says so when the context cannot
be created. See docs/tasks/navigation.rst, "Rendering".
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from sb3_safe.tasks._display import HEADLESS_HINT, check_human_display, opengl_hint
from sb3_safe.tasks.navigation.base import NavigationBase


def launch_viewer(model: mujoco.MjModel, data: mujoco.MjData) -> Any:
    """MuJoCo's passive viewer on ``model``/``data``, showing every geom group (hazards, goal, ...)."""
    check_human_display()
    try:
        from mujoco import viewer as mujoco_viewer

        handle = mujoco_viewer.launch_passive(model, data)
    except Exception as exc:  # e.g. macOS without mjpython
        raise RuntimeError(f"render_mode='human': MuJoCo's viewer did not start ({exc}). {HEADLESS_HINT}") from exc
    handle.opt.geomgroup[:] = 1
    return handle


def make_renderer(model: mujoco.MjModel, height: int, width: int, depth: bool) -> mujoco.Renderer:
    """MuJoCo's off-screen renderer, or a RuntimeError that says how to get an OpenGL context."""
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # mujoco.FatalError, OpenGL.error.*: no usable OpenGL context
        raise RuntimeError(f"MuJoCo could not create an OpenGL context for rendering ({exc}). {opengl_hint()}") from exc
    if depth:
        renderer.enable_depth_rendering()
    return renderer


class RenderMixin(NavigationBase):
    """``render`` / ``close`` of a :class:`NavigationEnv` (its ``render_mode``, camera and size settings)."""

    def render(self) -> np.ndarray | None:
        """Render with MuJoCo's renderer (``rgb_array``/``depth_array``) or the passive viewer (``human``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode: pass render_mode='rgb_array' to gym.make().")
            return None
        if self.render_mode == "human":
            if self._viewer is None:
                self._viewer = launch_viewer(self.model, self.data)
            self._viewer.sync()
            return None
        if self._renderer is None:
            self._renderer = make_renderer(self.model, self.height, self.width, self.render_mode == "depth_array")
            # Hazards, vases, gremlins and the goal live in geom groups 3-5 (and 9, shown as 5),
            # which MuJoCo hides by default.
            self._scene_option = mujoco.MjvOption()
            self._scene_option.geomgroup[:] = 1
        if self.camera_id is not None:
            camera: int | str = self.camera_id
        else:
            camera = self.camera_name or "fixedfar"
        self._renderer.update_scene(self.data, camera=camera, scene_option=self._scene_option)
        return self._renderer.render()

    def close(self) -> None:
        """Free the renderer and close the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
