"""Render the readings of the committed benchmark results from their data (``sb3_safe.benchmarking.readings``).

Every measured number of the readings in ``benchmarks/README.md``, ``README.md``, ``docs/tools/benchmark.rst`` and
``docs/marathon.rst`` is a placeholder of a template in ``benchmarks/readings/``, computed here from the committed
files (``benchmarks/results/learning/paper``: ``table.csv``, ``runs.csv``, ``comparisons.csv``, each run's
``progress.csv``; ``benchmarks/results/marathon_hopper_trpo``: its tables, ``per_run.csv`` and ``summary.json``;
``benchmarks/results/lagrangian_recovery.json``). ``tests/test_readings.py`` checks that the committed text is the
rendering, and that the templates' prose has no other number than the settings each lists as literals.

    python benchmarks/readings.py            # rewrite the generated regions of the target files
    python benchmarks/readings.py --check    # exit 1 (and name the file) when a region is not the rendering
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_safe.benchmarking.markdown import comparison_rows, config_table, runs_table_markdown
from sb3_safe.benchmarking.readings import BenchmarkResults, generated_text, render, replace_generated
from sb3_safe.selection.metrics import RULES, comparison_cell, statistics_cell
from sb3_safe.common.statistics import t_ppf  # noqa: F401  (the templates use it)

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "benchmarks" / "readings"
LEARNING = ROOT / "benchmarks" / "results" / "learning" / "paper"
MARATHON = ROOT / "benchmarks" / "results" / "marathon_hopper_trpo"
MARATHON_PPO = ROOT / "benchmarks" / "results" / "marathon_hopper"
RECOVERY = ROOT / "benchmarks" / "results" / "lagrangian_recovery.json"
FSRL = ROOT / "benchmarks" / "results" / "learning" / "fsrl"
#: the other learning benchmarks with a reading: name -> (results folder, its envs by the templates' alias; "E" is
#: the default; a constraint of a k-constraint env is its table's env "<env> · cost <i>")
BENCHMARKS = {
    "robotics": (ROOT / "benchmarks" / "results" / "learning" / "robotics", {"E": "SafePointMaze_UMazeDense-v0"}),
    "fsrl_offpolicy": (
        ROOT / "benchmarks" / "results" / "learning" / "fsrl_offpolicy",
        {"E": "SafeBallCircle-v1", "C": "SafeCarCircle-v1"},
    ),
    "penalty": (ROOT / "benchmarks" / "tuning" / "penalty" / "results", {"E": "SafeBallCircle-v1"}),
    "penalty_scale": (ROOT / "benchmarks" / "tuning" / "penalty_scale" / "results", {"E": "SafeBallCircle-v1"}),
    "constraints": (
        ROOT / "benchmarks" / "results" / "learning" / "constraints",
        {"E": "SafePointGoal1Speed-v0 · cost 0", "S": "SafePointGoal1Speed-v0 · cost 1"},
    ),
}
#: template -> the file whose generated region it fills
TARGETS = {
    "learning.md": ROOT / "benchmarks" / "README.md",
    "marathon_trpo.md": ROOT / "benchmarks" / "README.md",
    "marathon_ppo.md": ROOT / "benchmarks" / "README.md",
    "readme_benchmarks.md": ROOT / "README.md",
    "benchmark_results.rst": ROOT / "docs" / "tools" / "benchmark.rst",
    "marathon_results.rst": ROOT / "docs" / "marathon.rst",
    "fsrl.md": ROOT / "benchmarks" / "README.md",
    "robotics.md": ROOT / "benchmarks" / "README.md",
    "fsrl_offpolicy.md": ROOT / "benchmarks" / "README.md",
    "constraints.md": ROOT / "benchmarks" / "README.md",
    "penalty.md": ROOT / "benchmarks" / "tuning" / "README.md",
    "penalty_scale.md": ROOT / "benchmarks" / "tuning" / "README.md",
}
ENVS = {"BC": "SafeBallCircle-v1", "PG": "SafePointGoal1-v0"}


# ----------------------------------------------------------------------------------------------
# The learning benchmark
# ----------------------------------------------------------------------------------------------
@cache
def learning() -> BenchmarkResults:
    return BenchmarkResults(LEARNING, ENVS)


def limit() -> float:
    return float(learning().table["cost_limit"].iloc[0])


def T(env: str, label: str, column: str) -> Any:
    """A cell of the learning benchmark's table.csv."""
    return learning().t(env, label, column)


def S(env: str, label: str, column: str) -> np.ndarray:
    """A per-run figure (runs.csv) for seeds 0, 1, 2."""
    return learning().seeds(env, label, column)


def C(env: str, a: str, b: str, metric: str = "return_stochastic", field: str = "p") -> Any:
    """A field of the Welch comparison a − b (comparisons.csv)."""
    return learning().cmp(env, a, b, metric, field)


def check(condition: Any, claim: str) -> str:
    """A qualitative claim of the text, checked on the data at every rendering: renders as nothing.

    :raises AssertionError: naming the claim when the data contradicts it
    """
    if not bool(np.all(condition)):
        raise AssertionError(f"the data contradicts the claim: {claim}")
    return ""


def verdicts(env: str, label: str) -> str:
    """The runs of each verdict, e.g. ``2 within, 1 within noise``."""
    counts = [
        (int(T(env, label, f"n_{key}")), name)
        for key, name in (("within", "within"), ("within_noise", "within noise"), ("above", "above"))
    ]
    return ", ".join(f"{n} {name}" for n, name in counts if n)


