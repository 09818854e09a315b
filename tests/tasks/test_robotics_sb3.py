"""The robotics ids (sb3_safe/tasks/robotics/): registration, the `robotics` extra and its error when missing, and
the ids with SB3's PPO and SAC + HerReplayBuffer (MultiInputPolicy) and sb3-safe's PPOLag."""

from __future__ import annotations

import os
import sys
import tomllib
import warnings
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

import sb3_safe  # noqa: F401  (registers the ids)
from sb3_safe.tasks import robotics
from sb3_safe.tasks.registration import ROBOTICS_TASKS

ROOT = Path(__file__).resolve().parents[2]
MAZE_IDS = [f"Safe{r}Maze_{m}{d}-v0" for r in ("Point", "Ant") for m in ("UMaze", "Medium", "Large") for d in ("", "Dense")]
FETCH_IDS = [f"SafeFetch{t}{d}-v0" for t in ("Reach", "Push") for d in ("", "Dense")]


def test_ids_are_registered_with_the_base_episode_lengths():
    assert [t.id for t in ROBOTICS_TASKS] == MAZE_IDS + FETCH_IDS
    lengths = {"Point": {"UMaze": 300, "Medium": 600, "Large": 800}, "Ant": {"UMaze": 700, "Medium": 1000, "Large": 1000}}
    for env_id in MAZE_IDS:
        spec = gym.spec(env_id)
        robot, maze = env_id[4:].split("Maze_")
        assert spec.max_episode_steps == lengths[robot][maze.removesuffix("-v0").removesuffix("Dense")]
        assert spec.kwargs["reward_type"] == ("dense" if "Dense" in env_id else "sparse")
    assert all(gym.spec(env_id).max_episode_steps == 50 for env_id in FETCH_IDS)


def test_the_extra_pins_the_supported_versions():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    pin = f"gymnasium-robotics{robotics.SUPPORTED_VERSIONS}"
    assert extras["robotics"] == [pin] and pin in extras["test"]
    robotics.check_gymnasium_robotics_version("1.4.2")
    with pytest.raises(
        gym.error.DependencyNotInstalled, match=r"gymnasium-robotics 1\.3\.1 is installed.*sb3-safe\[robotics\]"
    ):
        robotics.check_gymnasium_robotics_version("1.3.1")


def test_without_gymnasium_robotics_the_ids_exist_and_make_names_the_extra():
    """In a fresh process where gymnasium-robotics cannot be imported: `import sb3_safe` works, registers the
    robotics ids, and gym.make of one says which extra to install."""
    import subprocess

    code = """
import sys
sys.modules["gymnasium_robotics"] = None  # `import gymnasium_robotics` raises ImportError from here on
import gymnasium as gym
import sb3_safe
assert "SafeAntMaze_Large-v0" in gym.registry and "SafeFetchPush-v0" in gym.registry
for env_id in ("SafePointMaze_UMaze-v0", "SafeFetchReach-v0"):
    try:
        gym.make(env_id)
    except gym.error.DependencyNotInstalled as error:
        assert "pip install 'sb3-safe[robotics]'" in str(error), error
    else:
        raise AssertionError(env_id + " was made without gymnasium-robotics")
print("ok")
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr[-2000:]


pytest.importorskip("gymnasium_robotics")


@pytest.mark.parametrize("env_id", ["SafePointMaze_UMaze-v0", "SafeAntMaze_UMaze-v0", "SafeFetchReach-v0", "SafeFetchPush-v0"])
def test_sb3_ppo_multi_input_policy_runs(env_id):
    from stable_baselines3 import PPO

    model = PPO("MultiInputPolicy", env_id, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(128)
    action, _ = model.predict(model.get_env().reset(), deterministic=True)
    assert action.shape == (1, *model.action_space.shape)


def test_sb3_sac_with_her_runs_a_few_hundred_steps():
    """SB3's SAC with HerReplayBuffer on a SafePointMaze id: HER relabels goals through the env's compute_reward,
    reached through the VecEnv and gymnasium's wrappers; the cost stays in the stored infos. (HER samples only
    finished episodes, so the episodes are cut to 100 steps, below learning_starts.)"""
    from stable_baselines3 import SAC, HerReplayBuffer

    model = SAC(
        "MultiInputPolicy",
        gym.make("SafePointMaze_UMaze-v0", max_episode_steps=100),
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        buffer_size=1_000,
        learning_starts=200,
        train_freq=4,
        batch_size=64,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
        device="cpu",
    )
    model.learn(300)
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 300
    infos = model.replay_buffer.infos[: model.replay_buffer.pos, 0]
    assert all("cost" in info for info in infos if info)


class _ToTheHazard:
    """A scripted 'model' for evaluate_safe_policy: push the ball toward the first hazard and stay there."""

    def __init__(self, hazard: np.ndarray) -> None:
        self.hazard = hazard

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        offset = self.hazard - obs["achieved_goal"]
        return np.clip(offset * 5.0 - obs["observation"][:, 2:4] * 0.5, -1, 1).astype(np.float32), None


def test_ppo_lag_and_the_safe_evaluation_see_the_hazard_cost():
    """sb3-safe's PPOLag trains on a maze id with MultiInputPolicy and tracks its episode costs; the safe
    evaluation counts the hazard cost of an agent that drives into a hazard and stays (cost on most steps)."""
    from sb3_safe import PPOLag
    from sb3_safe.common.evaluation import evaluate_safe_policy

    model = PPOLag("MultiInputPolicy", "SafePointMaze_UMaze-v0", n_steps=320, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(640)
    assert len(model.ep_cost_buffer) >= 2
    assert all(0 <= c <= 300 and float(c).is_integer() for c in model.ep_cost_buffer)
    env = gym.make("SafePointMaze_UMaze-v0")
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = evaluate_safe_policy(_ToTheHazard(env.unwrapped.hazard_xy[0]), env, n_eval_episodes=2)
    assert all(c > 150 for c in result.costs), result.costs
