"""``SafeEvalCallback``: SB3's ``EvalCallback`` that measures the episode cost too and keeps the best *feasible* model.

SB3's ``EvalCallback`` picks ``best_model.zip`` by the mean reward alone, so on a safe-RL task it keeps the model
that breaks the cost limit the most. This callback also sums the episode costs (the same evaluation episodes),
logs them (``eval/mean_cost``, ...), stores them in ``evaluations.npz`` and picks the best model with a rule that
respects the limit. The verdict is on the **stochastic** policy (sampled actions): the constraint of a safe-RL
problem is on the policy that was trained, and its mean action can be far safer (or less safe) than it.
"""

from __future__ import annotations

import copy
import os
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv, sync_envs_normalization

from sb3_safe.common.env_state import EnvStateError, capture_env_state, restore_env_state
from sb3_safe.common.evaluation import evaluate_safe_policy

SelectionLiteral = Literal["reward", "feasible_reward", "lagrangian"]
_SELECTIONS = ("reward", "feasible_reward", "lagrangian")


class SafeEvalCallback(EvalCallback):
    """Evaluate the agent every ``eval_freq`` calls, measuring return **and** episode cost.

    Every evaluation runs ``n_eval_episodes`` episodes of the **stochastic** policy (sampled actions): the
    constraint is on it, so its cost is the verdict. It logs ``eval/mean_reward``, ``eval/mean_ep_length`` (SB3's
    keys) and ``eval/mean_cost``, ``eval/std_cost``, ``eval/cost_violation_rate`` (fraction of episodes with
    cost above the limit) and ``eval/feasible`` (1 when the mean cost is within the limit), all of the stochastic
    policy. ``evaluations.npz`` gets a ``costs`` array shaped like ``results``.

    With ``deterministic=True`` the deterministic (mean-action) policy is evaluated as well, on as many
    episodes, and reported beside: ``eval/mean_reward_deterministic``, ``eval/mean_cost_deterministic`` and the
    ``results_deterministic``, ``costs_deterministic`` arrays of ``evaluations.npz``. It never decides
    feasibility nor the best model. (SB3's ``EvalCallback`` evaluates only the deterministic policy by default.)

    The best model (``best_model.zip``) is chosen by ``selection``, on the stochastic evaluation:

    - ``"feasible_reward"`` (default): the highest mean reward among evaluations whose mean cost is within the
      limit; until one is feasible, the lowest mean cost. A feasible evaluation always beats an infeasible one.
    - ``"reward"``: SB3's rule (highest mean reward, cost ignored).
    - ``"lagrangian"``: the highest ``mean_reward − coef · max(0, mean_cost − limit)``.

    ``best_mean_reward`` is the mean reward of the selected best model (so SB3/zoo callbacks that read it
    keep working) and ``best_mean_cost`` its mean cost. Without a cost limit (``cost_limit=None`` and a model
    that has no ``cost_limit``, e.g. plain PPO) every evaluation counts as feasible, so selection is by reward,
    while the costs are still measured and logged.

    :param eval_env: the env used for evaluation; its infos must hold the cost
    :param deterministic: also evaluate the deterministic policy and report it beside the stochastic one
    :param cost_limit: the episode-cost limit; None reads ``model.cost_limit`` at each evaluation, which
        follows a :class:`~sb3_safe.callbacks.CostLimitScheduleCallback`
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
        deterministic: bool = False,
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
        self.evaluations_costs: list[list[Any]] = []  # per evaluation, episode costs (k constraints: lists of k)
        self.evaluations_results_deterministic: list[list[float]] = []
        self.evaluations_costs_deterministic: list[list[float]] = []
        self.last_mean_cost = np.inf
        self.best_mean_cost = np.inf
        self.last_feasible = False
        #: the deterministic policy's last mean reward and cost (NaN unless ``deterministic=True``)
        self.last_mean_reward_deterministic = np.nan
        self.last_mean_cost_deterministic = np.nan
        self._best_key: tuple[float, float] = (-np.inf, -np.inf)

    #: what changes during training (SB3's ``EvalCallback`` attributes, then this class's)
    _STATE = (
        "best_mean_reward",
        "last_mean_reward",
        "evaluations_results",
        "evaluations_timesteps",
        "evaluations_length",
        "evaluations_successes",
        "_is_success_buffer",
        "evaluations_costs",
        "evaluations_results_deterministic",
        "evaluations_costs_deterministic",
        "last_mean_cost",
        "best_mean_cost",
        "last_feasible",
        "last_mean_reward_deterministic",
        "last_mean_cost_deterministic",
        "_best_key",
    )

    def state_dict(self) -> dict[str, Any]:
        """The evaluations so far, the best model's key and the eval env's state (resume checkpoints,
        :class:`~sb3_safe.callbacks.ResumeCallback`): a resumed run evaluates as the uninterrupted one would."""
        state: dict[str, Any] = {name: copy.deepcopy(getattr(self, name)) for name in self._STATE}
        try:
            state["eval_env"] = capture_env_state(self.eval_env)
        except EnvStateError:
            state["eval_env"] = None
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (before training starts)."""
        for name in self._STATE:
            setattr(self, name, state[name])
        eval_state = state.get("eval_env")
        if eval_state is not None and eval_state.envs is not None:
            restore_env_state(self.eval_env, eval_state)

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

    def _evaluate(self, deterministic: bool = False) -> tuple[list[float], list[int], list[float]]:
        """Run the episodes of the stochastic (or deterministic) policy; per-episode returns, lengths and costs."""
        evaluation = evaluate_safe_policy(
            self.model,
            self.eval_env,
            n_eval_episodes=self.n_eval_episodes,
            deterministic=deterministic,
            cost_info_key=self.cost_info_key,
            render=self.render,
            callback=None if deterministic else self._log_success_callback,
            warn=self.warn,
        )
        return evaluation.returns, evaluation.lengths, evaluation.costs

    def _save_evaluations(self, limit: float | list[float] | None) -> None:
        extra: dict[str, Any] = {}
        if self.evaluations_successes:
            extra["successes"] = self.evaluations_successes
        if self.evaluations_results_deterministic:
            extra["results_deterministic"] = self.evaluations_results_deterministic
            extra["costs_deterministic"] = self.evaluations_costs_deterministic
        np.savez(
            self.log_path,  # type: ignore[arg-type]
            timesteps=self.evaluations_timesteps,
            results=self.evaluations_results,
            ep_lengths=self.evaluations_length,
            costs=self.evaluations_costs,
            cost_limit=np.nan if limit is None else limit,
            **extra,
        )

    def _sync_normalization(self) -> None:
        if self.model.get_vec_normalize_env() is not None:
            try:
                sync_envs_normalization(self.training_env, self.eval_env)
            except AttributeError as error:
                raise AssertionError(
                    "The training and eval envs are not wrapped the same way (VecNormalize): wrap the eval env "
                    "like the training env so its normalisation statistics can be synced."
                ) from error

    def _on_step(self) -> bool:
        # Overridden whole: the parent dumps the logger and saves the best model by reward inside _on_step.
        if self.eval_freq <= 0 or self.n_calls % self.eval_freq != 0:
            return True
        self._sync_normalization()
        self._is_success_buffer = []
        returns, lengths, costs = self._evaluate()
        if int(getattr(self.model, "n_costs", 1)) > 1:
            return self._on_step_several_costs(returns, lengths, costs)
        limit = self.current_cost_limit()
        mean_reward, mean_cost = float(np.mean(returns)), float(np.mean(costs))
        self.last_mean_reward = mean_reward
        self.last_mean_cost = mean_cost
        self.last_feasible = limit is None or mean_cost <= limit
        det_returns: list[float] = []
        det_costs: list[float] = []
        if self.deterministic:
            det_returns, _, det_costs = self._evaluate(deterministic=True)
            self.last_mean_reward_deterministic = float(np.mean(det_returns))
            self.last_mean_cost_deterministic = float(np.mean(det_costs))
        if self.log_path is not None:
            self.evaluations_timesteps.append(self.num_timesteps)
            self.evaluations_results.append(returns)  # type: ignore[arg-type]
            self.evaluations_length.append(lengths)
            self.evaluations_costs.append(costs)
            if len(self._is_success_buffer) > 0:
                self.evaluations_successes.append(self._is_success_buffer)
            if self.deterministic:
                self.evaluations_results_deterministic.append(det_returns)
                self.evaluations_costs_deterministic.append(det_costs)
            self._save_evaluations(limit)
        self._report(returns, lengths, costs, limit)
        return self._update_best(mean_reward, mean_cost, limit)

    def _on_step_several_costs(self, returns: list[float], lengths: list[int], costs: list[Any]) -> bool:
        """An evaluation of a model with k constraints (docs/algorithms/constraints.rst): each episode's cost is k
        costs; it is feasible when every mean cost is within its limit, and the selection rules judge the total
        excess ``Σ_i max(0, C_i − d_i)`` against 0 (the lagrangian rule weighs each excess by its own multiplier)."""
        matrix = np.asarray(costs, dtype=np.float64).reshape(len(costs), -1)
        means = matrix.mean(axis=0)
        limits = np.asarray(self.cost_limit if self.cost_limit is not None else self.model.cost_limit, dtype=np.float64)  # type: ignore[attr-defined]
        excess = np.maximum(means - limits, 0.0)
        mean_reward = float(np.mean(returns))
        self.last_mean_reward = mean_reward
        self.last_mean_cost = float(excess.sum())  # the total excess over the limits (0: feasible)
        self.last_feasible = bool(np.all(means <= limits))
        if self.log_path is not None:
            self.evaluations_timesteps.append(self.num_timesteps)
            self.evaluations_results.append(returns)  # type: ignore[arg-type]
            self.evaluations_length.append(lengths)
            self.evaluations_costs.append(matrix.tolist())
            self._save_evaluations(limits.tolist())
        if self.verbose >= 1:
            verdict = "feasible" if self.last_feasible else "INFEASIBLE"
            shown = ", ".join(f"{mean:.2f} (limit {limit:g})" for mean, limit in zip(means, limits, strict=True))
            print(f"Eval num_timesteps={self.num_timesteps}, stochastic policy: episode_reward={mean_reward:.2f}, "
                  f"episode costs {shown}: {verdict}")  # fmt: skip
        self.logger.record("eval/mean_reward", mean_reward)
        self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
        for index, mean in enumerate(means):
            self.logger.record(f"eval/mean_cost_{index}", float(mean))
            self.logger.record(f"eval/cost_violation_rate_{index}", float(np.mean(matrix[:, index] > limits[index])))
        self.logger.record("eval/feasible", float(self.last_feasible))
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)
        if self.selection == "reward":
            key = (0.0, mean_reward)
        elif self.selection == "feasible_reward":
            key = (1.0, mean_reward) if self.last_feasible else (0.0, -self.last_mean_cost)
        else:  # lagrangian: each excess weighted by its constraint's multiplier (or by lagrangian_coef)
            weights = getattr(getattr(self.model, "penalty_state", None), "values", np.ones(len(means)))
            coefs = np.full(len(means), self.lagrangian_coef) if self.lagrangian_coef is not None else weights
            key = (0.0, mean_reward - float(np.dot(np.asarray(coefs, dtype=np.float64), excess)))
        text = (
            f"New best model ({self.selection}; stochastic policy): reward {mean_reward:.2f}, costs "
            f"{', '.join(f'{mean:.2f}' for mean in means)} (limits {', '.join(f'{limit:g}' for limit in limits)})"
        )
        return self._update_best(mean_reward, self.last_mean_cost, None, key=key, text=text)

    def _report(self, returns: list[float], lengths: list[int], costs: list[float], limit: float | None) -> None:
        """Print (verbose) and log the evaluation; the stochastic policy's keys are SB3's, the deterministic suffixed."""
        mean_reward, std_reward = float(np.mean(returns)), float(np.std(returns))
        mean_cost, std_cost = float(np.mean(costs)), float(np.std(costs))
        if self.verbose >= 1:
            verdict = "no limit" if limit is None else f"limit {limit:g}: {'feasible' if self.last_feasible else 'INFEASIBLE'}"
            line = (
                f"Eval num_timesteps={self.num_timesteps}, stochastic policy: episode_reward={mean_reward:.2f} "
                f"+/- {std_reward:.2f}, episode_cost={mean_cost:.2f} +/- {std_cost:.2f} ({verdict})"
            )
            if self.deterministic:
                line += (
                    f"; deterministic policy: episode_reward={self.last_mean_reward_deterministic:.2f}, "
                    f"episode_cost={self.last_mean_cost_deterministic:.2f}"
                )
            print(line)
        self.logger.record("eval/mean_reward", mean_reward)
        self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
        self.logger.record("eval/mean_cost", mean_cost)
        self.logger.record("eval/std_cost", std_cost)
        self.logger.record("eval/cost_violation_rate", 0.0 if limit is None else float(np.mean(np.asarray(costs) > limit)))
        self.logger.record("eval/feasible", float(self.last_feasible))
        if self.deterministic:
            self.logger.record("eval/mean_reward_deterministic", self.last_mean_reward_deterministic)
            self.logger.record("eval/mean_cost_deterministic", self.last_mean_cost_deterministic)
        if len(self._is_success_buffer) > 0:
            self.logger.record("eval/success_rate", float(np.mean(self._is_success_buffer)))
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)

    def _new_best_text(self, mean_reward: float, mean_cost: float, limit: float | None) -> str:
        """The line printed when ``best_model`` changes: what it now holds, in the words of the selection rule."""
        if self.selection == "feasible_reward" and limit is not None and mean_cost > limit:
            return (
                f"No feasible evaluation yet: keeping the lowest-cost model so far (stochastic policy): cost "
                f"{mean_cost:.2f} above the limit {limit:g}, reward {mean_reward:.2f}"
            )
        rule = {
            "feasible_reward": "the highest reward within the limit",
            "reward": "the highest reward, the cost ignored",
            "lagrangian": "the highest penalised reward",
        }[self.selection]
        return f"New best model ({rule}; stochastic policy): reward {mean_reward:.2f}, cost {mean_cost:.2f}"

    def _update_best(
        self,
        mean_reward: float,
        mean_cost: float,
        limit: float | None,
        key: tuple[float, float] | None = None,
        text: str | None = None,
    ) -> bool:
        """Save the best model by the selection rule (or by ``key``, with ``text`` to print: several constraints);
        run the child callbacks; whether training goes on."""
        continue_training = True
        key = self._selection_key(mean_reward, mean_cost, limit) if key is None else key
        if key > self._best_key:
            self._best_key = key
            self.best_mean_reward = mean_reward
            self.best_mean_cost = mean_cost
            if self.verbose >= 1:
                print(self._new_best_text(mean_reward, mean_cost, limit) if text is None else text)
            if self.best_model_save_path is not None:
                self.model.save(os.path.join(self.best_model_save_path, "best_model"))
            if self.callback_on_new_best is not None:
                continue_training = self.callback_on_new_best.on_step()
        if self.callback is not None:
            continue_training = continue_training and self._on_event()
        return continue_training
