"""Cost-aware evaluation and cost-limit schedules (sb3-integration §9).

``SafeEvalCallback`` is SB3's ``EvalCallback`` with the episode cost measured next to the return, the
``eval/*`` cost keys logged, the costs stored in ``evaluations.npz``, and a best-model rule that respects
the cost limit. ``CostLimitScheduleCallback`` moves ``model.cost_limit`` along a schedule of the training
progress (the zoo parses ``lin_*`` strings only for its own keys, so we parse ours).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, is_vecenv_wrapped, sync_envs_normalization

from sb3_safe.common.costs import extract_costs
from sb3_safe.common.schedules import parse_schedule

SelectionLiteral = Literal["reward", "feasible_reward", "lagrangian"]
_SELECTIONS = ("reward", "feasible_reward", "lagrangian")


class SafeEvalCallback(EvalCallback):
    """Evaluate the agent every ``eval_freq`` calls, measuring return **and** episode cost.

    Logs ``eval/mean_reward``, ``eval/mean_ep_length`` (as SB3) and ``eval/mean_cost``, ``eval/std_cost``,
    ``eval/cost_violation_rate`` (fraction of episodes with cost above the limit), ``eval/feasible``
    (1 when the mean cost is within the limit). ``evaluations.npz`` gets a ``costs`` array shaped like
    ``results``. The best model (``best_model.zip``) is chosen by ``selection``:

    - ``"feasible_reward"`` (default): the highest mean reward among evaluations whose mean cost is within the
      limit; until one is feasible, the lowest mean cost. A feasible evaluation always beats an infeasible one.
    - ``"reward"``: SB3's rule (highest mean reward, cost ignored).
    - ``"lagrangian"``: the highest ``mean_reward − coef · max(0, mean_cost − limit)``.

    ``best_mean_reward`` is the mean reward of the selected best model (so SB3/zoo callbacks that read it
    keep working) and ``best_mean_cost`` its mean cost. Without a cost limit (``cost_limit=None`` and a model
    that has no ``cost_limit``, e.g. plain PPO) every evaluation counts as feasible, so selection is by reward,
    while the costs are still measured and logged.

    :param eval_env: the env used for evaluation; its infos must hold the cost
    :param cost_limit: the episode-cost limit; None reads ``model.cost_limit`` at each evaluation, which
        follows a :class:`CostLimitScheduleCallback`
    :param selection: the best-model rule, see above
    :param lagrangian_coef: the coefficient of ``"lagrangian"`` selection (None: the model's current
        ``lagrange_multiplier`` if it has one, else 1.0)
    :param cost_info_key: the info key with the per-step cost
    The other parameters are ``EvalCallback``'s.
    """

    def __init__(
        self,
        eval_env: gym.Env | VecEnv,
        callback_on_new_best: BaseCallback | None = None,
        callback_after_eval: BaseCallback | None = None,
        n_eval_episodes: int = 5,
        eval_freq: int = 10000,
        log_path: str | None = None,
        best_model_save_path: str | None = None,
        deterministic: bool = True,
        render: bool = False,
        verbose: int = 1,
        warn: bool = True,
        cost_limit: float | None = None,
        selection: SelectionLiteral = "feasible_reward",
        lagrangian_coef: float | None = None,
        cost_info_key: str = "cost",
    ):
        if selection not in _SELECTIONS:
            raise ValueError(f"selection must be one of {_SELECTIONS}, got {selection!r}.")
        super().__init__(
            eval_env,
            callback_on_new_best=callback_on_new_best,
            callback_after_eval=callback_after_eval,
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            log_path=log_path,
            best_model_save_path=best_model_save_path,
            deterministic=deterministic,
            render=render,
            verbose=verbose,
            warn=warn,
        )
        self.cost_limit = cost_limit
        self.selection: SelectionLiteral = selection
        self.lagrangian_coef = lagrangian_coef
        self.cost_info_key = cost_info_key
        self.evaluations_costs: list[list[float]] = []
        self.last_mean_cost = np.inf
        self.best_mean_cost = np.inf
        self.last_feasible = False
        self._best_key: tuple[float, float] = (-np.inf, -np.inf)

    def current_cost_limit(self) -> float | None:
        """The limit used now: the constructor's, else the model's (None when neither exists)."""
        if self.cost_limit is not None:
            return float(self.cost_limit)
        model_limit = getattr(self.model, "cost_limit", None)
        return None if model_limit is None else float(model_limit)

    def _selection_key(self, mean_reward: float, mean_cost: float, limit: float | None) -> tuple[float, float]:
        """A key ordered like the selection rule (larger is better)."""
        feasible = limit is None or mean_cost <= limit
        if self.selection == "reward":
            return (0.0, mean_reward)
        if self.selection == "feasible_reward":
            return (1.0, mean_reward) if feasible else (0.0, -mean_cost)
        coef = self.lagrangian_coef
        if coef is None:
            coef = float(getattr(self.model, "lagrange_multiplier", 1.0))
        violation = 0.0 if limit is None else max(0.0, mean_cost - limit)
        return (0.0, mean_reward - coef * violation)

    def _evaluate(self) -> tuple[list[float], list[int], list[float]]:
        """Run the episodes; return per-episode returns, lengths and undiscounted costs."""
        env = self.eval_env
        is_monitor_wrapped = is_vecenv_wrapped(env, VecMonitor) or env.env_is_wrapped(Monitor)[0]
        running = np.zeros(env.num_envs, dtype=np.float64)
        costs: list[float] = []

        def _on_eval_step(local_vars: dict[str, Any], global_vars: dict[str, Any]) -> None:
            i, info = local_vars["i"], local_vars["info"]
            running[i] += extract_costs([info], self.cost_info_key, env_name="the eval env")[0]
            # evaluate_policy counts an episode at `done` unless Monitor says it was not a real end
            if local_vars["done"] and (not is_monitor_wrapped or "episode" in info):
                costs.append(float(running[i]))
                running[i] = 0.0
            self._log_success_callback(local_vars, global_vars)

        returns, lengths = evaluate_policy(
            self.model,
            env,
            n_eval_episodes=self.n_eval_episodes,
            render=self.render,
            deterministic=self.deterministic,
            return_episode_rewards=True,
            warn=self.warn,
            callback=_on_eval_step,
        )
        return [float(r) for r in returns], [int(n) for n in lengths], costs  # type: ignore[union-attr]

    def _on_step(self) -> bool:
        # Overridden whole: the parent dumps the logger and saves the best model by reward inside _on_step.
        if self.eval_freq <= 0 or self.n_calls % self.eval_freq != 0:
            return True
        if self.model.get_vec_normalize_env() is not None:
            try:
                sync_envs_normalization(self.training_env, self.eval_env)
            except AttributeError as error:
                raise AssertionError(
                    "The training and eval envs are not wrapped the same way (VecNormalize): wrap the eval env "
                    "like the training env so its normalisation statistics can be synced."
                ) from error
        self._is_success_buffer = []
        returns, lengths, costs = self._evaluate()
        limit = self.current_cost_limit()
        mean_reward, std_reward = float(np.mean(returns)), float(np.std(returns))
        mean_cost, std_cost = float(np.mean(costs)), float(np.std(costs))
        self.last_mean_reward = mean_reward
        self.last_mean_cost = mean_cost
        self.last_feasible = limit is None or mean_cost <= limit
        violation_rate = 0.0 if limit is None else float(np.mean(np.asarray(costs) > limit))

        if self.log_path is not None:
            self.evaluations_timesteps.append(self.num_timesteps)
            self.evaluations_results.append(returns)  # type: ignore[arg-type]
            self.evaluations_length.append(lengths)
            self.evaluations_costs.append(costs)
            extra: dict[str, Any] = {}
            if len(self._is_success_buffer) > 0:
                self.evaluations_successes.append(self._is_success_buffer)
                extra["successes"] = self.evaluations_successes
            np.savez(
                self.log_path,
                timesteps=self.evaluations_timesteps,
                results=self.evaluations_results,
                ep_lengths=self.evaluations_length,
                costs=self.evaluations_costs,
                cost_limit=np.nan if limit is None else limit,
                **extra,
            )

        if self.verbose >= 1:
            limit_text = "no limit" if limit is None else f"limit {limit:g}"
            print(
                f"Eval num_timesteps={self.num_timesteps}, episode_reward={mean_reward:.2f} +/- {std_reward:.2f}, "
                f"episode_cost={mean_cost:.2f} +/- {std_cost:.2f} ({limit_text})"
            )
        self.logger.record("eval/mean_reward", mean_reward)
        self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
        self.logger.record("eval/mean_cost", mean_cost)
        self.logger.record("eval/std_cost", std_cost)
        self.logger.record("eval/cost_violation_rate", violation_rate)
        self.logger.record("eval/feasible", float(self.last_feasible))
        if len(self._is_success_buffer) > 0:
            self.logger.record("eval/success_rate", float(np.mean(self._is_success_buffer)))
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)

        continue_training = True
        key = self._selection_key(mean_reward, mean_cost, limit)
        if key > self._best_key:
            self._best_key = key
            self.best_mean_reward = mean_reward
            self.best_mean_cost = mean_cost
            if self.verbose >= 1:
                print(f"New best model ({self.selection}): reward {mean_reward:.2f}, cost {mean_cost:.2f}")
            if self.best_model_save_path is not None:
                self.model.save(os.path.join(self.best_model_save_path, "best_model"))
            if self.callback_on_new_best is not None:
                continue_training = self.callback_on_new_best.on_step()
        if self.callback is not None:
            continue_training = continue_training and self._on_event()
        return continue_training


def parse_cost_limit_schedule(schedule: Callable[[float], float] | str | float) -> Callable[[float], float]:
    """A cost-limit schedule (``"lin_a_b"``: ``a`` at the start, ``b`` at the end; a number; or a callable of the
    progress remaining) as a callable of the progress remaining (``sb3_safe.common.schedules.parse_schedule``)."""
    return parse_schedule(schedule, "cost-limit schedule")


class CostLimitScheduleCallback(BaseCallback):
    """Set ``model.cost_limit`` from the training progress: a cost-limit curriculum.

    The limit is set at the start of training and at the end of every rollout, i.e. before the update
    that uses it. The progress is computed as ``1 − num_timesteps / total_timesteps``, which is the value
    SB3 assigns to ``_current_progress_remaining`` right after the rollout.

    :param schedule: ``"lin_a_b"`` (e.g. ``"lin_50_25"``: 50 at the start, 25 at the end), a number, or a
        callable of the progress remaining (1 → 0)
    :param verbose: 1 prints every change
    """

    def __init__(self, schedule: Callable[[float], float] | str | float, verbose: int = 0):
        super().__init__(verbose=verbose)
        self.schedule = parse_cost_limit_schedule(schedule)

    def _progress_remaining(self) -> float:
        total = getattr(self.model, "_total_timesteps", 0)
        if not total:
            return 1.0
        return float(min(max(1.0 - self.model.num_timesteps / total, 0.0), 1.0))

    def _apply(self) -> None:
        if not hasattr(self.model, "cost_limit"):
            raise TypeError(
                f"CostLimitScheduleCallback needs a safe algorithm with a cost_limit; {type(self.model).__name__} has none."
            )
        limit = float(self.schedule(self._progress_remaining()))
        if not np.isfinite(limit):
            raise ValueError(f"the cost-limit schedule returned a non-finite limit {limit}.")
        if self.verbose >= 1 and limit != self.model.cost_limit:
            print(f"cost_limit: {self.model.cost_limit:g} -> {limit:g} at {self.num_timesteps} steps")
        self.model.cost_limit = limit

    def _on_training_start(self) -> None:
        self._apply()

    def _on_rollout_end(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        return True


class ProgressCSVCallback(BaseCallback):
    """Also write the logger's records to ``<folder>/progress.csv``, whatever output formats the run set up.

    rl-zoo3 configures only stdout and tensorboard; the learning curves of ``sb3-safe plot`` are read from
    ``progress.csv`` (``time/total_timesteps``, ``rollout/ep_rew_mean``, ``rollout/ep_cost_mean``,
    ``train/cost_limit``), so this callback adds a CSV writer to the model's logger at training start.

    :param folder: where ``progress.csv`` is written (created if needed)
    """

    def __init__(self, folder: str, verbose: int = 0):
        super().__init__(verbose=verbose)
        self.folder = folder
        self._writer: Any = None

    def _on_training_start(self) -> None:
        from stable_baselines3.common.logger import CSVOutputFormat

        os.makedirs(self.folder, exist_ok=True)
        self._writer = CSVOutputFormat(os.path.join(self.folder, "progress.csv"))
        self.model.logger.output_formats.append(self._writer)

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self._writer is not None:
            if self._writer in self.model.logger.output_formats:
                self.model.logger.output_formats.remove(self._writer)
            self._writer.close()
            self._writer = None
