"""The dynamic and static curriculum callbacks on the fake constant-velocity env."""

from tests.marathon import marathon_helpers as helpers
import pytest
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback, StaticLimitCurriculum, latest_checkpoint
from sb3_safe.marathon.limit_schedules import StaticSchedule

# several tests use rollouts smaller than N*L on purpose; the warning itself is tested in test_rollout_size_mismatch_warns
pytestmark = pytest.mark.filterwarnings("ignore:rollout size n_steps")


def fake_vec_env(limit=1000, n_envs=1, **env_kwargs):
    return make_vec_env(lambda: helpers_env(limit, **env_kwargs), n_envs=n_envs)


def helpers_env(limit, **env_kwargs):
    from sb3_safe.marathon.step_limit import make_marathon_env

    return make_marathon_env(helpers.FAKE_ID, limit, **env_kwargs)


class StateAtRolloutEnd(BaseCallback):
    """Records the curriculum state after every rollout end (it runs after the curriculum in the list)."""

    def __init__(self, curriculum):
        super().__init__()
        self.curriculum = curriculum
        self.states = []

    def _on_step(self):
        return True

    def _on_rollout_end(self):
        self.states.append(self.curriculum.schedule.state)


def test_always_truncating_reference_schedule_advances_every_rollout():
    # 20000-step rollouts as in the spec. Deviation for test time: 10 envs x 2000 steps instead of 1 x 20000; each
    # state's N episodes still end exactly within one rollout (e.g. L=125: 16 episodes per env, 160 in all).
    env = fake_vec_env(n_envs=10)
    curriculum = DynamicLimitCurriculum()
    recorder = StateAtRolloutEnd(curriculum)
    A2C("MlpPolicy", env, n_steps=2000, device="cpu").learn(6 * 20000, callback=[curriculum, recorder])
    assert recorder.states == [(80, 250), (40, 500), (20, 1000), (10, 2000), (5, 4000), (5, 4000)]
    assert [state for _, state in curriculum.history] == [0, 1, 2, 3, 4, 5]
    assert [t for t, _ in curriculum.history] == [0, 20000, 40000, 60000, 80000, 100000]


def test_always_truncating_fast_variant_reaches_last_state_and_stays():
    env = fake_vec_env()
    curriculum = DynamicLimitCurriculum([(8, 5), (4, 10), (2, 20)])
    recorder = StateAtRolloutEnd(curriculum)
    A2C("MlpPolicy", env, n_steps=40, device="cpu").learn(5 * 40, callback=[curriculum, recorder])
    assert recorder.states == [(4, 10), (2, 20), (2, 20), (2, 20), (2, 20)]
    assert env.env_method("get_step_limit") == [20]


def test_always_falling_never_advances():
    env = fake_vec_env(fall_at=3)
    curriculum = DynamicLimitCurriculum([(8, 5), (4, 10), (2, 20)])
    recorder = StateAtRolloutEnd(curriculum)
    A2C("MlpPolicy", env, n_steps=40, device="cpu").learn(6 * 40, callback=[curriculum, recorder])
    assert recorder.states == [(8, 5)] * 6
    assert curriculum.last_reached_fraction == 0.0


@pytest.mark.parametrize("n_reached, advances", [(5, False), (6, True)])
def test_threshold_boundary_k_versus_k_plus_1(n_reached, advances):
    # N = 8, K = round(16/3) = 5: exactly K episodes at the limit do not advance, K + 1 do
    limit = 10
    script = [None] * n_reached + [2] * (8 - n_reached)  # None: runs into the limit
    n_steps = n_reached * limit + (8 - n_reached) * 2  # the rollout holds exactly these 8 episodes
    env = fake_vec_env(limit=limit, fall_at=script)
    curriculum = DynamicLimitCurriculum([(8, limit), (4, 20)])
    A2C("MlpPolicy", env, n_steps=n_steps, device="cpu").learn(n_steps, callback=curriculum)
    assert curriculum.schedule.n_decisions == 1
    assert curriculum.schedule.index == (1 if advances else 0)
    assert curriculum.last_reached_fraction == n_reached / 8


