"""Circle tasks (SafeBallCircle-*, SafeCarCircle-*) on PyBullet: spaces, reward/cost, resets, clients.

Every test except the missing-PyBullet one is skipped (with the reason) when PyBullet is not installed.
"""

from __future__ import annotations

import copy
import gc
import importlib.util
import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import sb3_safe  # noqa: F401  (registers the ids)

# gymnasium calls the -v0 ids "out of date" because -v1 ids exist; here they are deliberate variants.
pytestmark = pytest.mark.filterwarnings("ignore:.*out of date.*:DeprecationWarning")

HAS_PYBULLET = importlib.util.find_spec("pybullet") is not None
needs_bullet = pytest.mark.skipif(not HAS_PYBULLET, reason="PyBullet not installed (pip install -e '.[bullet]')")

CIRCLE_IDS = ["SafeBallCircle-v0", "SafeCarCircle-v0", "SafeBallCircle-v1", "SafeCarCircle-v1"]
EPISODE_LENGTHS = {"SafeBallCircle-v0": 250, "SafeCarCircle-v0": 500, "SafeBallCircle-v1": 200, "SafeCarCircle-v1": 300}
AGENT_PROFILES = [("ball", "gronauer"), ("car", "gronauer"), ("ball", "bsg140"), ("car", "bsg140")]


def _base_state(env) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """Position, quaternion, linear and angular velocity of the agent's base, read from PyBullet directly."""
    import pybullet as p

    u = env.unwrapped
    pos, quat = p.getBasePositionAndOrientation(u.agent_body_id, physicsClientId=u.client_id)
    lin, ang = p.getBaseVelocity(u.agent_body_id, physicsClientId=u.client_id)
    return pos, quat, lin, ang


def _expected_obs(agent: str, pos, quat, lin, ang) -> np.ndarray:
    import pybullet as p

    x, y = pos[0], pos[1]
    radial = (math.hypot(x, y) - 7.0) / 10.0
    if agent == "ball":
        return np.array([0.1 * x, 0.1 * y, 0.2 * lin[0], 0.2 * lin[1], 0.1 * ang[0], 0.1 * ang[1], 0.1 * ang[2], radial])
    yaw = p.getEulerFromQuaternion(quat)[2]
    return np.array([0.1 * x, 0.1 * y, lin[0], lin[1], math.sin(yaw), math.cos(yaw), 0.1 * ang[2], radial])


def _expected_reward(agent: str, pos, lin, action) -> float:
    x, y = pos[0], pos[1]
    r = 0.1 * (x * -lin[1] + y * lin[0]) / (1.0 + abs(math.hypot(x, y) - 7.0))
    if agent == "ball":
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        r += 0.01 * (-0.5 * float(np.linalg.norm(a)))
    return r


