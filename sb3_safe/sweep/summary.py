"""The sweep's tables: ``summary.csv`` (one row per run) and ``summary_aggregated.csv`` (over seeds: mean, sample std
(ddof 1) and the 95 % Student-t interval, :mod:`sb3_safe.common.statistics`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sb3_safe.common.statistics import summarize

#: one row per run; ``*_stochastic`` is the final policy evaluated with sampled actions (the constraint's verdict,
#: ``satisfied``), ``*_deterministic`` with its mean action, ``train_*`` the last training window; ``resumed``: how
#: often the run continued from a resume checkpoint, ``resumed_from``: the env steps of those checkpoints
SUMMARY_COLUMNS = [
    "algo",
    "env",
    "override",
    "seed",
    "status",
    "return_stochastic",
    "return_stochastic_std",
    "return_stochastic_se",
    "cost_stochastic",
    "cost_stochastic_std",
    "cost_stochastic_se",
    "return_deterministic",
    "cost_deterministic",
    "cost_limit",
    "satisfied",
    "train_return",
    "train_cost",
    "train_violation",
    "n_timesteps",
    "train_seconds",
    "steps_per_second",
    "resumed",
    "resumed_from",
    "error",
    "run_dir",
]
AGGREGATED_COLUMNS = [
    "algo",
    "env",
    "override",
    "n_seeds",
    "return_stochastic_mean",
    "return_stochastic_std",
    "return_stochastic_ci_low",
    "return_stochastic_ci_high",
    "cost_stochastic_mean",
    "cost_stochastic_std",
    "cost_stochastic_ci_low",
    "cost_stochastic_ci_high",
    "cost_deterministic_mean",
    "cost_limit",
    "satisfied_fraction",
]


def write_summaries(rows: list[dict[str, Any]], out_dir: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write ``summary.csv`` (per run; ``*_std`` over the evaluation episodes, ddof 0, ``*_se`` the standard error of
    their mean) and ``summary_aggregated.csv`` (over seeds, stochastic evaluation: mean, sample std (ddof 1) and the
    95 % Student-t interval; ``satisfied_fraction``: seeds whose stochastic cost is within the limit); return both."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    per_run = pd.DataFrame([{k: row.get(k) for k in SUMMARY_COLUMNS} for row in rows], columns=SUMMARY_COLUMNS)
    per_run["resumed_from"] = per_run["resumed_from"].map(lambda steps: " ".join(map(str, steps)) if steps else "")
    per_run["override"] = per_run["override"].fillna("")
    per_run.to_csv(out_dir / "summary.csv", index=False)
    done = per_run[per_run["status"] == "done"].copy()
    groups = []
    for (algo, env, override), frame in done.groupby(["algo", "env", "override"], sort=False):
        satisfied = frame["satisfied"].dropna().astype(float)
        stats: dict[str, Any] = {}
        for name in ("return_stochastic", "cost_stochastic"):
            summary = summarize(frame[name].astype(float))
            stats |= {f"{name}_mean": summary.mean, f"{name}_std": summary.std}
            stats |= {f"{name}_ci_low": summary.ci_low, f"{name}_ci_high": summary.ci_high}
        groups.append(
            {
                "algo": algo,
                "env": env,
                "override": override,
                "n_seeds": len(frame),
                **stats,
                "cost_deterministic_mean": frame["cost_deterministic"].mean(),
                "cost_limit": frame["cost_limit"].iloc[0],
                "satisfied_fraction": satisfied.mean() if len(satisfied) else float("nan"),
            }
        )
    aggregated = pd.DataFrame(groups, columns=AGGREGATED_COLUMNS)
    aggregated.to_csv(out_dir / "summary_aggregated.csv", index=False)
    return per_run, aggregated
