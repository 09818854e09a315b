"""Issue 12.7: the README says how long the packaged configs run and how to run a short one, and documents the safe
callbacks with code that runs; its commands are real commands with real flags."""

import re
import shlex
import warnings
from pathlib import Path

import pytest

from sb3_safe.cli import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _blocks(language):
    return re.findall(rf"```{language}\n(.*?)```", README, re.S)


def test_python_examples_run(tmp_path, monkeypatch):
    """Every ```python block runs as written, with its training budgets cut to 2000 steps (and evaluations every 100
    calls), without a warning."""
    monkeypatch.chdir(tmp_path)
    blocks = _blocks("python")
    assert any("SafeEvalCallback" in b and "CostLimitScheduleCallback" in b for b in blocks)
    for block in blocks:
        namespace = {}
        code = re.sub(r"eval_freq=[\d_]+", "eval_freq=100", re.sub(r"\.learn\([\d_]+", ".learn(2_000", block))
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)
            exec(code, namespace)
    best = namespace.get("eval_callback")
    assert best is not None and (tmp_path / "best" / "best_model.zip").is_file()


def test_readme_says_how_long_and_how_to_run_a_short_one():
    from sb3_safe.zoo.config import load_hyperparams, validate_hyperparams

    entry, _ = load_hyperparams("p2bpo", "SafePointGoal1-v0")
    assert entry["n_timesteps"] == 15e6 and "`sb3-safe train --algo\np2bpo --env SafePointGoal1-v0` is 15M steps" in README
    # the short-run recipe of the README is valid and keeps the profile's 16 critic minibatches
    recipe = re.search(r"-n (\d+) -params n_steps:(\d+) critic_batch_size:(\d+)", README)
    assert recipe is not None
    n_timesteps, n_steps, critic_batch_size = map(int, recipe.groups())
    short, _ = load_hyperparams("p2bpo", "SafeBallCircle-v1")
    short.update(n_timesteps=n_timesteps, n_steps=n_steps, critic_batch_size=critic_batch_size)
    validate_hyperparams("p2bpo", short, "README recipe")
    assert short["n_envs"] * n_steps == 16 * critic_batch_size
    assert "make run" in README and "SafeEvalCallback" in README and "CostLimitScheduleCallback" in README


@pytest.mark.parametrize(
    "command",
    [c for b in _blocks("bash") for c in b.splitlines() if c.startswith("sb3-safe ")]
    + re.findall(r"`(sb3-safe (?:run|sweep|plot|select)[^`]*)`", README),
)
def test_readme_commands_parse(command):
    """The README's sb3-safe commands name real subcommands and flags (train/enjoy take rl-zoo3's flags)."""
    argv = shlex.split(command.split("#")[0])[1:]
    if argv[0] in ("train", "enjoy") or "-h" in argv:
        return
    build_parser().parse_args(argv)
