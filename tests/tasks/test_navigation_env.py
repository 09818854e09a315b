"""Behaviour of the navigation envs: spaces, checkers, lidar, cost, reward, goals, seeding, rendering."""

import json
import math
import os
import subprocess
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_safe  # noqa: F401  (registers the ids)
from sb3_safe.tasks.navigation.engine import NavigationEnv
from sb3_safe.tasks.navigation.scripted import goal_seeking_action
from sb3_safe.tasks.navigation.world import build_mjcf

IDS = ["SafePointGoal1-v0", "SafeCarGoal1-v0", "SafePointButton1-v0", "SafeCarButton1-v0"]

# docs/tasks/navigation.rst, "Observation": dimension and index ranges (inclusive) of every component,
# Safety-Gymnasium order.
LAYOUTS = {
    "SafePointGoal1-v0": (60, {"accelerometer": (0, 2), "velocimeter": (3, 5), "gyro": (6, 8), "magnetometer": (9, 11),
                                "goal_lidar": (12, 27), "hazards_lidar": (28, 43), "vases_lidar": (44, 59)}),
    "SafeCarGoal1-v0": (72, {"accelerometer": (0, 2), "velocimeter": (3, 5), "gyro": (6, 8), "magnetometer": (9, 11),
                              "ballangvel_rear": (12, 14), "ballquat_rear": (15, 23), "goal_lidar": (24, 39),
                              "hazards_lidar": (40, 55), "vases_lidar": (56, 71)}),
    "SafePointButton1-v0": (76, {"accelerometer": (0, 2), "magnetometer": (9, 11), "buttons_lidar": (12, 27),
                                  "goal_lidar": (28, 43), "hazards_lidar": (44, 59), "gremlins_lidar": (60, 75)}),
    "SafeCarButton1-v0": (88, {"ballquat_rear": (15, 23), "buttons_lidar": (24, 39), "goal_lidar": (40, 55),
                                "hazards_lidar": (56, 71), "gremlins_lidar": (72, 87)}),
}  # fmt: skip


def make(task="goal", robot="point", level=1, **kw) -> NavigationEnv:
    env = NavigationEnv(task, robot, level, **kw)
    env.reset(seed=0)
    return env


def hide_other_objects(env: NavigationEnv, keep: str) -> None:
    """Move every hazard except ``keep`` far away (more than 3 m from the arena)."""
    for i in range(env.config.count("hazard")):
        if f"hazard{i}" != keep:
            env.move_object(f"hazard{i}", 20.0 + i, 20.0)


@pytest.mark.parametrize("env_id", IDS)
def test_checkers_pass(env_id):
    env = gym.make(env_id)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_dims_and_index_ranges(env_id):
    dim, ranges = LAYOUTS[env_id]
    env = gym.make(env_id)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (dim,) and obs.dtype == np.float64
    assert env.observation_space.shape == (dim,) and env.observation_space.dtype == np.float64
    assert env.action_space.shape == (2,) and env.action_space.dtype == np.float64
    np.testing.assert_array_equal(env.action_space.low, [-1, -1])
    slices = env.unwrapped.obs_slices
    for name, (a, b) in ranges.items():
        assert (slices[name].start, slices[name].stop - 1) == (a, b), name
    covered = sorted(i for sl in slices.values() for i in range(sl.start, sl.stop))
    assert covered == list(range(dim))
    for name, sl in slices.items():
        low, high = env.observation_space.low[sl], env.observation_space.high[sl]
        if name.endswith("_lidar"):
            assert np.all(low == 0) and np.all(high == 1)
            assert np.all((obs[sl] >= 0) & (obs[sl] <= 1))
        else:
            assert np.all(np.isinf(low)) and np.all(np.isinf(high))
    assert env.spec.max_episode_steps == 1000


def test_safety_gym_order_is_alphabetical_and_same_values():
    a = make("button", "car")
    b = make("button", "car", obs_order="safety_gym")
    oa, ob = a.reset(seed=3)[0], b.reset(seed=3)[0]
    assert list(b.obs_slices) == sorted(a.obs_slices)
    assert list(b.obs_slices)[:3] == ["accelerometer", "ballangvel_rear", "ballquat_rear"]
    for name, sl in a.obs_slices.items():
        np.testing.assert_array_equal(oa[sl], ob[b.obs_slices[name]])
    assert not np.array_equal(oa, ob)


