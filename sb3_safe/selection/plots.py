"""Selection plots: per run, Distance vs Speed per checkpoint (Last and Best* marked) and Steps and Speed vs
checkpoint; per method, Distance vs Speed of every checkpoint of every run (the paper's Fig. 2 view)."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless: the tool runs on servers and in worker processes
import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.ticker import MaxNLocator

from sb3_safe.selection.metrics import _ordered_methods

_RULE_STYLE = {
    "Last": {"marker": "s", "color": "black"},
    "BestSteps": {"marker": "^", "color": "tab:green"},
    "BestSpeed": {"marker": "v", "color": "tab:red"},
    "BestDistance": {"marker": "*", "color": "tab:purple"},
}


def plot_run(checkpoints: pd.DataFrame, run_selection: dict[str, Any], path: str, title: str | None = None) -> str:
    """Write the PNG of one run to ``path`` and return the path.

    :param checkpoints: rows of ``checkpoints.csv`` of that run
    :param run_selection: the run's entry of ``selection.json``
    """
    table = checkpoints.sort_values("checkpoint")
    fig, (ax_scatter, ax_curve) = plt.subplots(1, 2, figsize=(12, 4.8))
    ax_scatter.scatter(table["Speed"], table["Distance"], color="tab:blue", s=25, zorder=2, label="checkpoint")
    for _, row in table.iterrows():
        ax_scatter.annotate(
            str(int(row["checkpoint"])), (row["Speed"], row["Distance"]), fontsize=7, xytext=(3, 3), textcoords="offset points"
        )
    for offset, (rule, style) in enumerate(_RULE_STYLE.items()):
        picked = run_selection["rules"].get(rule)
        if picked is None:
            continue
        row = table[table["checkpoint"] == picked["checkpoint"]].iloc[0]
        # markers of coinciding rules shrink so that all stay visible
        ax_scatter.scatter(
            row["Speed"],
            row["Distance"],
            s=220 - 40 * offset,
            facecolors="none",
            linewidths=1.6,
            edgecolors=style["color"],
            marker=style["marker"],
            zorder=3,
            label=f"{rule} (k={picked['checkpoint']})",
        )
    ax_scatter.set_xlabel("Speed (mean x-velocity per step)")
    ax_scatter.set_ylabel("Distance (Steps x Speed)")
    ax_scatter.set_title("Distance vs speed per checkpoint")
    ax_scatter.grid(alpha=0.3)
    ax_scatter.legend(fontsize=7, loc="best")

    ax_curve.plot(table["checkpoint"], table["Steps"], "o-", color="tab:green", label="Steps")
    ax_curve.set_xlabel("checkpoint k")
    ax_curve.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_curve.set_ylabel("Steps (mean episode length)", color="tab:green")
    ax_speed = ax_curve.twinx()
    ax_speed.plot(table["checkpoint"], table["Speed"], "s--", color="tab:red", label="Speed")
    ax_speed.set_ylabel("Speed", color="tab:red")
    ax_curve.set_title("Steps and speed vs checkpoint")
    ax_curve.grid(alpha=0.3)
    fig.suptitle(title or f"{table['run'].iloc[0]} ({run_selection['method']})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_methods(
    checkpoints: pd.DataFrame, selection: dict[str, Any], path: str, title: str | None = None, methods: list[str] | None = None
) -> str:
    """One panel per method (shared axes): Distance vs Speed of every checkpoint of its runs, one colour per run,
    the run's Last (square) and BestDistance (star) checkpoints marked, a black x on checkpoints with capped
    evaluation episodes (their Distance is a lower bound). Writes ``path`` and returns it.

    :param checkpoints: rows of ``checkpoints.csv`` (several runs)
    :param selection: per-run selections (``selection.json``'s ``runs``)
    :param methods: panels in order (default: baseline, static, dynamic, then the others)
    """
    methods = methods or _ordered_methods(set(checkpoints["method"].astype(str)))
    fig, axes = plt.subplots(1, len(methods), figsize=(4.6 * len(methods), 4.4), sharex=True, sharey=True, squeeze=False)
    for ax, method in zip(axes[0], methods, strict=True):
        runs = sorted(checkpoints.loc[checkpoints["method"] == method, "run"].unique())
        for index, run in enumerate(runs):
            table = checkpoints[checkpoints["run"] == run].sort_values("checkpoint")
            color = f"C{index}"
            ax.plot(table["Speed"], table["Distance"], "o-", color=color, ms=3.5, lw=0.6, alpha=0.8, label=run)
            if "n_capped" in table:
                # checkpoints with evaluation episodes stopped at the safety cap: their Distance is a lower bound
                capped = table[table["n_capped"] > 0]
                ax.scatter(capped["Speed"], capped["Distance"], marker="x", s=30, color="black", lw=0.9, zorder=4)
            rules = selection.get(run, {}).get("rules", {})
            for rule, marker, size in (("Last", "s", 60), ("BestDistance", "*", 150)):
                picked = rules.get(rule)
                if picked is None:
                    continue
                ax.scatter(
                    picked["Speed"], picked["Distance"], marker=marker, s=size, facecolors="none", edgecolors=color, zorder=3
                )
        ax.set_title(f"{method} ({len(runs)} runs)")
        ax.set_xlabel("Speed (mean x-velocity)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0][0].set_ylabel("Distance (Steps x Speed)")
    fig.suptitle(title or "Distance vs speed of every checkpoint (square: Last, star: BestDistance, x: capped)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
