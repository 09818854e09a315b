"""Exact episode batches: every update holds the data of N finished episodes (one env: exactly N whole episodes)."""

from tests.marathon import marathon_helpers as helpers
import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback, load_sidecars
from sb3_safe.marathon import EpisodeBatchA2C, EpisodeBatchPPO, EpisodeBatchTRPO, VariableRolloutBuffer
from sb3_safe.marathon.step_limit import make_marathon_env

ALGOS = {
    "PPO": (EpisodeBatchPPO, {"batch_size": 8, "n_epochs": 1}),
    "A2C": (EpisodeBatchA2C, {}),
    "TRPO": (EpisodeBatchTRPO, {"batch_size": 8}),
}


class BatchRecorder(BaseCallback):
    """Per rollout: buffer size, and the lengths of the episodes that ended in it."""

    def __init__(self):
        super().__init__()
        self.batches, self._lengths = [], []

    def _on_step(self):
        self._lengths += [
            info["episode"]["l"] for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True) if done
        ]
        return True

    def _on_rollout_end(self):
        buffer = self.model.rollout_buffer
        self.batches.append((buffer.buffer_size, list(self._lengths), buffer.returns.shape[0]))
        self._lengths = []


def fake_env(limit, fall_at=None):
    return make_vec_env(lambda: make_marathon_env(helpers.FAKE_ID, limit, fall_at=fall_at), n_envs=1)


@pytest.mark.parametrize("algo", list(ALGOS))
def test_every_update_holds_exactly_n_episodes(algo):
    algo_class, kwargs = ALGOS[algo]
    # episodes of 3, 10 (limit), 5, 2 steps: 1 of 4 reaches the limit, the schedule stays at N=4
    env = fake_env(10, fall_at=[3, None, 5, 2])
    curriculum = DynamicLimitCurriculum([(4, 10), (2, 20)])
    recorder = BatchRecorder()
    model = algo_class("MlpPolicy", env, n_steps=40, device="cpu", **kwargs)
    model.learn(60, callback=[curriculum, recorder])
    assert [b[0] for b in recorder.batches] == [20, 20, 20]  # buffer size = sum of the episode lengths
    assert all(b[1] == [3, 10, 5, 2] and b[2] == 20 for b in recorder.batches)
    assert model.num_timesteps == 60 and curriculum.schedule.index == 0


def test_the_schedule_drives_n_as_well_as_l():
    env = fake_env(10)  # always truncates
    curriculum = DynamicLimitCurriculum([(4, 10), (2, 20), (1, 40)])
    recorder = BatchRecorder()
    model = EpisodeBatchPPO("MlpPolicy", env, n_steps=40, batch_size=8, n_epochs=1, device="cpu")
    model.learn(160, callback=[curriculum, recorder])
    assert [(size, lengths) for size, lengths, _ in recorder.batches] == [
        (40, [10, 10, 10, 10]),
        (40, [20, 20]),
        (40, [40]),
        (40, [40]),
    ]
    assert model.episodes_per_batch == 1


def test_capacity_cuts_a_batch_and_the_next_starts_fresh():
    env = fake_env(None)  # no limit at all: only the capacity ends a batch
    recorder = BatchRecorder()
    model = EpisodeBatchA2C("MlpPolicy", env, n_steps=15, episodes_per_batch=2, device="cpu")
    model.learn(30, callback=recorder)
    assert [(size, lengths) for size, lengths, _ in recorder.batches] == [(15, []), (15, [])]
    assert env.get_attr("elapsed_steps") == [15]  # reset at the start of batch 2, not 30 steps into one episode


def test_buffer_finalize_and_reset():
    env = fake_env(10)
    buffer = VariableRolloutBuffer(8, env.observation_space, env.action_space, device="cpu")
    import torch as th

    for step in range(3):
        buffer.add(np.zeros((1, 1)), np.zeros((1, 1)), np.ones(1), np.array([step == 0]), th.zeros(1), th.zeros(1))
    with pytest.raises(ValueError, match="3 steps were added"):
        buffer.finalize(5)
    buffer.finalize(3)
    buffer.compute_returns_and_advantage(th.zeros(1), np.zeros(1, dtype=bool))
    batch = next(buffer.get(batch_size=None))
    assert batch.observations.shape[0] == 3 and buffer.full
    buffer.reset()
    assert buffer.buffer_size == 8 and buffer.observations.shape[0] == 8 and not buffer.full


def test_several_envs_stop_at_the_n_th_episode_and_running_episodes_continue():
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    # env 0 falls every 3 steps, env 1 runs to its limit of 10
    env = DummyVecEnv(
        [
            lambda: Monitor(make_marathon_env(helpers.FAKE_ID, 10, fall_at=3)),
            lambda: Monitor(make_marathon_env(helpers.FAKE_ID, 10)),
        ]
    )
    recorder = BatchRecorder()
    elapsed = []

    class Elapsed(BaseCallback):
        def _on_step(self):
            return True

        def _on_rollout_end(self):
            elapsed.append(self.training_env.get_attr("elapsed_steps"))

    model = EpisodeBatchPPO("MlpPolicy", env, n_steps=50, batch_size=4, n_epochs=1, episodes_per_batch=2, device="cpu")
    model.learn(20, callback=[recorder, Elapsed()])
    # batch 1: env 0 ends at steps 3 and 6 -> stop after 6 steps per env; env 1 keeps its episode (6 steps in)
    # batch 2: env 0 ends at 9 (step 3), env 1 at its limit 10 (step 4) -> stop after 4 steps per env
    assert [(size, sorted(lengths)) for size, lengths, _ in recorder.batches[:2]] == [(6, [3, 3]), (4, [3, 10])]
    assert elapsed[:2] == [[0, 6], [1, 0]]
    assert recorder.batches[0][2] == 6 and model.rollout_buffer.returns.shape[0] == model.rollout_buffer.buffer_size * 2


def test_saves_and_loads(tmp_path):
    model = EpisodeBatchPPO(
        "MlpPolicy", fake_env(5), n_steps=20, batch_size=10, n_epochs=1, episodes_per_batch=2, device="cpu"
    )
    model.learn(20, callback=EvenCheckpointCallback(20, n_checkpoints=1, save_path=str(tmp_path)))
    sidecar = load_sidecars(str(tmp_path))[0]
    assert sidecar["algo"] == "sb3_safe.marathon.episode_batches:EpisodeBatchPPO"
    loaded = EpisodeBatchPPO.load(sidecar["model_path"], env=fake_env(5), device="cpu")
    assert loaded.episodes_per_batch == 2 and isinstance(loaded.rollout_buffer, VariableRolloutBuffer)
    assert sidecar["num_timesteps"] == 20 and model.rollout_buffer.buffer_size == 10  # two 5-step episodes per update


def test_a_batch_cut_at_capacity_equals_the_fixed_steps_rollout_of_sb3():
    # same seed, no episode-count stop: the collected buffer (incl. timeout bootstrapping at the limit) must match PPO's
    from stable_baselines3 import PPO

    buffers = []
    for algo_class, extra in ((PPO, {}), (EpisodeBatchPPO, {"episodes_per_batch": 10_000})):
        model = algo_class("MlpPolicy", fake_env(7), n_steps=30, batch_size=10, n_epochs=1, seed=3, device="cpu", **extra)
        model.learn(30)
        buffers.append(model.rollout_buffer)
    for name in ("observations", "actions", "rewards", "episode_starts", "values", "log_probs", "returns", "advantages"):
        np.testing.assert_allclose(getattr(buffers[0], name), getattr(buffers[1], name), rtol=1e-6, err_msg=name)
