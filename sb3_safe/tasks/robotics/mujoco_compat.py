"""gymnasium-robotics' ``mujoco_utils`` with joint accessors that work on MuJoCo ≥ 3.12 (docs/tasks/robotics.rst,
"Why FetchReach-v4 fails at reset").

``mujoco_utils.set_joint_qpos`` (and ``set_joint_qvel``, ``get_joint_qpos``, ``get_joint_qvel``) of
gymnasium-robotics 1.4.2 find a joint's width from its type, ending in
``assert joint_type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)``. ``joint_type`` is
``model.jnt_type[i]``, a ``numpy.int32``. Tuple membership compares from the tuple's side,
``mjtJoint.mjJNT_SLIDE == numpy.int32(2)``, and MuJoCo 3.12 and later (built with pybind11 3) answer False there,
while ``numpy.int32(2) == mjtJoint.mjJNT_SLIDE`` is still True. So the FREE and BALL branches (``==`` with the
numpy value on the left) work and every hinge or slide joint fails the assertion: the Fetch envs' first
``set_joint_qpos`` (the slide joints ``robot0:slide0..2`` in ``_env_setup``) aborts ``gym.make``, and
``robot_get_obs`` (every observation) would fail the same way. MuJoCo 3.11 and earlier compare equal both ways.

:data:`JOINT_SAFE_UTILS` is a copy of the module's namespace whose joint accessors compare plain integers; the
Fetch subclasses of :mod:`sb3_safe.tasks.robotics.fetch` set it as their ``_utils``. gymnasium-robotics itself is
not patched, so other code in the process sees the module unchanged.
"""

from __future__ import annotations

import types

import mujoco
import numpy as np
from gymnasium_robotics.utils import mujoco_utils

#: qpos and qvel widths by joint type: free, ball, slide, hinge (``mjtJoint`` values 0..3)
_QPOS_WIDTH = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}
_QVEL_WIDTH = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}


def _joint_id(model: mujoco.MjModel, name: str) -> int:
    joint_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if joint_id == -1:
        raise KeyError(f"Joint with name {name!r} is not part of the model.")
    return joint_id


def _qpos_slice(model: mujoco.MjModel, name: str) -> slice:
    joint_id = _joint_id(model, name)
    start = int(model.jnt_qposadr[joint_id])
    return slice(start, start + _QPOS_WIDTH.get(int(model.jnt_type[joint_id]), 1))


def _qvel_slice(model: mujoco.MjModel, name: str) -> slice:
    joint_id = _joint_id(model, name)
    start = int(model.jnt_dofadr[joint_id])
    return slice(start, start + _QVEL_WIDTH.get(int(model.jnt_type[joint_id]), 1))


def set_joint_qpos(model: mujoco.MjModel, data: mujoco.MjData, name: str, value: object) -> None:
    """Write joint ``name``'s qpos (7 values for a free joint, 4 for a ball joint, else 1)."""
    data.qpos[_qpos_slice(model, name)] = value


def set_joint_qvel(model: mujoco.MjModel, data: mujoco.MjData, name: str, value: object) -> None:
    """Write joint ``name``'s qvel (6 values for a free joint, 3 for a ball joint, else 1)."""
    data.qvel[_qvel_slice(model, name)] = value


def get_joint_qpos(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """A copy of joint ``name``'s qpos."""
    return data.qpos[_qpos_slice(model, name)].copy()


def get_joint_qvel(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """A copy of joint ``name``'s qvel."""
    return data.qvel[_qvel_slice(model, name)].copy()


def robot_get_obs(model: mujoco.MjModel, data: mujoco.MjData, joint_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """qpos and qvel of the joints whose name starts with ``robot``, concatenated in ``joint_names`` order (the
    values ``mujoco_utils.robot_get_obs`` returns for the Fetch robot's one-value joints)."""
    names = [n for n in joint_names if n.startswith("robot")]
    if data.qpos is None or not names:
        return np.zeros(0), np.zeros(0)
    return (
        np.concatenate([data.qpos[_qpos_slice(model, n)] for n in names]),
        np.concatenate([data.qvel[_qvel_slice(model, n)] for n in names]),
    )


#: ``mujoco_utils`` with the five functions above in place of its own
JOINT_SAFE_UTILS = types.SimpleNamespace(**vars(mujoco_utils))
for _function in (set_joint_qpos, set_joint_qvel, get_joint_qpos, get_joint_qvel, robot_get_obs):
    setattr(JOINT_SAFE_UTILS, _function.__name__, _function)
