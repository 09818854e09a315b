"""Episode state of the navigation tasks: pickling / deep copies and scripted placement.

:class:`EpisodeStateMixin` is part of :class:`~sb3_safe.tasks.navigation.engine.NavigationEnv`: an env
pickles as its constructor arguments plus the episode state (random streams, layout, goal, MuJoCo
state) and is rebuilt from them; :meth:`~EpisodeStateMixin.set_robot_pose` and
:meth:`~EpisodeStateMixin.move_object` place the robot and static objects by hand for tests and
scripted scenarios.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from sb3_safe.tasks.navigation.world import apply_layout, yaw_quat
from sb3_safe.tasks.navigation.base import NavigationBase


class EpisodeStateMixin(NavigationBase):
    """Pickling and scripting helpers of a :class:`NavigationEnv` (see the module docstring)."""

    def __getstate__(self) -> dict[str, Any]:
        """Constructor arguments plus the episode state (the MuJoCo buffers are rebuilt on load)."""
        d = self.data
        state: dict[str, Any] = {"kwargs": self._init_kwargs, "needs_reset": self._needs_reset}
        if not self._needs_reset:
            assert self._rng is not None  # reset() drew it
            state.update(
                rng=self._rng.get_state(),
                np_random=self.np_random.bit_generator.state,
                seed_used=self.seed_used,
                layout=self.layout.copy(),
                reset_layout=self.reset_layout.copy(),
                yaws=self.yaws.copy(),
                goal_xy=self.model.body_pos[self.index.goal_body, :2].copy(),
                goal_button=self.goal_button,
                button_timer=self.button_timer,
                steps=self._steps,
                last_dist_goal=self._last_dist_goal,
                sim=(d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.mocap_pos.copy(), d.qacc_warmstart.copy()),
            )
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the env from its constructor arguments and restore the episode state."""
        self._rebuild(state["kwargs"])
        self._restore_episode(state)

    def get_resume_state(self) -> dict[str, Any]:
        """The episode state (random streams, layout, goal, MuJoCo state with its warm start), for resume
        checkpoints (``sb3_safe.common.env_state``): :meth:`set_resume_state` continues it bit for bit."""
        return self.__getstate__()

    def set_resume_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_resume_state` in this env (built with the same arguments)."""
        if state["kwargs"] != self._init_kwargs:
            raise ValueError(f"the saved env was built with {state['kwargs']}, this one with {self._init_kwargs}.")
        self._restore_episode(state)

    def _restore_episode(self, state: dict[str, Any]) -> None:
        if state["needs_reset"]:
            self._needs_reset = True
            return
        self._rng = np.random.RandomState()
        self._rng.set_state(state["rng"])
        self.np_random  # noqa: B018 - creates the generator, whose state is restored next
        self.np_random.bit_generator.state = state["np_random"]
        self.seed_used = state["seed_used"]
        self.layout, self.reset_layout, self.yaws = state["layout"], state["reset_layout"], state["yaws"]
        apply_layout(self.model, self.data, self.index, self.config, self.robot, self.layout, self.yaws, self.trig)
        self.goal_button = state["goal_button"]
        self._flags_goal_button(self.goal_button if self.config.task == "button" else -1)
        self._move_goal(state["goal_xy"])
        d = self.data
        d.time, qpos, qvel, act, mocap, warm = state["sim"]
        d.qpos[:], d.qvel[:], d.act[:], d.mocap_pos[:], d.qacc_warmstart[:] = qpos, qvel, act, mocap, warm
        mujoco.mj_forward(self.model, self.data)
        self.button_timer, self._steps = state["button_timer"], state["steps"]
        self._last_dist_goal = state["last_dist_goal"]
        self._needs_reset = False
        self._update_offsets()

    # ------------------------------------------------------------------ scripting helpers
    def set_robot_pose(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Put the robot at rest at world ``(x, y)`` facing ``yaw`` (rad); returns the new observation.

        For tests and scripted scenarios: the reward's previous goal distance is reset too, so the
        next step's reward is the progress from here.
        """
        self._check_reset()
        m, d = self.model, self.data
        a = self.index.agent_qpos
        if self.index.agent_is_free:
            d.qpos[a : a + 3] = (x, y, self.robot.z_height)
            d.qpos[a + 3 : a + 7] = yaw_quat(yaw, self.trig)
            v = int(m.jnt_dofadr[m.body_jntadr[self.index.agent_body]])
            d.qvel[v : v + 6] = 0.0
        else:
            # Point: slide joints along the initial body axes, hinge relative to the initial yaw.
            x0, y0, _ = m.body_pos[self.index.agent_body]
            yaw0 = self.yaws[0]
            c, s = math.cos(yaw0), math.sin(yaw0)
            dx, dy = x - x0, y - y0
            d.qpos[a : a + 3] = (c * dx + s * dy, -s * dx + c * dy, yaw - yaw0)
            v = int(m.jnt_dofadr[m.body_jntadr[self.index.agent_body]])
            d.qvel[v : v + 3] = 0.0
        mujoco.mj_forward(m, d)
        self._last_dist_goal = self._goal_distance()
        self._update_offsets()
        return self._observation()

    def move_object(self, key: str, x: float, y: float) -> None:
        """Move a static object (``"goal"``, ``"hazard{i}"``, ``"button{i}"``) to world ``(x, y)``.

        For tests and scripted scenarios; the layout is updated too. Moving the goal resets the
        reward's previous goal distance.
        """
        self._check_reset()
        if not (key == "goal" or key.startswith(("hazard", "button"))) or key not in self.sampler.index:
            raise ValueError(f"move_object moves the goal, hazards and buttons of this task, not {key!r}.")
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, key)
        self.model.body_pos[body, :2] = (x, y)
        self.layout[self.sampler.index[key]] = (x, y)
        mujoco.mj_forward(self.model, self.data)
        if key == "goal" or (self.config.task == "button" and key == f"button{self.goal_button}"):
            if self.config.task == "button":
                self._move_goal(np.array([x, y]))
            self._last_dist_goal = self._goal_distance()
        self._update_offsets()

    def _check_reset(self) -> None:
        if self._needs_reset:
            raise RuntimeError("Call reset() first: the environment has not been reset yet.")