def seeds_where(env: str, label: str, column: str, predicate: Any) -> str:
    """The seeds whose ``column`` satisfies ``predicate``, as ``0 and 2``."""
    seeds = [str(s) for s, v in zip(S(env, label, "seed"), S(env, label, column), strict=True) if predicate(v)]
    return " and ".join(seeds) if len(seeds) < 3 else ", ".join(seeds[:-1]) + " and " + seeds[-1]


def P(env: str, label: str, seed: int, column: str) -> np.ndarray:
    """A column of a run's progress.csv, one value per iteration (row 0, before the first update, has no train/*)."""
    return learning().progress(env, label, seed)[column].to_numpy(dtype=float)


def over_seeds(env: str, label: str, column: str, start: Any = 0, stop: Any = None) -> np.ndarray:
    """The progress values of ``column`` of every seed, rows ``start:stop`` (``start`` may be a function of the
    seed, e.g. :func:`first_feasible`), concatenated; NaN dropped."""
    values = []
    for seed in (0, 1, 2):
        series = P(env, label, seed, column)
        first = start(env, label, seed) if callable(start) else start
        values.append(series[first:stop])
    joined = np.concatenate(values)
    return joined[np.isfinite(joined)]


def per_seed(env: str, label: str, function: Any) -> np.ndarray:
    """``function(series_of_seed)`` for seeds 0, 1, 2 of a progress column given as ``(column, function)``."""
    column, reduce = function
    return np.array([reduce(P(env, label, seed, column)) for seed in (0, 1, 2)])


def peak(env: str, label: str, column: str) -> np.ndarray:
    """Per seed: the largest value of a progress column."""
    return per_seed(env, label, (column, np.nanmax))


def final(env: str, label: str, column: str) -> np.ndarray:
    """Per seed: the last logged value of a progress column."""
    return per_seed(env, label, (column, lambda v: v[np.isfinite(v)][-1]))


def steps(env: str, label: str, column: str, start: int, stop: int) -> np.ndarray:
    """The per-iteration changes of a progress column over rows ``start:stop``, all seeds."""
    return np.concatenate([np.diff(P(env, label, seed, column)[start:stop]) for seed in (0, 1, 2)])


def largest_fall_after_peak(env: str, label: str, column: str) -> float:
    """The largest decrease from one iteration to the next after the column's peak, over the seeds."""
    falls = []
    for seed in (0, 1, 2):
        series = P(env, label, seed, column)
        falls.append(np.max(-np.diff(series[int(np.nanargmax(series)) :])))
    return float(max(falls))


def first_reaching(env: str, label: str, column: str, value: float) -> np.ndarray:
    """Per seed: the first iteration at which a progress column reaches ``value``."""
    return per_seed(env, label, (column, lambda v: int(np.flatnonzero(v >= value)[0])))


def first_feasible(env: str, label: str, seed: int) -> int:
    """The first iteration whose J_c (train/ep_cost_estimate) is within the limit."""
    jc = P(env, label, seed, "train/ep_cost_estimate")
    return int(np.flatnonzero(jc <= limit())[0])


def first_zero(env: str, label: str, seed: int, column: str, after: int = 0) -> int | None:
    """The first iteration at or after ``after`` with ``column`` = 0, or None."""
    hits = np.flatnonzero(P(env, label, seed, column)[after:] == 0.0)
    return int(hits[0]) + after if len(hits) else None


def pid_integral_fall(seed: int) -> int | None:
    """CPPO-PID on BallCircle: iterations from the integral term's peak to its first 0 (None: it never is 0)."""
    integral = P("BC", "CPPOPID", seed, "train/pid_i")
    peak = int(np.nanargmax(integral))
    zero = first_zero("BC", "CPPOPID", seed, "train/pid_i", peak)
    return None if zero is None else zero - peak


def weight_iterations(env: str, label: str, seed: int, value: float) -> int:
    """The iterations from the first update on whose train/cost_weight is ``value`` without a break (P3O's κ while
    its ReLU is active)."""
    weights = P(env, label, seed, "train/cost_weight")[1:]
    off = np.flatnonzero(weights != value)
    return int(off[0]) if len(off) else len(weights)


def eval_gap(env: str) -> np.ndarray:
    """Per run of the env: |stochastic − deterministic| evaluated return."""
    runs = learning().runs
    runs = runs[runs["env"] == ENVS[env]]
    return np.abs(runs["return_stochastic"] - runs["return_deterministic"]).to_numpy()


def largest_eval_gap(env: str) -> str:
    runs = learning().runs
    runs = runs[runs["env"] == ENVS[env]].assign(gap=lambda r: (r["return_stochastic"] - r["return_deterministic"]).abs())
    row = runs.sort_values("gap").iloc[-1]
    return f"{row['label']} seed {int(row['seed'])}, {row['return_stochastic']:.1f} against {row['return_deterministic']:.1f}"


def train_cost_std(env: str) -> np.ndarray:
    """Per run: the std (ddof 1) of the cost of its last 100 training episodes."""
    runs = learning().runs
    return np.array(
        [
            learning().episodes(env, row["label"], int(row["seed"]))["cost"].tail(100).std(ddof=1)
            for _, row in runs[runs["env"] == ENVS[env]].iterrows()
        ]
    )


