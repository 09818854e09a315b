"""``sb3-safe train``: rl-zoo3's ``train`` with our algorithms, packaged configs and the cost-aware manager.

rl-zoo3 has no plugin mechanism and fixes its ``--algo`` choices before ``--gym-packages`` is imported
(sb3-integration §10), so this wrapper (1) imports ``sb3_safe`` (task ids), (2) adds our algorithms to the
zoo's ``ALGOS`` in place, (3) swaps ``rl_zoo3.train.ExperimentManager`` for :class:`SafeExperimentManager`,
(4) passes ``-conf <packaged algo.yml>`` when no ``-conf`` is given, and (5) calls ``rl_zoo3.train.train()``
with every zoo flag untouched.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from sb3_safe.zoo import ALGOS, config_dir, register_zoo_algos


def _flag_value(argv: Sequence[str], *names: str) -> str | None:
    """The value of the last ``--name VALUE`` or ``--name=VALUE`` in ``argv``."""
    value = None
    for index, arg in enumerate(argv):
        for name in names:
            if arg == name and index + 1 < len(argv):
                value = argv[index + 1]
            elif arg.startswith(name + "="):
                value = arg.split("=", 1)[1]
    return value


def has_flag(argv: Sequence[str], *names: str) -> bool:
    """Whether any of ``names`` is given (as ``--name value`` or ``--name=value``)."""
    return any(arg in names or arg.split("=", 1)[0] in names for arg in argv)


def with_packaged_config(argv: Sequence[str]) -> list[str]:
    """``argv`` plus ``-conf <packaged algo.yml>`` when it has no ``-conf``.

    Safe algorithms always get their packaged file (the zoo has none). The ppo/trpo baselines get ours only when
    it has an entry for the env, so ``sb3-safe train --algo ppo --env CartPole-v1`` keeps the zoo's own config.
    """
    argv = list(argv)
    if has_flag(argv, "-conf", "--conf-file") or has_flag(argv, "-h", "--help"):
        return argv
    algo = _flag_value(argv, "--algo") or "ppo"
    path = config_dir() / f"{algo}.yml"
    if algo not in ALGOS or not path.is_file():
        return argv
    if algo in ("ppo", "trpo"):
        from sb3_safe.zoo.config import load_config_file

        env_id = _flag_value(argv, "--env") or "CartPole-v1"
        if env_id not in load_config_file(path):
            return argv
    return [*argv, "-conf", str(path)]


def main(argv: Sequence[str] | None = None) -> int:
    """Run rl-zoo3's training with sb3-safe's algorithms; ``argv`` are rl-zoo3 train flags."""
    argv = list(sys.argv[1:] if argv is None else argv)
    register_zoo_algos()
    import rl_zoo3.train as zoo_train

    from sb3_safe.zoo.exp_manager import SafeExperimentManager

    zoo_train.ExperimentManager = SafeExperimentManager  # train() looks the name up at call time
    saved_argv = sys.argv
    sys.argv = ["sb3-safe train", *with_packaged_config(argv)]
    try:
        zoo_train.train()
    finally:
        sys.argv = saved_argv
    return 0


if __name__ == "__main__":
    from sb3_safe.cli import main as cli_main

    sys.exit(cli_main(["train", *sys.argv[1:]]))
