"""``SafeExperimentManager``: rl-zoo3's ExperimentManager with cost-aware evaluation and optimisation.

What changes against the stock manager:

- every config entry (YAML plus ``-params``) is validated against the zoo's keys and the algorithm's
  constructor, so a typo'd key or a wrong type fails naming the key, and a missing env entry lists the ids
  the file has;
- ``lin_<start>[_<end>]`` schedules (``sb3_safe.common.schedules``) also work for ``critic_learning_rate``,
  ``clip_range_cost_vf`` and ``std_schedule``;
- the stock ``EvalCallback`` (best model by reward) is replaced by :class:`SafeEvalCallback` (feasible best
  model, costs in ``evaluations.npz``), whenever the env reports a cost;
- ``progress.csv`` is written into the run folder (the curves of ``sb3-safe plot``), and so are the checkpoints
  of an ``EvenCheckpointCallback`` given without a ``save_path`` (where ``sb3-safe select`` looks for them);
- the optuna objective scores a trial by ``mean_reward − objective_cost_coef · max(0, mean_cost − cost_limit)``
  instead of the reward alone;
- under ``sb3-safe train`` (:attr:`SafeExperimentManager.resume_options` set), runs write resume checkpoints and
  the same command continues an unfinished run of the same settings in its folder (:mod:`sb3_safe.zoo.resume`).
"""

from __future__ import annotations

import os
import warnings
from pprint import pprint
from typing import Any

import gymnasium as gym
import optuna
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER
from rl_zoo3.utils import ALGOS, get_callback_list
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.utils import ConstantSchedule
from stable_baselines3.common.vec_env import VecEnv

from sb3_safe.callbacks import EvenCheckpointCallback, ProgressCSVCallback, SafeEvalCallback
from sb3_safe.common.off_policy_algorithm import SafeOffPolicyMixin
from sb3_safe.common.on_policy_algorithm import SafeOnPolicyAlgorithm
from sb3_safe.callbacks.resume import ResumeSession
from sb3_safe.common.schedules import parse_linear_schedule
from sb3_safe.config.files import load_config_file
from sb3_safe.config.errors import ConfigError
from sb3_safe.zoo.resume import ZooResumeOptions, find_unfinished_run, zoo_settings
from sb3_safe.config.validation import SCHEDULE_KEYS, validate_hyperparams


class SafeTrialEvalCallback(SafeEvalCallback):
    """Report a cost-penalised score to an optuna trial after every evaluation, and prune when told.

    :param trial: the optuna trial
    :param cost_coef: weight of the violation ``max(0, mean_cost − cost_limit)`` subtracted from the reward
    """

    def __init__(self, eval_env: Any, trial: optuna.Trial, cost_coef: float = 1.0, **kwargs: Any):
        super().__init__(eval_env, **kwargs)
        self.trial = trial
        self.cost_coef = cost_coef
        self.eval_idx = 0
        self.is_pruned = False
        self.last_score = -float("inf")

    def score(self) -> float:
        """The penalised score of the last evaluation."""
        limit = self.current_cost_limit()
        violation = 0.0 if limit is None else max(0.0, self.last_mean_cost - limit)
        return float(self.last_mean_reward - self.cost_coef * violation)

    def _on_step(self) -> bool:
        if self.eval_freq <= 0 or self.n_calls % self.eval_freq != 0:
            return True
        super()._on_step()
        self.eval_idx += 1
        self.last_score = self.score()
        self.trial.report(self.last_score, self.eval_idx)
        if self.trial.should_prune():
            self.is_pruned = True
            return False
        return True


def env_reports_cost(env_id: str, env_kwargs: dict[str, Any] | None = None, cost_info_key: str = "cost") -> bool:
    """Whether one step of ``env_id`` puts a cost in its info (used to decide the eval callback of baselines)."""
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        _, info = env.reset(seed=0)
        _, _, _, _, info = env.step(env.action_space.sample())
        return cost_info_key in info
    finally:
        env.close()