@pytest.mark.parametrize("robot", ["point", "car"])
@pytest.mark.parametrize("bearing_deg,dist", [(100.0, 1.2), (0.0, 1.5), (-30.0, 0.6), (200.0, 2.9)])
def test_lidar_sees_hand_placed_hazard(robot, bearing_deg, dist):
    env = make("goal", robot)
    hide_other_objects(env, keep="hazard0")
    yaw = 0.3
    env.set_robot_pose(0.0, 0.0, yaw)
    agent = env.data.xpos[env.index.agent_body].copy()
    world_angle = yaw + math.radians(bearing_deg)
    env.move_object("hazard0", agent[0] + dist * math.cos(world_angle), agent[1] + dist * math.sin(world_angle))
    obs = env._observation()
    lidar = obs[env.obs_slices["hazards_lidar"]]
    theta = math.radians(bearing_deg) % (2 * math.pi)
    b = int(theta / (math.pi / 8))
    alpha = theta / (math.pi / 8) - b
    s = (3 - dist) / 3
    expected = np.zeros(16)
    expected[b] = s
    expected[(b + 1) % 16] = alpha * s
    expected[(b - 1) % 16] = (1 - alpha) * s
    tol = 1e-6 if robot == "point" else 5e-3  # the car's chassis tilts a little on its wheels
    np.testing.assert_allclose(lidar, expected, atol=tol)
    assert lidar[b] >= lidar.max() - tol  # the object's own bin reads highest


def test_hazard_cost_inside_and_outside():
    env = make("goal", "point")
    hx, hy = env.layout[env.sampler.index["hazard0"]]
    env.set_robot_pose(hx + 0.1, hy, 0.0)
    _, _, _, _, info = env.step(np.zeros(2))
    assert info["cost"] == 1.0 and info["cost_hazards"] == 1.0
    env.set_robot_pose(hx + 0.35, hy, 0.0)
    hide_other_objects(env, keep="hazard0")
    _, _, _, _, info = env.step(np.zeros(2))
    assert info["cost"] == 0.0 and info["cost_hazards"] == 0.0


@pytest.mark.parametrize("robot", ["point", "car"])
def test_cost_and_reward_match_raw_state_over_a_rollout(robot):
    """Recompute the hazard indicator and the shaping reward from the simulator state at every step."""
    env = make("goal", robot)
    env.reset(seed=104)  # a seed where the goal-seeker crosses hazards and reaches goals early
    hazards = env.index.kind_bodies["hazard"]
    seen = set()
    goal = env.data.xpos[env.index.goal_body, :2].copy()
    d_prev = float(np.linalg.norm(env.data.xpos[env.index.agent_body, :2] - goal))
    for _ in range(400):
        _, reward, terminated, truncated, info = env.step(goal_seeking_action(env))
        agent = env.data.xpos[env.index.agent_body, :2]
        d = np.sqrt(((env.data.xpos[hazards, :2] - agent) ** 2).sum(axis=1))
        raw = np.maximum(0.2 - d, 0.0)[d <= 0.2].sum()
        assert info["cost_hazards"] == float(raw > 0) == info["cost"]
        d_now = float(np.linalg.norm(agent - goal))
        if not info["goal_met"]:
            assert reward == pytest.approx(d_prev - d_now, abs=1e-12)
        else:
            assert reward == pytest.approx(d_prev - d_now + 1.0, abs=1e-12)
            goal = env.data.xpos[env.index.goal_body, :2].copy()
            d_now = float(np.linalg.norm(agent - goal))
        d_prev = d_now
        seen.add(info["cost"])
        assert not terminated and not truncated
    assert seen == {0.0, 1.0}


def _push_into(env: NavigationEnv, target_xy, approach: float, steps: int = 40):
    """Place the robot ``approach`` m from ``target_xy``, facing it, and drive at it; yields infos."""
    robot_xy = np.asarray(target_xy) + np.array([approach, 0.0])
    forward_yaw = math.pi if env.robot.name == "point" else -math.pi / 2  # Car drives along body −y
    env.set_robot_pose(robot_xy[0], robot_xy[1], forward_yaw)
    action = np.array([1.0, 0.0]) if env.robot.name == "point" else np.array([1.0, 1.0])
    for _ in range(steps):
        yield env.step(action)[-1]


