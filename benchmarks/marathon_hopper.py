"""Marathon benchmark: baseline (fixed step limit 1000) vs dynamic episode-limit curriculum, SB3 PPO on Hopper-v5.

Both methods train for the same number of env steps with the same PPO settings and the same rollout size;
each run saves 20 evenly spaced checkpoints (EvenCheckpointCallback). Every checkpoint is then evaluated on
``--eval-seeds`` seeds without a training limit (stopped at ``--safety-cap``), and the checkpoint selection picks
Last / BestSteps / BestSpeed / BestDistance per run. Printed and written: the median over training runs of Speed,
Distance and Steps of the selected checkpoints for both methods, the per-run PNGs and a comparison PNG.

The dynamic curriculum uses the reference TRPO schedule (N, L) = (160, 125) ... (5, 4000) of "Learning to Run a
Marathon" unchanged; SB3 rollouts stay ``n_steps * n_envs`` steps (fixed-steps mode), so a decision over N
episodes may span several rollouts (the callback warns about the size mismatch, expected here).

    python benchmarks/marathon_hopper.py --timesteps 300000 --train-seeds 3   # ~35 min on one core
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback
from sb3_safe.selection import CheckpointSelection, headline_table
from sb3_safe.marathon.step_limit import make_marathon_env

ENV_ID = "Hopper-v5"
METHODS = ("baseline", "dynamic")
RULES = ("Last", "BestSteps", "BestSpeed", "BestDistance")


def train_run(method: str, seed: int, args: argparse.Namespace, run_dir: str) -> dict:
    """Train one PPO run of ``method`` and save its 20 checkpoints into ``run_dir``."""
    initial_limit = 1000 if method == "baseline" else 125
    env = make_vec_env(lambda: make_marathon_env(ENV_ID, initial_limit), n_envs=args.n_envs, seed=seed)
    env = VecNormalize(env, norm_obs=True, norm_reward=True, gamma=0.99)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=64,
        n_epochs=10,
        learning_rate=3e-4,
        gamma=0.99,
        gae_lambda=0.95,
        clip_range=0.2,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    callbacks = [EvenCheckpointCallback(args.timesteps, n_checkpoints=20, save_path=run_dir, method=method)]
    curriculum = None
    if method == "dynamic":
        curriculum = DynamicLimitCurriculum()  # reference TRPO schedule, K = round(2N/3)
        callbacks.insert(0, curriculum)
    start = time.time()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="rollout size n_steps")
        model.learn(args.timesteps, callback=callbacks)
    info = {"method": method, "seed": seed, "seconds": time.time() - start, "num_timesteps": model.num_timesteps}
    if curriculum is not None:
        info["final_state"] = curriculum.schedule.index
        info["history"] = curriculum.history
    env.close()
    return info


def comparison_plot(checkpoints: pd.DataFrame, selection: dict, path: str, title: str) -> None:
    """Per metric: the selected checkpoints' values per rule, one point per run, medians as bars."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    width = 0.38
    for ax, metric in zip(axes, ("Steps", "Speed", "Distance"), strict=True):
        for m, method in enumerate(METHODS):
            runs = [s for s in selection.values() if s["method"] == method]
            for r, rule in enumerate(RULES):
                values = [s["rules"][rule][metric] for s in runs if s["rules"][rule] is not None]
                x = r + (m - 0.5) * width
                if values:
                    ax.bar(x, np.median(values), width=width * 0.9, color=f"C{m}", alpha=0.5, label=method if r == 0 else None)
                    ax.scatter(np.full(len(values), x), values, color=f"C{m}", s=14, zorder=3)
        ax.set_xticks(range(len(RULES)), RULES, fontsize=8)
        ax.set_title(f"{metric} of the selected checkpoint")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=1_000_000, help="env steps per run (both methods)")
    parser.add_argument("--train-seeds", type=int, default=3, help="training runs per method")
    parser.add_argument("--eval-seeds", type=int, default=10, help="evaluation seeds per checkpoint")
    parser.add_argument("--safety-cap", type=int, default=4000, help="step cap of the unlimited evaluation episodes")
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--n-steps", type=int, default=1024, help="steps per env per rollout")
    parser.add_argument("--workers", type=int, default=1, help="evaluation processes")
    parser.add_argument("--out", default="benchmarks/results/marathon_hopper")
    parser.add_argument("--skip-training", action="store_true", help="reuse the runs already in --out")
    args = parser.parse_args()
    torch.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)

    run_dirs, infos = [], []
    wall_start = time.time()
    for seed in range(args.train_seeds):
        for method in METHODS:
            run_dir = os.path.join(args.out, "runs", f"{method}_s{seed}")
            run_dirs.append(run_dir)
            if args.skip_training:
                continue
            info = train_run(method, seed, args, run_dir)
            infos.append(info)
            print(json.dumps({k: v for k, v in info.items() if k != "history"}), flush=True)
    train_seconds = time.time() - wall_start
    if infos:
        with open(os.path.join(args.out, "training.json"), "w") as file_handler:
            json.dump(infos, file_handler, indent=2)

    selection = CheckpointSelection(
        run_dirs,
        env_id=ENV_ID,
        seeds=range(args.eval_seeds),
        eval_limit=None,
        safety_cap=args.safety_cap,
        n_workers=args.workers,
        progress_bar=True,
    )
    eval_start = time.time()
    result = selection.run(os.path.join(args.out, "selection"))
    eval_seconds = time.time() - eval_start
    table = headline_table(result.summary)
    print(
        f"\nHopper-v5, PPO, {args.timesteps} steps/run, {args.train_seeds} runs/method, {args.eval_seeds} eval seeds, "
        f"unlimited eval capped at {args.safety_cap} steps. Median over runs:"
    )
    print(table.round(3).to_string())
    capped = result.checkpoints.groupby("method")["n_capped"].sum()
    print("capped evaluation episodes per method:", capped.to_dict())
    print(f"training {train_seconds / 60:.1f} min, evaluation {eval_seconds / 60:.1f} min")
    table.round(3).to_csv(os.path.join(args.out, "table.csv"))
    comparison_plot(
        result.checkpoints,
        result.selection,
        os.path.join(args.out, "marathon_hopper.png"),
        f"Hopper-v5 PPO, {args.timesteps} steps/run: baseline (L=1000) vs dynamic curriculum",
    )


if __name__ == "__main__":
    main()
