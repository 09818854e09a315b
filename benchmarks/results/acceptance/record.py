"""Record a run of the issue's acceptance command: ``sb3-safe train`` with the packaged entry, then ``sb3-safe enjoy
--stochastic``, into ``<name>.json`` beside this file (the readings read it).

    python benchmarks/results/acceptance/record.py <name> <run folder> "<train command>" "<enjoy command>"

``<run folder>`` holds ``train.log``, ``enjoy.log`` and ``time.txt`` (three ``date`` lines: the start, the end of
training, the end of the evaluation), as ``accept.sh``-style scripts write them.
"""

from __future__ import annotations

import json
import re
import sys
from datetime import datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent


def evaluation(enjoy: str) -> dict[str, object]:
    """The evaluation ``sb3-safe enjoy`` printed: mean and std of the return and cost, the policy, the episodes."""
    reward = re.search(r"Mean reward: ([-\d.]+) \+/- ([\d.]+)", enjoy)
    cost = re.search(r"Mean cost: ([-\d.]+) \+/- ([\d.]+) \((\w+) policy, (\d+) episodes\)", enjoy)
    if reward is None or cost is None:
        raise ValueError("the enjoy log has no 'Mean reward' / 'Mean cost' line: did the evaluation finish?")
    return {
        "return_mean": float(reward.group(1)),
        "return_std": float(reward.group(2)),
        "cost_mean": float(cost.group(1)),
        "cost_std": float(cost.group(2)),
        "policy": cost.group(3),
        "episodes": int(cost.group(4)),
        "episode_costs": [float(c) for c in re.findall(r"Episode Cost: ([-\d.]+)", enjoy)],
    }


def record(folder: Path, train_command: str, enjoy_command: str) -> dict[str, object]:
    """The record of one run folder (``train.log``, ``enjoy.log``, ``time.txt``)."""
    lines = (folder / "time.txt").read_text().splitlines()
    stamps = [datetime.strptime(line.strip(), "%a %b %d %H:%M:%S %Z %Y") for line in lines]
    steps = re.findall(r"total_timesteps\s*\|\s*(\d+)", (folder / "train.log").read_text())
    return {
        "train_command": train_command,
        "enjoy_command": enjoy_command,
        "env_steps": int(steps[-1]),
        "train_minutes": (stamps[1] - stamps[0]).total_seconds() / 60,
        **evaluation((folder / "enjoy.log").read_text()),
    }


def main() -> None:
    name, folder, train_command, enjoy_command = sys.argv[1], Path(sys.argv[2]), sys.argv[3], sys.argv[4]
    result = record(folder, train_command, enjoy_command)
    (HERE / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
    print(result)


if __name__ == "__main__":
    main()