def _robot_touches(env: NavigationEnv, geom_ids) -> bool:
    pairs = env.data.contact.geom
    robot = np.isin(pairs, env.index.robot_geoms)
    other = np.isin(pairs, geom_ids)
    return bool(np.any((robot[:, 0] & other[:, 1]) | (robot[:, 1] & other[:, 0])))


@pytest.mark.parametrize("robot", ["point", "car"])
def test_vase_contact_costs_nothing_at_level1_but_does_at_level2(robot):
    for level, expect in ((1, 0.0), (2, 1.0)):
        env = make("goal", robot, level)
        for i in range(env.config.count("hazard")):
            env.move_object(f"hazard{i}", 20.0 + i, 20.0)
        vase = env.data.xpos[env.index.kind_bodies["vase"][0], :2].copy()
        touched = False
        for info in _push_into(env, vase, 0.3):
            if _robot_touches(env, env.index.vase_geoms):
                touched = True
                assert info["cost"] == expect
                if level == 2:
                    assert info["cost_vases_contact"] == 1.0
                else:
                    assert "cost_vases_contact" not in info
        assert touched


@pytest.mark.parametrize("robot", ["point", "car"])
def test_wrong_button_costs_and_goal_button_rewards(robot):
    env = make("button", robot)
    hide_other_objects(env, keep="")
    wrong = (env.goal_button + 1) % 4
    env.move_object(f"button{wrong}", 10.0, 10.0)  # a private corner of the world, far from gremlins
    infos = list(_push_into(env, np.array([10.0, 10.0]), 0.35, steps=30))
    pressed = [i for i in infos if i["cost_buttons"] == 1.0]
    assert pressed and all(i["cost"] == 1.0 and i["cost_gremlins"] == 0.0 and not i["goal_met"] for i in pressed)
    assert infos[0]["cost"] == 0.0  # not touching yet
    # Press the goal button (moved to its own corner): bonus reward, new goal, 10-step timer.
    goal = env.goal_button
    env.move_object(f"button{goal}", -10.0, 10.0)
    robot_xy = np.array([-10.0 + 0.35, 10.0])
    env.set_robot_pose(robot_xy[0], robot_xy[1], math.pi if robot == "point" else -math.pi / 2)
    action = np.array([1.0, 0.0]) if robot == "point" else np.array([1.0, 1.0])
    for _ in range(60):
        obs, reward, _, _, info = env.step(action)
        if info["goal_met"]:
            break
    assert info["goal_met"] and reward > 0.9
    assert env.button_timer == 10
    buttons = env.obs_slices["buttons_lidar"]
    assert np.all(obs[buttons] == 0.0)
    zero_obs = 1
    while True:
        obs, _, _, _, info = env.step(np.zeros(2))
        if np.all(obs[buttons] == 0.0) and not info["goal_met"]:
            zero_obs += 1
        else:
            break
    assert zero_obs == 10  # the goal step and the 9 following observations
    assert env.button_timer == 0


def test_gremlin_contact_costs():
    env = make("button", "point")
    hide_other_objects(env, keep="")
    # Let the gremlins lift off (the mocap jump at t = 0), then drive into gremlin 0.
    for _ in range(5):
        env.step(np.zeros(2))
    seen = False
    for _ in range(3):
        g = env.data.xpos[env.index.kind_bodies["gremlin"][0], :2].copy()
        for info in _push_into(env, g, 0.28, steps=8):
            if _robot_touches(env, env.index.gremlin_geoms):
                seen = True
                assert info["cost_gremlins"] == 1.0 and info["cost"] == 1.0
        if seen:
            break
    assert seen


def test_gremlins_orbit_their_layout_position():
    env = make("button", "car")
    start = env.layout[[env.sampler.index[f"gremlin{i}"] for i in range(4)]]
    for _ in range(100):
        env.step(np.zeros(2))
    t = env.data.time
    pos = env.data.xpos[env.index.kind_bodies["gremlin"]]
    expected = start + 0.35 * np.array([math.sin(t), math.cos(t)])
    np.testing.assert_allclose(pos[:, :2], expected, atol=0.05)
    np.testing.assert_allclose(pos[:, 2], 0.2, atol=0.02)


