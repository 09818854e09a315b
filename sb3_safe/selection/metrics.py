"""Aggregation of evaluation episodes and the checkpoint selection rules ("Learning to Run a Marathon" §4.5-4.6;
see ``docs/marathon.rst``).

Per checkpoint: ``Steps = mean steps``, ``Speed = mean speed``, ``Distance = Steps * Speed`` (product of means, as
in the reference code's ``best_models_selection.py``) or ``DistanceMean = mean distance`` with
``distance_rule="mean_of_products"``. Per run: ``Last`` = the highest present checkpoint, ``BestSteps`` /
``BestSpeed`` / ``BestDistance`` = argmax of that column, ties to the earliest checkpoint; a pick that is an alias
(an index whose boundary the same rollout crossed as a later one's) names the checkpoint it was saved as. Across
runs: median (headline), mean, sample standard deviation and an optional percentile-bootstrap CI of the median.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pandas as pd

from sb3_safe.common.statistics import summarize as summarize_values
from sb3_safe.common.statistics import welch_test

DistanceRule = Literal["product_of_means", "mean_of_products"]
DISTANCE_RULES = ("product_of_means", "mean_of_products")
#: Per-episode numeric fields aggregated per checkpoint.
FIELDS = ["steps", "speed", "distance", "displacement_m", "return", "cost", "ctrl_energy"]
#: Selection rules and the column each maximises (None: the last checkpoint).
RULES: dict[str, str | None] = {"Last": None, "BestSteps": "Steps", "BestSpeed": "Speed", "BestDistance": "Distance"}
#: Metrics reported for the checkpoint a rule selects.
REPORTED = ["Speed", "Distance", "Steps", "DistanceMean", "Return", "Cost"]


def aggregate_checkpoints(episodes: pd.DataFrame, distance_rule: DistanceRule = "product_of_means") -> pd.DataFrame:
    """Per (run, checkpoint): mean/median/std of every field and the selection columns.

    :param episodes: rows of ``episodes.csv``
    :param distance_rule: what the ``Distance`` column holds: ``Steps * Speed`` (``"product_of_means"``, default)
        or the mean of per-episode distances (``"mean_of_products"``)
    """
    if distance_rule not in DISTANCE_RULES:
        raise ValueError(f"distance_rule must be one of {DISTANCE_RULES}, got {distance_rule!r}")
    if episodes.empty:
        raise ValueError("no evaluation episodes to aggregate")
    rows = []
    for (run, checkpoint), group in episodes.groupby(["run", "checkpoint"], sort=True):
        row: dict[str, Any] = {
            "run": run,
            "method": group["method"].iloc[0],
            "checkpoint": int(checkpoint),
            "alias_of": group["alias_of"].iloc[0] if "alias_of" in group else None,
            "num_timesteps": int(group["num_timesteps"].iloc[0]),
            "n_episodes": len(group),
        }
        for name in FIELDS:
            values = group[name].astype(float)
            row[f"{name}_mean"] = values.mean()
            row[f"{name}_median"] = values.median()
            row[f"{name}_std"] = values.std(ddof=1) if len(values) > 1 else np.nan
        row["Steps"] = row["steps_mean"]
        row["Speed"] = row["speed_mean"]
        row["DistanceProduct"] = row["Steps"] * row["Speed"]
        row["DistanceMean"] = row["distance_mean"]
        row["Distance"] = row["DistanceProduct"] if distance_rule == "product_of_means" else row["DistanceMean"]
        row["Return"] = row["return_mean"]
        row["Cost"] = row["cost_mean"]
        row["n_capped"] = int(group["capped"].astype(bool).sum())
        row["n_terminated"] = int(group["terminated"].astype(bool).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def _argmax_earliest(values: np.ndarray) -> int | None:
    """Index of the maximum ignoring NaN; the first one on ties; None if all are NaN."""
    if values.size == 0 or np.all(np.isnan(values)):
        return None
    return int(np.nanargmax(values))


def select_run(checkpoints: pd.DataFrame, n_expected: int | None = None) -> dict[str, Any]:
    """Apply the four selection rules to the checkpoints of one run.

    :param checkpoints: rows of ``checkpoints.csv`` of a single run
    :param n_expected: number of checkpoints the run should have (20); missing indices flag the run
    :return: ``{"method", "n_checkpoints", "missing", "complete", "rules": {rule: {...}}}``
    """
    if checkpoints["run"].nunique() != 1:
        raise ValueError("select_run expects the checkpoints of exactly one run")
    table = checkpoints.sort_values("checkpoint").reset_index(drop=True)
    present = [int(k) for k in table["checkpoint"]]
    missing = [k for k in range(1, n_expected + 1) if k not in present] if n_expected else []
    rules: dict[str, Any] = {}
    for rule, column in RULES.items():
        index = len(table) - 1 if column is None else _argmax_earliest(table[column].to_numpy(dtype=float))
        if index is None:
            rules[rule] = None
            continue
        selected = table.iloc[index]
        saved = int(selected["checkpoint"]) if pd.isna(selected.get("alias_of")) else int(selected["alias_of"])
        rules[rule] = {
            "checkpoint": saved,  # the saved checkpoint: an alias index stands for the file it was saved as
            "aliases": _aliases_of(table, saved),
            "num_timesteps": int(selected["num_timesteps"]),
            **{metric: _json_float(selected[metric]) for metric in REPORTED},
            "n_capped": int(selected["n_capped"]),
        }
    return {
        "method": str(table["method"].iloc[0]),
        "n_checkpoints": len(present),
        "missing": missing,
        "complete": not missing,
        "rules": rules,
    }


def _aliases_of(table: pd.DataFrame, saved: int) -> list[int]:
    """The indices that stand for the saved checkpoint ``saved`` (one rollout crossed their boundaries too)."""
    if "alias_of" not in table:
        return []
    alias_of = pd.to_numeric(table["alias_of"], errors="coerce")
    return sorted(int(k) for k in table.loc[alias_of == saved, "checkpoint"])


def select_checkpoints(checkpoints: pd.DataFrame, n_expected: dict[str, int] | int | None = None) -> dict[str, Any]:
    """:func:`select_run` for every run of ``checkpoints``; ``n_expected`` per run name or for all runs."""
    result = {}
    for run, group in checkpoints.groupby("run", sort=True):
        expected = n_expected.get(run) if isinstance(n_expected, dict) else n_expected
        result[str(run)] = select_run(group, expected)
    return result


def _json_float(value: Any) -> float | None:
    value = float(value)
    return None if np.isnan(value) else value


def bootstrap_median_ci(values: np.ndarray, n_bootstrap: int = 2000, confidence: float = 0.95, seed: int = 0) -> tuple:
    """Percentile bootstrap CI of the median over runs; ``(nan, nan)`` with fewer than 2 values or no resamples."""
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    if len(values) < 2 or n_bootstrap <= 0:
        return (np.nan, np.nan)
    rng = np.random.default_rng(seed)
    samples = rng.choice(values, size=(n_bootstrap, len(values)), replace=True)
    medians = np.median(samples, axis=1)
    alpha = (1.0 - confidence) / 2.0
    return (float(np.quantile(medians, alpha)), float(np.quantile(medians, 1.0 - alpha)))


def summarize(selection: dict[str, Any], n_bootstrap: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Per method x rule x metric over runs: n_runs, median, mean, std (ddof=1), 95% bootstrap CI of the median."""
    records: dict[tuple[str, str, str], list[float]] = {}
    for run_selection in selection.values():
        for rule, picked in run_selection["rules"].items():
            for metric in [*REPORTED, "checkpoint"]:
                value = np.nan if picked is None or picked[metric] is None else float(picked[metric])
                records.setdefault((run_selection["method"], rule, metric), []).append(value)
    rows = []
    rule_order = list(RULES)
    ordered = sorted(records.items(), key=lambda kv: (kv[0][0], rule_order.index(kv[0][1]), kv[0][2]))
    for (method, rule, metric), values in ordered:
        array = np.asarray(values, dtype=float)
        finite = array[~np.isnan(array)]
        low, high = bootstrap_median_ci(finite, n_bootstrap=n_bootstrap, seed=seed)
        rows.append(
            {
                "method": method,
                "rule": rule,
                "metric": metric,
                "n_runs": len(finite),
                "median": float(np.median(finite)) if len(finite) else np.nan,
                "mean": float(np.mean(finite)) if len(finite) else np.nan,
                "std": float(np.std(finite, ddof=1)) if len(finite) > 1 else np.nan,
                "ci_low": low,
                "ci_high": high,
            }
        )
    return pd.DataFrame(rows)


