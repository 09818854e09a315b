"""``sb3-safe enjoy``: rl-zoo3's ``enjoy`` with our algorithms, plus the episode cost printed next to the reward.

The defaults differ from the zoo's in two places: the log folder is ``logs`` (where ``sb3-safe train`` writes)
instead of ``rl-trained-agents``, whose missing models the zoo tries to download from the Hugging Face hub; and the
policy is the **stochastic** one (``--stochastic``; the constraint is on it), where the zoo shows the deterministic
one unless told. ``--deterministic`` shows the mean action.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from sb3_safe.cli_arguments import has_flag
from sb3_safe.common.costs import EpisodeCostAccumulator, extract_costs
from sb3_safe.zoo.algos import register_zoo_algos
from sb3_safe.config.errors import run_reporting_errors
from sb3_safe.zoo.train import check_key_value_flags


class VecCostPrinter(VecEnvWrapper):
    """Sum ``info[cost_info_key]`` per episode of sub-env 0, print it at episode end and the mean at close.

    Envs without the key are passed through silently (baselines on cost-free envs). An env whose cost is a vector
    of k costs (several constraints, docs/algorithms/constraints.rst) gets its k episode costs printed.

    :param venv: the env to wrap
    :param cost_info_key: the info key with the per-step cost
    :param policy: which policy acts (``"stochastic"`` or ``"deterministic"``), named in the printed lines
    """

    def __init__(self, venv: VecEnv, cost_info_key: str = "cost", policy: str = "stochastic"):
        super().__init__(venv)
        self.cost_info_key = cost_info_key
        self.policy = policy
        self._running: list[EpisodeCostAccumulator] = []  # one per constraint, made at the first step
        self.episode_costs: list[Any] = []  # floats, or lists of k costs

    def reset(self) -> Any:
        for running in self._running:
            running.reset()
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        if all(self.cost_info_key in info for info in infos):
            if not self._running:  # k from the env's first cost: a number, or a vector of k
                k = max(int(np.size(infos[0][self.cost_info_key])), 1)
                self._running = [EpisodeCostAccumulator(self.num_envs) for _ in range(k)]
            costs = extract_costs(infos, self.cost_info_key, n_costs=len(self._running))
            columns = [costs] if costs.ndim == 1 else [costs[:, i] for i in range(costs.shape[1])]
            ended = [dict(running.step(column, dones)) for running, column in zip(self._running, columns, strict=True)]
            if 0 in ended[0]:
                totals = [episode[0] for episode in ended]
                self.episode_costs.append(totals[0] if len(totals) == 1 else totals)
                print("Episode Cost: " + ", ".join(f"{total:.2f}" for total in totals))
        return obs, rewards, dones, infos

    def close(self) -> None:
        if self.episode_costs:
            costs = np.asarray(self.episode_costs, dtype=float).reshape(len(self.episode_costs), -1)
            shown = ", ".join(f"{m:.2f} +/- {s:.2f}" for m, s in zip(costs.mean(axis=0), costs.std(axis=0), strict=True))
            print(f"Mean cost: {shown} ({self.policy} policy, {len(self.episode_costs)} episodes)")
        self.venv.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Run rl-zoo3's enjoy with sb3-safe's algorithms; ``argv`` are rl-zoo3 enjoy flags."""
    argv = list(sys.argv[1:] if argv is None else argv)
    register_zoo_algos()
    import rl_zoo3.enjoy as zoo_enjoy
    import rl_zoo3.utils as zoo_utils

    check_key_value_flags(argv, vars(zoo_utils), ("--env-kwargs",))

    stock_create_test_env = zoo_enjoy.create_test_env
    if not has_flag(argv, "--deterministic", "--stochastic", "-h", "--help"):
        argv = [*argv, "--stochastic"]  # the policy the constraint is on
    policy = "stochastic" if has_flag(argv, "--stochastic") else "deterministic"

    def create_test_env(*args: Any, **kwargs: Any) -> VecEnv:
        return VecCostPrinter(stock_create_test_env(*args, **kwargs), policy=policy)

    if not has_flag(argv, "-f", "--folder", "-h", "--help"):
        argv = [*argv, "-f", "logs"]
    zoo_enjoy.create_test_env = create_test_env
    saved_argv = sys.argv
    sys.argv = ["sb3-safe enjoy", *argv]
    try:
        zoo_enjoy.enjoy()
    finally:
        sys.argv = saved_argv
        zoo_enjoy.create_test_env = stock_create_test_env
    return 0


if __name__ == "__main__":  # python -m sb3_safe.zoo.enjoy, the same as sb3-safe enjoy
    sys.exit(run_reporting_errors("enjoy", main, sys.argv[1:]))
