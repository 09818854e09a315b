"""Evaluation of a policy on a cost env: episode returns, costs and lengths."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, is_vecenv_wrapped

from sb3_safe.common.costs import CostKey, EpisodeCostAccumulator, extract_costs


@dataclass
class SafeEvaluation:
    """Per-episode results of ``evaluate_safe_policy`` (lists in the order episodes finished); with k constraints
    each episode's cost is a list of k costs (:attr:`cost_matrix`, :attr:`mean_costs`)."""

    returns: list[float] = field(default_factory=list)
    costs: list[Any] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    #: ``info["is_success"]`` at each episode's last step (SB3's convention, as its ``EvalCallback`` reads it);
    #: empty when the env does not report it
    successes: list[float] = field(default_factory=list)

    @property
    def mean_return(self) -> float:
        return float(np.mean(self.returns))

    @property
    def cost_matrix(self) -> np.ndarray:
        """The episodes' costs as an array ``(episodes, k)`` (k = 1 for one constraint)."""
        return np.asarray(self.costs, dtype=np.float64).reshape(len(self.costs), -1)

    @property
    def mean_costs(self) -> np.ndarray:
        """The mean episode cost of each of the k constraints."""
        return self.cost_matrix.mean(axis=0)

    @property
    def mean_cost(self) -> float:
        if self.costs and self.cost_matrix.shape[1] > 1:
            raise ValueError("These episodes have several costs (one per constraint): read mean_costs.")
        return float(np.mean(self.costs))

    @property
    def std_return(self) -> float:
        return float(np.std(self.returns))

    @property
    def std_cost(self) -> float:
        return float(np.std(self.costs))

    @property
    def success_rate(self) -> float:
        """Fraction of episodes that ended in success (NaN when the env reports no ``is_success``)."""
        return float(np.mean(self.successes)) if self.successes else float("nan")

    def violation_rate(self, cost_limit: float | list[float]) -> float:
        """Fraction of episodes whose cost exceeds ``cost_limit`` (with k limits: any of its k costs its limit)."""
        limits = np.asarray(cost_limit, dtype=np.float64).reshape(-1)
        return float(np.mean(np.any(self.cost_matrix > limits, axis=1)))


def evaluate_safe_policy(
    model: Any,
    env: gym.Env | VecEnv,
    n_eval_episodes: int = 10,
    deterministic: bool = False,
    cost_info_key: CostKey = "cost",
    render: bool = False,
    callback: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    warn: bool = False,
    env_name: str = "the eval env",
    n_costs: int | None = None,
) -> SafeEvaluation:
    """Run ``n_eval_episodes`` episodes and return their returns, undiscounted costs and lengths.

    Episodes are counted exactly as SB3's ``evaluate_policy`` counts them (it does the stepping;
    the costs are summed through its callback), so returns and lengths match it, Monitor included.

    The default is the **stochastic** policy (sampled actions, ``deterministic=False``), unlike SB3's
    ``evaluate_policy``: the constraint is on the policy that was trained, whose cost is what a safe-RL result
    reports. A deterministic (mean-action) policy may be much safer or much less safe than that.

    :param model: anything with SB3's ``predict`` (an algorithm or a policy)
    :param env: a gymnasium env or a VecEnv whose info has the per-step cost
    :param n_eval_episodes: number of episodes, spread over the VecEnv's sub-envs as SB3 does
    :param deterministic: deterministic (mean) actions instead of sampled ones
    :param cost_info_key: the info key with the cost (a missing key raises ``MissingCostError``)
    :param render: render each step
    :param callback: called after every step of every sub-env with ``evaluate_policy``'s ``(locals, globals)``,
        as ``evaluate_policy``'s own callback
    :param warn: let ``evaluate_policy`` warn when the env has no Monitor
    :param env_name: a name of the env for error messages
    :param n_costs: the number of constraints k, each episode's cost then k costs (None: the model's ``n_costs``,
        1 for a model without one)
    """
    k = int(getattr(model, "n_costs", 1) if n_costs is None else n_costs)
    if not isinstance(env, VecEnv):
        env = DummyVecEnv([lambda: env])  # type: ignore[list-item, return-value]
    is_monitor_wrapped = is_vecenv_wrapped(env, VecMonitor) or env.env_is_wrapped(Monitor)[0]
    # one accumulator per constraint (sum k independent episode costs)
    episode_costs = [EpisodeCostAccumulator(env.num_envs) for _ in range(k)]
    result = SafeEvaluation()

    def _sum_costs(local_vars: dict[str, Any], global_vars: dict[str, Any]) -> None:
        i, info = local_vars["i"], local_vars["info"]
        step_costs = extract_costs([info], cost_info_key, env_name=env_name, n_costs=k)[0]
        if k == 1:
            episode_costs[0].add_one(i, step_costs)
        else:
            for index in range(k):
                episode_costs[index].add_one(i, float(step_costs[index]))
        # evaluate_policy counts an episode at `done` unless Monitor says it is not a real end
        if local_vars["done"] and (not is_monitor_wrapped or "episode" in info):
            totals = [accumulator.end(i) for accumulator in episode_costs]
            result.costs.append(totals[0] if k == 1 else totals)
            if "is_success" in info:
                result.successes.append(float(info["is_success"]))
        if callback is not None:
            callback(local_vars, global_vars)

    returns, lengths = evaluate_policy(
        model,
        env,
        n_eval_episodes=n_eval_episodes,
        deterministic=deterministic,
        render=render,
        callback=_sum_costs,
        return_episode_rewards=True,
        warn=warn,
    )
    result.returns = [float(r) for r in returns]  # type: ignore[union-attr]
    result.lengths = [int(n) for n in lengths]  # type: ignore[union-attr]
    return result