def headline_table(summary: pd.DataFrame, metrics: tuple[str, ...] = ("Speed", "Distance", "Steps")) -> pd.DataFrame:
    """Median over runs, one row per (method, rule), one column per metric (the paper's table layout)."""
    table = summary[summary["metric"].isin(metrics)].pivot_table(
        index=["method", "rule"], columns="metric", values="median", sort=False
    )
    return table[[m for m in metrics if m in table.columns]]


#: Order of the training methods in tables (others follow alphabetically).
METHOD_ORDER = ("baseline", "static", "dynamic")


def _ordered_methods(methods: set[str]) -> list[str]:
    return [m for m in METHOD_ORDER if m in methods] + sorted(methods - set(METHOD_ORDER))


def paper_table(selection: dict[str, Any], metrics: tuple[str, ...] = ("Speed", "Distance")) -> pd.DataFrame:
    """The layout of the paper's Tables 3 and 4: one row per (metric, method), per rule the median over runs and
    the spread (min and max over runs) of the metric of the checkpoint that rule selects; beside them the mean, the
    sample std (ddof 1) and the 95 % Student-t interval of the mean over runs.

    :param selection: per-run selections (``selection.json``'s ``runs``, or :func:`select_checkpoints` output)
    :param metrics: rows of the table, in order
    :return: columns ``metric, method, n_runs`` and ``{rule}_median``, ``{rule}_min``, ``{rule}_max``,
        ``{rule}_mean``, ``{rule}_std``, ``{rule}_ci_low``, ``{rule}_ci_high`` per rule
    """
    methods = _ordered_methods({str(run["method"]) for run in selection.values()})
    rows = []
    for metric in metrics:
        for method in methods:
            runs = [run for run in selection.values() if run["method"] == method]
            row: dict[str, Any] = {"metric": metric, "method": method, "n_runs": len(runs)}
            for rule in RULES:
                picked = [run["rules"][rule] for run in runs]
                values = np.array([np.nan if p is None or p[metric] is None else p[metric] for p in picked], dtype=float)
                values = values[~np.isnan(values)]
                row[f"{rule}_median"] = float(np.median(values)) if len(values) else np.nan
                row[f"{rule}_min"] = float(np.min(values)) if len(values) else np.nan
                row[f"{rule}_max"] = float(np.max(values)) if len(values) else np.nan
                stats = summarize_values(values)
                for stat in ("mean", "std", "ci_low", "ci_high"):
                    row[f"{rule}_{stat}"] = getattr(stats, stat)
            rows.append(row)
    return pd.DataFrame(rows)


