"""Every algorithm learns on every space and env set-up an SB3 user would try (sb3-contrib style)."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

import sb3_safe  # noqa: F401  (registers the ids)
from sb3_safe import PPOLag
from sb3_safe.common.policies import ACTOR_GROUP
from sb3_safe.common.trust_region_algorithm import SafeTrustRegionBase
from tests.algos import ALGO_IDS, ALGOS, PPO_ALGOS, passes, tiny


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
@pytest.mark.parametrize(
    "env_id,policy",
    [("SafeToySpeed-v0", "MlpPolicy"), ("SafeToySpeedDict-v0", "MultiInputPolicy"), ("SafeToySpeedDiscrete-v0", "MlpPolicy")],
    ids=["box", "dict", "discrete"],
)
@pytest.mark.parametrize("n_envs", [1, 2])
def test_learn_spaces(algo, env_id, policy, n_envs):
    env = make_vec_env(env_id, n_envs=n_envs, seed=0)
    model = algo(policy, env, seed=0, **tiny(algo))
    actor = [p for group in model.policy.optimizer.param_groups if group["name"] == ACTOR_GROUP for p in group["params"]]
    before = [p.detach().clone() for p in actor]
    model.learn(256)
    assert model.num_timesteps >= 256
    assert len(model.ep_cost_buffer) > 0  # 100-step episodes finished
    assert np.isfinite(model.penalty_state.value)
    assert "train/ep_cost_estimate" in model.logger.name_to_value
    assert any(not th.equal(a, b) for a, b in zip(before, actor, strict=True))  # an actor step was taken


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_subproc_vecnormalize_callbacks(algo, tmp_path):
    env = VecNormalize(make_vec_env("SafeToySpeed-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv), norm_reward=False)
    eval_env = VecNormalize(make_vec_env("SafeToySpeed-v0", n_envs=1, seed=1), norm_reward=False, training=False)
    callbacks = [
        EvalCallback(eval_env, eval_freq=64, n_eval_episodes=2, best_model_save_path=str(tmp_path / "best")),
        CheckpointCallback(save_freq=64, save_path=str(tmp_path / "ckpt"), save_vecnormalize=True),
    ]
    model = algo("MlpPolicy", env, seed=0, tensorboard_log=str(tmp_path / "tb"), **tiny(algo))
    model.learn(256, callback=callbacks, progress_bar=True)
    env.close()
    assert (tmp_path / "best" / "best_model.zip").exists()
    assert any(p.name.endswith(".zip") for p in (tmp_path / "ckpt").iterdir())
    assert any((tmp_path / "tb").iterdir())
    loaded = algo.load(tmp_path / "best" / "best_model.zip")
    action, _ = loaded.predict(np.zeros(2, dtype=np.float32), deterministic=True)
    assert action.shape == (1,)


def test_string_env_and_default_sizes():
    # A user's first line: an env id string and the algorithm's own (SB3 PPO's, issue 22) defaults must construct.
    for algo in PPO_ALGOS:  # the trust-region methods' (sb3-contrib TRPO's): tests/test_cpo.py
        model = algo("MlpPolicy", "SafeToySpeed-v0")
        assert model.n_steps == 2048 and model.batch_size == 64 and model.n_epochs == 10
    assert PPOLag("MlpPolicy", "SafeToySpeed-v0", **PPOLag.omnisafe_profile).n_epochs == 40


def test_cnn_policy_on_images():
    """CnnPolicy: image observations with a cost (the toy env rendered as the observation)."""
    from sb3_safe.tasks.toy import ToySpeedEnv

    class ImageToy(gym.ObservationWrapper):
        def __init__(self, env):
            super().__init__(env)
            self.observation_space = gym.spaces.Box(0, 255, (36, 36, 3), np.uint8)

        def observation(self, observation):
            image = np.zeros((36, 36, 3), np.uint8)
            image[:, : int(18 * (observation[0] + 1)), 0] = 255
            return image

    env = make_vec_env(lambda: gym.wrappers.TimeLimit(ImageToy(ToySpeedEnv()), 100), n_envs=1, seed=0)
    model = PPOLag("CnnPolicy", env, seed=0, n_steps=64, batch_size=32, n_epochs=1)
    model.learn(128)
    assert model.num_timesteps == 128


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_paper_profile_is_valid(algo):
    """Every ``paper_profile`` names real constructor arguments and trains (sized down)."""
    model = algo("MlpPolicy", "SafeToySpeed-v0", **{**algo.paper_profile, "n_steps": 100, "batch_size": 50, **passes(algo, 1)})
    assert model.ep_cost_source == "last_rollout" and model.cost_adv_norm == "standardize"
    model.learn(200)
    assert np.isfinite(model.penalty_state.value)


@pytest.mark.parametrize("algo", ALGOS, ids=ALGO_IDS)
def test_logging_keys(algo, tmp_path):
    """SB3's keys unchanged, plus the cost keys, ``train/cost_weight`` from the base class for every algorithm, and
    each algorithm's own state under its own name (docs/algorithms/common.rst, "Logged values")."""
    from stable_baselines3.common.logger import configure

    model = algo("MlpPolicy", "SafeToySpeed-v0", seed=0, n_steps=100, batch_size=50, **passes(algo, 1))
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(400)
    header = set((tmp_path / "progress.csv").read_text().splitlines()[0].split(","))
    shared = {"rollout/ep_rew_mean", "rollout/ep_cost_mean", "rollout/cost_rate", "train/approx_kl", "train/value_loss",
              "train/policy_gradient_loss", "train/cost_value_loss", "train/ep_cost_estimate", "train/cost_limit",
              "train/cost_violation", "train/penalty_update_skipped", "train/cost_weight", "train/actor_updates",
              "train/critic_updates", "train/critic_learning_rate", "train/explained_variance",
              "train/cost_explained_variance"}  # fmt: skip
    if issubclass(algo, SafeTrustRegionBase):
        shared |= {"train/kl", "train/is_line_search_success", "train/line_search_steps", "train/policy_objective"}
    own = {
        "PPOLag": {"train/lagrange_multiplier"},
        "CPPOPID": {"train/lagrange_multiplier", "train/pid_p", "train/pid_i", "train/pid_d"},
        "IPO": {"train/infeasible"},
        "P3O": {"train/violation", "train/cost_penalty_loss", "train/penalty_active_frac"},
        "P2BPO": {"train/chi", "train/violation", "train/barrier", "train/barrier_gate", "train/multiplier_loss"},
        "FOCOPS": {"train/lagrange_multiplier", "train/multiplier_loss", "train/kl_active_frac"},
        "UnconstrainedPPO": set(),
        "CPO": {"train/optim_case", "train/lambda_star", "train/nu_star", "train/constraint_value"},
        "PCPO": {"train/projection_coefficient", "train/constraint_value"},
        "TRPOLag": {"train/lagrange_multiplier", "train/multiplier_loss"},
    }[algo.__name__]
    assert shared | own <= header, sorted((shared | own) - header)
    # no algorithm-name prefixes and no superseded keys
    prefixes = ("train/p2bpo_", "train/p3o_", "train/ipo_", "train/dual", "train/cpo_", "train/pcpo_", "train/trpo_")
    assert not {k for k in header if k.startswith(prefixes)}
    assert "train/penalty" not in header
