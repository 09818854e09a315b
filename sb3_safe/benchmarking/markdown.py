"""``table.md``: the benchmark's tables (per configuration, per run, comparisons) as Markdown, from the tables of
:mod:`sb3_safe.benchmarking.report` (i.e. from ``table.csv``, ``runs.csv`` and ``comparisons.csv``).

The cell formats are public so that a reading quoting a table (``benchmarks/README.md``) can be rendered from, and
tested against, the CSV files: :func:`config_table`, :func:`runs_table_markdown` and :func:`comparison_rows`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sb3_safe.benchmarking.peers import WINDOW
from sb3_safe.common.statistics import summarize

#: what every table.md says about its statistics (the issue of the numbers: ddof, interval, verdict, test)
STATISTICS_NOTE = (
    "**Statistics**: per configuration, each cell is *mean ± sd [95 % CI]* over the seeds that finished: sd is the "
    "sample standard deviation (ddof 1) and the interval the Student-t interval of the mean, mean ± t(0.975, n − 1)·"
    "sd/√n (with 3 seeds t = 4.30: the intervals are wide). *Verdict*: the mean evaluated cost against the limit d "
    "with its standard error SE: *within noise* when |mean − d| < 2 SE (the evaluation cannot tell it from the "
    "limit), else *within* or *above*; per configuration SE = sd/√n over the seeds, per run SE = the sample std of "
    "its evaluation episodes / √(episodes). *runs within / noise / above*: the runs of each verdict. Per run, each "
    "evaluated cell is *mean ± SE* of its evaluation episodes. *Comparisons*: Welch's two-sided t-test over seeds "
    "(unequal variances, Welch–Satterthwaite df) of the difference of the means A − B, with its 95 % interval; "
    "**bold**: p < 0.05, every other difference is within noise."
)


def _finite(value: Any) -> bool:
    return value is not None and not (isinstance(value, float) and np.isnan(value)) and bool(np.isfinite(float(value)))


def number(value: float, digits: int = 1) -> str:
    """A number with thousands separators and ``digits`` decimals; ``–`` for NaN."""
    return f"{float(value):,.{digits}f}" if _finite(value) else "–"


def stat_cell(mean: float, std: float, low: float, high: float, digits: int = 1) -> str:
    """``mean ± sd [low, high]``; the mean alone when there is one seed; ``–`` without a value."""
    if not _finite(mean):
        return "–"
    if not _finite(std):
        return number(mean, digits)
    return f"{number(mean, digits)} ± {number(std, digits)} [{number(low, digits)}, {number(high, digits)}]"


def se_cell(mean: float, se: float, digits: int = 1) -> str:
    """``mean ± SE``; the mean alone without a standard error; ``–`` without a value."""
    if not _finite(mean):
        return "–"
    return number(mean, digits) if not _finite(se) else f"{number(mean, digits)} ± {number(se, digits)}"


def p_value(p: float) -> str:
    """``p = 0.69``, ``p = 0.004``, ``p < 0.001``; ``–`` when the test could not be made."""
    if not _finite(p):
        return "–"
    if p < 0.001:
        return "p < 0.001"
    return f"p = {p:.3f}" if p < 0.01 else f"p = {p:.2f}"


def difference_cell(row: pd.Series | dict[str, Any], digits: int = 1) -> str:
    """``diff [low, high], p = …`` of a comparison row; bold when p < 0.05."""
    if not _finite(row["diff"]):
        return "–"
    text = (
        f"{row['diff']:+,.{digits}f} [{number(row['ci_low'], digits)}, {number(row['ci_high'], digits)}], {p_value(row['p'])}"
    )
    return text if row["within_noise"] or not _finite(row["p"]) else f"**{text}**"


def markdown_table(header: list[str], rows: list[list[str]], left: int = 1) -> list[str]:
    """The lines of a Markdown table; the first ``left`` columns left-aligned, the others right-aligned."""
    align = ["---"] * left + ["---:"] * (len(header) - left)
    return ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|", *("| " + " | ".join(r) + " |" for r in rows)]


def config_header(reference: str | None) -> list[str]:
    return [
        "algorithm",
        "seeds",
        "return (stochastic eval)",
        "cost (stochastic eval)",
        "verdict",
        "runs within / noise / above",
        f"return / {reference}" if reference else "return ratio",
        "return (train)",
        "cost (train)",
        "violation while training",
        "env steps/s",
    ]


def _stat(row: pd.Series, name: str, digits: int = 1) -> str:
    return stat_cell(row[f"{name}_mean"], row[f"{name}_std"], row[f"{name}_ci_low"], row[f"{name}_ci_high"], digits)


def _has_success(frame: pd.DataFrame, column: str) -> bool:
    """Whether a goal env's success rate is in ``frame`` (a column with a finite value)."""
    return column in frame and bool(pd.to_numeric(frame[column], errors="coerce").notna().any())