def _rule_values(selection: dict[str, Any], method: str, rule: str, metric: str) -> np.ndarray:
    picked = [run["rules"][rule] for run in selection.values() if run["method"] == method]
    values = np.array([np.nan if p is None or p[metric] is None else p[metric] for p in picked], dtype=float)
    return values[~np.isnan(values)]


def method_comparisons(
    selection: dict[str, Any], metrics: tuple[str, ...] = ("Distance", "Speed"), pairs: list[tuple[str, str]] | None = None
) -> pd.DataFrame:
    """Welch's two-sided t-test over runs of ``a − b`` for pairs of methods (default: every later method of
    ``baseline, static, dynamic`` against every earlier one), per metric and rule, on the checkpoint the rule selects.

    :return: columns ``metric, rule, a, b, n_a, n_b, diff, ci_low, ci_high, df, p, within_noise`` (``within_noise``:
        p ≥ 0.05)
    """
    methods = _ordered_methods({str(run["method"]) for run in selection.values()})
    if pairs is None:
        pairs = [(later, earlier) for i, earlier in enumerate(methods) for later in methods[i + 1 :]]
    rows = []
    for metric in metrics:
        for rule in RULES:
            for a, b in pairs:
                test = welch_test(_rule_values(selection, a, rule, metric), _rule_values(selection, b, rule, metric))
                rows.append(
                    {
                        "metric": metric,
                        "rule": rule,
                        "a": a,
                        "b": b,
                        **{k: getattr(test, k) for k in ("n_a", "n_b", "diff", "ci_low", "ci_high", "df", "p")},
                        "within_noise": bool(np.isfinite(test.p)) and not test.significant,
                    }
                )
    return pd.DataFrame(rows)


