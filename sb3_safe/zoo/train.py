"""``sb3-safe train``: rl-zoo3's ``train`` with our algorithms, packaged configs and the cost-aware manager.

rl-zoo3 has no plugin mechanism and fixes its ``--algo`` choices (``rl_zoo3.utils.ALGOS``) when its parser is
built, before ``--gym-packages`` is imported, so this wrapper (1) imports ``sb3_safe`` (task ids), (2) adds our
algorithms to the zoo's ``ALGOS`` in place, (3) swaps ``rl_zoo3.train.ExperimentManager`` for :class:`SafeExperimentManager`,
(4) passes ``-conf <packaged algo.yml>`` when no ``-conf`` is given, and (5) calls ``rl_zoo3.train.train()``
with every zoo flag untouched. Two flags of its own are taken out first: ``--checkpoint-every PERIOD`` (resume
checkpoints, default every 10 minutes; ``off``) and ``--no-resume`` (start a new run folder even when an
unfinished run of the same settings could continue; :mod:`sb3_safe.zoo.resume`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from sb3_safe.cli_arguments import flag_value, has_flag
from sb3_safe.common.resume import parse_period
from sb3_safe.config.algos import ALGOS, BASELINE_ALGOS, OFF_POLICY_BASELINE_ALGOS
from sb3_safe.config.errors import run_reporting_errors
from sb3_safe.config.files import config_dir, load_config_file
from sb3_safe.zoo.algos import register_zoo_algos
from sb3_safe.zoo.hyperparams_opt import SEARCH_SPACES
from sb3_safe.zoo.resume import ZooResumeOptions


def with_packaged_config(argv: Sequence[str], config_set: str | None = None) -> list[str]:
    """``argv`` plus ``-conf <packaged algo.yml>`` when it has no ``-conf``.

    Safe algorithms always get their packaged file (the zoo has none). The ppo/trpo baselines get ours only when
    it has an entry for the env, so ``sb3-safe train --algo ppo --env CartPole-v1`` keeps the zoo's own config.

    :param config_set: the packaged config set (``--config-set``; None: the default set)
    :raises ValueError: for a config set together with ``-conf``, or a set without a file for the algorithm
    """
    argv = list(argv)
    if has_flag(argv, "-h", "--help"):
        return argv
    if has_flag(argv, "-conf", "--conf-file"):
        if config_set is not None:
            raise ValueError("--config-set chooses a packaged config file and -conf gives one: pass only one of them.")
        return argv
    algo = flag_value(argv, "--algo") or "ppo"
    path = config_dir(config_set or "default") / f"{algo}.yml"
    if config_set is not None and algo in ALGOS and not path.is_file():
        raise ValueError(f"the {config_set!r} config set has no file for --algo {algo} (looked for {path}).")
    if algo not in ALGOS or not path.is_file():
        return argv
    if algo in (*BASELINE_ALGOS, *OFF_POLICY_BASELINE_ALGOS):  # SB3's own: rl-zoo3's configs for other ids
        env_id = flag_value(argv, "--env") or "CartPole-v1"
        if env_id not in load_config_file(path):
            return argv
    return [*argv, "-conf", str(path)]


#: rl-zoo3's ``KEY:VALUE`` flags (its ``StoreDict`` action evaluates each VALUE as Python)
STORE_DICT_FLAGS: tuple[str, ...] = ("-params", "--hyperparams", "--env-kwargs", "--eval-env-kwargs")


def check_key_value_flags(argv: Sequence[str], namespace: dict[str, Any], flags: Sequence[str] = STORE_DICT_FLAGS) -> None:
    """Check the ``KEY:VALUE`` items of rl-zoo3's dict flags before rl-zoo3 parses them.

    rl-zoo3 splits each item at its first colon and evaluates the rest, so ``-params cost_limit`` (no colon)
    fails deep inside argparse with a bare ``SyntaxError`` traceback. Here it fails naming the flag and the item.

    :param namespace: the globals rl-zoo3 evaluates the values in (``vars(rl_zoo3.utils)``)
    :raises ValueError: for an item without ``KEY:`` or whose value is not a Python expression
    """
    example = 'e.g. -params cost_limit:10.0 n_epochs:5 policy_kwargs:"dict(net_arch=[64, 64])"'
    for index, arg in enumerate(argv):
        flag, _, inline = arg.partition("=")
        if flag not in flags:
            continue
        items = [inline] if inline else []
        for item in argv[index + 1 :]:
            if item.startswith("-"):
                break
            items.append(item)
        for item in items:
            key, colon, value = item.partition(":")
            if not colon or not key:
                raise ValueError(f"{flag} {item!r}: expected KEY:VALUE items, {example}.")
            try:
                eval(value, dict(namespace))
            except Exception as error:
                raise ValueError(
                    f"{flag} {item!r}: the value {value!r} is not a Python expression ({type(error).__name__}: {error}); "
                    f"numbers as 0.001, strings in quotes (learning_rate:\"'lin_3e-4'\"), {example}."
                ) from None


#: our own flags (rl-zoo3 does not know them; they are taken out before its parser runs): the packaged config set,
#: and the options of ``-optimize``
OUR_FLAGS: tuple[str, ...] = ("--config-set", "--objective-cost-coef", "--search-space")


def pop_our_flags(argv: list[str]) -> dict[str, str]:
    """Remove :data:`OUR_FLAGS` (``--flag VALUE`` or ``--flag=VALUE``) from ``argv`` in place; their values by
    flag name.

    :raises ValueError: for a flag without a value
    """
    values: dict[str, str] = {}
    index = 0
    while index < len(argv):
        flag, equals, inline = argv[index].partition("=")
        if flag not in OUR_FLAGS:
            index += 1
            continue
        if equals:
            values[flag] = inline
            del argv[index]
        elif index + 1 < len(argv) and not argv[index + 1].startswith("--"):
            values[flag] = argv[index + 1]
            del argv[index : index + 2]
        else:
            raise ValueError(
                f"{flag} needs a value, e.g. --config-set paper, --objective-cost-coef 10, --search-space penalty."
            )
    return values


def configure_optimization(manager: type[Any], values: dict[str, str]) -> None:
    """Set the optimisation options of ``manager`` (the experiment manager class) from :func:`pop_our_flags`."""
    if "--objective-cost-coef" in values:
        text = values["--objective-cost-coef"]
        try:
            coef = float(text)
        except ValueError:
            coef = -1.0
        if not coef >= 0.0:
            raise ValueError(f"--objective-cost-coef must be a number >= 0, got {text!r}.")
        manager.objective_cost_coef = coef
    if "--search-space" in values:
        space = values["--search-space"]
        if space not in SEARCH_SPACES:
            raise ValueError(f"--search-space must be one of {', '.join(SEARCH_SPACES)}, got {space!r}.")
        manager.search_space = space


#: the help of the flags ``sb3-safe train`` adds to rl-zoo3's
RESUME_HELP = """
sb3-safe train's own flags (besides rl-zoo3's above):
  --checkpoint-every PERIOD
                        write a resume checkpoint every PERIOD of training: 10min (default), 600s, 1h, or a number
                        of env steps (50000); off for none
  --no-resume           start a new run folder even when an unfinished run of the same settings exists (by default
                        the same command continues it from its newest checkpoint)