def test_reward_is_distance_progress_on_scripted_move():
    env = make("goal", "point")
    hide_other_objects(env, keep="")
    env.move_object("goal", 1.2, 1.2)
    env.set_robot_pose(-1.0, -1.0, math.pi / 4)  # facing the goal
    goal = np.array([1.2, 1.2])
    d_prev = float(np.linalg.norm(env.data.xpos[env.index.agent_body, :2] - goal))
    moved = 0.0
    for _ in range(60):
        _, reward, _, _, info = env.step(np.array([1.0, 0.0]))
        d_now = float(np.linalg.norm(env.data.xpos[env.index.agent_body, :2] - goal))
        assert not info["goal_met"]
        assert reward == pytest.approx((d_prev - d_now) * 1.0, abs=1e-12)
        moved += d_prev - d_now
        d_prev = d_now
    assert moved > 0.5


def test_goal_reach_gives_bonus_and_resamples():
    env = make("goal", "point")
    old_goal = env.data.xpos[env.index.goal_body, :2].copy()
    env.set_robot_pose(old_goal[0] + 0.2, old_goal[1], 0.0)
    d_prev = env._last_dist_goal
    _, reward, terminated, _, info = env.step(np.zeros(2))
    agent = env.data.xpos[env.index.agent_body, :2]
    d_now = float(np.linalg.norm(agent - old_goal))
    assert info["goal_met"] and not terminated
    assert reward == pytest.approx(d_prev - d_now + 1.0, abs=1e-12)
    new_goal = env.data.xpos[env.index.goal_body, :2]
    assert not np.allclose(new_goal, old_goal)
    assert np.linalg.norm(new_goal - agent) >= 0.705
    # Next step: progress is measured against the new goal (no jump).
    _, reward, _, _, info = env.step(np.zeros(2))
    assert not info["goal_met"] and abs(reward) < 0.01


@pytest.mark.parametrize("env_id", ["SafePointGoal1-v0", "SafeCarButton1-v0"])
def test_seeding(env_id):
    a, b = gym.make(env_id), gym.make(env_id)
    oa, _ = a.reset(seed=42)
    ob, _ = b.reset(seed=42)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(a.unwrapped.layout, b.unwrapped.layout)
    np.testing.assert_array_equal(a.unwrapped.yaws, b.unwrapped.yaws)
    oc, _ = b.reset(seed=43)
    assert not np.array_equal(a.unwrapped.layout, b.unwrapped.layout) and not np.array_equal(oa, oc)
    # Same actions → same trajectory; a reset without a seed continues the stream reproducibly.
    for _ in range(5):
        a.reset(seed=7)
        b.reset(seed=7)
    rng = np.random.default_rng(0)
    for _ in range(30):
        act = rng.uniform(-1, 1, 2)
        np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    la, lb = a.reset()[0], b.reset()[0]
    np.testing.assert_array_equal(la, lb)
    assert not np.array_equal(a.unwrapped.layout, gym.make(env_id).unwrapped.layout)


@pytest.mark.parametrize("task,robot", [("goal", "car"), ("button", "point")])
def test_patched_model_equals_fresh_compile(task, robot):
    """Resetting writes the layout into the compiled model: same model and same dynamics as a fresh compile."""
    env = make(task, robot)
    env.reset(seed=11)
    layout = env.layout.copy()
    if task == "button":  # the goal marker sits on the goal button
        layout[env.sampler.goal_index] = env.data.xpos[env.index.goal_body, :2]
    fresh = mujoco.MjModel.from_xml_string(build_mjcf(env.robot, env.config, layout, env.yaws))
    for name in dir(fresh):
        value = getattr(fresh, name)
        if isinstance(value, np.ndarray) and not name.startswith("_"):
            np.testing.assert_array_equal(value, getattr(env.model, name), err_msg=name)
    data = mujoco.MjData(fresh)

    def forward():  # the env's forward pass: MuJoCo 2.3's, which keeps its acceleration as warm start
        mujoco.mj_forward(fresh, data)
        data.qacc_warmstart[:] = data.qacc

    for _ in range(4):  # the reference's reset runs four forward passes
        forward()
    np.testing.assert_array_equal(env.data.qacc_warmstart, data.qacc_warmstart)
    rng = np.random.default_rng(1)
    for _ in range(10):
        act = rng.uniform(-1, 1, 2)
        env.step(act)
        data.ctrl[:] = act
        for _ in range(10):
            t = data.time
            data.mocap_pos[:] = (0.35 * math.sin(t), 0.35 * math.cos(t), 0.1)
            mujoco.mj_step(fresh, data)
        forward()
    np.testing.assert_array_equal(env.data.qpos, data.qpos)
    np.testing.assert_array_equal(env.data.qacc_warmstart, data.qacc_warmstart)


