"""Learning curves of safe RL runs: episode return and episode cost vs env steps, mean ± std over seeds.

A run folder is anything with a ``progress.csv`` written by SB3's CSV logger: a sweep run
(``<out>/<algo>/<env>/seed_<s>/``, with ``config.json``), an ``sb3-safe run`` folder, or an
``sb3-safe train`` folder (``logs/<algo>/<env>_<n>/``, whose ``<env>/args.yml`` holds the seed). The curves are
SB3's ``rollout/ep_rew_mean`` and ``rollout/ep_cost_mean`` (the mean of the last 100 training episodes) at
``time/total_timesteps``; the cost limit comes from ``train/cost_limit`` (drawn as a curve when it changes,
e.g. under a cost-limit schedule). A third panel shows ``train/cost_weight``, the weight each algorithm's
penalty put on the cost in that iteration (λ, χ, φ, ...; docs/algorithms/common.rst), when the runs logged it:
it is where a penalty that rises too slowly or too far shows. One PNG per env, one line per algorithm (and
override), shaded ± std.
The Agg backend is used, so no display is needed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

STEP_KEY = "time/total_timesteps"
RETURN_KEY = "rollout/ep_rew_mean"
COST_KEY = "rollout/ep_cost_mean"
LIMIT_KEY = "train/cost_limit"
WEIGHT_KEY = "train/cost_weight"


@dataclass
class RunCurve:
    """The curves of one run."""

    run_dir: Path
    algo: str
    env: str
    label: str
    seed: int | None
    steps: np.ndarray
    returns: np.ndarray
    costs: np.ndarray | None
    limit_steps: np.ndarray | None
    limits: np.ndarray | None
    weight_steps: np.ndarray | None = None
    weights: np.ndarray | None = None
    #: a run with k constraints: ``rollout/ep_cost_mean_<i>`` and the last ``train/cost_limit_<i>`` of each
    constraint_costs: list[np.ndarray] | None = None
    constraint_limits: list[float] | None = None


def find_run_dirs(paths: list[str | Path]) -> list[Path]:
    """Every folder with a ``progress.csv`` at or under ``paths`` (a sweep folder expands to its runs)."""
    found: list[Path] = []
    for path in map(Path, paths):
        if not path.exists():
            raise FileNotFoundError(f"run folder {path} does not exist.")
        if (path / "progress.csv").is_file():
            found.append(path)
        else:
            found.extend(sorted(p.parent for p in path.rglob("progress.csv")))
    if not found:
        raise FileNotFoundError(
            f"no progress.csv under {', '.join(map(str, paths))}: give run folders of sb3-safe train, run or sweep."
        )
    return list(dict.fromkeys(found))


def _run_meta(run_dir: Path) -> tuple[str, str, str, int | None]:
    """(algo, env, label, seed) of a run folder."""
    config = run_dir / "config.json"
    if config.is_file():  # sweep / sb3-safe run
        data = json.loads(config.read_text())
        label = data.get("label") or data["algo"] + (f"/{data['override']}" if data.get("override") else "")
        return data["algo"], data["env"], label, data.get("seed")
    # sb3-safe train (rl-zoo3 layout): logs/<algo>/<env>_<n>/<env>/args.yml

    for args_file in run_dir.glob("*/args.yml"):
        args = yaml.load(args_file.read_text(), Loader=yaml.UnsafeLoader)  # our own file; the zoo dumps an OrderedDict
        return str(args["algo"]), str(args["env"]), str(args["algo"]), args.get("seed")
    env = run_dir.name.rsplit("_", 1)[0]
    return run_dir.parent.name, env, run_dir.parent.name, None


def load_run(run_dir: str | Path) -> RunCurve:
    """Read the curves of one run folder."""
    run_dir = Path(run_dir)
    progress = pd.read_csv(run_dir / "progress.csv")
    if STEP_KEY not in progress or RETURN_KEY not in progress:
        raise ValueError(f"{run_dir}/progress.csv has no {RETURN_KEY!r} column (no episode finished during training?).")
    algo, env, label, seed = _run_meta(run_dir)
    rows = progress.dropna(subset=[STEP_KEY, RETURN_KEY])
    costs = rows[COST_KEY].to_numpy(float) if COST_KEY in rows else None
    if costs is None or not np.isfinite(costs).any():  # SB3's own algorithms (SAC) log no cost: the episode log has it
        costs = _episode_cost_means(run_dir / "episodes.csv", rows[STEP_KEY].to_numpy(float))
    constraint_costs, constraint_limits = _constraint_curves(progress, rows)
    limit_rows = progress.dropna(subset=[STEP_KEY, LIMIT_KEY]) if LIMIT_KEY in progress else None
    weight_rows = progress.dropna(subset=[STEP_KEY, WEIGHT_KEY]) if WEIGHT_KEY in progress else None
    if weight_rows is not None and weight_rows.empty:
        weight_rows = None
    return RunCurve(
        run_dir=run_dir,
        algo=algo,
        env=env,
        label=label,
        seed=seed,
        steps=rows[STEP_KEY].to_numpy(float),
        returns=rows[RETURN_KEY].to_numpy(float),
        costs=costs,
        limit_steps=None if limit_rows is None or limit_rows.empty else limit_rows[STEP_KEY].to_numpy(float),
        limits=None if limit_rows is None or limit_rows.empty else limit_rows[LIMIT_KEY].to_numpy(float),
        weight_steps=None if weight_rows is None else weight_rows[STEP_KEY].to_numpy(float),
        weights=None if weight_rows is None else weight_rows[WEIGHT_KEY].to_numpy(float),
        constraint_costs=constraint_costs,
        constraint_limits=constraint_limits,
    )


def _constraint_curves(progress: pd.DataFrame, rows: pd.DataFrame) -> tuple[list[np.ndarray] | None, list[float] | None]:
    """A k-constraint run's cost curves (``rollout/ep_cost_mean_<i>`` on ``rows``) and limits
    (``train/cost_limit_<i>``, the last logged), or ``(None, None)`` for a one-constraint run."""
    k = 0
    while f"{COST_KEY}_{k}" in progress:
        k += 1
    if k == 0:
        return None, None
    costs = [rows[f"{COST_KEY}_{i}"].to_numpy(float) for i in range(k)]
    limits = []
    for i in range(k):
        logged = progress[f"{LIMIT_KEY}_{i}"].dropna() if f"{LIMIT_KEY}_{i}" in progress else pd.Series(dtype=float)
        limits.append(float(logged.iloc[-1]) if len(logged) else float("nan"))
    return costs, limits


def _episode_cost_means(episodes_csv: Path, steps: np.ndarray, window: int = 100) -> np.ndarray | None:
    """At each of ``steps``: the mean cost of the last ``window`` episodes that ended by then (the window of
    ``rollout/ep_cost_mean``), from a run's episode log (``episodes.csv``: timesteps, return, length, cost); None
    without one, NaN before the first episode."""
    if not episodes_csv.is_file():
        return None
    episodes = pd.read_csv(episodes_csv)
    if "cost" not in episodes or "timesteps" not in episodes or episodes.empty:
        return None
    episodes = episodes.sort_values("timesteps", kind="stable")
    ends, costs = episodes["timesteps"].to_numpy(float), episodes["cost"].to_numpy(float)
    sums = np.concatenate([[0.0], np.cumsum(costs)])
    done = np.searchsorted(ends, steps, side="right")
    first = np.maximum(done - window, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(done > 0, (sums[done] - sums[first]) / (done - first), np.nan)


def _plot_costs(ax: Any, grid: np.ndarray, curves: list[tuple[np.ndarray, np.ndarray | None]], name: str, color: Any) -> None:
    """One configuration's mean cost curve over its seeds (± std), from the seeds whose curve has data."""
    with_cost = [(steps, costs) for steps, costs in curves if costs is not None and np.isfinite(costs).any()]
    if with_cost:
        xs = [steps[np.isfinite(costs)] for steps, costs in with_cost]
        ys = [costs[np.isfinite(costs)] for _, costs in with_cost]
        mean, std = _mean_std(grid, xs, ys)
        ax.plot(grid, mean, label=name, color=color)
        ax.fill_between(grid, mean - std, mean + std, alpha=0.2, color=color)


