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


class EpisodeLogCallback(BaseCallback):
    """Append one row per finished training episode to ``path`` (``timesteps,return,length,cost``).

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
        self._has_cost = True

    def _on_training_start(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.path.exists() or self.model.num_timesteps == 0:
            self.path.write_text(",".join(EPISODE_LOG_COLUMNS) + "\n")
        if self._running is None or len(self._running.running) != self.training_env.num_envs:
            self._running = EpisodeCostAccumulator(self.training_env.num_envs)

    # -- state (resume checkpoints, sb3_safe.callbacks.ResumeCallback) ----------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The running episodes' costs (their rows are written when they end)."""
        return {"running": None if self._running is None else self._running.running.copy(), "has_cost": self._has_cost}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (before training starts)."""
        self._has_cost = bool(state["has_cost"])
        if state["running"] is not None:
            self._running = EpisodeCostAccumulator(len(state["running"]))
            self._running.running[:] = state["running"]

    def reset_running_episodes(self) -> None:
        """The envs were reset (a resumed run whose envs could not be saved): the running sums restart at 0."""
        if self._running is not None:
            self._running.reset()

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
        for index, cost in self._running.step(self._step_costs(), self.locals["dones"]):
            episode = self.locals["infos"][index].get("episode")
            if episode is not None:  # Monitor's record of a real episode end
                self._rows.append(f"{self.num_timesteps},{episode['r']},{episode['l']},{cost}\n")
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
