"""The benchmark's results: per-run, per-configuration and comparison tables from the per-run files, as CSV and
Markdown, and curves.

Every number comes from a run's files (written by :func:`sb3_safe.sweep.run_one`): ``eval_episodes.csv`` (the
evaluation episodes of the final policy, stochastic and deterministic; runs made before it was stored have only
``result.json``'s mean and std of them), ``result.json`` (the last training window, the mean of the last 100
training episodes of ``episodes.csv``, the training violation ``Σ_episodes max(0, C_e − d)``, the env steps per
second). The statistics are :mod:`sb3_safe.common.statistics`': over the seeds that finished, the mean, the sample
std (ddof 1) and the 95 % Student-t interval of the mean; per run, the evaluation's mean with its standard error;
the feasibility verdicts (within / within noise / above the limit); and Welch's t-test for every pair of
configurations on an env.
"""

from __future__ import annotations

import math
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_safe.benchmarking.markdown import report_markdown
from sb3_safe.benchmarking.peers import peer_runs
from sb3_safe.common.statistics import VERDICTS, summarize, verdict, welch_test
from sb3_safe.plotting import plot_learning_curves
from sb3_safe.sweep.runner import ERROR_FILE, read_eval_episodes, read_result

#: numeric per-run fields aggregated over seeds (mean, sample std, 95 % t-interval)
PER_RUN_FIELDS = (
    "return_stochastic",
    "cost_stochastic",
    "train_return",
    "train_cost",
    "train_violation",
    "return_deterministic",
    "cost_deterministic",
    "steps_per_second",
)
SUMMARY_STATS = ("mean", "std", "ci_low", "ci_high")
#: per-run figures of goal envs only (``info["is_success"]``): their columns appear when a run has them
GOAL_FIELDS = ("success_stochastic", "success_deterministic")
TABLE_COLUMNS = [
    "env",
    "label",
    "algo",
    "n_seeds",
    "n_runs",
    "n_timesteps",
    "cost_limit",
    "eval_episodes_stored",
    *[f"{name}_{stat}" for name in PER_RUN_FIELDS for stat in SUMMARY_STATS],
    "cost_stochastic_se",
    "verdict",
    *[f"n_{v.replace(' ', '_')}" for v in VERDICTS],
    "feasible_fraction",
    "return_ratio_to_reference",
    "resumed_runs",
]
#: one row per finished run: the evaluation's means with their standard errors and the run's verdict
RUN_COLUMNS = [
    "env",
    "label",
    "algo",
    "seed",
    "n_timesteps",
    "cost_limit",
    "eval_episodes",
    "eval_episodes_stored",
    *[
        f"{quantity}_{mode}{suffix}"
        for mode in ("stochastic", "deterministic")
        for quantity in ("return", "cost")
        for suffix in ("", "_se")
    ],
    "verdict",
    "train_return",
    "train_cost",
    "train_violation",
    "train_episodes",
    "steps_per_second",
]
#: the per-run figures every pair of configurations is compared on (Welch's t-test over seeds)
COMPARED = ("return_stochastic", "cost_stochastic", "train_return", "train_cost", "train_violation")
COMPARISON_COLUMNS = ["env", "a", "b", "metric", "n_a", "n_b", "mean_a", "mean_b", "diff", "se", "df", "t", "p",
                      "ci_low", "ci_high", "within_noise"]  # fmt: skip


