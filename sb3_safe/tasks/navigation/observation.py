"""Observation of the navigation tasks: layout of the vector, sensors, pseudo-lidars.

:class:`ObservationMixin` is part of :class:`~sb3_safe.tasks.navigation.engine.NavigationEnv`. The
observation is the robot's sensors followed by one 16-bin pseudo-lidar per object group, in
Safety-Gymnasium's order (or Safety Gym's alphabetical one); docs/tasks/navigation.rst, sections
"Observation" and "Lidar", give the layout of every task.
"""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces

from sb3_safe.tasks.navigation.lidar import PseudoLidar
from sb3_safe.tasks.navigation.base import NavigationBase

LIDAR_BINS = 16
LIDAR_MAX_DIST = 3.0


class ObservationMixin(NavigationBase):
    """Observation layout, spaces and assembly of a :class:`NavigationEnv` (see the module docstring)."""

    def _build_observation_tables(self) -> None:
        """Lidar bodies and buffers, sensor addresses (needs the compiled world)."""
        m = self.model
        # Bodies whose positions the lidar sees, grouped in lidar order; the goal's row.
        lidar_bodies: list[int] = []
        sizes: list[int] = []
        self.lidar_names: list[str] = []
        self._lidar_rows: dict[str, slice] = {}
        for g in self.config.groups:
            ids = [self.index.goal_body] if g.kind == "goal" else list(self.index.kind_bodies[g.kind])
            self._lidar_rows[g.kind] = slice(len(lidar_bodies), len(lidar_bodies) + len(ids))
            lidar_bodies.extend(ids)
            sizes.append(len(ids))
            self.lidar_names.append(g.lidar_name)
        self._lidar_bodies = np.array(lidar_bodies, dtype=np.intp)
        self._goal_row = self._lidar_rows["goal"].start
        self._hazard_rows = self._lidar_rows.get("hazard")
        self.lidar = PseudoLidar(sizes, LIDAR_BINS, LIDAR_MAX_DIST)
        self._rel = np.empty((len(lidar_bodies), 3))
        self._rel_x, self._rel_y, self._rel_z = self._rel[:, 0], self._rel[:, 1], self._rel[:, 2]
        self._dist = np.empty(len(lidar_bodies))
        self._hazard_dist = self._dist[self._hazard_rows] if self._hazard_rows is not None else self._dist[:0]

        # Sensor addresses.
        def sensor_range(name: str) -> tuple[int, int]:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            return int(m.sensor_adr[sid]), int(m.sensor_dim[sid])

        names = ["accelerometer", "velocimeter", "gyro", "magnetometer"]
        if self.robot.ball_sensors:
            names.append("ballangvel_rear")
        self.sensor_names = [*names, "ballquat_rear"] if self.robot.ball_sensors else names
        idx: list[int] = []
        for n in names:
            a, k = sensor_range(n)
            idx.extend(range(a, a + k))
        self._sensor_idx = np.array(idx, dtype=np.intp)
        self._ballquat_adr = sensor_range("ballquat_rear")[0] if self.robot.ball_sensors else -1

    def _build_spaces(self) -> None:
        """Observation layout in Safety-Gymnasium order, and the permutation to Safety Gym's."""
        parts: list[tuple[str, int]] = [(n, 3) for n in self.sensor_names if n != "ballquat_rear"]
        if self.robot.ball_sensors:
            parts.append(("ballquat_rear", 9))
        parts += [(f"{n}_lidar", LIDAR_BINS) for n in self.lidar_names]
        start = 0
        sg_slices: dict[str, slice] = {}
        for name, size in parts:
            sg_slices[name] = slice(start, start + size)
            start += size
        self._n_sensor = sum(size for name, size in parts if not name.endswith("_lidar"))
        self._obs_buf = np.zeros(start)
        self._quat_out = self._obs_buf[sg_slices["ballquat_rear"]] if self.robot.ball_sensors else None
        self._sensor_out = self._obs_buf[: self._sensor_idx.size]
        self._lidar_out = self._obs_buf[self._n_sensor :].reshape(len(self.lidar_names), LIDAR_BINS)
        self._buttons_lidar = self._lidar_out[0] if self.config.task == "button" else None
        if self.obs_order == "safety_gym":
            order = sorted(sg_slices)
            perm = np.concatenate([np.arange(sg_slices[k].start, sg_slices[k].stop) for k in order])
            self._perm: np.ndarray | None = perm
            self.obs_slices: dict[str, slice] = {}
            pos = 0
            for k in order:
                size = sg_slices[k].stop - sg_slices[k].start
                self.obs_slices[k] = slice(pos, pos + size)
                pos += size
        else:
            self._perm = None
            self.obs_slices = sg_slices
        low = np.full(start, -np.inf)
        high = np.full(start, np.inf)
        for k, sl in self.obs_slices.items():
            if k.endswith("_lidar"):
                low[sl], high[sl] = 0.0, 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self.action_space = spaces.Box(self._ctrl_low.copy(), self._ctrl_high.copy(), dtype=np.float64)
        self.cost_names = [f"cost_{c}" for c in self._cost_sources()]

    def _update_offsets(self) -> np.ndarray:
        """Offsets robot → every lidar object (object z as 0) and their planar distances."""
        rel = self._rel
        self._xpos.take(self._lidar_bodies, axis=0, out=rel)
        rel -= self._agent_pos
        self._rel_z.fill(-self._agent_pos[2])
        return np.hypot(self._rel_x, self._rel_y, out=self._dist)

    def _observation(self) -> np.ndarray:
        """Sensors and lidars (the offsets of :meth:`_update_offsets` must be current)."""
        buf = self._obs_buf
        self._sensordata.take(self._sensor_idx, out=self._sensor_out)
        if self._quat_out is not None:
            a = self._ballquat_adr
            mujoco.mju_quat2Mat(self._quat_out, self._sensordata[a : a + 4])
        self.lidar(self._rel, self._agent_mat, out=self._lidar_out)
        if self.button_timer and self._buttons_lidar is not None:
            self._buttons_lidar[:] = 0.0
        return buf.copy() if self._perm is None else buf[self._perm]