def test_fewer_than_n_episodes_carry_over_to_the_next_rollout():
    env = fake_vec_env()
    curriculum = DynamicLimitCurriculum([(8, 5), (4, 10)])
    recorder = StateAtRolloutEnd(curriculum)
    # 25-step rollouts hold 5 episodes: the first decision happens at the end of rollout 2
    A2C("MlpPolicy", env, n_steps=25, device="cpu").learn(50, callback=[curriculum, recorder])
    assert recorder.states == [(8, 5), (4, 10)]


def test_rollout_fraction_decision():
    env = fake_vec_env(fall_at=[None, None, 2])  # 2 of 3 reach the limit
    curriculum = DynamicLimitCurriculum(
        [(100, 5), (50, 10)], decision="rollout_fraction", min_episodes=3, threshold="two_thirds"
    )
    A2C("MlpPolicy", env, n_steps=12, device="cpu").learn(12, callback=curriculum)
    assert curriculum.schedule.index == 1  # 2/3 >= 2/3 under the paper-text reading


def test_curriculum_without_limit_wrapper_fails_clearly():
    env = make_vec_env(helpers.FAKE_ID, n_envs=1)
    with pytest.raises(ValueError, match="MutableStepLimit"):
        A2C("MlpPolicy", env, n_steps=8, device="cpu").learn(8, callback=DynamicLimitCurriculum([(2, 4)]))


def test_time_limit_below_the_wrapper_is_refused_and_monitor_below_warns():
    import gymnasium as gym

    from sb3_safe.marathon.step_limit import MutableStepLimit

    hidden_limit = make_vec_env(lambda: MutableStepLimit(gym.make(helpers.FAKE_ID, max_episode_steps=50), 100), n_envs=1)
    with pytest.raises(ValueError, match="TimeLimit lies below"):
        A2C("MlpPolicy", hidden_limit, n_steps=10, device="cpu").learn(10, callback=DynamicLimitCurriculum([(1, 10)]))
    outside_monitor = make_vec_env(helpers.FAKE_ID, n_envs=1, wrapper_class=MutableStepLimit, wrapper_kwargs={"limit": 10})
    with pytest.warns(UserWarning, match="Monitor lies below"):
        A2C("MlpPolicy", outside_monitor, n_steps=10, device="cpu").learn(10, callback=DynamicLimitCurriculum([(1, 10)]))


def test_rollout_size_mismatch_warns():
    env = fake_vec_env()
    with pytest.warns(UserWarning, match="differs from the schedule"):
        A2C("MlpPolicy", env, n_steps=8, device="cpu").learn(8, callback=DynamicLimitCurriculum([(2, 5), (1, 10)]))


def test_static_switches_at_half_of_the_timesteps_and_later_episodes_use_2000():
    env = fake_vec_env()
    curriculum = StaticLimitCurriculum()  # (20, 1000) -> (10, 2000) at 0.5 T
    recorder = helpers.EpisodeRecorder()
    A2C("MlpPolicy", env, n_steps=1000, device="cpu").learn(6000, callback=[curriculum, recorder])
    assert curriculum.history == [(0, 0), (3000, 1)]  # 3000 is the first rollout end with t >= 0.5 * 6000
    assert [(e["t"], e["l"], e["limit"]) for e in recorder.episodes] == [
        (1000, 1000, 1000),
        (2000, 1000, 1000),
        (3000, 1000, 1000),
        (5000, 2000, 2000),
    ]


def test_static_switch_by_episodes():
    env = fake_vec_env()
    curriculum = StaticLimitCurriculum(StaticSchedule((2, 10), (1, 20)), switch_at="episodes", switch_episodes=5)
    recorder = helpers.EpisodeRecorder()
    A2C("MlpPolicy", env, n_steps=20, device="cpu").learn(100, callback=[curriculum, recorder])
    assert curriculum.history == [(0, 0), (60, 1)]  # 2 episodes per rollout: 6 >= 5 after rollout 3
    assert [e["l"] for e in recorder.episodes] == [10] * 6 + [20] * 2