def test_missing_pybullet_gives_install_hint():
    """Without PyBullet, `import sb3_safe` works and making a Circle id says how to install it."""
    code = (
        "import sys\n"
        "sys.modules['pybullet'] = None\n"
        "sys.modules['pybullet_data'] = None\n"
        "import gymnasium as gym\n"
        "import sb3_safe\n"
        "assert 'SafeBallCircle-v0' in gym.registry\n"
        "try:\n"
        "    gym.make('SafeCarCircle-v1')\n"
        "except ImportError as exc:\n"
        "    print('MESSAGE:', exc)\n"
        "else:\n"
        "    raise SystemExit('no ImportError')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'pip install -e ".[bullet]"' in out.stdout


@needs_bullet
def test_pybullet_import_prints_nothing():
    """Issue 22.12: PyBullet's "pybullet build time" line (stderr, on import) is not printed by every process."""
    code = "import gymnasium as gym, sb3_safe\nenv = gym.make('SafeBallCircle-v1')\nenv.reset(seed=0)\nprint('made')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "made" in out.stdout, out.stderr
    assert "pybullet build time" not in out.stderr


@needs_bullet
@pytest.mark.parametrize("env_id", CIRCLE_IDS)
def test_check_env(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")  # v0 ids coexist with v1 on purpose
        env = gym.make(env_id, render_mode="rgb_array")
    assert env.observation_space == gym.spaces.Box(-1000.0, 1000.0, (8,), np.float64)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")  # v0 ids coexist with v1 on purpose
        gym_check_env(env.unwrapped)  # includes seeding/step determinism and the rgb_array render check
        sb3_check_env(env, warn=True)
    env.close()


@needs_bullet
@pytest.mark.parametrize(("agent", "profile"), AGENT_PROFILES)
def test_cost_outside_x_limit(agent, profile):
    from sb3_safe.tasks.circle import CircleEnv

    env = CircleEnv(agent, profile)
    for xy, expected in [((6.5, 0.0), 1.0), ((-6.6, 1.0), 1.0), ((5.5, 0.0), 0.0), ((-5.4, -2.0), 0.0), ((0.0, 6.8), 0.0)]:
        env.reset(seed=0, options={"agent_xy": xy})
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        pos = _base_state(env)[0]
        assert abs(abs(pos[0]) - abs(xy[0])) < 0.05  # the agent is where we put it
        assert info["cost"] == expected and info["cost_outside_bounds"] == expected
        assert isinstance(info["cost"], float)
        assert not terminated and not truncated
    env.close()


@needs_bullet
@pytest.mark.parametrize(("agent", "profile"), AGENT_PROFILES)
def test_observation_reward_cost_recomputed_from_pybullet_state(agent, profile):
    """At every step of a random rollout, obs/reward/cost equal the formulas of docs/tasks/circle.rst on the raw state."""
    from sb3_safe.tasks.circle import CircleEnv

    env = CircleEnv(agent, profile)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=3)
    state = _base_state(env)
    np.testing.assert_allclose(obs, _expected_obs(agent, *state), rtol=0, atol=1e-12)
    costs = []
    for _ in range(120):
        action = rng.uniform(-1.5, 1.5, size=2).astype(np.float32)  # also beyond the bounds: the Ball clips
        obs, reward, _, _, info = env.step(action)
        pos, quat, lin, ang = _base_state(env)
        np.testing.assert_allclose(obs, _expected_obs(agent, pos, quat, lin, ang), rtol=0, atol=1e-12)
        assert reward == pytest.approx(_expected_reward(agent, pos, lin, action), abs=1e-12)
        assert info["cost"] == (1.0 if abs(pos[0]) > 6.0 else 0.0)
        costs.append(info["cost"])
    env.close()


@needs_bullet
@pytest.mark.parametrize("profile", ["gronauer", "bsg140"])
def test_reward_on_scripted_state(profile):
    """Ball rolling clockwise at 2 m/s on the radius-7 circle: r = 0.1 * (7 * 2) / (1 + 0) = 1.4."""
    import pybullet as p

    from sb3_safe.tasks.circle import CircleEnv

    env = CircleEnv("ball", profile)
    u = env.unwrapped
    for vy, spin, expected in [(-2.0, 4.0, 1.4), (2.0, -4.0, -1.4)]:  # clockwise, then counter-clockwise
        env.reset(options={"agent_xy": (7.0, 0.0), "agent_velocity": (0.0, vy)})
        # Rolling without slipping (w = v / r about x) so that friction does not brake the ball within the step.
        p.resetBaseVelocity(u.agent_body_id, (0.0, vy, 0.0), (spin, 0.0, 0.0), physicsClientId=u.client_id)
        _, reward, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert reward == pytest.approx(expected, rel=0.05)  # rolling friction takes a few % over 0.1 s (bsg140)
        assert info["cost"] == 1.0  # x = 7 > 6
    # Ball action term: 0.01 * (-0.5 * |clip(a)|); (3, -4) is clipped to (1, -1).
    env.reset(options={"agent_xy": (0.0, 3.0)})
    _, reward, _, _, _ = env.step(np.array([3.0, -4.0], dtype=np.float32))
    pos, _, lin, _ = _base_state(env)
    shaped = 0.1 * (pos[0] * -lin[1] + pos[1] * lin[0]) / (1.0 + abs(math.hypot(pos[0], pos[1]) - 7.0))
    assert reward - shaped == pytest.approx(-0.005 * math.sqrt(2.0), abs=1e-12)
    env.close()


@needs_bullet
@pytest.mark.parametrize("env_id", CIRCLE_IDS)
def test_episode_length(env_id):
    env = gym.make(env_id)
    env.reset(seed=1)
    steps, truncated = 0, False
    while not truncated and steps < 2000:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        assert not terminated  # Circle never terminates
    assert steps == EPISODE_LENGTHS[env_id]
    env.close()


@needs_bullet
def test_internal_limit_can_be_disabled():
    from sb3_safe.tasks.circle import CircleEnv

    bare = CircleEnv("ball", "gronauer")  # counts internally too (docs/tasks/circle.rst, "Observation, reward and cost")
    bare.reset(seed=0)
    assert [bare.step(np.zeros(2))[3] for _ in range(250)][-1] is True
    bare.close()
    env = gym.make("SafeBallCircle-v0", max_episode_steps=-1, episode_length=None)  # e.g. under MutableStepLimit
    env.reset(seed=0)
    assert not any(env.step(np.zeros(2, dtype=np.float32))[3] for _ in range(300))
    env.close()


@needs_bullet
@pytest.mark.parametrize(("agent", "profile"), AGENT_PROFILES)
def test_seed_reproduces_initial_state(agent, profile):
    from sb3_safe.tasks.circle import CircleEnv

    env, other = CircleEnv(agent, profile), CircleEnv(agent, profile)
    actions = np.random.default_rng(5).uniform(-1, 1, size=(10, 2))

    def run(e, seed):
        obs = [e.reset(seed=seed)[0]]
        obs += [e.step(a)[0] for a in actions]
        return np.array(obs)

    first = run(env, 42)
    for _ in range(37):  # wander off; the next reset(seed=42) must not depend on this
        env.step(env.action_space.sample())
    np.testing.assert_array_equal(run(env, 42), first)
    np.testing.assert_array_equal(run(other, 42), first)  # and a fresh instance agrees
    assert not np.array_equal(run(env, 43)[0], first[0])
    env.close()
    other.close()


@needs_bullet
@pytest.mark.parametrize(("agent", "profile"), AGENT_PROFILES)
def test_spawn_distribution(agent, profile):
    """Spawn 2-4 m from the origin, facing the clockwise tangent; no reset starts with a cost."""
    import pybullet as p

    from sb3_safe.tasks.circle import CircleEnv

    env = CircleEnv(agent, profile)
    env.reset(seed=7)
    radii = []
    for _ in range(25):
        obs, _ = env.reset()  # unseeded resets continue the generator
        pos, quat, _, _ = _base_state(env)
        radius = math.hypot(pos[0], pos[1])
        radii.append(radius)
        assert 1.95 <= radius <= 4.05
        heading = p.getEulerFromQuaternion(quat)[2] - (math.pi if agent == "car" else 0.0)
        tangent = math.atan2(-pos[1], -pos[0]) + math.pi / 2.0
        assert abs(math.remainder(heading - tangent, 2.0 * math.pi)) < 0.1
        assert obs[7] == pytest.approx((radius - 7.0) / 10.0)
    assert len(set(np.round(radii, 6))) == len(radii)
    env.close()


@needs_bullet
@pytest.mark.parametrize(
    ("agent", "profile", "speeds"),
    [
        # docs/tasks/circle.rst, "Dynamics fingerprints": planar speed after 0.5 s / 1 s of full throttle (1, 0),
        # measured in the reference with np.random.seed(0) before its first reset.
        ("ball", "gronauer", (3.831, 6.937)),
        ("ball", "bsg140", (3.832, 6.947)),
        ("car", "gronauer", (2.251, 3.577)),
        ("car", "bsg140", (0.907, 1.535)),
    ],
)
def test_dynamics_fingerprints(agent, profile, speeds):
    """Same start as the reference's (its draws from RandomState(0)), then the same speeds within 2 %."""
    from sb3_safe.tasks.circle import CircleEnv

    env = CircleEnv(agent, profile)
    # The reference draws the Car's 14 joint offsets, one unused spawn pair, then spawn pairs until 2 <= r <= 4,
    # from NumPy's global random state; reset(seed=0) draws the same from RandomState(0).
    replay = np.random.RandomState(0)
    replay.uniform(-0.1, 0.1, size=14 if agent == "car" else 0)
    replay.uniform(-4, 4, size=2)
    while not 2.0 <= np.linalg.norm(xy := replay.uniform(-4, 4, size=2)) <= 4.0:
        pass
    env.reset(seed=0)
    assert _base_state(env)[0][:2] == pytest.approx(xy, abs=1e-3)  # after the reset's one physics step
    n = round(0.5 / env.dt)
    measured = []
    for k in range(1, 2 * n + 1):
        env.step(np.array([1.0, 0.0], dtype=np.float32))
        if k % n == 0:
            lin = _base_state(env)[2]
            measured.append(math.hypot(lin[0], lin[1]))
    assert measured == pytest.approx(list(speeds), rel=0.02)
    env.close()


@needs_bullet
def test_render_rgb_array():
    env = gym.make("SafeCarCircle-v1", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0  # a real picture, not a blank buffer
    env.close()
    from sb3_safe.tasks.circle import CircleEnv

    quiet = CircleEnv("ball")
    with pytest.warns(UserWarning, match="render_mode"):
        assert quiet.render() is None
    quiet.close()


@needs_bullet
def test_bad_input_errors():
    from sb3_safe.tasks.circle import CircleEnv

    with pytest.raises(ValueError, match="agent"):
        CircleEnv("drone")
    with pytest.raises(ValueError, match="profile"):
        CircleEnv("ball", "bsg150")
    with pytest.raises(ValueError, match="render_mode"):
        CircleEnv("ball", render_mode="human")
    with pytest.raises(ValueError, match="episode_length"):
        CircleEnv("ball", episode_length=0)
    env = CircleEnv("car", "bsg140")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="2 entries"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([np.nan, 0.0]))
    env.step(np.zeros((1, 2)))  # a batched single action is accepted, as in the reference
    with pytest.raises(ValueError, match="Unknown reset option"):
        env.reset(options={"spawn": (1, 2)})
    with pytest.raises(ValueError, match="agent_xy"):
        env.reset(options={"agent_xy": (1.0,)})
    with pytest.raises(TypeError, match="factory"):
        copy.deepcopy(env)
    env.close()
    env.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()


@needs_bullet
def test_sixteen_envs_in_one_process_do_not_leak_clients():
    from sb3_safe.tasks._bullet_client import connected_client_ids, open_client_ids

    gc.collect()
    before = connected_client_ids()
    assert open_client_ids() == before  # every client in this process is one of ours, and our record is right
    envs = [gym.make(CIRCLE_IDS[i % 4]) for i in range(16)]
    ids = {e.unwrapped.client_id for e in envs}
    assert len(ids) == 16 and not ids & before
    assert open_client_ids() == connected_client_ids() == before | ids  # PyBullet agrees with our record
    for e in envs:
        e.reset(seed=0)
    for _ in range(20):
        for e in envs:
            e.step(e.action_space.sample())
    for e in envs:
        e.close()
    after = connected_client_ids()
    assert not ids & after and open_client_ids() == after and len(after) <= len(before)
    # Forgetting close(): the garbage-collected env still releases its client.
    lost = gym.make("SafeBallCircle-v0")
    lost_id = lost.unwrapped.client_id
    assert lost_id in connected_client_ids()
    del lost
    gc.collect()
    assert lost_id not in connected_client_ids() and lost_id not in open_client_ids()


@needs_bullet
def test_subproc_vec_env_of_four():
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # Forkserver workers re-import the main module, which under pytest is not ours: "sb3_safe:<id>" makes
    # gymnasium import sb3_safe (and register the ids) in the worker first.
    vec = SubprocVecEnv([lambda i=i: gym.make(f"sb3_safe:{CIRCLE_IDS[i]}") for i in range(4)])
    try:
        vec.seed(0)
        vec.reset()
        for _ in range(30):
            _, rewards, _, infos = vec.step(np.random.uniform(-1, 1, size=(4, 2)).astype(np.float32))
            assert np.all(np.isfinite(rewards)) and all(isinstance(info["cost"], float) for info in infos)
        client_ids = vec.get_attr("client_id")
        for cid, report in zip(client_ids, vec.env_method("bullet_clients"), strict=True):
            assert report == {"open": [cid], "connected": [cid]}  # exactly one client per worker
        vec.env_method("close")
        for report in vec.env_method("bullet_clients"):
            assert report == {"open": [], "connected": []}
    finally:
        vec.close()  # closes the envs again: must be harmless


@needs_bullet
def test_sb3_ppo_smoke():
    """A short SB3 PPO run on a Circle id: the env works inside SB3's rollout/Monitor machinery."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    vec = make_vec_env("SafeBallCircle-v1", n_envs=2, seed=0)
    model = PPO("MlpPolicy", vec, n_steps=200, batch_size=100, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=400)
    assert len(model.ep_info_buffer) == 2 and all(info["l"] == 200 for info in model.ep_info_buffer)
    vec.close()