def format_paper_table(table: pd.DataFrame, digits: dict[str, int] | None = None) -> str:
    """:func:`paper_table` as a Markdown table, each cell ``median (min-max)``.

    :param digits: decimals per metric (default: Speed 2, Distance and Steps 0)
    """
    digits = _digits(digits)
    header = "| metric | method | runs | " + " | ".join(RULES) + " |"
    lines = [header, "|---|---|---:|" + "---:|" * len(RULES)]
    for _, row in table.iterrows():
        d = digits.get(row["metric"], 2)
        cells = [f"{row[f'{rule}_median']:,.{d}f} ({row[f'{rule}_min']:,.{d}f}–{row[f'{rule}_max']:,.{d}f})" for rule in RULES]
        lines.append(f"| {row['metric']} | {row['method']} | {row['n_runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _digits(digits: dict[str, int] | None) -> dict[str, int]:
    return {"Speed": 2, "Distance": 0, "Steps": 0, **(digits or {})}


def statistics_cell(row: pd.Series | dict[str, Any], rule: str, d: int) -> str:
    """``mean ± sd [low, high]`` of a :func:`paper_table` row's ``rule``; the mean alone with one run."""
    mean, std = row[f"{rule}_mean"], row[f"{rule}_std"]
    if not np.isfinite(mean):
        return "–"
    if not np.isfinite(std):
        return f"{mean:,.{d}f}"
    return f"{mean:,.{d}f} ± {std:,.{d}f} [{row[f'{rule}_ci_low']:,.{d}f}, {row[f'{rule}_ci_high']:,.{d}f}]"


def format_statistics_table(table: pd.DataFrame, digits: dict[str, int] | None = None) -> str:
    """:func:`paper_table`'s statistics as a Markdown table, each cell ``mean ± sd [95 % t-interval]`` over runs."""
    digits = _digits(digits)
    lines = ["| metric | method | runs | " + " | ".join(RULES) + " |", "|---|---|---:|" + "---:|" * len(RULES)]
    for _, row in table.iterrows():
        d = digits.get(row["metric"], 2)
        cells = [statistics_cell(row, rule, d) for rule in RULES]
        lines.append(f"| {row['metric']} | {row['method']} | {row['n_runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def comparison_cell(row: pd.Series | dict[str, Any], d: int) -> str:
    """``diff [low, high], p = …`` of a :func:`method_comparisons` row; bold when p < 0.05."""
    if not np.isfinite(row["p"]):
        return f"{row['diff']:+,.{d}f} (no test)" if np.isfinite(row["diff"]) else "–"
    p = row["p"]
    p_text = "p < 0.001" if p < 0.001 else (f"p = {p:.3f}" if p < 0.01 else f"p = {p:.2f}")
    text = f"{row['diff']:+,.{d}f} [{row['ci_low']:,.{d}f}, {row['ci_high']:,.{d}f}], {p_text}"
    return text if row["within_noise"] else f"**{text}**"


def format_comparisons(comparisons: pd.DataFrame, digits: dict[str, int] | None = None) -> str:
    """:func:`method_comparisons` as a Markdown table: one row per (metric, pair), one column per rule."""
    digits = _digits(digits)
    lines = ["| metric | A − B | " + " | ".join(RULES) + " |", "|---|---|" + "---:|" * len(RULES)]
    for (metric, a, b), group in comparisons.groupby(["metric", "a", "b"], sort=False):
        by_rule = group.set_index("rule")
        cells = [comparison_cell(by_rule.loc[rule], digits.get(metric, 2)) for rule in RULES]
        lines.append(f"| {metric} | {a} − {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