def test_static_rejects_bad_arguments():
    with pytest.raises(ValueError, match="switch_episodes"):
        StaticLimitCurriculum(switch_at="episodes")
    with pytest.raises(ValueError, match="switch_fraction"):
        StaticLimitCurriculum(switch_fraction=1.5)
    with pytest.raises(ValueError, match="switch_at"):
        StaticLimitCurriculum(switch_at="updates")


def test_state_dict_round_trip_and_resume(tmp_path):
    schedule = [(4, 5), (2, 10), (1, 20)]
    env = fake_vec_env()
    curriculum = DynamicLimitCurriculum(schedule)
    checkpoints = EvenCheckpointCallback(40, n_checkpoints=2, save_path=str(tmp_path))
    model = PPO("MlpPolicy", env, n_steps=20, batch_size=20, n_epochs=1, device="cpu")
    model.learn(20, callback=[curriculum, checkpoints])  # 4 episodes of 5 -> state 1 (L=10)
    assert curriculum.schedule.index == 1
    assert latest_checkpoint(str(tmp_path))["curriculum"]["schedule"]["index"] == 1  # saved at training end

    # round trip through JSON-like dicts
    state = curriculum.state_dict()
    copy = DynamicLimitCurriculum(schedule)
    copy.load_state_dict(state)
    assert copy.state_dict() == state
    with pytest.raises(ValueError, match="cannot be loaded"):
        StaticLimitCurriculum().load_state_dict(state)

    # continue the same model (checkpoint 1 is kept, not rewritten), then resume a fresh copy from the latest sidecar
    model.learn(20, callback=[curriculum, checkpoints], reset_num_timesteps=False)  # writes checkpoint 2 at t=40
    sidecar = latest_checkpoint(str(tmp_path))
    assert sidecar["k"] == 2 and sidecar["curriculum"]["schedule"]["index"] == 2
    resumed_env = fake_vec_env(limit=1000)
    resumed = DynamicLimitCurriculum(schedule)
    resumed.load_state_dict(sidecar["curriculum"])
    resumed_model = PPO.load(sidecar["model_path"], env=resumed_env, device="cpu")
    resumed_ckpt = EvenCheckpointCallback(80, n_checkpoints=4, save_path=str(tmp_path / "resumed"))
    recorder = helpers.EpisodeRecorder()
    resumed_model.learn(40, callback=[resumed, resumed_ckpt, recorder], reset_num_timesteps=False)
    assert resumed_env.env_method("get_step_limit") == [20]  # the restored limit was pushed, not the env's 1000
    assert [e["l"] for e in recorder.episodes] == [20, 20]
    assert resumed.history[-1] == (40, 2)


@pytest.mark.parametrize("reset_each_rollout, expected_elapsed", [(False, 90), (True, 30)])
def test_reset_at_rollout_start(reset_each_rollout, expected_elapsed):
    from sb3_safe.callbacks import ResetAtRolloutStart

    env = fake_vec_env(limit=1000)
    recorder = helpers.EpisodeRecorder()
    callbacks = [ResetAtRolloutStart(), recorder] if reset_each_rollout else [recorder]
    A2C("MlpPolicy", env, n_steps=30, device="cpu").learn(90, callback=callbacks)
    assert env.get_attr("elapsed_steps") == [expected_elapsed]
    assert recorder.episodes == []  # the cut episodes are never reported as finished


def test_static_state_restores_the_switch():
    env = fake_vec_env()
    curriculum = StaticLimitCurriculum(StaticSchedule((2, 10), (1, 20)))
    model = A2C("MlpPolicy", env, n_steps=20, device="cpu")
    model.learn(40, callback=curriculum)  # switches at t=20 (>= 0.5 * 40)
    restored = StaticLimitCurriculum(StaticSchedule((2, 10), (1, 20)))
    restored.load_state_dict(curriculum.state_dict())
    assert restored.schedule.switched and restored.n_episodes_total == curriculum.n_episodes_total
    fresh_env = fake_vec_env(limit=1000)
    A2C("MlpPolicy", fresh_env, n_steps=20, device="cpu").learn(20, callback=restored)
    assert fresh_env.env_method("get_step_limit") == [20]