def _finish_cost_axes(
    cost_axes: list[Any], env: str, k: int, cost_limit: float | list[float] | None, limit_run: RunCurve | None
) -> None:
    """Titles and limits of the cost panels (drawn last, so that the limit's legend entry follows the algorithms'):
    one panel with the run's limit, or one per constraint with its own."""
    for index, ax_cost in enumerate(cost_axes):
        if k:
            limits = None if limit_run is None else limit_run.constraint_limits
            limit = cost_limit[index] if isinstance(cost_limit, (list, tuple)) else None
            if limit is None and limits is not None and np.isfinite(limits[index]):
                limit = limits[index]
            if limit is not None:
                ax_cost.axhline(limit, color="r", linestyle="--", label=f"cost limit {limit:g}")
            title = f"{env}: cost {index}"
        else:
            _draw_limit(ax_cost, cost_limit if not isinstance(cost_limit, (list, tuple)) else None, limit_run)
            title = f"{env}: episode cost"
        ax_cost.set(title=title, xlabel="env steps", ylabel="cost (mean of last 100 episodes)")
        if not ax_cost.lines:
            ax_cost.text(0.5, 0.5, "no episode cost logged", ha="center", va="center", transform=ax_cost.transAxes)


def _cost_curve(run: RunCurve, index: int, k: int) -> np.ndarray | None:
    """Cost panel ``index``'s curve of ``run``: its constraint's (k constraints) or its one cost curve."""
    if k == 0:
        return run.costs
    return None if run.constraint_costs is None or index >= len(run.constraint_costs) else run.constraint_costs[index]