def config_table(group: pd.DataFrame, reference: str | None) -> list[str]:
    """The per-configuration table of one env (rows of ``table.csv``); on a goal env a column of the stochastic
    evaluation's success rate follows its cost."""
    success = _has_success(group, "success_stochastic_mean")
    header = config_header(reference)
    if success:
        header.insert(4, "success (stochastic eval)")
    rows = []
    for _, row in group.iterrows():
        done = int(row["n_seeds"])
        counts = "–" if not done else " / ".join(str(int(row[f"n_{v}"])) for v in ("within", "within_noise", "above"))
        ratio = "–" if not _finite(row["return_ratio_to_reference"]) else f"{row['return_ratio_to_reference']:.2f}"
        rows.append(
            [
                str(row["label"]),
                f"{done}/{int(row['n_runs'])}",
                _stat(row, "return_stochastic"),
                _stat(row, "cost_stochastic"),
                str(row["verdict"]) if isinstance(row["verdict"], str) else "–",
                counts,
                ratio,
                _stat(row, "train_return"),
                _stat(row, "train_cost"),
                _stat(row, "train_violation", 0),
                _stat(row, "steps_per_second", 0),
            ]
        )
        if success:
            rows[-1].insert(4, _stat(row, "success_stochastic", 2))
    return markdown_table(header, rows)


RUN_HEADER = [
    "algorithm",
    "seed",
    "return (stochastic eval)",
    "cost (stochastic eval)",
    "verdict",
    "return (deterministic eval)",
    "cost (deterministic eval)",
    "return (train)",
    "cost (train)",
    "violation while training",
]


def runs_table_markdown(group: pd.DataFrame) -> list[str]:
    """The per-run table of one env (rows of ``runs.csv``): evaluated figures as mean ± SE of the episodes; on a
    goal env the stochastic evaluation's success rate follows its cost."""
    rows = [
        [
            str(row["label"]),
            str(int(row["seed"])),
            se_cell(row["return_stochastic"], row["return_stochastic_se"]),
            se_cell(row["cost_stochastic"], row["cost_stochastic_se"]),
            str(row["verdict"]) if isinstance(row["verdict"], str) else "–",
            se_cell(row["return_deterministic"], row["return_deterministic_se"]),
            se_cell(row["cost_deterministic"], row["cost_deterministic_se"]),
            number(row["train_return"]),
            number(row["train_cost"]),
            number(row["train_violation"], 0),
        ]
        for _, row in group.iterrows()
    ]
    if not _has_success(group, "success_stochastic"):
        return markdown_table(RUN_HEADER, rows, left=2)
    for row_cells, (_, row) in zip(rows, group.iterrows(), strict=True):
        row_cells.insert(4, number(row["success_stochastic"], 2))
    return markdown_table([*RUN_HEADER[:4], "success (stochastic eval)", *RUN_HEADER[4:]], rows, left=2)


#: the figures of the comparison table in table.md (comparisons.csv has COMPARED)
COMPARISON_MARKDOWN = {
    "return_stochastic": "return (stochastic eval)",
    "cost_stochastic": "cost (stochastic eval)",
    "train_return": "return (train)",
    "train_cost": "cost (train)",
}


def comparison_rows(group: pd.DataFrame, pairs: list[tuple[str, str]] | None = None) -> list[str]:
    """The comparison table of one env (rows of ``comparisons.csv``): one row per pair ``A − B`` (all pairs of the
    group, or ``pairs`` in that order), one column per figure of :data:`COMPARISON_MARKDOWN`."""
    if pairs is None:
        pairs = list(dict.fromkeys(zip(group["a"], group["b"], strict=True)))
    rows = []
    for a, b in pairs:
        pair = group[(group["a"] == a) & (group["b"] == b)].set_index("metric")
        if pair.empty:
            raise KeyError(f"no comparison {a} − {b} in the table (its pairs: a before b in the suite's order)")
        rows.append([f"{a} − {b}", *(difference_cell(pair.loc[m]) for m in COMPARISON_MARKDOWN)])
    return markdown_table(["A − B", *COMPARISON_MARKDOWN.values()], rows)


