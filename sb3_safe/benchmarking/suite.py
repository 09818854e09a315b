"""Benchmark suites: which algorithms, with which settings, on which tasks, for how many seeds and steps.

A suite is a YAML file (the packaged ones are ``sb3_safe/benchmarking/suites/<name>.yml``)::

    description: what the suite compares
    envs: [SafeBallCircle-v1, SafePointGoal1-v0]
    seeds: 3                     # or a list of seeds
    n_timesteps: 15000000        # the budget per run (``--timesteps`` scales it down); or one per env:
                                 # {SafeBallCircle-v1: 800000, SafeCarCircle-v1: 1500000}
    eval_episodes: 10            # stochastic evaluation of the final policy, per seed
    reference: PPO               # the label whose return the others are compared with
    source: zoo                  # zoo: the packaged (tuned) zoo config of (algo, env); paper: the packaged paper
                                 # config set (the P2BPO appendix profile); defaults: the class defaults
    profile: omnisafe            # with source: defaults, start from each class's omnisafe_profile (or paper_profile)
    defaults: {policy: MlpPolicy, n_envs: 1}   # the zoo keys of a "defaults" run
    cost_limit: 10.0             # optional: every safe algorithm's cost_limit, and the limit the cost of an
                                 # algorithm without one (PPO, SAC) is judged against
    hyperparams: {gamma: 0.99}   # optional: applied to every run (before each config's own)
    configs:
      - {label: PPO, algo: unconstrained_ppo}
      - {label: P2BPO-R2, algo: p2bpo, hyperparams: {barrier_form: chi_outside}}
      - {label: SAC-HER, algo: sac, n_timesteps: 100000}   # a config's own budget (a number or one per env)
    peers:                       # optional: a peer library's published figures, a column beside ours
      name: FSRL
      what: training-episode return at the budget, read off the published curves
      figures:
        SafeBallCircle-v1:
          source: "liuzuxin/FSRL docs/_static/images/bullet/SafetyBallCircle-v0-reward.png, 0.8M steps, limit 10"
          values: {PPOLag: 500, CPO: [590, 9.0]}     # a return, or [return, cost]

A config's ``source`` and ``profile`` override the suite's. A run's settings are, in this order: the zoo entry
(``source: zoo`` or ``paper``) or the suite's ``defaults``, then the class's named profile (``profile``, e.g.
``PPOLag.omnisafe_profile``: :mod:`sb3_safe.config.profile_entries`), then the suite's and the config's ``hyperparams``.
Every run is validated before the first one starts.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym

from sb3_safe.config import ConfigError, load_hyperparams, read_yaml_mapping, validate_hyperparams
from sb3_safe.config.algos import get_algo
from sb3_safe.config.profile_entries import class_profile, profile_hyperparams
from sb3_safe.config.validation import constructor_parameters
from sb3_safe.sweep.spec import check_constructor

SUITE_KEYS = (
    "description",
    "envs",
    "seeds",
    "n_timesteps",
    "eval_episodes",
    "reference",
    "source",
    "profile",
    "defaults",
    "configs",
    "hyperparams",
    "cost_limit",
    "peers",
)
PEER_KEYS = ("name", "what", "figures")
PEER_FIGURE_KEYS = ("source", "values")
CONFIG_KEYS = ("label", "algo", "hyperparams", "source", "profile", "n_timesteps")
SOURCES = ("zoo", "paper", "defaults")
_LABEL_RE = re.compile(r"^[A-Za-z0-9_.+-]+$")


def packaged_suites() -> dict[str, Path]:
    """The suites shipped with sb3-safe, by name."""
    folder = Path(str(resources.files("sb3_safe") / "benchmarking" / "suites"))
    return {path.stem: path for path in sorted(folder.glob("*.yml"))}


@dataclass
class SuiteConfig:
    """One algorithm configuration of a suite: a table row per env."""

    label: str
    algo: str
    hyperparams: dict[str, Any] = field(default_factory=dict)
    source: str = "zoo"
    profile: str | None = None  # a named class profile (``omnisafe``, ``paper``) under the hyperparams
    #: this config's budget per run (one number, or one per env), instead of the suite's
    n_timesteps: int | dict[str, int] | None = None


@dataclass
class PeerFigures:
    """A peer library's published figures, shown beside ours: per env, where they come from and one figure per
    config label (a return, with the cost when the peer publishes it)."""

    name: str
    what: str = ""
    #: env id -> {"source": text, "values": {label: (return, cost or None)}}
    figures: dict[str, dict[str, Any]] = field(default_factory=dict)

    def value(self, env_id: str, label: str) -> tuple[float, float | None] | None:
        """The peer's (return, cost) of ``label`` on ``env_id``, or None when it publishes none."""
        return self.figures.get(env_id, {}).get("values", {}).get(label)

    def source(self, env_id: str) -> str:
        """Where the figures of ``env_id`` come from (repository, file, steps, limit, seeds)."""
        return str(self.figures.get(env_id, {}).get("source", ""))

    def check(self, envs: list[str], labels: list[str], where: str) -> None:
        """Every env and label the figures name is one the suite runs."""
        for env_id, block in self.figures.items():
            unknown = [label for label in block["values"] if label not in labels]
            if env_id not in envs or unknown:
                raise ConfigError(
                    f"{where}: peers.figures names {'env ' + repr(env_id) if env_id not in envs else unknown}, "
                    f"which the suite does not run (envs {envs}, labels {labels})."
                )

    def to_dict(self) -> dict[str, Any]:
        """The ``peers`` block as a suite file writes it (:meth:`from_dict` reads it back)."""
        figures = {
            env_id: {
                "source": block["source"],
                "values": {label: ret if cost is None else [ret, cost] for label, (ret, cost) in block["values"].items()},
            }
            for env_id, block in self.figures.items()
        }
        return {"name": self.name, "what": self.what, "figures": figures}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> PeerFigures:
        """Read and check the ``peers`` block of a suite."""
        if not isinstance(data, dict) or "name" not in data or "figures" not in data:
            raise ConfigError(f"{where}: peers must be a mapping with name, what and figures, got {data!r}.")
        _check_keys(data, PEER_KEYS, f"{where}: peers")
        figures: dict[str, dict[str, Any]] = {}
        if not isinstance(data["figures"], dict):
            raise ConfigError(f"{where}: peers.figures must map env ids to {{source, values}}.")
        for env_id, block in data["figures"].items():
            here = f"{where}: peers.figures.{env_id}"
            if not isinstance(block, dict) or "source" not in block or "values" not in block:
                raise ConfigError(f"{here} must have a source (repository, file, steps, limit, seeds) and values.")
            _check_keys(block, PEER_FIGURE_KEYS, here)
            values = {}
            for label, value in dict(block["values"]).items():
                pair = value if isinstance(value, list) else [value]
                if not 1 <= len(pair) <= 2 or not all(_is_number(v) for v in pair):
                    raise ConfigError(f"{here}.values.{label} must be a return or [return, cost], got {value!r}.")
                values[str(label)] = (float(pair[0]), float(pair[1]) if len(pair) == 2 else None)
            figures[str(env_id)] = {"source": str(block["source"]), "values": values}
        return cls(name=str(data["name"]), what=str(data.get("what", "")), figures=figures)