def collect_rows(specs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per run of the suite: its ``result.json`` with its evaluation statistics (:func:`run_statistics`,
    status ``done``), or ``failed`` / ``missing``. A run with k constraints is k rows, one per constraint, whose env
    is :func:`constraint_env` (``"<env> · cost <i>"``): every table, verdict and comparison is then per constraint."""
    rows = []
    for spec in specs:
        result = read_result(spec["run_dir"])
        if result is not None:
            for view, episodes in constraint_views(result, read_eval_episodes(spec["run_dir"])):
                rows.append({**view, **run_statistics(view, episodes), "label": spec["label"]})
            continue
        status = "failed" if (Path(spec["run_dir"]) / ERROR_FILE).is_file() else "missing"
        limit = spec.get("hyperparams", {}).get("cost_limit")
        envs = [constraint_env(spec["env"], i) for i in range(len(limit))] if isinstance(limit, list) else [spec["env"]]
        for env in envs:
            rows.append({"env": env, "label": spec["label"], "algo": spec["algo"], "seed": spec["seed"], "status": status})
    return rows


def constraint_env(env: str, index: int) -> str:
    """The table's name of constraint ``index`` of ``env`` (docs/algorithms/constraints.rst)."""
    return f"{env} · cost {index}"


def constraint_views(result: dict[str, Any], episodes: pd.DataFrame | None) -> list[tuple[dict[str, Any], Any]]:
    """A run's result and evaluation episodes as one-constraint runs: itself, or for k constraints one view per
    constraint (its ``constraints[i]`` figures, its episodes' ``cost_<i>`` as their cost, env
    :func:`constraint_env`)."""
    if "constraints" not in result:
        return [(result, episodes)]
    views = []
    base = {key: value for key, value in result.items() if key != "constraints"}
    for index, figures in enumerate(result["constraints"]):
        view = {**base, **figures, "env": constraint_env(result["env"], index), "constraint": index}
        view_episodes = None if episodes is None else episodes.assign(cost=episodes[f"cost_{index}"])
        views.append((view, view_episodes))
    return views


def run_statistics(result: dict[str, Any], episodes: pd.DataFrame | None = None) -> dict[str, Any]:
    """A finished run's evaluation figures with their standard errors, and its verdict.

    From its evaluation episodes (``eval_episodes.csv``) when the run stored them: their means and standard errors
    (sample std / sqrt(n)). For a run made before they were stored, from ``result.json``: its means, and the
    standard error from its std over the episodes, which is ``np.std`` (ddof 0), so ``se = std / sqrt(n − 1)``
    (the same sample std / sqrt(n)).
    """
    stats: dict[str, Any] = {"eval_episodes_stored": episodes is not None}
    for mode in ("stochastic", "deterministic"):
        for quantity in ("return", "cost"):
            key = f"{quantity}_{mode}"
            if episodes is not None:
                values = episodes.loc[episodes["mode"] == mode, quantity].astype(float)
                summary = summarize(values)
                complete = len(values) > 0 and bool(values.notna().all())
                stats[key] = summary.mean if complete else math.nan
                stats[f"{key}_se"] = summary.se if complete else math.nan
            else:
                n = int(result.get("eval_episodes", 10))
                std = float(result.get(f"{key}_std", math.nan))
                stats[key] = float(result.get(key, math.nan))
                stats[f"{key}_se"] = std / math.sqrt(n - 1) if n > 1 else math.nan
        key = f"success_{mode}"
        if episodes is not None and "success" in episodes:
            values = episodes.loc[episodes["mode"] == mode, "success"].astype(float)
            summary = summarize(values)
            stats[key], stats[f"{key}_se"] = summary.mean, summary.se
        elif key in result:
            stats[key], stats[f"{key}_se"] = float(result[key]), math.nan
    stats["eval_episodes"] = (
        int((episodes["mode"] == "stochastic").sum()) if episodes is not None else int(result.get("eval_episodes", 10))
    )
    stats["verdict"] = verdict(stats["cost_stochastic"], stats["cost_stochastic_se"], float(result["cost_limit"]))
    return stats


def _with_statistics(row: dict[str, Any]) -> dict[str, Any]:
    """A finished run's row with its :func:`run_statistics` (from its result alone when it has none yet)."""
    if row.get("status") != "done" or "verdict" in row:
        return row
    return {**row, **run_statistics(row)}


def runs_table(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The finished runs, one row each (``runs.csv``), in the order of ``rows``."""
    done = [_with_statistics(row) for row in rows if row.get("status") == "done"]
    columns = RUN_COLUMNS + [f"{name}{suffix}" for name in _goal_fields(done) for suffix in ("", "_se")]
    return pd.DataFrame([{k: row.get(k) for k in columns} for row in done], columns=columns)


def _goal_fields(rows: list[dict[str, Any]]) -> list[str]:
    """The :data:`GOAL_FIELDS` some finished run has (a goal env's success rate), in their order."""
    return [name for name in GOAL_FIELDS if any(_finite_number(row.get(name)) for row in rows)]


def _finite_number(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def benchmark_table(rows: list[dict[str, Any]], reference: str | None = None) -> pd.DataFrame:
    """Aggregate per-run rows into one row per (env, label), in the order they first appear.

    Per figure of :data:`PER_RUN_FIELDS` (and of :data:`GOAL_FIELDS` when a run has them): the mean, the sample std
    (ddof 1) and the 95 % Student-t interval over the finished seeds. ``verdict``: the mean evaluated cost against
    the limit with the standard error over seeds (``std / sqrt(n)``; :func:`~sb3_safe.common.statistics.verdict`);
    ``n_within``, ``n_within_noise``, ``n_above``: the runs of each verdict; ``feasible_fraction``: the fraction of
    seeds whose evaluated cost is within the limit; ``return_ratio_to_reference``: the mean stochastic return over
    the reference label's (same env), when both finished.
    """
    with_stats = [_with_statistics(row) for row in rows]
    runs = pd.DataFrame(with_stats)
    fields = (*PER_RUN_FIELDS, *_goal_fields([row for row in with_stats if row.get("status") == "done"]))
    table = []
    for (env, label), group in runs.groupby(["env", "label"], sort=False):
        done = group[group["status"] == "done"]
        row: dict[str, Any] = {
            "env": env,
            "label": label,
            "algo": group["algo"].iloc[0],
            "n_seeds": len(done),
            "n_runs": len(group),
        }
        if len(done):
            row["n_timesteps"] = int(done["n_timesteps"].max())
            row["cost_limit"] = float(done["cost_limit"].iloc[0])
            row["eval_episodes_stored"] = int(done["eval_episodes_stored"].astype(bool).sum())
            for name in fields:
                summary = summarize(done[name].astype(float) if name in done else [])
                for stat in SUMMARY_STATS:
                    row[f"{name}_{stat}"] = getattr(summary, stat)
            costs = done["cost_stochastic"].astype(float)
            cost_summary = summarize(costs)
            row["cost_stochastic_se"] = cost_summary.se
            # one seed has no spread over seeds: its verdict is the run's own (the SE of its evaluation episodes)
            one_run = len(done) == 1 and "verdict" in done
            over_seeds = verdict(cost_summary.mean, cost_summary.se, row["cost_limit"])
            row["verdict"] = done["verdict"].iloc[0] if one_run else over_seeds
            for name in VERDICTS:
                row[f"n_{name.replace(' ', '_')}"] = int((done["verdict"] == name).sum())
            row["feasible_fraction"] = (
                float((costs <= done["cost_limit"].astype(float)).mean()) if costs.notna().all() else math.nan
            )
            row["resumed_runs"] = int((done["resumed"].fillna(0) > 0).sum()) if "resumed" in done else 0
        table.append(row)
    goal_columns = [f"{name}_{stat}" for name in fields[len(PER_RUN_FIELDS) :] for stat in SUMMARY_STATS]
    frame = pd.DataFrame(table).reindex(columns=TABLE_COLUMNS + goal_columns)
    if reference is not None:
        for _env, group in frame.groupby("env", sort=False):
            ref = group.loc[group["label"] == reference, "return_stochastic_mean"]
            if len(ref) and np.isfinite(ref.iloc[0]) and ref.iloc[0] != 0:
                frame.loc[group.index, "return_ratio_to_reference"] = group["return_stochastic_mean"] / ref.iloc[0]
    return frame


def comparison_table(rows: list[dict[str, Any]], pairs: list[tuple[str, str]] | None = None) -> pd.DataFrame:
    """Welch's two-sided t-test over seeds of ``a − b`` for every pair of configurations of an env (``a`` before
    ``b`` in the suite's order) on each figure of :data:`COMPARED`, or only for ``pairs``
    (:class:`~sb3_safe.common.statistics.WelchTest`'s fields; ``within_noise``: p ≥ 0.05, the interval holds 0).

    :raises ValueError: when a label of ``pairs`` has no finished run on an env
    """
    runs = pd.DataFrame([_with_statistics(row) for row in rows if row.get("status") == "done"])
    records = []
    if runs.empty:
        return pd.DataFrame(columns=COMPARISON_COLUMNS)
    for env, group in runs.groupby("env", sort=False):
        labels = list(dict.fromkeys(group["label"]))
        wanted = list(combinations(labels, 2)) if pairs is None else pairs
        for a, b in wanted:
            missing = [label for label in (a, b) if label not in labels]
            if missing:
                raise ValueError(f"--compare {a} {b}: {env} has no finished run of {missing}; it has {', '.join(labels)}.")
            for metric in COMPARED:
                values_a = group.loc[group["label"] == a, metric].astype(float)
                values_b = group.loc[group["label"] == b, metric].astype(float)
                test = welch_test(values_a, values_b)
                records.append(
                    {
                        "env": env,
                        "a": a,
                        "b": b,
                        "metric": metric,
                        "mean_a": values_a.mean(),
                        "mean_b": values_b.mean(),
                        **{k: getattr(test, k) for k in ("n_a", "n_b", "diff", "se", "df", "t", "p", "ci_low", "ci_high")},
                        "within_noise": bool(np.isfinite(test.p)) and not test.significant,
                    }
                )
    return pd.DataFrame(records, columns=COMPARISON_COLUMNS)


def _curve_limit(table: pd.DataFrame, env: str) -> float | list[float] | None:
    """The limit the curves of ``env`` draw: its table's, or the k limits of its constraints."""
    own = table.loc[table["env"] == env, "cost_limit"].dropna()
    if len(own):
        return float(own.iloc[0])
    k, limits = 0, []
    while len(rows := table.loc[table["env"] == constraint_env(env, k), "cost_limit"].dropna()):
        limits.append(float(rows.iloc[0]))
        k += 1
    if limits:
        return limits
    every = table["cost_limit"].dropna()
    return float(every.iloc[0]) if len(every) else None


def write_report(
    specs: list[dict[str, Any]],
    out_dir: str | Path,
    title: str,
    notes: list[str],
    reference: str | None = None,
    curves: bool = True,
    peers: Any = None,
) -> tuple[pd.DataFrame, list[Path]]:
    """Write ``table.csv`` (per configuration), ``runs.csv`` (per run), ``comparisons.csv`` (every pair of
    configurations), ``table.md`` (all three) and ``curves/<env>.png`` for the runs of ``specs``; with ``peers``
    (the suite's :class:`~sb3_safe.benchmarking.suite.PeerFigures`) also ``peers.csv`` (:mod:`sb3_safe.benchmarking.peers`)
    and a section beside the peer per env; return the table and the PNGs."""

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = collect_rows(specs)
    table = benchmark_table(rows, reference)
    runs = runs_table(rows)
    comparisons = comparison_table(rows)
    table.to_csv(out_dir / "table.csv", index=False)
    runs.to_csv(out_dir / "runs.csv", index=False)
    comparisons.to_csv(out_dir / "comparisons.csv", index=False)
    beside = peer_runs(specs, rows, peers) if peers is not None else None
    if beside is not None:
        beside.to_csv(out_dir / "peers.csv", index=False)
    (out_dir / "table.md").write_text(report_markdown(table, runs, comparisons, title, notes, reference, beside, peers))
    pngs: list[Path] = []
    if curves:
        for env in dict.fromkeys(spec["env"] for spec in specs):
            finished = [s["run_dir"] for s in specs if s["env"] == env and read_result(s["run_dir"]) is not None]
            if finished:
                pngs += plot_learning_curves(finished, out_dir / "curves", cost_limit=_curve_limit(table, env))
    return table, pngs
