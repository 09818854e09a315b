"""How long a benchmark takes: env steps per run, and a time from a measured env-steps-per-second rate of every
(configuration, env).

The rate of a (configuration, env) is, in this order:

* ``measured``: the mean ``steps_per_second`` of its runs that finished in the benchmark folder (their
  ``result.json``: training steps per second of wall time, one torch thread per run), or else
* ``probe``: a timed probe of the run's own settings, in this process with one torch thread: one training
  iteration (rollout and update) with the rollout cut to :data:`PROBE_SMALL` and one cut to :data:`PROBE_LARGE` env
  steps, the batch sizes cut alike (so each pass keeps its number of minibatches, and the update its number of
  gradient steps). The time of an iteration is about ``a + b·N`` for a rollout of ``N`` steps (the gradient steps
  cost ``a`` whatever the size, the env and the per-sample work ``b``), so the two points give the time of the
  run's own rollout. A rollout of at most :data:`PROBE_LARGE` steps is timed as it is. An off-policy config
  (SAC, SACLag, ...) is timed over ``k`` and ``3k`` of its own update cycles (``train_freq`` steps, then its
  ``gradient_steps``) after one cycle of warm-up; the difference is the rate. It is an estimate, typically within a
  factor of two of the run's rate.

The time of the benchmark is the sum of the runs' ``budget / rate`` spread over the workers (one run per worker;
each worker is one core), plus nothing for evaluations, which take seconds.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_safe.config.algos import get_algo
from sb3_safe.config.build import build_model, process_hyperparams
from sb3_safe.sweep.progress import format_duration, run_budget
from sb3_safe.sweep.runner import read_result

#: env steps of the probes' two cut rollouts
PROBE_SMALL, PROBE_LARGE = 512, 2048
#: batch-size keys that are cut with the rollout in a probe
BATCH_KEYS = ("batch_size", "critic_batch_size", "actor_batch_size")


@dataclass
class PairEstimate:
    """The estimate of one (configuration, env): its runs, their env steps, the rate and where it comes from."""

    label: str
    env: str
    runs: int
    remaining_runs: int
    steps_per_run: int
    rate: float
    source: str  # "measured (N runs)" or "probe"

    @property
    def seconds_per_run(self) -> float:
        return self.steps_per_run / self.rate if self.rate > 0 else math.inf


def rollout_steps(hyperparams: dict[str, Any]) -> int:
    """Env steps per iteration (``n_steps × n_envs``; SB3's default ``n_steps`` 2048 when the config has none)."""
    return int(hyperparams.get("n_steps", 2048)) * int(hyperparams.get("n_envs", 1))


def probe_hyperparams(hyperparams: dict[str, Any], probe_steps: int) -> dict[str, Any]:
    """The run's config with its rollout cut to about ``probe_steps`` env steps (batch sizes cut alike) and a budget
    of one rollout."""
    hp = dict(hyperparams)
    n_envs = int(hp.get("n_envs", 1))
    rollout = rollout_steps(hp)
    if rollout > probe_steps:
        new_n_steps = max(2, math.ceil(probe_steps / n_envs))
        scale = new_n_steps * n_envs / rollout
        hp["n_steps"] = new_n_steps
        for key in BATCH_KEYS:
            if isinstance(hp.get(key), int) and not isinstance(hp.get(key), bool):
                hp[key] = max(2, round(hp[key] * scale))
    hp["n_timesteps"] = rollout_steps(hp)
    return hp


def off_policy_cycle_steps(hyperparams: dict[str, Any]) -> int:
    """Env steps between two updates of an off-policy config (``train_freq`` steps per env × ``n_envs``; a
    ``train_freq`` counted in episodes is taken as :data:`PROBE_SMALL` steps)."""
    train_freq = hyperparams.get("train_freq", 1)
    n_envs = int(hyperparams.get("n_envs", 1))
    if isinstance(train_freq, int):
        return max(1, train_freq) * n_envs
    frequency, unit = train_freq
    return int(frequency) * n_envs if str(unit).startswith("step") else PROBE_SMALL


def off_policy_probe_hyperparams(hyperparams: dict[str, Any], cycles: int) -> dict[str, Any]:
    """An off-policy config cut to one update cycle of warm-up (``learning_starts``; a HER buffer keeps the
    config's own, since it samples only finished episodes) and then ``cycles`` cycles of collection and gradient
    steps, the config's own settings otherwise."""
    hp = dict(hyperparams)
    cycle = off_policy_cycle_steps(hp)
    her = "HerReplayBuffer" in str(hp.get("replay_buffer_class", ""))
    warm_up = int(hp.get("learning_starts", 100)) if her else cycle
    hp["learning_starts"] = warm_up
    hp["n_timesteps"] = warm_up + cycle * cycles
    return hp


def _is_off_policy(spec: dict[str, Any]) -> bool:
    return issubclass(get_algo(spec["algo"]), OffPolicyAlgorithm)


def _time_iterations(
    spec: dict[str, Any], probe_steps: int, repeats: int = 1, off_policy_cycles: int | None = None
) -> tuple[int, float]:
    """(env steps, seconds) of the last of ``repeats`` timed ``learn`` calls: one iteration at a cut rollout, or
    with ``off_policy_cycles`` that many update cycles of an off-policy config after one cycle of warm-up."""
    if off_policy_cycles is None:
        hp = probe_hyperparams(spec["hyperparams"], probe_steps)
    else:
        hp = off_policy_probe_hyperparams(spec["hyperparams"], off_policy_cycles)
    config = process_hyperparams(spec["algo"], spec["env"], hp, f"probe of {spec['algo']} on {spec['env']}")
    env = config.make_env(seed=0)
    try:
        model = build_model(config, env, seed=0)
        elapsed = 0.0
        for _ in range(repeats):  # the first call also pays one-time costs (imports, first env resets)
            start = time.perf_counter()
            model.learn(config.n_timesteps)
            elapsed = time.perf_counter() - start
    finally:
        env.close()
    return config.n_timesteps, elapsed


def probe_rate(spec: dict[str, Any]) -> float:
    """Env steps per second of ``spec``'s training iterations, from timed cut iterations (one torch thread)."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if _is_off_policy(spec):
                return _off_policy_rate(spec)
            rollout = rollout_steps(spec["hyperparams"])
            small, t_small = _time_iterations(spec, min(PROBE_SMALL, rollout), repeats=2)
            if rollout <= PROBE_SMALL:
                return small / max(t_small, 1e-9)
            large, t_large = _time_iterations(spec, min(PROBE_LARGE, rollout))
    finally:
        th.set_num_threads(threads)
    if rollout <= PROBE_LARGE or large <= small:
        return large / max(t_large, 1e-9)
    per_step = max((t_large - t_small) / (large - small), 0.0)  # b: the env and per-sample work
    fixed = max(t_small - per_step * small, 0.0)  # a: the update's gradient steps, whatever the size
    return rollout / max(fixed + per_step * rollout, 1e-9)


def _off_policy_rate(spec: dict[str, Any]) -> float:
    """Env steps per second of an off-policy config's update cycles (collection and gradient steps), from two timed
    runs of ``k`` and ``3k`` cycles after the same warm-up: their difference holds 2k cycles and no one-time cost."""
    cycle = off_policy_cycle_steps(spec["hyperparams"])
    k = max(1, math.ceil(PROBE_SMALL / cycle))
    _, t_small = _time_iterations(spec, 0, repeats=2, off_policy_cycles=k)
    _, t_large = _time_iterations(spec, 0, off_policy_cycles=3 * k)
    return 2 * k * cycle / max(t_large - t_small, 1e-9)


def estimate(specs: list[dict[str, Any]], probe: bool = True, probe_all: bool = False) -> list[PairEstimate]:
    """One :class:`PairEstimate` per (configuration, env) of ``specs``, in their order.

    A pair with finished runs takes their measured rate. Of the others, with ``probe_all`` each is probed; by
    default only the first configuration on every env and every configuration on the first env are (``E + C − 1``
    probes instead of ``E × C``), and a pair between them gets ``rate(env, first config) × rate(first env, config) /
    rate(first env, first config)``: how much slower a task is and how much slower a configuration is, multiplied
    (``source`` ``"scaled"``). Without ``probe`` the rates of unfinished pairs are unknown (NaN).
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for spec in specs:
        groups.setdefault((str(spec.get("label") or spec["algo"]), spec["env"]), []).append(spec)
    labels = list(dict.fromkeys(label for label, _ in groups))
    envs = list(dict.fromkeys(env for _, env in groups))
    rates: dict[tuple[str, str], tuple[float, str]] = {}
    for key, group in groups.items():
        finished = [r for r in (read_result(spec["run_dir"]) for spec in group) if r is not None and r.get("steps_per_second")]
        if finished:
            rate = sum(float(r["steps_per_second"]) for r in finished) / len(finished)
            rates[key] = (rate, f"measured, {len(finished)} finished run{'s' if len(finished) > 1 else ''}")

    def rate_of(label: str, env: str) -> float:
        """The measured or probed rate of a pair (probing it now if needed)."""
        if (label, env) not in rates:
            rates[(label, env)] = (probe_rate(groups[(label, env)][0]), "probe")
        return rates[(label, env)][0]

    pairs = []
    for (label, env), group in groups.items():
        if (label, env) in rates or (probe and (probe_all or label == labels[0] or env == envs[0])):
            rate, source = rate_of(label, env), rates[(label, env)][1]
        elif probe:
            rate = rate_of(labels[0], env) * rate_of(label, envs[0]) / rate_of(labels[0], envs[0])
            source = f"scaled from {labels[0]} on {env} and {label} on {envs[0]}"
        else:
            rate, source = math.nan, "unknown: no finished run"
        n_finished = sum(read_result(spec["run_dir"]) is not None for spec in group)
        budget = max(run_budget(spec) for spec in group)
        pairs.append(PairEstimate(label, env, len(group), len(group) - n_finished, budget, rate, source))
    return pairs


def total_seconds(pairs: list[PairEstimate], workers: int, remaining: bool = True) -> float:
    """Wall time of the runs (the remaining ones by default) on ``workers`` worker processes."""
    seconds = sum((p.remaining_runs if remaining else p.runs) * p.seconds_per_run for p in pairs)
    return seconds / max(1, workers)


def describe(pairs: list[PairEstimate], workers: int) -> list[str]:
    """The lines of the estimate: the total, then one line per (configuration, env)."""
    runs = sum(p.runs for p in pairs)
    remaining = sum(p.remaining_runs for p in pairs)
    steps = sum(p.runs * p.steps_per_run for p in pairs)
    left = total_seconds(pairs, workers)
    finished = f" ({runs - remaining} finished)" if remaining < runs else ""
    lines = [
        f"estimate: {runs} runs{finished}, {steps:,} env steps in all; the {remaining} runs to go take about "
        f"{format_duration(left)} on {workers} worker{'s' if workers > 1 else ''} (one core each), at these rates:"
    ]
    width = max(len(f"{p.label} on {p.env}") for p in pairs)
    for pair in pairs:
        rate = "unknown" if math.isnan(pair.rate) else f"{pair.rate:,.0f} env steps/s"
        lines.append(
            f"  {pair.label + ' on ' + pair.env:<{width}}  {rate:>18} ({pair.source}): "
            f"{format_duration(pair.seconds_per_run)} per run of {pair.steps_per_run:,} steps"
        )
    return lines


def cut_note(directory: str | Path) -> str:
    """A pointer for the user: the estimate improves once runs finish."""
    return (
        "(probe: two short timed training iterations here, one torch thread; scaled: the product of the probed task "
        f"and configuration factors; once runs have finished in {directory} their measured rates are used)"
    )