def _no_budget_in_hyperparams(hyperparams: Any, where: str) -> None:
    """A budget under ``hyperparams`` would be overwritten by the suite's budget without a word (a config meant to run
    2M steps ran the suite's 1 000): it is refused, naming the key that sets a budget."""
    if isinstance(hyperparams, dict) and "n_timesteps" in hyperparams:
        raise ConfigError(
            f"{where} hyperparams set n_timesteps={hyperparams['n_timesteps']!r}, which the suite's budget replaces. "
            "Give a config its own budget with the config key n_timesteps (e.g. {label: Long, algo: ppo_lag, "
            "n_timesteps: 2000000}), or the whole suite's with the top-level n_timesteps."
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass
class BenchmarkSuite:
    """A suite: ``configs × envs × seeds`` runs of ``n_timesteps`` env steps each."""

    name: str
    envs: list[str]
    seeds: list[int]
    configs: list[SuiteConfig]
    #: the budget per run: one number, or one per env id
    n_timesteps: int | dict[str, int]
    eval_episodes: int = 10
    reference: str | None = None
    defaults: dict[str, Any] = field(default_factory=lambda: {"policy": "MlpPolicy"})
    description: str = ""
    peers: PeerFigures | None = None
    #: applied to every run, before each config's own hyperparameters
    hyperparams: dict[str, Any] = field(default_factory=dict)
    #: the ``cost_limit`` of every algorithm that has one (before ``hyperparams``), and the limit the others'
    #: (unconstrained baselines') cost is judged against; None: each algorithm's own, and 25 for the others
    cost_limit: float | None = None

    def budget(self, env_id: str, config: SuiteConfig | None = None) -> int:
        """The budget per run on ``env_id``: the config's own when it has one, else the suite's."""
        budget = self.n_timesteps if config is None or config.n_timesteps is None else config.n_timesteps
        return int(budget[env_id] if isinstance(budget, dict) else budget)

    def budget_text(self) -> str:
        """The suite's budget for the report: ``15,000,000`` or ``800,000 on SafeBallCircle-v1, ...``."""
        if isinstance(self.n_timesteps, dict):
            text = ", ".join(f"{self.budget(env):,} on {env}" for env in self.envs)
        else:
            text = f"{int(self.n_timesteps):,}"
        own = [
            f"{c.label} {', '.join(f'{self.budget(env, c):,}' for env in self.envs)}" for c in self.configs if c.n_timesteps
        ]
        return text + (f" ({'; '.join(own)})" if own else "")

    @classmethod
    def load(cls, suite: str | Path) -> BenchmarkSuite:
        """A packaged suite by name (``paper``, ``omnisafe``) or a suite YAML file."""
        packaged = packaged_suites()
        if str(suite) in packaged:
            path = packaged[str(suite)]
        else:
            path = Path(suite)
            if not path.is_file():
                close = difflib.get_close_matches(str(suite), list(packaged), n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                raise ConfigError(
                    f"unknown benchmark suite {str(suite)!r}: give a packaged suite ({', '.join(packaged)}) or a suite "
                    f"YAML file.{hint}"
                )
        data = read_yaml_mapping(path, "suite file", f"be a mapping with keys {', '.join(SUITE_KEYS)}")
        return cls.from_dict(data, name=path.stem, where=str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str, where: str = "suite") -> BenchmarkSuite:
        """Build and validate a suite from the dict of a suite file."""
        _check_keys(data, SUITE_KEYS, where)
        for key in ("envs", "configs", "n_timesteps"):
            if key not in data:
                raise ConfigError(f"{where}: missing key {key!r} (a suite needs envs, configs and n_timesteps).")
        seeds = data.get("seeds", 3)
        if isinstance(seeds, int) and not isinstance(seeds, bool):
            seeds = list(range(seeds))
        source = data.get("source", "zoo")
        profile = data.get("profile")
        if not isinstance(data["configs"], list) or not data["configs"]:
            raise ConfigError(f"{where}: configs must be a non-empty list of {{label, algo, hyperparams}} dicts.")
        configs = []
        for i, entry in enumerate(data["configs"]):
            if not isinstance(entry, dict) or "algo" not in entry:
                raise ConfigError(f"{where}: configs[{i}] must be a dict with at least 'algo', got {entry!r}.")
            _check_keys(entry, CONFIG_KEYS, f"{where}: configs[{i}]")
            _no_budget_in_hyperparams(entry.get("hyperparams"), f"{where}: configs[{i}] ({entry.get('label', entry['algo'])})")
            configs.append(
                SuiteConfig(
                    label=str(entry.get("label", entry["algo"])),
                    algo=str(entry["algo"]),
                    hyperparams=dict(entry.get("hyperparams") or {}),
                    source=str(entry.get("source", source)),
                    profile=entry.get("profile", profile),
                    n_timesteps=entry.get("n_timesteps"),
                )
            )
        _no_budget_in_hyperparams(data.get("hyperparams"), f"{where}: the suite's")
        envs = data["envs"] if isinstance(data["envs"], list) else [data["envs"]]
        suite = cls(
            name=name,
            envs=[str(e) for e in envs],
            seeds=seeds,
            configs=configs,
            n_timesteps=data["n_timesteps"],
            eval_episodes=data.get("eval_episodes", 10),
            reference=data.get("reference"),
            defaults=dict(data.get("defaults") or {"policy": "MlpPolicy"}),
            description=str(data.get("description", "")),
            peers=PeerFigures.from_dict(data["peers"], where) if data.get("peers") is not None else None,
            hyperparams=dict(data.get("hyperparams") or {}),
            cost_limit=None if data.get("cost_limit") is None else _positive_limit(data["cost_limit"], where),
        )
        suite.validate(where)
        return suite

    def select(self, envs: list[str] | None = None, labels: list[str] | None = None) -> BenchmarkSuite:
        """A copy with only these envs and config labels (each must be in the suite)."""
        for wanted, have, what in ((envs, self.envs, "env"), (labels, [c.label for c in self.configs], "config")):
            unknown = [w for w in wanted or [] if w not in have]
            if unknown:
                raise ConfigError(f"suite {self.name!r} has no {what} {unknown}; it has: {', '.join(have)}.")
        return BenchmarkSuite(
            name=self.name,
            envs=[e for e in self.envs if envs is None or e in envs],
            seeds=list(self.seeds),
            configs=[c for c in self.configs if labels is None or c.label in labels],
            n_timesteps=dict(self.n_timesteps) if isinstance(self.n_timesteps, dict) else self.n_timesteps,
            eval_episodes=self.eval_episodes,
            reference=self.reference,
            defaults=dict(self.defaults),
            description=self.description,
            peers=self.peers,
            hyperparams=dict(self.hyperparams),
            cost_limit=self.cost_limit,
        )

    def _check_budget(self, owner: str, value: Any, where: str) -> None:
        """A budget is a positive number, or one per env of the suite."""
        budgets = value if isinstance(value, dict) else {env: value for env in self.envs}
        missing = [env for env in self.envs if env not in budgets]
        if missing or not all(_is_number(b) and b > 0 for b in budgets.values()):
            raise ConfigError(
                f"{where}: {owner}n_timesteps must be a positive number or map every env to one"
                + (f" (no budget for {missing})" if missing else "")
                + f", got {value!r}."
            )

    def validate(self, where: str = "suite") -> None:
        """Check the env ids, seeds, budget and every run's config; raise ConfigError otherwise."""
        for env_id in self.envs:
            if env_id not in gym.registry:
                close = difflib.get_close_matches(env_id, list(gym.registry), n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                raise ConfigError(f"{where}: env {env_id!r} is not a registered gymnasium id.{hint}")
        if not self.seeds or not all(isinstance(s, int) and not isinstance(s, bool) for s in self.seeds):
            raise ConfigError(f"{where}: seeds must be a positive count or a list of integers, got {self.seeds!r}.")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"{where}: seeds has duplicates: {self.seeds}.")
        self._check_budget("", self.n_timesteps, where)
        for config in self.configs:
            if config.n_timesteps is not None:
                self._check_budget(f"{config.label}'s ", config.n_timesteps, where)
        if not isinstance(self.eval_episodes, int) or self.eval_episodes < 1:
            raise ConfigError(f"{where}: eval_episodes must be a positive integer, got {self.eval_episodes!r}.")
        labels = [c.label for c in self.configs]
        if len(set(labels)) != len(labels):
            raise ConfigError(f"{where}: config labels must be unique, got {labels}.")
        if self.peers is not None:
            self.peers.check(self.envs, labels, where)
        if self.reference is not None and self.reference not in labels:
            raise ConfigError(f"{where}: reference {self.reference!r} is not one of the config labels {labels}.")
        for config in self.configs:
            if not _LABEL_RE.match(config.label):
                raise ConfigError(f"{where}: label {config.label!r} must use letters, digits and _.+- only (it is a folder).")
            if config.source not in SOURCES:
                raise ConfigError(f"{where}: source of {config.label!r} must be one of {SOURCES}, got {config.source!r}.")
            get_algo(config.algo)
            _check_profile(config, where)
            for env_id in self.envs:
                validate_hyperparams(config.algo, self.run_hyperparams(config, env_id), f"{where}: {config.label} on {env_id}")

    def check_constructors(self, where: str = "suite") -> int:
        """Build every (config, env) once, envs and model, as a run would (``--dry-run``): settings the algorithm
        rejects fail here, naming the configuration and env.

        :return: the number of (config, env) pairs built
        """
        for config in self.configs:
            for env_id in self.envs:
                label = f"{where}: {config.label} on {env_id}"
                check_constructor(config.algo, env_id, self.run_hyperparams(config, env_id), label)
        return len(self.configs) * len(self.envs)

    def run_hyperparams(self, config: SuiteConfig, env_id: str, n_timesteps: int | None = None) -> dict[str, Any]:
        """The full config entry of one run: the zoo's entry (or the suite's ``defaults``), the suite's
        ``hyperparams``, the config's, and the budget."""
        if config.source in ("zoo", "paper"):
            entry, _ = load_hyperparams(config.algo, env_id, config_set="default" if config.source == "zoo" else "paper")
        else:
            entry = dict(self.defaults)
        if config.profile is not None:
            entry.update(profile_hyperparams(config.algo, str(config.profile)))
        if self.cost_limit is not None and _has_cost_limit(config.algo):
            entry["cost_limit"] = self.cost_limit
        entry.update(self.hyperparams)
        entry.update(config.hyperparams)
        entry["n_timesteps"] = int(n_timesteps if n_timesteps is not None else self.budget(env_id, config))
        return entry

    def runs(self, out_dir: str | Path, n_timesteps: int | None = None) -> list[dict[str, Any]]:
        """Every run as a :func:`sb3_safe.sweep.run_one` dict in ``out_dir/runs/<env>/<label>/seed_<s>``, ordered
        seed by seed (all of seed 0 first), so an interrupted suite has whole seeds rather than whole envs."""
        root = Path(out_dir).resolve() / "runs"
        judged = {} if self.cost_limit is None else {"baseline_cost_limit": self.cost_limit}
        return [
            {
                "algo": config.algo,
                "env": env_id,
                "override": config.label,
                "label": config.label,
                "seed": seed,
                "hyperparams": self.run_hyperparams(config, env_id, n_timesteps),
                "eval_episodes": self.eval_episodes,
                "run_dir": str(root / env_id / config.label / f"seed_{seed}"),
                **({} if _has_cost_limit(config.algo) else judged),
            }
            for seed in self.seeds
            for env_id in self.envs
            for config in self.configs
        ]


def _has_cost_limit(algo: str) -> bool:
    """Whether zoo algorithm ``algo`` takes a ``cost_limit`` (the safe ones; not SB3's PPO or SAC)."""
    return "cost_limit" in constructor_parameters(get_algo(algo))


def _positive_limit(value: Any, where: str) -> float:
    if not _is_number(value) or value < 0:
        raise ConfigError(f"{where}: cost_limit must be a number >= 0 (the limit on an episode's cost), got {value!r}.")
    return float(value)


def _check_profile(config: SuiteConfig, where: str) -> None:
    """A config's ``profile`` replaces the class defaults, so it needs ``source: defaults``; the class must have it."""
    if config.profile is None:
        return
    if config.source != "defaults":
        raise ConfigError(
            f"{where}: {config.label!r} has profile {config.profile!r} with source {config.source!r}: a profile replaces "
            "the class defaults, so it needs source: defaults (a zoo entry has settings of its own)."
        )
    class_profile(config.algo, str(config.profile))


def _check_keys(data: dict[str, Any], allowed: tuple[str, ...], where: str) -> None:
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{where}: unknown key {key!r}.{hint} Valid keys: {', '.join(allowed)}.")