"""


def resume_options(argv: list[str]) -> tuple[ZooResumeOptions, list[str]]:
    """Take ``--checkpoint-every`` and ``--no-resume`` out of ``argv`` (rl-zoo3 does not know them).

    :raises ValueError: for a period :func:`~sb3_safe.common.resume.parse_period` does not read
    """
    options = ZooResumeOptions(seed=flag_value(argv, "--seed"))
    rest: list[str] = []
    index = 0
    while index < len(argv):
        arg = argv[index]
        if arg == "--no-resume":
            options.resume = False
        elif arg == "--checkpoint-every" or arg.startswith("--checkpoint-every="):
            if "=" in arg:
                value = arg.split("=", 1)[1]
            elif index + 1 < len(argv):
                index += 1
                value = argv[index]
            else:
                raise ValueError("--checkpoint-every needs a period: 10min, 600s, 1h, 50000 (env steps) or off.")
            options.period = parse_period(value)
        else:
            rest.append(arg)
        index += 1
    if options.seed is not None and options.seed.lstrip("-").isdigit() and int(options.seed) < 0:
        options.seed = None  # rl-zoo3's "random seed"
    return options, rest


def main(argv: Sequence[str] | None = None) -> int:
    """Run rl-zoo3's training with sb3-safe's algorithms; ``argv`` are rl-zoo3 train flags plus ours
    (:data:`OUR_FLAGS`, and the resume flags of :data:`RESUME_HELP`)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    options, argv = resume_options(argv)
    our_flags = pop_our_flags(argv)
    config_set = our_flags.pop("--config-set", None)
    register_zoo_algos()
    import rl_zoo3.train as zoo_train
    import rl_zoo3.utils as zoo_utils

    check_key_value_flags(argv, vars(zoo_utils))

    from sb3_safe.zoo.exp_manager import SafeExperimentManager

    configure_optimization(SafeExperimentManager, our_flags)
    packaged = with_packaged_config(argv, config_set)
    vars(zoo_train)["ExperimentManager"] = SafeExperimentManager  # train() looks the name up at call time
    saved_argv = sys.argv
    sys.argv = ["sb3-safe train", *packaged]
    SafeExperimentManager.resume_options = options
    try:
        zoo_train.train()
    except SystemExit:
        if has_flag(argv, "-h", "--help"):
            print(RESUME_HELP)
        raise
    finally:
        sys.argv = saved_argv
        SafeExperimentManager.resume_options = None
    return 0


if __name__ == "__main__":  # python -m sb3_safe.zoo.train, the same as sb3-safe train
    sys.exit(run_reporting_errors("train", main, sys.argv[1:]))
