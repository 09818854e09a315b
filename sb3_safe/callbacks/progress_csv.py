"""``ProgressCSVCallback``: the logger's records also go to ``<folder>/progress.csv`` (the curves of ``sb3-safe plot``)."""

from __future__ import annotations

import os
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat

from sb3_safe.common.files import ContinuingCSVOutputFormat


class ProgressCSVCallback(BaseCallback):
    """Also write the logger's records to ``<folder>/progress.csv``, whatever output formats the run set up.

    rl-zoo3 configures only stdout and tensorboard; the learning curves of ``sb3-safe plot`` are read from
    ``progress.csv`` (``time/total_timesteps``, ``rollout/ep_rew_mean``, ``rollout/ep_cost_mean``,
    ``train/cost_limit``), so this callback adds a CSV writer to the model's logger at training start.

    A run that starts from 0 steps starts a new file; one that continues (``num_timesteps > 0`` at training start:
    a resumed run) appends to the existing one.

    :param folder: where ``progress.csv`` is written (created if needed)
    """

    def __init__(self, folder: str, verbose: int = 0):
        super().__init__(verbose=verbose)
        self.folder = folder
        self._writer: Any = None

    def _on_training_start(self) -> None:

        os.makedirs(self.folder, exist_ok=True)
        path = os.path.join(self.folder, "progress.csv")
        # a run that continues (a resumed run, or learn(reset_num_timesteps=False)) continues the file
        self._writer = ContinuingCSVOutputFormat(path) if self.model.num_timesteps > 0 else CSVOutputFormat(path)
        self.model.logger.output_formats.append(self._writer)

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self._writer is not None:
            if self._writer in self.model.logger.output_formats:
                self.model.logger.output_formats.remove(self._writer)
            self._writer.close()
            self._writer = None