def episodes_note(table: pd.DataFrame) -> str:
    """Where the evaluated figures come from: every run's stored episodes, or ``result.json`` for runs made before
    ``eval_episodes.csv`` was stored (their episodes cannot be recomputed)."""
    finished = int(table["n_seeds"].sum())
    stored = int(table["eval_episodes_stored"].fillna(0).sum())
    if stored == finished:
        return "**Evaluation episodes**: every run's are in its `eval_episodes.csv` (mode, return, cost, length)."
    before = "every run" if stored == 0 else f"{finished - stored} of the {finished} runs"
    return (
        f"**Evaluation episodes not stored** for {before} (runs made before `eval_episodes.csv` was written): their "
        "evaluated means come from `result.json`, and their standard errors from its std over the episodes (ddof 0: "
        "SE = std/√(n − 1)); the episodes themselves cannot be recomputed without the model."
    )


def report_markdown(
    table: pd.DataFrame,
    runs: pd.DataFrame,
    comparisons: pd.DataFrame,
    title: str,
    notes: list[str],
    reference: str | None,
    peer_runs: pd.DataFrame | None = None,
    peers: Any = None,
) -> str:
    """``table.md``: per env the configuration table, the comparison with the peer's figures (when the suite has
    ``peers``: :func:`peer_section`), the per-run table and the comparisons."""
    lines = [f"# {title}", "", *notes, STATISTICS_NOTE, episodes_note(table), ""]
    for env, group in table.groupby("env", sort=False):
        lines += [f"## {env}", "", *config_table(group, reference), ""]
        if peer_runs is not None:
            lines += peer_section(str(env), peer_runs, peers)
        env_runs = runs[runs["env"] == env]
        if len(env_runs):
            lines += [f"### {env}: per run", "", *runs_table_markdown(env_runs), ""]
        env_comparisons = comparisons[comparisons["env"] == env]
        if len(env_comparisons):
            lines += [
                f"### {env}: comparisons (Welch's t-test over seeds; bold: p < 0.05)",
                "",
                *comparison_rows(env_comparisons),
                "",
            ]
    return "\n".join(lines)


def peer_section(env: str, runs: pd.DataFrame, peers: Any) -> list[str]:
    """The Markdown lines of one env's comparison with the peer: per label, the peer's figure (and its cost when it
    publishes one: OmniSafe does, FSRL's curves are read for the return only), our final training window (mean ±
    sample std over seeds), how many seeds reached the figure within the limit, and the mean env steps and one-core
    minutes of those that did."""
    group = runs[runs["env"] == env]
    if group.empty:
        return []
    name = str(group["peer"].iloc[0])
    with_cost = bool(group["peer_cost"].notna().any())
    # FSRL's figures are read off its curves to the unit; OmniSafe prints two decimals
    digits = 0 if (group["peer_return"] == group["peer_return"].round()).all() else 2
    rows = []
    for label, runs_of in group.groupby("label", sort=False):
        returns, costs = summarize(runs_of["train_return"]), summarize(runs_of["train_cost"])
        reached = runs_of["steps_to_peer"].dropna()
        minutes = runs_of["minutes_to_peer"].dropna()
        peer_cost = [number(runs_of["peer_cost"].iloc[0], 2)] if with_cost else []
        rows.append(
            [
                str(label),
                number(runs_of["peer_return"].iloc[0], digits),
                *peer_cost,
                stat_cell(returns.mean, returns.std, returns.ci_low, returns.ci_high, 1),
                stat_cell(costs.mean, costs.std, costs.ci_low, costs.ci_high, 1),
                f"{len(reached)}/{len(runs_of)}",
                f"{reached.mean():,.0f}" if len(reached) else "–",
                number(minutes.mean(), 1) if len(minutes) else "–",
            ]
        )
    header = [
        "algorithm",
        *([f"{name} return", f"{name} cost"] if with_cost else [f"{name} return (train)"]),
        "our return (train)",
        "our cost (train)",
        f"seeds reaching {name}'s figure within the limit",
        "env steps to it (mean)",
        "one-core minutes to it (mean)",
    ]
    lines = [f"### {env}: beside {name}", ""]
    lines += [f"**{name}'s figures**: {peers.what.strip()}. Source: {peers.source(env).strip()}", ""]
    lines += [
        "*Reaching the figure*: the first env step at which the mean of our last "
        f"{WINDOW} training episodes is at least the figure while their mean cost is within the limit; the minutes "
        "are those steps over the run's training steps/s (one run per worker process and one torch thread: one "
        "core, slowed by whatever else ran beside it).",
        "",
    ]
    return lines + markdown_table(header, rows) + [""]
