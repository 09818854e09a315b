"""Callbacks for tests/test_interrupt.py, importable by dotted path from a zoo config's ``callback`` key."""

import json
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback


class InterruptAt(BaseCallback):
    """Raises KeyboardInterrupt (what Ctrl-C raises) once ``steps`` env steps are done, as SIGINT would there."""

    def __init__(self, steps: int = 512):
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.steps:
            raise KeyboardInterrupt
        return True


class RecordPhases(BaseCallback):
    """Reads the run's started.json when training ends (the phase while ``learn`` runs)."""

    seen: list = []

    def _on_training_end(self) -> None:
        started = Path(self.model.logger.get_dir()) / "started.json"
        RecordPhases.seen.append(json.loads(started.read_text())["phase"])

    def _on_step(self) -> bool:
        return True
