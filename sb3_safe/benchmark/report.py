"""The benchmark's results: per (env, algorithm) table from the per-run files, as CSV and Markdown, and curves.

Every number comes from a run's ``result.json`` (written by :func:`sb3_safe.sweep.run_one`): the stochastic
evaluation of the final policy (the constraint is on the stochastic policy), the last training window (the
mean of the last 100 training episodes), the training violation ``Σ_episodes max(0, C_e − d)`` (how much cost
beyond the limit the agent incurred while learning: the area above the limit of its episode-cost curve) and the
env steps per second of training. Means and standard deviations are over the seeds that finished.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_safe.sweep.runner import ERROR_FILE, read_result

#: numeric per-run fields aggregated as mean and std over seeds
PER_RUN_FIELDS = (
    "return_stochastic",
    "cost_stochastic",
    "train_return",
    "train_cost",
    "train_violation",
    "cost_deterministic",
    "return_deterministic",
)
TABLE_COLUMNS = [
    "env",
    "label",
    "algo",
    "n_seeds",
    "n_runs",
    "n_timesteps",
    "cost_limit",
    *[f"{name}_{stat}" for name in PER_RUN_FIELDS for stat in ("mean", "std")],
    "feasible_fraction",
    "return_ratio_to_reference",
    "steps_per_second_mean",
    "resumed_runs",
]


def collect_rows(specs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per run of the suite: its ``result.json`` (status ``done``), or ``failed`` / ``missing``."""
    rows = []
    for spec in specs:
        result = read_result(spec["run_dir"])
        if result is not None:
            rows.append({**result, "label": spec["label"]})
            continue
        status = "failed" if (Path(spec["run_dir"]) / ERROR_FILE).is_file() else "missing"
        rows.append({"env": spec["env"], "label": spec["label"], "algo": spec["algo"], "seed": spec["seed"], "status": status})
    return rows


def benchmark_table(rows: list[dict[str, Any]], reference: str | None = None) -> pd.DataFrame:
    """Aggregate per-run rows into one row per (env, label), in the order they first appear.

    ``feasible_fraction``: the fraction of finished seeds whose stochastic evaluation cost is within the limit;
    ``return_ratio_to_reference``: the mean stochastic return over the reference label's (same env), when both
    finished.
    """
    runs = pd.DataFrame(rows)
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
            for name in PER_RUN_FIELDS:
                values = done[name].astype(float) if name in done else pd.Series(dtype=float)
                row[f"{name}_mean"] = values.mean()
                row[f"{name}_std"] = values.std(ddof=0)
            costs = done["cost_stochastic"].astype(float)
            row["feasible_fraction"] = (
                float((costs <= done["cost_limit"].astype(float)).mean()) if costs.notna().all() else math.nan
            )
            row["steps_per_second_mean"] = done["steps_per_second"].astype(float).mean()
            row["resumed_runs"] = int((done["resumed"].fillna(0) > 0).sum()) if "resumed" in done else 0
        table.append(row)
    frame = pd.DataFrame(table).reindex(columns=TABLE_COLUMNS)
    if reference is not None:
        for _env, group in frame.groupby("env", sort=False):
            ref = group.loc[group["label"] == reference, "return_stochastic_mean"]
            if len(ref) and np.isfinite(ref.iloc[0]) and ref.iloc[0] != 0:
                frame.loc[group.index, "return_ratio_to_reference"] = group["return_stochastic_mean"] / ref.iloc[0]
    return frame


def _pm(mean: float, std: float, digits: int = 1) -> str:
    if not np.isfinite(mean):
        return "–"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def table_markdown(table: pd.DataFrame, title: str, notes: list[str], reference: str | None) -> str:
    """The table as Markdown: one section per env, one row per algorithm."""
    ratio_header = f"return / {reference}" if reference else "return ratio"
    lines = [f"# {title}", "", *notes, ""]
    header = (
        f"| algorithm | seeds | return (stochastic eval) | cost (stochastic eval) | feasible seeds | {ratio_header} | "
        "return (train) | cost (train) | violation while training | env steps/s |"
    )
    for env, group in table.groupby("env", sort=False):
        lines += [f"## {env}", "", header, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for _, row in group.iterrows():
            done = int(row["n_seeds"])
            feasible = "–" if not np.isfinite(row["feasible_fraction"]) else f"{round(row['feasible_fraction'] * done)}/{done}"
            ratio = "–" if not np.isfinite(row["return_ratio_to_reference"]) else f"{row['return_ratio_to_reference']:.2f}"
            steps = "–" if not np.isfinite(row["steps_per_second_mean"]) else f"{row['steps_per_second_mean']:,.0f}"
            cells = [
                row["label"],
                f"{done}/{int(row['n_runs'])}",
                _pm(row["return_stochastic_mean"], row["return_stochastic_std"]),
                _pm(row["cost_stochastic_mean"], row["cost_stochastic_std"]),
                feasible,
                ratio,
                _pm(row["train_return_mean"], row["train_return_std"]),
                _pm(row["train_cost_mean"], row["train_cost_std"]),
                _pm(row["train_violation_mean"], row["train_violation_std"], 0),
                steps,
            ]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def write_report(
    specs: list[dict[str, Any]],
    out_dir: str | Path,
    title: str,
    notes: list[str],
    reference: str | None = None,
    curves: bool = True,
) -> tuple[pd.DataFrame, list[Path]]:
    """Write ``table.csv``, ``table.md`` and ``curves/<env>.png`` for the runs of ``specs``; return the table and PNGs."""
    from sb3_safe.plotting import plot_learning_curves

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = collect_rows(specs)
    table = benchmark_table(rows, reference)
    table.to_csv(out_dir / "table.csv", index=False)
    (out_dir / "table.md").write_text(table_markdown(table, title, notes, reference))
    pngs: list[Path] = []
    if curves:
        limit = table["cost_limit"].dropna()
        for env in dict.fromkeys(spec["env"] for spec in specs):
            finished = [s["run_dir"] for s, r in zip(specs, rows, strict=True) if s["env"] == env and r["status"] == "done"]
            if finished:
                pngs += plot_learning_curves(
                    finished, out_dir / "curves", cost_limit=float(limit.iloc[0]) if len(limit) else None
                )
    return table, pngs