class SafeExperimentManager(ExperimentManager):
    """rl-zoo3's experiment manager with cost-aware evaluation, best-model selection and optuna objective."""

    #: weight of the cost-limit violation in the optuna objective (reward units per unit of episode cost;
    #: ``sb3-safe train -optimize --objective-cost-coef``)
    objective_cost_coef: float = 1.0
    #: which part of the search space a trial samples (``--search-space``, ``sb3_safe.zoo.hyperparams_opt``)
    search_space: str = "full"
    #: set by ``sb3-safe train`` (``--no-resume``, ``--checkpoint-every``); None: no resume checkpoints
    resume_options: ZooResumeOptions | None = None
    _resume: ResumeSession | None = None
    _saved_hyperparams: dict[str, Any] | None = None

    # -- resuming (sb3_safe.zoo.resume) ------------------------------------------------------------------------------
    def _resumable(self) -> bool:
        return (
            self.resume_options is not None
            and not self.optimize_hyperparameters
            and issubclass(ALGOS[self.algo], (OnPolicyAlgorithm, OffPolicyAlgorithm))
        )

    def create_log_folder(self) -> None:
        """Choose the run folder: an unfinished run of the same settings when there is one (it continues), else
        rl-zoo3's new ``<env>_<N>``."""
        if self._resumable():
            options = self.resume_options
            assert options is not None and self._saved_hyperparams is not None
            settings = zoo_settings(self.args, self._saved_hyperparams, options.seed)
            session = None
            if options.resume:
                session = find_unfinished_run(self.log_path, str(self.env_name), settings, options.period)
            if session is None:
                session = ResumeSession(self.save_path, settings, options.period, fresh=True)
            else:
                point = session.point
                assert point is not None
                self.save_path = str(session.run_dir)
                self.params_path = f"{self.save_path}/{self.env_name}"
                self.seed = self.args.seed = point.meta.get("seed", self.seed)
                point.truncate_logs()  # before the Monitor files and progress.csv are opened again
            self._resume = session
        super().create_log_folder()

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> VecEnv:
        if self._resume is None or self._resume.point is None or eval_env or no_log:
            return super().create_envs(n_envs, eval_env, no_log)
        monitor_kwargs = self.monitor_kwargs
        self.monitor_kwargs = {**monitor_kwargs, "override_existing": False}  # continue the Monitor files
        try:
            return super().create_envs(n_envs, eval_env, no_log)
        finally:
            self.monitor_kwargs = monitor_kwargs

    def setup_experiment(self) -> tuple[BaseAlgorithm, dict[str, Any]] | None:
        results = super().setup_experiment()
        if results is None or self._resume is None or self._resume.point is None:
            return results
        model, saved_hyperparams = results
        resumed = self._resume.point.load_model(
            ALGOS[self.algo], model.get_env(), tensorboard_log=self.tensorboard_log, verbose=self.verbose
        )
        return resumed, saved_hyperparams

    def learn(self, model: BaseAlgorithm) -> None:
        """rl-zoo3's ``learn``, with the resume callback first and a resumed run continued to the budget."""
        if self._resume is None:
            return super().learn(model)
        kwargs: dict[str, Any] = {}
        if self.log_interval > -1:
            kwargs["log_interval"] = self.log_interval
        elif self.log_interval < -1:
            kwargs["log_interval"] = None
        progress_bar = self.callbacks[0] if self.callbacks else None
        kwargs["callback"] = [self._resume.make_callback(self.seed), *self.callbacks]
        self._interrupted = False
        try:
            model.learn(self.n_timesteps - model.num_timesteps, reset_num_timesteps=self._resume.point is None, **kwargs)
        except KeyboardInterrupt:  # rl-zoo3 saves the model of an interrupted run
            self._interrupted = True
        finally:
            if progress_bar is not None:
                progress_bar.on_training_end()
            try:
                assert model.env is not None
                model.env.close()
            except EOFError:
                pass

    def save_trained_model(self, model: BaseAlgorithm) -> None:
        super().save_trained_model(model)
        if self._resume is None:
            return
        if model.num_timesteps >= self.n_timesteps and not getattr(self, "_interrupted", False):
            self._resume.finish()
        else:
            print(
                f"The run stopped at {model.num_timesteps:,} of {self.n_timesteps:,} env steps; run the same command "
                f"again to {self._resume.how_to_continue()} (--no-resume starts a new run instead).",
                flush=True,
            )

    # -- hyperparameters ---------------------------------------------------------------------------------------------
    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        where_file = self.config
        if self.config.endswith((".yml", ".yaml")):
            data = load_config_file(self.config)
            if self.env_name.gym_id not in data and "default" not in data and not self._is_atari:
                ids = ", ".join(sorted(data))
                raise ConfigError(
                    f"{self.config} has no entry for env {self.env_name.gym_id!r} (algorithm {self.algo}); it has: {ids}. "
                    f"Add an entry '{self.env_name.gym_id}:' (n_timesteps, policy, ...) or pass another file with -conf."
                )
        hyperparams, saved_hyperparams = super().read_hyperparameters()
        validate_hyperparams(self.algo, hyperparams, f"{os.path.basename(where_file)}[{self.env_name.gym_id}] (with -params)")
        self._saved_hyperparams = saved_hyperparams  # the run's settings, for resuming
        return hyperparams, saved_hyperparams

    @staticmethod
    def _preprocess_schedules(hyperparams: dict[str, Any]) -> dict[str, Any]:
        """``lin_<x>`` and numbers become schedules, as rl-zoo3 does, but with SB3's own schedule classes
        (``LinearSchedule``/``ConstantSchedule``): rl-zoo3's would be pickled into the saved model, which then
        could not be loaded without rl-zoo3 installed (and loading it would import rl-zoo3)."""
        for key in sorted(SCHEDULE_KEYS):
            value = hyperparams.get(key)
            if isinstance(value, str):
                hyperparams[key] = parse_linear_schedule(value, key)
            elif isinstance(value, (float, int)) and not isinstance(value, bool) and value >= 0:
                hyperparams[key] = ConstantSchedule(float(value))
        return hyperparams

    # -- callbacks ---------------------------------------------------------------------------------------------------
    def _uses_costs(self) -> bool:
        if issubclass(ALGOS[self.algo], (SafeOnPolicyAlgorithm, SafeOffPolicyMixin)):
            return True
        return env_reports_cost(self.env_name.gym_id, self.eval_env_kwargs)

    def create_callbacks(self) -> None:
        super().create_callbacks()
        for callback in self.callbacks:
            if isinstance(callback, EvenCheckpointCallback) and callback.save_path is None:
                callback.save_path = self.save_path  # the run's log folder, beside the final model (sb3-safe select)
        if not self.optimize_hyperparameters:
            self.callbacks.append(ProgressCSVCallback(self.save_path))
        for index, callback in enumerate(self.callbacks):
            if type(callback) is EvalCallback and self._uses_costs():
                self.callbacks[index] = SafeEvalCallback(
                    callback.eval_env,
                    callback_on_new_best=callback.callback_on_new_best,
                    best_model_save_path=self.save_path,
                    n_eval_episodes=self.n_eval_episodes,
                    log_path=self.save_path,
                    eval_freq=self.eval_freq,
                    deterministic=self.deterministic_eval,
                )

    # -- optuna ------------------------------------------------------------------------------------------------------
    def objective(self, trial: optuna.Trial) -> float:
        """One optuna trial: sample, train, and score by reward minus the weighted cost-limit violation."""
        kwargs = self._hyperparams.copy()
        n_envs = self.n_envs
        sampled = HYPERPARAMS_SAMPLER[self.algo](trial, self.n_actions, n_envs, {"search_space": self.search_space})
        kwargs.update(sampled)
        # Each trial has its own seed, --seed + the trial's number, so a study is reproducible and its trials do not
        # all tune to one seed's luck; tuning seeds are kept apart from the seeds a report uses (docs/tools/runs.rst).
        base_seed = self.seed
        self.seed = base_seed + trial.number
        try:
            env = self.create_envs(n_envs, no_log=True)
            eval_env = self.create_envs(n_envs=self.n_eval_envs, eval_env=True)
        finally:
            self.seed = base_seed
        trial.set_user_attr("seed", base_seed + trial.number)
        with warnings.catch_warnings():
            # a sampled minibatch that does not divide the sampled rollout is fine for a trial (one short batch)
            warnings.filterwarnings("ignore", message=r"batch_size=\d+ does not divide the rollout")
            model = ALGOS[self.algo](
                env=env,
                tensorboard_log=None,
                seed=base_seed + trial.number,
                verbose=self.verbose if self.verbose >= 2 else 0,
                device=self.device,
                **kwargs,
            )
        eval_freq = max(int(self.n_timesteps / self.n_evaluations) // self.n_envs, 1)
        path = None
        if self.optimization_log_path is not None:
            path = os.path.join(self.optimization_log_path, f"trial_{trial.number!s}")
        eval_callback = SafeTrialEvalCallback(
            eval_env,
            trial,
            cost_coef=self.objective_cost_coef,
            best_model_save_path=path,
            log_path=path,
            n_eval_episodes=self.n_eval_episodes,
            eval_freq=eval_freq,
            deterministic=self.deterministic_eval,
            verbose=0,
        )
        callbacks = [*get_callback_list({"callback": self.specified_callbacks}), eval_callback]
        for callback in callbacks:  # a trial's checkpoints go to its own folder (none without an optimisation log)
            if isinstance(callback, EvenCheckpointCallback) and callback.save_path is None:
                callback.save_path = path
        callbacks = [c for c in callbacks if not (isinstance(c, EvenCheckpointCallback) and c.save_path is None)]
        try:
            model.learn(self.n_timesteps, callback=callbacks)
        except (AssertionError, ValueError) as error:
            # diverging sampled hyperparameters (NaNs): prune the trial, as the stock objective does
            print(error)
            pprint(sampled)
            raise optuna.exceptions.TrialPruned() from error
        finally:
            train_env = model.get_env()
            if train_env is not None:
                train_env.close()
            eval_env.close()
        if eval_callback.is_pruned:
            raise optuna.exceptions.TrialPruned()
        trial.set_user_attr("mean_reward", eval_callback.last_mean_reward)
        trial.set_user_attr("mean_cost", eval_callback.last_mean_cost)
        return eval_callback.last_score