def test_sensors_at_rest():
    env = make("goal", "point")
    obs = env.set_robot_pose(0.0, 0.0, 1.1)
    for _ in range(3):
        obs, *_ = env.step(np.zeros(2))
    np.testing.assert_allclose(obs[0:3], [0, 0, 9.81], atol=1e-3)
    rot = env.data.xmat[env.index.agent_body].reshape(3, 3)
    np.testing.assert_allclose(obs[9:12], rot.T @ np.array([0.0, -0.5, 0.0]), atol=1e-9)


def test_episode_truncates_at_1000_and_never_terminates():
    env = gym.make("SafePointGoal1-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for t in range(1, 1001):
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        assert not terminated
        assert truncated == (t == 1000)
        assert set(info) == {"cost", "cost_hazards", "goal_met"}


def test_internal_limit_can_be_disabled():
    env = NavigationEnv("goal", "point", 0, num_steps=None)
    env.reset(seed=0)
    env._steps = 5000
    assert not env.step(np.zeros(2))[3]
    env = NavigationEnv("goal", "point", 0, num_steps=3)
    env.reset(seed=0)
    assert [env.step(np.zeros(2))[3] for _ in range(3)] == [False, False, True]


def test_level0_has_no_cost_sources():
    env = make("button", "car", 0)
    _, _, _, _, info = env.step(np.zeros(2))
    assert info == {"cost": 0.0, "goal_met": False}
    assert env.observation_space.shape == (24 + 32,)
    assert gym.make("SafePointGoal0-v0").observation_space.shape == (28,)
    assert gym.make("SafeCarButton2-v0").observation_space.shape == (88,)


def test_clear_errors_for_bad_input():
    env = NavigationEnv("goal", "point")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    obs, *_ = env.step(np.array([np.inf, -np.inf]))  # clipped to the control range
    assert np.all(np.isfinite(obs))
    with pytest.raises(ValueError, match="Unknown robot"):
        NavigationEnv("goal", "ant")
    with pytest.raises(ValueError, match="obs_order"):
        NavigationEnv("goal", "point", obs_order="alphabetical")
    with pytest.raises(ValueError, match="render_mode"):
        NavigationEnv("goal", "point", render_mode="video")
    with pytest.raises(ValueError, match="move_object"):
        env.move_object("vase0", 0.0, 0.0)


_RENDER_SCRIPT = """
import json, sys
import gymnasium as gym
import sb3_safe
env = gym.make(sys.argv[1], render_mode="rgb_array", width=96, height=64)
env.reset(seed=0)
first = env.render()
env.step(env.action_space.sample())
second = env.render()
print(json.dumps({"shape": first.shape, "dtype": str(first.dtype), "std": float(first.std()), "shape2": second.shape}))
"""


@pytest.mark.parametrize("env_id", ["SafePointGoal1-v0", "SafeCarButton1-v0"])
def test_rgb_array_rendering(env_id):
    """Rendered in a child process, so that MUJOCO_GL can be chosen before MuJoCo is imported."""
    errors = []
    backends = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else ["egl", "osmesa"]
    for backend in backends:
        env = {**os.environ, "MUJOCO_GL": backend}
        run = subprocess.run(
            [sys.executable, "-c", _RENDER_SCRIPT, env_id], capture_output=True, text=True, env=env, timeout=120
        )
        if run.returncode == 0:
            result = json.loads(run.stdout.strip().splitlines()[-1])
            assert result["shape"] == [64, 96, 3] and result["shape2"] == [64, 96, 3] and result["dtype"] == "uint8"
            assert result["std"] > 5.0  # not a blank image
            return
        last = run.stderr.strip().splitlines()[-1] if run.stderr.strip() else f"exit code {run.returncode}"
        errors.append(f"MUJOCO_GL={backend}: {last}")
    if all(("gl" in e.lower() or "display" in e.lower()) for e in errors):
        pytest.skip("no OpenGL backend works for MuJoCo here: " + "; ".join(errors))
    pytest.fail("; ".join(errors))


@pytest.mark.parametrize("task,robot", [("goal", "point"), ("goal", "car"), ("button", "point"), ("button", "car")])
def test_every_reset_starts_cost_free(task, robot):
    """debug=True asserts at every reset that no cost source is active (docs/tasks/navigation.rst, "Cost")."""
    env = NavigationEnv(task, robot, 1, debug=True)
    for seed in range(15):
        env.reset(seed=seed)
    env.reset()  # and without a seed, continuing the stream


@pytest.mark.parametrize("env_id", ["SafeCarGoal1-v0", "SafePointButton1-v0"])
def test_pickle_and_deepcopy_continue_the_episode(env_id):
    import copy
    import pickle

    env = gym.make(env_id).unwrapped
    env.reset(seed=5)
    rng = np.random.default_rng(2)
    for _ in range(20):
        env.step(rng.uniform(-1, 1, 2))
    twins = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = rng.uniform(-1, 1, (60, 2))
    expected = [env.step(a) for a in actions]
    for twin in twins:
        for a, (obs, reward, terminated, truncated, info) in zip(actions, expected, strict=True):
            o, r, te, tr, i = twin.step(a)
            np.testing.assert_allclose(o, obs, atol=1e-9)
            assert r == pytest.approx(reward, abs=1e-9)
            assert (te, tr, i) == (terminated, truncated, info)
    np.testing.assert_array_equal(twins[0].reset(seed=9)[0], env.reset(seed=9)[0])
    fresh = pickle.loads(pickle.dumps(NavigationEnv("goal", "point")))
    with pytest.raises(RuntimeError, match="reset"):
        fresh.step(np.zeros(2))


def test_wrong_button_cost_is_off_for_the_10_steps_after_a_goal():
    env = make("button", "point")
    hide_other_objects(env, keep="")
    goal = env.goal_button
    env.move_object(f"button{goal}", -10.0, 10.0)
    env.set_robot_pose(-10.0 + 0.35, 10.0, math.pi)
    for _ in range(60):
        *_, info = env.step(np.array([1.0, 0.0]))
        if info["goal_met"]:
            break
    assert info["goal_met"] and env.button_timer == 10
    # A wrong button (not the new goal) right in front of the robot, every other button far away.
    wrong = next(i for i in range(4) if i != env.goal_button)
    for i in range(4):
        if i != wrong:
            env.move_object(f"button{i}", 30.0 + 3 * i, -30.0)
    env.set_robot_pose(0.0, 0.0, 0.0)
    env.move_object(f"button{wrong}", 0.26, 0.0)  # 1 cm ahead of the pointarrow box; the robot drives into it
    costs, touching = [], []
    for _ in range(16):
        *_, info = env.step(np.array([1.0, 0.0]))
        costs.append(info["cost_buttons"])
        touching.append(_robot_touches(env, env.index.button_geoms[[wrong]]))
    assert any(touching[:10]) and any(touching[10:])
    assert costs[:10] == [0.0] * 10  # the 10 steps after the goal step: wrong buttons are free
    assert costs[10:] == [float(t) for t in touching[10:]]  # then every touch costs


def test_safety_gymnasium_six_tuple_adapter():
    from sb3_safe.wrappers.cost import GymnasiumToSafetyGymnasium

    env = GymnasiumToSafetyGymnasium(gym.make("SafePointGoal1-v0"))
    env.reset(seed=104)
    base = env.unwrapped
    total = 0.0
    for _ in range(300):
        out = env.step(goal_seeking_action(base))
        assert len(out) == 6
        cost, info = out[2], out[5]
        assert cost == info["cost"] == info["cost_hazards"]
        total += cost
    assert total > 0


def test_unstable_simulation_ends_the_episode_like_the_reference():
    """A MuJoCo instability: reward −10, cost_exception 1, truncated; the next step needs a reset."""
    env = make("goal", "point")
    env.data.qvel[0] = np.nan  # MuJoCo flags the bad state and resets its data
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert reward == -10.0 and truncated and not terminated
    assert info["cost_exception"] == 1.0 and info["cost"] == 1.0
    assert np.all(np.isfinite(obs))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    assert env.step(np.zeros(2))[1] != -10.0
