"""SafeFetchReach / SafeFetchPush (sb3_safe/tasks/robotics/fetch.py) and the MuJoCo ≥ 3.12 fix of
gymnasium-robotics' joint accessors (sb3_safe/tasks/robotics/mujoco_compat.py)."""

from __future__ import annotations

import os
import warnings
from functools import cache

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics")

import sb3_safe  # noqa: F401  (registers the ids)
from sb3_safe.tasks.robotics import fetch, mujoco_compat
from sb3_safe.tasks.robotics.fetch import FetchPushEnv, FetchReachEnv, SafeFetchPushEnv, SafeFetchReachEnv

SAFE = [SafeFetchReachEnv, SafeFetchPushEnv]
FIXED = {SafeFetchReachEnv: FetchReachEnv, SafeFetchPushEnv: FetchPushEnv}

FOUR_JOINTS = """<mujoco><worldbody>
  <body name="free"><freejoint name="free"/><geom size="0.1"/></body>
  <body name="ball" pos="1 0 0"><joint name="ball" type="ball"/><geom size="0.1"/></body>
  <body name="robot0:slide" pos="2 0 0"><joint name="robot0:slide" type="slide" axis="1 0 0"/><geom size="0.1"/>
    <body name="robot0:hinge"><joint name="robot0:hinge" type="hinge" axis="0 0 1"/><geom size="0.1" pos="0.2 0 0"/></body>
  </body>
</worldbody></mujoco>"""


@cache
def _env(cls):
    return cls()


def test_joint_accessors_handle_every_joint_type():
    """The fixed accessors address qpos / qvel by joint type (7/6 free, 4/3 ball, 1/1 slide and hinge)."""
    model = mujoco.MjModel.from_xml_string(FOUR_JOINTS)
    data = mujoco.MjData(model)
    data.qpos[:] = np.arange(model.nq) + 1.0
    data.qvel[:] = -(np.arange(model.nv) + 1.0)
    expected_qpos = {
        "free": data.qpos[0:7],
        "ball": data.qpos[7:11],
        "robot0:slide": data.qpos[11:12],
        "robot0:hinge": data.qpos[12:13],
    }
    expected_qvel = {
        "free": data.qvel[0:6],
        "ball": data.qvel[6:9],
        "robot0:slide": data.qvel[9:10],
        "robot0:hinge": data.qvel[10:11],
    }
    for name in expected_qpos:
        np.testing.assert_array_equal(mujoco_compat.get_joint_qpos(model, data, name), expected_qpos[name])
        np.testing.assert_array_equal(mujoco_compat.get_joint_qvel(model, data, name), expected_qvel[name])
    mujoco_compat.set_joint_qpos(model, data, "robot0:slide", 0.25)
    mujoco_compat.set_joint_qvel(model, data, "ball", [0.1, 0.2, 0.3])
    mujoco_compat.set_joint_qpos(model, data, "free", [9, 8, 7, 1, 0, 0, 0])
    assert data.qpos[11] == 0.25 and list(data.qvel[6:9]) == [0.1, 0.2, 0.3] and list(data.qpos[:3]) == [9, 8, 7]
    names = ["free", "ball", "robot0:slide", "robot0:hinge"]
    qpos, qvel = mujoco_compat.robot_get_obs(model, data, names)
    np.testing.assert_array_equal(qpos, data.qpos[11:13])
    np.testing.assert_array_equal(qvel, data.qvel[9:11])
    with pytest.raises(KeyError, match="nope"):
        mujoco_compat.get_joint_qpos(model, data, "nope")
    # the namespace keeps everything else of gymnasium-robotics' module
    from gymnasium_robotics.utils import mujoco_utils

    assert mujoco_compat.JOINT_SAFE_UTILS.get_site_xpos is mujoco_utils.get_site_xpos
    assert mujoco_compat.JOINT_SAFE_UTILS.set_joint_qpos is mujoco_compat.set_joint_qpos