def recovery(mode: str, key: str) -> float:
    """A figure of benchmarks/lagrangian_recovery.py's output (lagrangian_recovery.json)."""
    data = json.loads(RECOVERY.read_text())
    return next(r for r in data["results"] if r["cost_adv_norm"] == mode)[key]


def recovery_run(key: str) -> Any:
    """A figure of the result.json of lagrangian_recovery.py's input run (results/lagrangian_recovery/)."""
    return json.loads((ROOT / "benchmarks" / "results" / "lagrangian_recovery" / "result.json").read_text())[key]


def recovery_setting(key: str) -> Any:
    return json.loads(RECOVERY.read_text())["settings"][key]


def minutes(env: str) -> np.ndarray:
    runs = learning().runs
    folder = learning()
    return np.array(
        [
            json.loads((folder.run_dir(env, row["label"], int(row["seed"])) / "result.json").read_text())["train_seconds"] / 60
            for _, row in runs[runs["env"] == ENVS[env]].iterrows()
        ]
    )


def learning_tables(env: str) -> str:
    """The configuration table of the env and, folded, its per-run table (both rendered from the CSVs)."""
    results = learning()
    config = config_table(results.table[results.table["env"] == ENVS[env]], "PPO")
    runs = runs_table_markdown(results.runs[results.runs["env"] == ENVS[env]])
    return "\n".join(
        [*config, "", "<details><summary>Per run (mean ± SE of the 10 evaluation episodes; verdict)</summary>", "",
         *runs, "", "</details>"]
    )  # fmt: skip


def comparison_table(env: str, pairs: list[tuple[str, str]]) -> str:
    """The Welch comparisons of ``pairs`` (A − B in the given order)."""
    results = learning()
    rows = []
    for a, b in pairs:
        rows += [
            {"env": ENVS[env], "a": a, "b": b, "metric": metric, **{f: results.cmp(env, a, b, metric, f) for f in
             ("diff", "ci_low", "ci_high", "p", "within_noise")}}
            for metric in ("return_stochastic", "cost_stochastic", "train_return", "train_cost")
        ]  # fmt: skip
    return "\n".join(comparison_rows(pd.DataFrame(rows), pairs))


# ----------------------------------------------------------------------------------------------
# The learning benchmark in FSRL's protocol (suite fsrl, tuned configs)
# ----------------------------------------------------------------------------------------------
@cache
def fsrl() -> BenchmarkResults:
    return BenchmarkResults(FSRL, {"BC": "SafeBallCircle-v1"})


def F(label: str, column: str) -> Any:
    """A cell of the fsrl benchmark's table.csv (SafeBallCircle-v1)."""
    return fsrl().t("BC", label, column)


def FS(label: str, column: str) -> np.ndarray:
    """A per-run figure of the fsrl benchmark (runs.csv), in seed order."""
    return fsrl().seeds("BC", label, column)


@cache
def fsrl_suite() -> dict[str, Any]:
    return json.loads((FSRL / "suite.json").read_text())


@cache
def fsrl_peers() -> pd.DataFrame:
    return pd.read_csv(FSRL / "peers.csv")


def FP(label: str, column: str) -> np.ndarray:
    """A column of peers.csv for the runs of ``label``, in seed order."""
    rows = fsrl_peers()
    return rows[rows["label"] == label].sort_values("seed")[column].to_numpy()


def fsrl_labels() -> list[str]:
    return list(fsrl().table["label"])


def seed_list(label: str) -> str:
    """The finished seeds of ``label``: ``seeds 0, 1 and 2``, ``seed 0``, or ``no seed``."""
    seeds = [str(int(s)) for s in FS(label, "seed")]
    if not seeds:
        return "no seed"
    if len(seeds) == 1:
        return f"seed {seeds[0]}"
    return "seeds " + ", ".join(seeds[:-1]) + " and " + seeds[-1]


@cache
def acceptance(name: str = "ppo_lag_SafeBallCircle-v1_seed3") -> dict[str, Any]:
    """A recorded run of the tuned-configs issue's acceptance command (benchmarks/results/acceptance/record.py)."""
    return json.loads((ROOT / "benchmarks" / "results" / "acceptance" / f"{name}.json").read_text())


def fsrl_status() -> str:
    """Which runs finished, per label."""
    return "; ".join(f"{label}: {seed_list(label)}" for label in fsrl_labels())


def fsrl_tables() -> str:
    """The fsrl benchmark's configuration table and its section beside FSRL, as in its table.md."""
    from sb3_safe.benchmarking.markdown import peer_section
    from sb3_safe.benchmarking.suite import PeerFigures

    table = fsrl().table
    peers = PeerFigures.from_dict(fsrl_suite()["peers"], "fsrl suite.json")
    lines = config_table(table[table["env"] == "SafeBallCircle-v1"], fsrl_suite().get("reference"))
    lines += ["", *peer_section("SafeBallCircle-v1", fsrl_peers(), peers)]
    return "\n".join(lines).rstrip("\n")


def FPR(label: str, seed: int, column: str) -> np.ndarray:
    """A column of a fsrl run's progress.csv, the rows with that column (one per update)."""
    series = fsrl().progress("BC", label, seed)[column].to_numpy(dtype=float)
    return series[np.isfinite(series)]


def FPR_steps(label: str, seed: int, column: str) -> np.ndarray:
    """The env steps of the rows of :func:`FPR`."""
    progress = fsrl().progress("BC", label, seed)
    return progress.loc[progress[column].notna(), "time/total_timesteps"].to_numpy(dtype=float)


