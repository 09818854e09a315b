"""Issue 12.7 and 22.3/22.5: the README says how long the packaged configs run and how to run a short one, how to
install and run sb3-safe; its commands are real commands with real flags (tests/test_examples.py runs its Python)."""

import importlib.util
import re
import shlex
from pathlib import Path

import pytest

from sb3_safe.cli import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _blocks(language):
    return re.findall(rf"```{language}\n(.*?)```", README, re.S)


def test_readme_says_how_long_and_how_to_run_a_short_one():
    from sb3_safe.config import load_hyperparams, validate_hyperparams

    entry, _ = load_hyperparams("p2bpo", "SafePointGoal1-v0")
    assert entry["n_timesteps"] == 15e6 and "`sb3-safe train --algo\np2bpo --env SafePointGoal1-v0` is 15M steps" in README
    # the short-run recipe of the README is valid and keeps the profile's 16 critic minibatches
    recipe = re.search(r"-n (\d+) -params n_steps:(\d+) critic_batch_size:(\d+)", README)
    assert recipe is not None
    n_timesteps, n_steps, critic_batch_size = map(int, recipe.groups())
    short, _ = load_hyperparams("p2bpo", "SafePointGoal1-v0")
    short.update(n_timesteps=n_timesteps, n_steps=n_steps, critic_batch_size=critic_batch_size)
    validate_hyperparams("p2bpo", short, "README recipe")
    assert short["n_envs"] * n_steps == 16 * critic_batch_size
    circle, _ = load_hyperparams("p2bpo", "SafeBallCircle-v1")  # the tuned entry, as the README says
    assert circle["n_timesteps"] == 800_000 and circle["n_envs"] * circle["n_steps"] == 4000
    assert circle["cost_limit"] == 10.0 and "the tuned entry (800 000 steps)" in README
    assert "make run" in README and "SafeEvalCallback" in README and "CostLimitScheduleCallback" in README


COMMANDS = [c for b in _blocks("bash") for c in b.splitlines() if c.startswith("sb3-safe ")] + re.findall(
    r"`(sb3-safe (?:run|sweep|plot|select|benchmark|train|enjoy)[^`]*)`", README.replace("\n", " ")
)
ZOO_COMMANDS = list(dict.fromkeys(c for c in COMMANDS if shlex.split(c.split("#")[0])[1] in ("train", "enjoy")))


@pytest.mark.parametrize("command", list(dict.fromkeys(COMMANDS)))
def test_readme_commands_parse(command, capsys):
    """The README's sb3-safe commands name real subcommands and flags: each parses (``-h`` prints the subcommand's
    help and exits 0). ``train`` and ``enjoy`` hand their flags to rl-zoo3, whose own parser checks them in
    :func:`test_readme_train_and_enjoy_commands_parse_with_rl_zoo3`; here their subcommand must exist."""
    argv = shlex.split(command.split("#")[0])[1:]
    parser = build_parser()
    if argv[0] in ("train", "enjoy"):
        assert parser.parse_args(argv[:1]).command == argv[0] and command in ZOO_COMMANDS
    elif "-h" in argv:
        with pytest.raises(SystemExit) as exit_info:
            parser.parse_args(argv)
        assert exit_info.value.code == 0 and f"usage: sb3-safe {argv[0]}" in capsys.readouterr().out
    else:
        assert parser.parse_args(argv).command == argv[0]


#: runs each command's sb3-safe part up to rl-zoo3's own argparse, which must accept it, then stops before training
_PARSE_ZOO = """
import argparse, json, sys
import sb3_safe.zoo.enjoy, sb3_safe.zoo.train

class Parsed(Exception):
    pass

real = argparse.ArgumentParser.parse_args

def parse_args(self, *args, **kwargs):
    raise Parsed(real(self, *args, **kwargs))

argparse.ArgumentParser.parse_args = parse_args
for argv in json.loads(sys.argv[1]):
    module = sb3_safe.zoo.train if argv[0] == "train" else sb3_safe.zoo.enjoy
    try:
        module.main(argv[1:])
    except Parsed as parsed:
        args = vars(parsed.args[0])
        print("PARSED", argv[0], args["algo"], args["env"], flush=True)
"""


def test_readme_train_and_enjoy_commands_parse_with_rl_zoo3(tmp_path):
    """Issue 22.3: the train and enjoy commands are checked too, by rl-zoo3's own argparse (in a subprocess:
    rl-zoo3 patches gymnasium on import); ``-params`` items are checked by sb3-safe before."""
    import json
    import subprocess
    import sys

    if importlib.util.find_spec("rl_zoo3") is None:  # find_spec: importing it here would patch gymnasium for all tests
        pytest.skip("rl-zoo3 is not installed (pip install -e '.[zoo]')")
    argvs = [shlex.split(command.split("#")[0])[1:] for command in ZOO_COMMANDS]
    assert len(argvs) >= 5 and any(argv[0] == "enjoy" for argv in argvs) and ["train"] in argvs
    result = subprocess.run(
        [sys.executable, "-c", _PARSE_ZOO, json.dumps(argvs)], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    parsed = [line.split()[1:] for line in result.stdout.splitlines() if line.startswith("PARSED")]

    def given(argv, flag, zoo_default):
        return argv[argv.index(flag) + 1] if flag in argv else zoo_default

    assert parsed == [[argv[0], given(argv, "--algo", "ppo"), given(argv, "--env", "CartPole-v1")] for argv in argvs]


def test_readme_toy_train_command_runs(tmp_path):
    """The README's toy ``sb3-safe train`` command runs as written, with a tiny -n (its config is the packaged one)."""
    import os
    import subprocess
    import sys

    if importlib.util.find_spec("rl_zoo3") is None:  # find_spec: importing it here would patch gymnasium for all tests
        pytest.skip("rl-zoo3 is not installed (pip install -e '.[zoo]')")
    (command,) = [c for c in ZOO_COMMANDS if "SafeToySpeed-v0" in c]
    argv = shlex.split(command.split("#")[0])[1:]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "sb3_safe.cli", *argv, "-n", "2000", "--eval-freq", "-1", "-f", str(tmp_path / "logs")],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    assert list((tmp_path / "logs" / "ppo_lag").glob("SafeToySpeed-v0_1/SafeToySpeed-v0.zip"))


def test_readme_install_text():
    """Issue 22.5: how to get sb3-safe on the PATH, how to install from the clone, no PyPI package that does not exist."""
    assert "source .venv/bin/activate" in README and ".venv/bin/sb3-safe" in README
    assert 'pip install -e ".[bullet]"' in README and "pip install sb3-safe" not in README
    assert "sb3-safe --version" in README
