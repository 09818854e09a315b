"""The grid of a sweep: algorithms × envs × seeds × hyperparameter overrides, read from YAML and checked up front.

A grid file looks like::

    algos: [p2bpo, ppo_lag]          # zoo names (sb3-safe train --algo ...)
    envs: [SafeToySpeed-v0, SafeToySpeedDiscrete-v0]
    seeds: [0, 1, 2]                 # or an int n for seeds 0..n-1
    n_timesteps: 30000               # optional: replaces each config's n_timesteps
    hyperparams: {n_epochs: 5}       # optional: applied to every run
    overrides:                       # optional: each named set multiplies the grid
      - {name: base}
      - {name: lr1e-3, learning_rate: 0.001}
    eval_episodes: 10                # final evaluation episodes per run
    conf_file: my_configs/{algo}.yml # optional: instead of the packaged configs ({algo} is replaced)
    config_set: paper                # optional: a packaged config set instead of the default one
    baseline_cost_limit: 25.0        # limit used to judge the ppo/trpo baselines
    out: sweeps/demo                 # output folder (the CLI's --out wins)

Every (algo, env, override) is validated before the first run starts, so a typo fails at once with its name.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from sb3_safe.config.algos import get_algo
from sb3_safe.config.build import build_model, process_hyperparams
from sb3_safe.config.errors import ConfigError
from sb3_safe.config.files import CONFIG_SETS, load_hyperparams, read_yaml_mapping
from sb3_safe.config.validation import validate_hyperparams

GRID_KEYS = (
    "algos",
    "envs",
    "seeds",
    "n_timesteps",
    "hyperparams",
    "overrides",
    "eval_episodes",
    "conf_file",
    "config_set",
    "baseline_cost_limit",
    "out",
)
_NAME_RE = re.compile(r"^[A-Za-z0-9_.+-]+$")


@dataclass
class SweepSpec:
    """A grid of runs; :meth:`runs` expands it into JSON-serialisable run dicts."""

    algos: list[str]
    envs: list[str]
    seeds: list[int]
    n_timesteps: int | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    overrides: list[dict[str, Any]] = field(default_factory=lambda: [{}])
    eval_episodes: int = 10
    conf_file: str | None = None
    config_set: str = "default"
    baseline_cost_limit: float = 25.0
    out: str = "sweeps/sweep"

    @classmethod
    def from_yaml(cls, path: str | Path) -> SweepSpec:
        """Read a grid file; unknown top-level keys fail naming the key."""
        path = Path(path)
        data = read_yaml_mapping(path, "grid file", f"be a mapping with keys {', '.join(GRID_KEYS)}")
        return cls.from_dict(data, where=str(path), default_out=str(Path("sweeps") / path.stem))

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "grid", default_out: str = "sweeps/sweep") -> SweepSpec:
        """Build and validate a grid from a dict with the keys of a grid file."""
        for key in data:
            if key not in GRID_KEYS:
                close = difflib.get_close_matches(str(key), GRID_KEYS, n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                raise ConfigError(f"{where}: unknown key {key!r}.{hint} Valid keys: {', '.join(GRID_KEYS)}.")
        for key in ("algos", "envs", "seeds"):
            if key not in data:
                raise ConfigError(f"{where}: missing key {key!r} (a sweep needs algos, envs and seeds).")
        seeds = data["seeds"]
        if isinstance(seeds, int) and not isinstance(seeds, bool):
            seeds = list(range(seeds))
        spec = cls(
            algos=_str_list(data["algos"], "algos", where),
            envs=_str_list(data["envs"], "envs", where),
            seeds=seeds,
            n_timesteps=data.get("n_timesteps"),
            hyperparams=dict(data.get("hyperparams") or {}),
            overrides=list(data.get("overrides") or [{}]),
            eval_episodes=data.get("eval_episodes", 10),
            conf_file=data.get("conf_file"),
            config_set=str(data.get("config_set", "default")),
            baseline_cost_limit=data.get("baseline_cost_limit", 25.0),
            out=str(data.get("out", default_out)),
        )
        spec.validate(where)
        return spec

    def override_names(self) -> list[str | None]:
        """Folder names of the overrides (None when the grid has a single unnamed one)."""
        if len(self.overrides) == 1 and "name" not in self.overrides[0]:
            return [None]
        return [str(o.get("name", f"override{i}")) for i, o in enumerate(self.overrides)]

    def _conf_file(self, algo: str) -> str | None:
        return None if self.conf_file is None else self.conf_file.replace("{algo}", algo)

    def validate(self, where: str = "grid") -> None:  # noqa: C901
        """Check algorithms, env ids, seeds and every config entry of the grid; raise ConfigError otherwise."""
        if not self.algos or not self.envs or not self.seeds:
            raise ConfigError(f"{where}: algos, envs and seeds must each list at least one item.")
        if self.config_set not in CONFIG_SETS:
            raise ConfigError(f"{where}: config_set must be one of {', '.join(CONFIG_SETS)}, got {self.config_set!r}.")
        if self.conf_file is not None and self.config_set != "default":
            raise ConfigError(f"{where}: give conf_file or config_set, not both (conf_file replaces the packaged set).")
        for algo in self.algos:
            get_algo(algo)
        for env_id in self.envs:
            if env_id not in gym.registry:
                close = difflib.get_close_matches(env_id, list(gym.registry), n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                raise ConfigError(f"{where}: env {env_id!r} is not a registered gymnasium id.{hint}")
        if not isinstance(self.seeds, list) or not all(isinstance(s, int) and not isinstance(s, bool) for s in self.seeds):
            raise ConfigError(f"{where}: seeds must be a list of integers or a count, got {self.seeds!r}.")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"{where}: seeds has duplicates: {self.seeds}.")
        if self.n_timesteps is not None and (not isinstance(self.n_timesteps, (int, float)) or self.n_timesteps <= 0):
            raise ConfigError(f"{where}: n_timesteps must be a positive number, got {self.n_timesteps!r}.")
        if not isinstance(self.eval_episodes, int) or self.eval_episodes < 1:
            raise ConfigError(f"{where}: eval_episodes must be a positive integer, got {self.eval_episodes!r}.")
        if not all(isinstance(o, dict) for o in self.overrides):
            raise ConfigError(f"{where}: overrides must be a list of dicts (each optionally with a 'name').")
        names = self.override_names()
        if len(set(names)) != len(names):
            raise ConfigError(f"{where}: override names must be unique, got {names}.")
        for name in names:
            if name is not None and not _NAME_RE.match(name):
                raise ConfigError(f"{where}: override name {name!r} must use letters, digits and _.+- only (it is a folder).")
        for algo in self.algos:
            for env_id in self.envs:
                for override in self.overrides:
                    hyperparams = self.run_hyperparams(algo, env_id, override)
                    validate_hyperparams(algo, hyperparams, f"{where}: {algo} on {env_id}")

    def check_constructors(self, where: str = "grid") -> int:
        """Build every (algo, env, override) once, envs and model, as a run would (``--dry-run``): arguments that
        the algorithm rejects (``n_steps: 0``, a ``batch_size`` it refuses, ...) fail here, naming the run.

        :return: the number of combinations built
        """
        count = 0
        for algo in self.algos:
            for env_id in self.envs:
                for name, override in zip(self.override_names(), self.overrides, strict=True):
                    label = f"{where}: {algo} on {env_id}" + (f" (override {name})" if name else "")
                    check_constructor(algo, env_id, self.run_hyperparams(algo, env_id, override), label)
                    count += 1
        return count

    def run_hyperparams(self, algo: str, env_id: str, override: dict[str, Any]) -> dict[str, Any]:
        """The config entry of one run: the file's entry, then ``hyperparams``, the override and ``n_timesteps``."""
        entry, _ = load_hyperparams(
            algo, env_id, self._conf_file(algo), other_file_hint="the grid key conf_file", config_set=self.config_set
        )
        entry.update(self.hyperparams)
        entry.update({k: v for k, v in override.items() if k != "name"})
        if self.n_timesteps is not None:
            entry["n_timesteps"] = self.n_timesteps
        return entry

    def runs(self, out_dir: str | Path | None = None) -> list[dict[str, Any]]:
        """Every run of the grid as a dict for :func:`sb3_safe.sweep.run_one` (absolute ``run_dir``)."""
        root = Path(out_dir if out_dir is not None else self.out).resolve()
        specs = []
        for algo in self.algos:
            for env_id in self.envs:
                for name, override in zip(self.override_names(), self.overrides, strict=True):
                    for seed in self.seeds:
                        parts = [algo, env_id] + ([name] if name is not None else []) + [f"seed_{seed}"]
                        specs.append(
                            {
                                "algo": algo,
                                "env": env_id,
                                "override": name,
                                "seed": seed,
                                "hyperparams": self.run_hyperparams(algo, env_id, override),
                                "eval_episodes": self.eval_episodes,
                                "baseline_cost_limit": self.baseline_cost_limit,
                                "run_dir": str(root.joinpath(*parts)),
                            }
                        )
        return specs


def check_constructor(algo: str, env_id: str, hyperparams: dict[str, Any], label: str) -> None:
    """Build the envs and the model of one run's config, as the run would, and close them (the ``--dry-run`` of
    sweeps and benchmarks).

    :param algo: the algorithm name
    :param env_id: the gymnasium id
    :param hyperparams: the run's full config entry
    :param label: names the run in the error
    :raises ConfigError: when the algorithm rejects the settings (``n_steps: 0``, a ``batch_size`` it refuses, ...)
    """
    config = process_hyperparams(algo, env_id, hyperparams, label)
    env = config.make_env(seed=0)
    try:
        build_model(config, env, seed=0)
    except (AssertionError, ValueError, TypeError) as error:
        raise ConfigError(f"{label}: the algorithm rejects these settings: {error}") from None
    finally:
        env.close()


def _str_list(value: Any, key: str, where: str) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}: {key} must be a list of names, got {value!r}.")
    return value