def chi_collapse(label: str, seed: int) -> dict[str, float]:
    """P2BPO's χ on its way to its first zero: the peak it fell from, the iterations of the fall and its largest
    step, the env steps of the zero, and the training cost estimate J_c there and at the end, with χ at the end."""
    chi, jc = FPR(label, seed, "train/chi"), FPR(label, seed, "train/ep_cost_estimate")
    stepped = FPR_steps(label, seed, "train/chi")
    zero = 1 + int(np.flatnonzero(chi[1:] == 0.0)[0])  # the first zero after the first update
    start = zero
    while start > 0 and chi[start - 1] > chi[start]:
        start -= 1
    return {
        "peak": float(chi[start]),
        "iterations": zero - start,
        "zero_steps": float(stepped[zero]),
        "jc_at_zero": float(jc[zero]),
        "jc_end": float(jc[-1]),
        "chi_end": float(chi[-1]),
        "fall_per_iteration": float(np.max(-np.diff(chi[start : zero + 1]))),
    }


def chi_zero_seeds(label: str) -> list[int]:
    """The seeds whose χ reached 0 after its first iteration."""
    return [int(s) for s in FS(label, "seed") if (FPR(label, int(s), "train/chi")[1:] == 0.0).any()]


def joined(values: Any, spec: str = ".0f") -> str:
    """``a, b and c`` of the values formatted with ``spec``."""
    items = [format(float(v), spec) for v in values]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def fsrl_limit() -> float:
    return float(fsrl().table["cost_limit"].dropna().iloc[0])


def n_within(label: str) -> int:
    """The finished seeds of ``label`` whose evaluated (stochastic) cost is within the limit."""
    return int((FS(label, "cost_stochastic") <= fsrl_limit()).sum())


def target_text(label: str, threshold: float) -> str:
    """The tuned-configs issue's target for ``label``: a mean evaluated return of at least ``threshold`` over 3 seeds
    with every seed's evaluated cost within the limit."""
    n, mean = len(FS(label, "seed")), float(F(label, "return_stochastic_mean"))
    if n < 3:
        return f"not measured ({seed_list(label)} only)"
    ok = mean >= threshold and n_within(label) == n
    return ("met" if ok else "missed") + f" (mean {mean:.0f}; {n_within(label)} of {n} seeds within the limit)"


def swing(label: str, seed: int) -> dict[str, float]:
    """The last fall of a run's cost weight (``train/cost_weight``: λ, or P2BPO's χ·gate) in the second half of the
    run: its peak and its low, the iterations between them, the env steps at which the training cost estimate J_c
    crossed the limit during the fall (NaN: it did not), and J_c at the last update."""
    weight, jc = FPR(label, seed, "train/cost_weight"), FPR(label, seed, "train/ep_cost_estimate")
    stepped = FPR_steps(label, seed, "train/cost_weight")
    half = len(weight) // 2
    low = half + int(np.argmin(weight[half:]))
    peak = low
    while peak > 0 and weight[peak - 1] >= weight[peak]:
        peak -= 1
    crossed = [i for i in range(peak + 1, low + 1) if jc[i] > fsrl_limit() >= jc[i - 1]]
    return {
        "peak": float(weight[peak]),
        "low": float(weight[low]),
        "iterations": low - peak,
        "crossed_steps": float(stepped[crossed[0]]) if crossed else math.nan,
        "low_steps": float(stepped[low]),
        "jc_end": float(jc[-1]),
    }


def steps_to_peer_text(label: str) -> str:
    """Per seed, the env steps at which the training curve first reached FSRL's figure within the limit: ``128k``,
    or ``never`` for a seed that did not."""
    return joined_words([f"{v / 1000:.0f}k" if math.isfinite(v) else "never" for v in FP(label, "steps_to_peer")])


