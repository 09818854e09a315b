"""``EpisodeLogCallback``: every training episode's return, length and cost, as a small CSV.

The learning curves and tables of ``sb3-safe benchmark`` are built from it: per episode the env steps at its end,
its return and length (from Monitor's ``info["episode"]``) and its undiscounted cost. For the sb3-safe
algorithms the cost is the one the algorithm itself read this step (``locals["costs"]``); for other algorithms
(SB3's PPO, sb3-contrib's TRPO) it is read from ``info[cost_key]`` (0 when the env gives none).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_safe.common.costs import EpisodeCostAccumulator, extract_costs

EPISODE_LOG_COLUMNS = ("timesteps", "return", "length", "cost")


def episode_log_columns(n_costs: int = 1) -> tuple[str, ...]:
    """The columns of ``episodes.csv``: :data:`EPISODE_LOG_COLUMNS`, or ``cost_0 .. cost_<k-1>`` for k constraints."""
    if n_costs == 1:
        return EPISODE_LOG_COLUMNS
    return (*EPISODE_LOG_COLUMNS[:3], *(f"cost_{i}" for i in range(n_costs)))


class EpisodeLogCallback(BaseCallback):
    """Append one row per finished training episode to ``path`` (``timesteps,return,length,cost``; for a model with
    k constraints ``timesteps,return,length,cost_0,...,cost_<k-1>``, docs/algorithms/constraints.rst).

    Rows are written at the end of every rollout and of training, so a killed run keeps what it had.

    :param path: the CSV file (created with a header; an existing file is replaced when training starts from 0
        steps, appended to when it continues)
    :param cost_key: the info key with the per-step cost, for algorithms that do not read costs themselves
    :param verbose: verbosity level
    """

    def __init__(self, path: str | Path, cost_key: str = "cost", verbose: int = 0):
        super().__init__(verbose)
        self.path = Path(path)
        self.cost_key = cost_key
        self._rows: list[str] = []
        self._running: EpisodeCostAccumulator | None = None
        #: with k constraints, one sum per constraint after the first (``_running`` holds the first)
        self._more: list[EpisodeCostAccumulator] = []
        self._has_cost = True

    @property
    def n_costs(self) -> int:
        """The model's number of constraints (1 for a model without cost limits)."""
        return int(getattr(self.model, "n_costs", 1))

    def _on_training_start(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.path.exists() or self.model.num_timesteps == 0:
            self.path.write_text(",".join(episode_log_columns(self.n_costs)) + "\n")
        if self._running is None or len(self._running.running) != self.training_env.num_envs:
            self._running = EpisodeCostAccumulator(self.training_env.num_envs)
            self._more = [EpisodeCostAccumulator(self.training_env.num_envs) for _ in range(self.n_costs - 1)]

    # -- state (resume checkpoints, sb3_safe.callbacks.ResumeCallback) ----------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The running episodes' costs (their rows are written when they end)."""
        return {
            "running": None if self._running is None else self._running.running.copy(),
            "more": [accumulator.running.copy() for accumulator in self._more],
            "has_cost": self._has_cost,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (before training starts)."""
        self._has_cost = bool(state["has_cost"])
        if state["running"] is not None:
            self._running = EpisodeCostAccumulator(len(state["running"]))
            self._running.running[:] = state["running"]
        self._more = []
        for running in state.get("more", []):
            self._more.append(EpisodeCostAccumulator(len(running)))
            self._more[-1].running[:] = running

    def reset_running_episodes(self) -> None:
        """The envs were reset (a resumed run whose envs could not be saved): the running sums restart at 0."""
        for accumulator in [*([self._running] if self._running is not None else []), *self._more]:
            accumulator.reset()

    def _step_costs(self) -> np.ndarray:
        costs = self.locals.get("costs")
        if costs is not None:
            return costs
        infos = self.locals["infos"]
        if self._has_cost and all(self.cost_key in info for info in infos):
            return extract_costs(infos, self.cost_key)
        self._has_cost = False
        return np.zeros(len(infos), dtype=np.float32)

    def _on_step(self) -> bool:
        assert self._running is not None
        costs, dones = self._step_costs(), self.locals["dones"]
        if self._more:  # k constraints: costs (n_envs, k), one sum per column
            more = [dict(accumulator.step(costs[:, i + 1], dones)) for i, accumulator in enumerate(self._more)]
            costs = costs[:, 0]
        for index, cost in self._running.step(costs, dones):
            episode = self.locals["infos"][index].get("episode")
            if episode is not None:  # Monitor's record of a real episode end
                others = "".join(f",{totals[index]}" for totals in more) if self._more else ""
                self._rows.append(f"{self.num_timesteps},{episode['r']},{episode['l']},{cost}{others}\n")
        return True

    def _flush(self) -> None:
        if self._rows:
            with self.path.open("a") as handle:
                handle.writelines(self._rows)
            self._rows = []

    def _on_rollout_end(self) -> None:
        self._flush()

    def _on_training_end(self) -> None:
        self._flush()