def _mean_std(grid: np.ndarray, xs: list[np.ndarray], ys: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    values = np.stack([np.interp(grid, x, y) for x, y in zip(xs, ys, strict=True)])
    return values.mean(axis=0), values.std(axis=0)


def _draw_limit(ax: Any, cost_limit: float | None, run: RunCurve | None) -> None:
    """The cost limit on the cost panel: ``cost_limit``, else the one a run logged (a curve when it changed)."""
    if cost_limit is not None:
        ax.axhline(cost_limit, color="r", linestyle="--", label=f"cost limit {cost_limit:g}")
    elif run is not None and run.limits is not None:
        if np.ptp(run.limits) > 0:
            ax.plot(run.limit_steps, run.limits, "r--", label="cost limit (scheduled)")
        else:
            ax.axhline(run.limits[0], color="r", linestyle="--", label=f"cost limit {run.limits[0]:g}")


def _steps_label(x: float, _position: Any = None) -> str:
    """An env-step tick: ``0``, ``250k``, ``1.5M``."""
    if abs(x) >= 1e6:
        return f"{x / 1e6:g}M"
    return f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


def plot_learning_curves(
    run_dirs: list[str | Path], out_dir: str | Path, cost_limit: float | list[float] | None = None, n_points: int = 200
) -> list[Path]:
    """Write ``<out_dir>/<env>.png`` for every env of the runs; return the PNG paths.

    :param run_dirs: run folders, or folders containing them (e.g. a sweep folder)
    :param out_dir: where the PNGs go
    :param cost_limit: the limit to draw (None: from each run's ``train/cost_limit``; not drawn if unknown); a list
        of k limits for runs with k constraints, which get one cost panel each
    :param n_points: points of the common step grid on which seeds are averaged
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    runs = [load_run(d) for d in find_run_dirs(list(run_dirs))]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for env in dict.fromkeys(r.env for r in runs):
        env_runs = [r for r in runs if r.env == env]
        weighted = any(r.weights is not None for r in env_runs)
        k = max((len(r.constraint_costs) for r in env_runs if r.constraint_costs is not None), default=0)
        n_cost_panels = max(k, 1)  # one cost panel per constraint
        n_panels = 1 + n_cost_panels + int(weighted)
        fig, axes = plt.subplots(1, n_panels, figsize=(5.5 * n_panels, 4.8))
        ax_ret, cost_axes = axes[0], list(axes[1 : 1 + n_cost_panels])
        ax_weight = axes[-1] if weighted else None
        limit_run: RunCurve | None = None
        for label in dict.fromkeys(r.label for r in env_runs):
            group = [r for r in env_runs if r.label == label and len(r.steps) > 0]
            if not group:
                continue
            # average where every seed has data: from the latest first point to the earliest last point
            lo, hi = max(r.steps[0] for r in group), min(r.steps[-1] for r in group)
            grid = np.linspace(lo, hi, n_points) if hi > lo else np.array([hi])
            name = f"{label} ({len(group)} seed{'s' if len(group) > 1 else ''})"
            mean, std = _mean_std(grid, [r.steps for r in group], [r.returns for r in group])
            (line,) = ax_ret.plot(grid, mean, label=name)
            ax_ret.fill_between(grid, mean - std, mean + std, alpha=0.2, color=line.get_color())
            for index, ax_cost in enumerate(cost_axes):
                _plot_costs(ax_cost, grid, [(r.steps, _cost_curve(r, index, k)) for r in group], name, line.get_color())
            with_weight = [(r.weight_steps, r.weights) for r in group if r.weight_steps is not None and r.weights is not None]
            if ax_weight is not None and with_weight:
                mean, std = _mean_std(grid, [x for x, _ in with_weight], [y for _, y in with_weight])
                ax_weight.plot(grid, mean, label=name, color=line.get_color())
                ax_weight.fill_between(grid, mean - std, mean + std, alpha=0.2, color=line.get_color())
            if limit_run is None:
                limit_run = next((r for r in group if r.limits is not None or r.constraint_limits is not None), None)
        ax_ret.set(title=f"{env}: episode return", xlabel="env steps", ylabel="return (mean of last 100 episodes)")
        _finish_cost_axes(cost_axes, env, k, cost_limit, limit_run)
        if ax_weight is not None:
            ax_weight.set(title=f"{env}: cost weight", xlabel="env steps", ylabel="cost weight of the penalty (λ, χ, φ, ...)")
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.xaxis.set_major_formatter(FuncFormatter(_steps_label))  # 800k, not 800000 (labels that run together)
        # one legend for the figure, below the panels: the algorithms, then the limit
        handles, names = ax_ret.get_legend_handles_labels()
        for ax in cost_axes:
            for handle, name in zip(*ax.get_legend_handles_labels(), strict=True):
                if name.startswith("cost limit") and name not in names:
                    handles.append(handle)
                    names.append(name)
        if handles:
            fig.legend(handles, names, loc="lower center", ncol=min(len(handles), 8), fontsize=8, frameon=False)
        rows = -(-len(handles) // 8) if handles else 0
        fig.tight_layout(rect=(0, 0.05 * rows + 0.02 * bool(rows), 1, 1))
        path = out_dir / f"{env}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