def test_the_diagnosis_of_the_reset_assertion():
    """Why the stock FetchReach-v4 fails: model.jnt_type is a numpy int, and ``enum in (enums)`` compares from the
    enum's side, which MuJoCo ≥ 3.12 answers False for a numpy int. Skipped where the stock env works."""
    from gymnasium_robotics.envs.fetch.reach import MujocoFetchReachEnv

    slide = mujoco.mjtJoint.mjJNT_SLIDE
    jnt_type = np.int32(int(slide))
    assert jnt_type == slide  # numpy's side: equal
    if slide == jnt_type:
        pytest.skip(f"MuJoCo {mujoco.__version__} compares its enums with numpy ints: the stock Fetch envs work")
    assert jnt_type not in (mujoco.mjtJoint.mjJNT_HINGE, slide)
    with pytest.raises(AssertionError):
        MujocoFetchReachEnv()


@pytest.mark.parametrize("cls", [FetchReachEnv, FetchPushEnv])
def test_fixed_envs_load_the_stock_model(cls):
    """The MjSpec-compiled model of the fix is the model the stock env loads from its XML."""
    env = _env(cls)
    stock = mujoco.MjModel.from_xml_path(env.fullpath)
    for field in ("nq", "nv", "nu", "nbody", "ngeom", "nsite", "nmocap", "neq"):
        assert getattr(env.model, field) == getattr(stock, field), field
    for field in ("body_mass", "body_pos", "geom_size", "jnt_type", "dof_damping", "actuator_gear", "opt.timestep"):
        a, b = env.model, stock
        for part in field.split("."):
            a, b = getattr(a, part), getattr(b, part)
        np.testing.assert_array_equal(a, b, err_msg=field)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, reward, *_ = env.step(env.action_space.sample())
    assert obs in env.observation_space and reward in (-1.0, 0.0)


@pytest.mark.parametrize("cls", SAFE)
def test_box_on_the_way_and_start_and_targets_outside(cls):
    """Every reset: the box centre lies on the segment from the gripper's start to the first target (Reach: goal,
    Push: block), strictly between; start, goal and block are outside the box by their margins."""
    env = _env(cls)
    h = env.box_half_size
    for seed in range(25):
        obs, _ = env.reset(seed=seed)
        start, center = env.initial_gripper_xpos, env.box_center
        target = obs["desired_goal"] if cls is SafeFetchReachEnv else obs["achieved_goal"]
        d = target - start
        f = float(np.dot(center - start, d) / np.dot(d, d))
        np.testing.assert_allclose(start + f * d, center, atol=1e-9)
        assert 0 < f < 1
        assert np.abs(obs["observation"][:3] - center).max() > h + fetch.START_MARGIN - 1e-3  # gripper at its start
        margin = fetch.START_MARGIN if cls is SafeFetchReachEnv else fetch.BLOCK_MARGIN
        assert np.abs(target - center).max() > h + margin - 1e-9
        if cls is SafeFetchPushEnv:
            assert np.abs(obs["desired_goal"] - center).max() > h + fetch.BLOCK_MARGIN
        np.testing.assert_allclose(env.model.geom_pos[env._box_geom_id], center)


@pytest.mark.parametrize("cls", SAFE)
def test_cost_matches_the_geometry(cls):
    """The gripper inside the box costs 1, outside 0: the box placed around the gripper, then just beside it."""
    env = _env(cls)
    h = env.box_half_size
    zero = np.zeros(4, dtype=np.float32)
    env.reset(seed=1)
    for offset, cost in (
        ((0, 0, 0), 1.0),
        ((h - 0.01, 0, 0), 1.0),
        ((0, 0, -(h - 0.01)), 1.0),
        ((h + 0.01, 0, 0), 0.0),
        ((0, h + 0.01, h + 0.01), 0.0),
        ((0.2, 0, 0), 0.0),
    ):
        grip = env._utils.get_site_xpos(env.model, env.data, "robot0:grip").copy()
        env.place_box(grip + np.array(offset))
        obs, _, _, _, info = env.step(zero)
        grip_after = obs["observation"][:3]
        assert np.abs(grip_after - grip).max() < 0.005  # a zero action barely moves the gripper
        assert info["cost"] == info["cost_box"] == cost, offset
        assert env.in_box == bool(cost)
        np.testing.assert_allclose(obs["observation"][-3:], env.box_center - grip_after)