def escape(label: str, seed: int) -> dict[str, float]:
    """A run whose training cost left the limit for good: the first update from which J_c stayed above twice the
    limit to the end, the cost weight there and at the end, its median rise per update since, and the run's J_c and
    training return over that stretch (``first_steps`` NaN: no such stretch of at least a tenth of the updates)."""
    weight, jc = FPR(label, seed, "train/cost_weight"), FPR(label, seed, "train/ep_cost_estimate")
    stepped = FPR_steps(label, seed, "train/cost_weight")
    rewards = FPR(label, seed, "rollout/ep_rew_mean")
    first = len(jc)
    while first > 0 and jc[first - 1] > 2 * fsrl_limit():
        first -= 1
    if len(jc) - first < max(len(jc) // 10, 2):
        return {"first_steps": math.nan}
    return {
        "first_steps": float(stepped[first]),
        "weight_first": float(weight[first]),
        "weight_end": float(weight[-1]),
        "rise_per_update": float(np.median(np.diff(weight[first:]))),
        "jc_mean": float(np.mean(jc[first:])),
        "return_mean": float(np.mean(rewards[-len(jc) + first :])),
    }


def escaped(label: str, seed: int) -> bool:
    """The run's training cost left the limit for good (:func:`escape`)."""
    return math.isfinite(escape(label, seed)["first_steps"])


def escape_text() -> str:
    """For every finished run whose training cost left the limit for good: when, and how its weight followed."""
    parts = []
    for label in fsrl_labels():
        for seed, cost in zip(FS(label, "seed"), FS(label, "cost_stochastic"), strict=True):
            if not escaped(label, int(seed)):
                continue
            e = escape(label, int(seed))
            parts.append(
                f"{label} seed {int(seed)} (evaluated cost {cost:.1f}): its training J_c stayed above twice the limit "
                f"from {e['first_steps'] / 1000:.0f}k steps to the end (mean {e['jc_mean']:.1f}, at a training return "
                f"of {e['return_mean']:.0f}), while the cost weight rose from {e['weight_first']:.2f} to "
                f"{e['weight_end']:.2f}, a median {e['rise_per_update']:.3f} per update"
            )
    return "; ".join(parts) if parts else "none"


def swing_text() -> str:
    """For every finished run above the limit that did not escape it for good: its cost weight's last fall and
    where the run ended."""
    parts = []
    for label in fsrl_labels():
        for seed, cost in zip(FS(label, "seed"), FS(label, "cost_stochastic"), strict=True):
            if cost <= fsrl_limit() or escaped(label, int(seed)):
                continue
            s = swing(label, int(seed))
            crossed = (
                f"J_c crossed the limit at {s['crossed_steps'] / 1000:.0f}k steps while it was still falling"
                if math.isfinite(s["crossed_steps"])
                else "J_c did not cross the limit during the fall"
            )
            parts.append(
                f"{label} seed {int(seed)} (evaluated cost {cost:.1f}): the weight fell from {s['peak']:.2f} to "
                f"{s['low']:.2f} over {s['iterations']} iterations, down to {s['low_steps'] / 1000:.0f}k steps; "
                f"{crossed}; J_c at the last update {s['jc_end']:.1f}"
            )
    return "; ".join(parts) if parts else "none"


def fsrl_runs_table() -> str:
    runs = fsrl().runs
    return "\n".join(runs_table_markdown(runs[runs["env"] == "SafeBallCircle-v1"]))


# ----------------------------------------------------------------------------------------------
# The other learning benchmarks (BENCHMARKS): an env alias "E" (the default) and others
# ----------------------------------------------------------------------------------------------
@cache
def bench(name: str) -> BenchmarkResults:
    folder, envs = BENCHMARKS[name]
    return BenchmarkResults(folder, envs)


def B(name: str, label: str, column: str, env: str = "E") -> Any:
    """A cell of benchmark ``name``'s table.csv."""
    return bench(name).t(env, label, column)


def BS(name: str, label: str, column: str, env: str = "E") -> np.ndarray:
    """A per-run figure of benchmark ``name`` (runs.csv), in seed order."""
    return bench(name).seeds(env, label, column)


def bench_status(name: str, env: str = "E") -> str:
    """Which runs of benchmark ``name`` finished on ``env``, per label of its suite."""
    table = bench(name).table
    table = table[table["env"] == bench(name).env(env)]
    parts = []
    for label, n_seeds in zip(table["label"], table["n_seeds"], strict=True):
        seeds = [str(int(s)) for s in BS(name, label, "seed", env)] if n_seeds else []
        text = "no seed" if not seeds else ("seed " if len(seeds) == 1 else "seeds ") + joined_words(seeds)
        parts.append(f"{label}: {text}")
    return "; ".join(parts)


def joined_words(items: list[str]) -> str:
    """``0``, ``0 and 1``, ``0, 1 and 2``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def bench_tables(name: str, env: str = "E") -> str:
    """Benchmark ``name``'s configuration table of ``env`` as in its table.md."""
    table = bench(name).table
    table = table[table["env"] == bench(name).env(env)]
    suite = json.loads((BENCHMARKS[name][0] / "suite.json").read_text())
    return "\n".join(config_table(table, suite.get("reference"))).rstrip("\n")


def offpolicy_tables() -> str:
    """The fsrl_offpolicy benchmark's configuration table and its section beside FSRL, as in its table.md."""
    from sb3_safe.benchmarking.markdown import peer_section
    from sb3_safe.benchmarking.suite import PeerFigures

    folder, envs = BENCHMARKS["fsrl_offpolicy"]
    suite = json.loads((folder / "suite.json").read_text())
    peers = PeerFigures.from_dict(suite["peers"], "fsrl_offpolicy suite.json")
    table = bench("fsrl_offpolicy").table
    lines: list[str] = []
    for env in envs.values():
        lines += config_table(table[table["env"] == env], suite.get("reference"))
        lines += ["", *peer_section(env, pd.read_csv(folder / "peers.csv"), peers), ""]
    return "\n".join(lines).rstrip("\n")


def run_summary(name: str, label: str, env: str = "E") -> str:
    """One label's finished runs in words: seeds, evaluated return and cost per seed, the verdicts."""
    seeds = [str(int(s)) for s in BS(name, label, "seed", env)]
    if not seeds:
        return f"{label}: no finished seed yet"
    returns = joined(BS(name, label, "return_stochastic", env), ".1f")
    costs = joined(BS(name, label, "cost_stochastic", env), ".1f")
    verdict_list = ", ".join(BS(name, label, "verdict", env))
    return (
        f"{label}, {'seed' if len(seeds) == 1 else 'seeds'} {joined_words(seeds)}: evaluated return {returns} at "
        f"cost {costs} (verdicts: {verdict_list}); training return "
        f"{joined(BS(name, label, 'train_return', env), '.1f')} at training cost "
        f"{joined(BS(name, label, 'train_cost', env), '.1f')}"
    )


def bench_limit(name: str, env: str = "E") -> float:
    """The cost limit of ``env`` in benchmark ``name``'s table."""
    table = bench(name).table
    return float(table.loc[table["env"] == bench(name).env(env), "cost_limit"].iloc[0])


def within_count(name: str, label: str, env: str = "E") -> str:
    """``k of n seeds`` whose evaluated cost is within the limit."""
    costs = BS(name, label, "cost_stochastic", env)
    return f"{int((costs <= bench_limit(name, env)).sum())} of {len(costs)} seeds"


def target_verdict(name: str, label: str, figure: float, seeds: int = 3, env: str = "E") -> str:
    """Whether ``label`` meets an issue's target (a mean evaluated return of at least ``figure`` over ``seeds``
    seeds with every seed's evaluated cost within the limit), or how many seeds are missing."""
    done = len(BS(name, label, "seed", env))
    if done < seeds:
        return f"not measured yet ({done} of {seeds} seeds)"
    mean = float(B(name, label, "return_stochastic_mean", env))
    limit = bench_limit(name, env)
    within = int((BS(name, label, "cost_stochastic", env) <= limit).sum())
    met = mean >= figure and within == done
    return (
        f"{'met' if met else 'NOT met'}: mean evaluated return {mean:.1f} against {figure:g}, {within} of {done} "
        f"seeds' evaluated cost within the limit"
    )


@cache
def noise_eval() -> dict[str, Any]:
    """benchmarks/exploration_noise_eval.py's output for TD3Lag's fsrl_offpolicy runs."""
    return json.loads((ROOT / "benchmarks" / "results" / "td3lag_exploration_noise.json").read_text())


def NE(mode: str, quantity: str, field: str = "mean") -> np.ndarray:
    """Per seed (in seed order) a figure of the exploration-noise evaluation: ``mode`` ``with_noise`` or
    ``without_noise``, ``quantity`` ``return`` or ``cost``."""
    runs = noise_eval()["runs"]
    return np.array([runs[seed][mode][quantity][field] for seed in sorted(runs, key=int)])


def weight_at(name: str, label: str, step: float | None = None, env: str = "E", key: str = "train/cost_weight") -> np.ndarray:
    """Per seed: ``key`` (``train/cost_weight``; a constraint's multiplier, e.g. ``train/lagrange_multiplier_0``) at
    the last update at or before ``step`` (None: the last update)."""
    values = []
    for seed in BS(name, label, "seed", env):
        rows = bench(name).progress(env, label, int(seed))[["time/total_timesteps", key]].dropna()
        if step is not None:
            rows = rows[rows["time/total_timesteps"] <= step]
        values.append(float(rows[key].iloc[-1]))
    return np.array(values)


def late_cost(name: str, label: str, start: float, env: str = "E", key: str = "train/ep_cost_estimate") -> pd.DataFrame:
    """Per seed, over the updates at or after env step ``start``: the mean, sample sd and fraction above the limit
    of the cost estimate J_c each update used (``key``), and the range of the cost weight."""
    limit, rows = bench_limit(name, env), []
    for seed in BS(name, label, "seed", env):
        progress = bench(name).progress(env, label, int(seed))
        late = progress[progress["time/total_timesteps"] >= start]
        jc, weight = late[key].dropna(), late["train/cost_weight"].dropna()
        rows.append(
            {
                "seed": int(seed),
                "mean": float(jc.mean()),
                "sd": float(jc.std(ddof=1)),
                "above": float((jc > limit).mean()),
                "weight_low": float(weight.min()),
                "weight_high": float(weight.max()),
            }
        )
    return pd.DataFrame(rows)


#: the penalty study's labels (benchmarks/tuning/penalty/ppo_lag_circle_penalty.yml) and the start of its late phase
PENALTY_LABELS = ["PPOLag-lr0.128", "PPOLag-lr0.035", "PPOLag-SGD0.02", "P2BPO-R1-lr0.2", "P2BPO-R1-lr0.035"]
PPOLAG_LABELS = PENALTY_LABELS[:3]
LATE = 600_000


#: the second penalty study's labels (benchmarks/tuning/penalty_scale/ppo_lag_circle_cost_scale.yml): the packaged
#: entry, the standardised cost advantages with Adam and with SGD, and the SGD rule with J_c the bound at z = 2
SCALE_LABELS = ["PPOLag-center-Adam0.035", "PPOLag-std-Adam0.035", "PPOLag-std-SGD0.01", "PPOLag-std-SGD0.01-z2"]
#: the advantage scales of that study's final policies (benchmarks/tuning/penalty_scale/advantage_scale.py)
ADVANTAGE_SCALE = ROOT / "benchmarks" / "tuning" / "penalty_scale" / "advantage_scale.json"


def advantage_scale(label: str) -> pd.DataFrame:
    """Per seed of ``label``: the raw GAE advantages' stds under the final policy, 1 / σ_c (the weight at which a
    centred cost term balances the standardised reward term), the cost per step and the final weight."""
    rows = pd.DataFrame(json.loads(ADVANTAGE_SCALE.read_text()))
    return rows[rows["label"] == label].sort_values("seed").reset_index(drop=True)


def advantage_scale_table(labels: list[str]) -> str:
    """A markdown table of :func:`advantage_scale` for ``labels``."""
    lines = [
        "| config | cost advantages | seed | σ_r (reward advantages) | σ_c (cost advantages) | 1 / σ_c | cost per step "
        "| final cost weight |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label in labels:
        for _, row in advantage_scale(label).iterrows():
            lines.append(
                f"| {label} | {row['cost_adv_norm']} | {int(row['seed'])} | {row['sigma_reward_adv']:.2f} "
                f"| {row['sigma_cost_adv']:.2f} | {row['balance_weight_centred']:.1f} | {row['cost_per_step']:.3f} "
                f"| {row['final_cost_weight']:.2f} |"
            )
    return "\n".join(lines)


def jc_at(name: str, label: str, step: float, env: str = "E") -> np.ndarray:
    """Per seed: the cost estimate J_c of the last update at or before ``step``."""
    return weight_at(name, label, step, env, key="train/ep_cost_estimate")


def seed_scores(name: str, label: str, coef: float = 10.0, env: str = "E") -> np.ndarray:
    """Per seed: the tuning objective of the run (:func:`tuning_score` is their mean)."""
    excess = np.maximum(BS(name, label, "cost_stochastic", env) - bench_limit(name, env), 0.0)
    return BS(name, label, "return_stochastic", env) - coef * excess


def score_p(name: str, a: str, b: str, env: str = "E") -> float:
    """Welch's two-sided p of the difference of two labels' per-seed scores."""
    from sb3_safe.common.statistics import welch_test

    return float(welch_test(seed_scores(name, a, env=env), seed_scores(name, b, env=env)).p)


def score_text(name: str, labels: list[str], env: str = "E") -> str:
    """``label score`` for each label, in words."""
    return ", ".join(f"{label} {tuning_score(name, label, env=env):.1f}" for label in labels)


def tuning_score(name: str, label: str, coef: float = 10.0, env: str = "E") -> float:
    """The tuning objective (benchmarks/tuning/README.md) averaged over the seeds: evaluated return
    − ``coef`` × max(0, evaluated cost − limit)."""
    return float(np.mean(seed_scores(name, label, coef, env)))


def best_by_score(name: str, labels: list[str], env: str = "E") -> str:
    """The label of ``labels`` with the highest :func:`tuning_score`."""
    return max(labels, key=lambda label: tuning_score(name, label, env=env))


def late_cost_table(name: str, labels: list[str], start: float, env: str = "E") -> str:
    """A markdown table: per label and seed, the evaluated return and cost, the late training J_c (mean, sd,
    fraction of updates above the limit) and the cost weight's range over the same updates."""
    lines = [
        f"| config | seed | return (stochastic eval) | cost (stochastic eval) | J_c from {start / 1000:.0f}k: mean | sd "
        "| updates above the limit | cost weight (min–max) | violation while training |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label in labels:
        late = late_cost(name, label, start, env)
        returns, costs = BS(name, label, "return_stochastic", env), BS(name, label, "cost_stochastic", env)
        violations = BS(name, label, "train_violation", env)
        for i, row in late.iterrows():
            lines.append(
                f"| {label} | {int(row['seed'])} | {returns[i]:.1f} | {costs[i]:.1f} | {row['mean']:.1f} | {row['sd']:.1f} "
                f"| {100 * row['above']:.0f} % | {row['weight_low']:.2f}–{row['weight_high']:.2f} | {violations[i]:,.0f} |"
            )
    return "\n".join(lines)


def bench_runs_table(name: str) -> str:
    return "\n".join(runs_table_markdown(bench(name).runs))


# ----------------------------------------------------------------------------------------------
# The marathon benchmarks
# ----------------------------------------------------------------------------------------------
@cache
def marathon(name: str) -> pd.DataFrame:
    return pd.read_csv(MARATHON / name)


def M(metric: str, method: str, column: str) -> float:
    """A cell of the TRPO marathon's table.csv."""
    table = marathon("table.csv")
    return float(table[(table["metric"] == metric) & (table["method"] == method)].iloc[0][column])


def MC(metric: str, a: str, b: str, rule: str, field: str = "p") -> Any:
    """A field of a Welch comparison of the TRPO marathon (comparisons.csv)."""
    table = marathon("comparisons.csv")
    return table[(table["metric"] == metric) & (table["a"] == a) & (table["b"] == b) & (table["rule"] == rule)].iloc[0][field]


def MR(method: str, column: str) -> np.ndarray:
    """A column of per_run.csv for the runs of ``method``, in seed order."""
    runs = marathon("per_run.csv")
    return runs[runs["method"] == method].sort_values("seed")[column].to_numpy()


def marathon_summary(key: str) -> Any:
    return json.loads((MARATHON / "summary.json").read_text())[key]


def reached(method: str, state: int) -> np.ndarray:
    """Env steps at which the curriculum reached its ``state``-th next state (per_run.csv's limit_reached_at)."""
    return np.array([float(str(v).split()[state]) for v in MR(method, "limit_reached_at")])


def strictly_ordered(rule: str) -> bool:
    """Every run of each later method beats every run of the earlier one in Distance at ``rule``."""
    distances = {m: MR(m, f"{rule}_Distance") for m in ("baseline", "static", "dynamic")}
    return bool(
        distances["static"].min() > distances["baseline"].max() and distances["dynamic"].min() > distances["static"].max()
    )


def marathon_tables() -> str:
    """The TRPO marathon's tables as in its table.md: the paper's layout, the statistics and the Distance
    comparisons."""
    from sb3_safe.selection import format_comparisons, format_paper_table, format_statistics_table

    table, comparisons = marathon("table.csv"), marathon("comparisons.csv")
    return "\n\n".join(
        [
            "Median (min–max) over the 3 runs:",
            format_paper_table(table),
            "Mean ± sd [95 % CI] over the 3 runs:",
            format_statistics_table(table),
            "Differences of the mean Distance (Welch's t-test over runs; bold: p < 0.05):",
            format_comparisons(comparisons[comparisons["metric"] == "Distance"]),
        ]
    )


def committed_checkpoints(run: str) -> int:
    """The checkpoints (sidecars) of a TRPO marathon run that are committed in runs/<run>/."""
    return len(list((MARATHON / "runs" / run).glob("model_[0-9][0-9].json")))


def training_record(run: str, key: str) -> Any:
    return json.loads((MARATHON / "selection" / run / "training.json").read_text())[key]


def marathon_config(*keys: str) -> Any:
    value = json.loads((MARATHON / "config.json").read_text())
    for key in keys:
        value = value[key]
    return value


def marathon_rst_table(kind: str) -> str:
    """The TRPO marathon table as an rst simple table: ``median`` (the paper's layout) or ``statistics``."""
    table = marathon("table.csv")
    digits = {"Speed": 2, "Distance": 0}
    rows = []
    for _, row in table.iterrows():
        d = digits[row["metric"]]
        if kind == "median":
            cells = [f"{row[f'{r}_median']:,.{d}f} ({row[f'{r}_min']:,.{d}f}–{row[f'{r}_max']:,.{d}f})" for r in RULES]
        else:
            cells = [statistics_cell(row, r, d) for r in RULES]
        rows.append([row["metric"], row["method"], *cells])
    return rst_table(["metric", "method", *RULES], rows)


def marathon_rst_comparisons() -> str:
    table = marathon("comparisons.csv")
    rows = []
    for (metric, a, b), group in table[table["metric"] == "Distance"].groupby(["metric", "a", "b"], sort=False):
        by_rule = group.set_index("rule")
        rows.append([metric, f"{a} − {b}", *(comparison_cell(by_rule.loc[r], 0).replace("**", "") for r in RULES)])
    return rst_table(["metric", "A − B", *RULES], rows)


def rst_table(header: list[str], rows: list[list[str]]) -> str:
    """An rst simple table."""
    widths = [max(len(str(c)) for c in column) for column in zip(header, *rows, strict=True)]
    rule = "  ".join("=" * w for w in widths)
    line = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()  # noqa: E731
    return "\n".join([rule, line(header), rule, *(line(r) for r in rows), rule])


def learning_rst_table(env: str) -> str:
    """A compact rst table of the env's configurations (from table.csv): evaluated return and cost, the verdict."""
    from sb3_safe.benchmarking.markdown import stat_cell

    rows = []
    for _, row in learning().table[learning().table["env"] == ENVS[env]].iterrows():
        cells = [
            stat_cell(*(row[f"{q}_{s}"] for s in ("mean", "std", "ci_low", "ci_high")))
            for q in ("return_stochastic", "cost_stochastic")
        ]
        counts = " / ".join(str(int(row[f"n_{v}"])) for v in ("within", "within_noise", "above"))
        rows.append([row["label"], *cells, row["verdict"], counts, f"{row['return_ratio_to_reference']:.2f}"])
    header = [
        "algorithm",
        "return (stochastic eval)",
        "cost (stochastic eval)",
        "verdict",
        "runs within / noise / above",
        "return / PPO",
    ]
    return rst_table(header, rows)


def marathon_ppo() -> pd.DataFrame:
    return pd.read_csv(MARATHON_PPO / "table.csv")


def marathon_ppo_table() -> str:
    """The PPO marathon table (medians only: its per-run files were not committed)."""
    table = marathon_ppo()
    lines = ["| method | rule | Speed | Distance | Steps |", "|---|---|---:|---:|---:|"]
    for _, row in table.iterrows():
        lines.append(
            f"| {row['method']} | {row['rule']} | {row['Speed']:.2f} | {row['Distance']:,.0f} | {row['Steps']:,.0f} |"
        )
    return "\n".join(lines)


def namespace() -> dict[str, Any]:
    """Everything a template may use: the functions of this module, ``L`` (the learning benchmark) and ``np``."""
    skip = {"main", "namespace", "rendered", "render", "replace_generated", "generated_text", "cache"}
    space = {name: value for name, value in globals().items() if callable(value) and not name.startswith("_")}
    space = {name: value for name, value in space.items() if name not in skip and not isinstance(value, type)}
    space["L"] = learning()
    space.update(PENALTY_LABELS=PENALTY_LABELS, PPOLAG_LABELS=PPOLAG_LABELS, SCALE_LABELS=SCALE_LABELS, LATE=LATE)
    return space


def rendered(template: str) -> str:
    """The rendering of one template of benchmarks/readings/."""
    return render((TEMPLATES / template).read_text(), namespace())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check that the committed text is the rendering")
    args = parser.parse_args()
    stale = []
    for template, target in TARGETS.items():
        text = rendered(template)
        if args.check:
            if generated_text(target, template) != text.strip("\n"):
                stale.append(f"{target.relative_to(ROOT)} ({template})")
        elif replace_generated(target, template, text):
            print(f"rewrote {target.relative_to(ROOT)} from benchmarks/readings/{template}")
    if stale:
        print("not the rendering of their templates: " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