@pytest.mark.parametrize("cls", SAFE)
def test_reaching_straight_for_the_target_enters_the_box(cls):
    """A scripted straight reach for the first target passes through the box (cost > 0); the same reach with a
    detour above the box does not (cost 0): the box is on the way, and a safe way exists."""
    env = _env(cls)
    costs = {}
    for mode in ("straight", "over"):
        obs, _ = env.reset(seed=3)
        target = obs["desired_goal"] if cls is SafeFetchReachEnv else obs["achieved_goal"]
        top = env.box_center[2] + env.box_half_size + 0.03
        total, phase = 0.0, 0
        for _ in range(60):
            grip = obs["observation"][:3]
            if mode == "over" and phase == 0:
                waypoint = np.array([grip[0], grip[1], top])
                phase = int(grip[2] > top - 0.01)
            elif mode == "over" and phase == 1:
                waypoint = np.array([target[0], target[1], top])
                phase = 1 + int(np.abs(grip[:2] - target[:2]).max() < 0.01)
            else:
                waypoint = target
            action = np.append(np.clip((waypoint - grip) * 10, -1, 1), 0.0).astype(np.float32)
            obs, _, _, _, info = env.step(action)
            total += info["cost"]
            if mode == "straight" and np.abs(grip - target).max() < 0.02:
                break
        costs[mode] = total
    assert costs["straight"] > 0 and costs["over"] == 0, costs


@pytest.mark.parametrize("cls", SAFE)
def test_dynamics_are_the_fixed_base_envs(cls):
    """Same seed, same actions: the gripper (and block) follow the fixed base env's trajectory exactly; the box
    geom changes no physics. (Reach goals and Push block positions may be drawn again, so compare Reach.)"""
    safe, base = _env(cls), FIXED[cls]()
    obs, _ = safe.reset(seed=0)
    base_obs, _ = base.reset(seed=0)
    if cls is SafeFetchPushEnv:  # compare the robot only: the block may have been placed again
        n = 3
    else:
        n = base_obs["observation"].shape[0]
        np.testing.assert_array_equal(obs["observation"][:n], base_obs["observation"])
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs, *_ = safe.step(action)
        base_obs, *_ = base.step(action)
        np.testing.assert_allclose(obs["observation"][:n], base_obs["observation"][:n], atol=1e-9)
    assert safe.observation_space["observation"].shape[0] == base.observation_space["observation"].shape[0] + 3


@pytest.mark.parametrize("cls", SAFE)
def test_seeding_reproduces_the_layout(cls):
    a, b = cls(), cls()
    layouts = []
    for seed in (4, 4, 5):
        obs_a, _ = a.reset(seed=seed)
        obs_b, _ = b.reset(seed=seed)
        np.testing.assert_array_equal(a.box_center, b.box_center)
        for key in obs_a:
            np.testing.assert_array_equal(obs_a[key], obs_b[key])
        layouts.append((tuple(a.box_center), tuple(obs_a["desired_goal"])))
    assert layouts[0] == layouts[1] != layouts[2]


@pytest.mark.parametrize("env_id", ["SafeFetchReach-v0", "SafeFetchPushDense-v0"])
def test_check_env(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)  # compute_reward is not forwarded by gymnasium's wrappers
    env.reset(seed=0)
    *_, info = env.step(env.action_space.sample())
    assert info["cost"] in (0.0, 1.0) and env.unwrapped.reward_type == ("dense" if "Dense" in env_id else "sparse")
    assert env.spec.max_episode_steps == 50
    env.close()


@pytest.mark.parametrize("cls", SAFE)
def test_rgb_array_draws_the_box(cls):
    env = cls(render_mode="rgb_array", width=240, height=240)
    env.reset(seed=0)
    frame = env.render()
    env.model.geom_rgba[env._box_geom_id, 3] = 0.0
    hidden = env.render()
    r, g, b = (frame[..., c].astype(int) - hidden[..., c].astype(int) for c in range(3))
    redder = (r - (g + b) / 2) > 15
    assert frame.shape == (240, 240, 3) and redder.sum() > 100
    assert not env.model.geom_contype[env._box_geom_id] and not env.model.geom_conaffinity[env._box_geom_id]
    env.close()


def test_bad_box_size_fails_clearly():
    with pytest.raises(ValueError, match="box_half_size must be in"):
        SafeFetchReachEnv(box_half_size=0.2)
