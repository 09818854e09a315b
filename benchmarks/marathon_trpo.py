"""Marathon benchmark with TRPO on Hopper: baseline (fixed limit 1000) vs static vs dynamic episode-limit curriculum.

Reproduces the set-up of "Learning to Run a Marathon: Avoid Overfitting to Speed" (its Table 3, TRPO) with
sb3-contrib's TRPO at a smaller budget. Every method trains ``--timesteps`` env steps per run with the same TRPO
settings; each run saves 20 evenly spaced checkpoints; every checkpoint is then evaluated on ``--eval-seeds``
seeds without a step limit (stopped at ``--safety-cap``) by ``CheckpointSelection`` (what ``sb3-safe select``
runs), which picks Last / BestSteps / BestSpeed / BestDistance per run.

Settings (``config.json`` records all of them; ``docs/marathon.rst`` discusses what differs from the paper):

- batches of whole episodes (``EpisodeBatchTRPO``): N = 20 episodes per update for the baseline, the
  curricula's N otherwise (static 20 -> 10 at half of the env steps, dynamic 160 / 80 / 40 / 20 / 10 / 5);
  ``--n-envs`` envs step together and a batch ends when the N-th episode ends (running episodes continue into the
  next batch), or at the capacity ``--capacity`` steps per env;
- gamma 0.995, GAE lambda 0.98, TRPO step size (KL target) 0.003, advantages normalised;
- policy: tanh MLP with hidden sizes int(sqrt(d_o*10 * d_a*10)) and d_a*10, value function: tanh MLP with
  int(sqrt(d_o*10*5)) and 5 (paper §4.1), state-independent log-std initialised at -0.5 (variance e^-1);
- the step count as an extra observation (``time_feature`` 1e-3) and an episode cut by the step limit treated as
  terminal (no bootstrapping), as in the TRPO code the paper builds on (pat-coady/trpo, paper §4.1);
- observations normalised by ``VecNormalize`` (the time feature included), returns scaled by its running std.

Each run writes ``runs/<method>_s<seed>/`` (checkpoints, ``training.json`` when the training finished) and
``selection/<method>_s<seed>/`` (``episodes.csv``, ``checkpoints.csv``, ``selection.json``, ``plots/``); runs
whose files exist are skipped, so the script resumes after an interruption (an unfinished run is restarted).
Runs are interleaved by seed (seed 0 of every method first). At the end, or with ``--aggregate-only``:
``table.csv`` / ``table.md`` (the paper's layout, the mean, sample std and 95 % t-interval over runs, and Welch's
t-tests between the methods, also in ``comparisons.csv``), ``per_run.csv``, ``distance_vs_speed.png``,
``summary.json`` and ``files.sha256`` (the digests of the raw per-run files).

    python benchmarks/marathon_trpo.py                        # 3 methods x 3 seeds x 3M steps (several hours)
    python benchmarks/marathon_trpo.py --timesteps 100000 --train-seeds 1 --out /tmp/marathon_smoke
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import time
import warnings
from typing import Any

import numpy as np
import pandas as pd
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

import sb3_safe
from sb3_safe.benchmarking.digests import write_digests
from sb3_safe.callbacks import DynamicLimitCurriculum, EvenCheckpointCallback, StaticLimitCurriculum
from sb3_safe.marathon import EpisodeBatchTRPO
from sb3_safe.selection import (
    CheckpointSelection,
    aggregate_checkpoints,
    format_comparisons,
    format_paper_table,
    format_statistics_table,
    method_comparisons,
    paper_table,
    plot_methods,
    select_checkpoints,
)
from sb3_safe.marathon.step_limit import make_marathon_env

METHODS = ("baseline", "static", "dynamic")
#: the raw files of the results folder, listed with their digests in files.sha256 (sb3_safe.benchmarking.digests)
RAW_FILES = ("config.json", "selection/*/episodes.csv", "selection/*/training.json", "runs/*/*")
N_CHECKPOINTS = 20


def network_sizes(obs_dim: int, act_dim: int) -> dict[str, list[int]]:
    """Hidden layer sizes of the paper's §4.1 (policy and value function, two hidden layers each)."""
    return {
        "pi": [int(math.sqrt(obs_dim * 10 * act_dim * 10)), act_dim * 10],
        "vf": [int(math.sqrt(obs_dim * 10 * 5)), 5],
    }


def make_config(args: argparse.Namespace) -> dict[str, Any]:
    """Every setting of the benchmark (written to ``config.json``)."""
    probe = make_marathon_env(args.env, 1000, time_feature=args.time_feature)
    obs_dim, act_dim = probe.observation_space.shape[0], probe.action_space.shape[0]
    probe.close()
    return {
        "env_id": args.env,
        "methods": list(METHODS),
        "timesteps_per_run": args.timesteps,
        "train_seeds": list(range(args.train_seeds)),
        "n_checkpoints": N_CHECKPOINTS,
        "algorithm": "sb3_safe.marathon.EpisodeBatchTRPO (sb3-contrib TRPO, batches of whole episodes)",
        "n_envs": args.n_envs,
        "capacity_steps_per_env": args.capacity,
        "episodes_per_batch": {"baseline": 20, "static": [20, 10], "dynamic": [160, 80, 40, 20, 10, 5]},
        "step_limits": {"baseline": 1000, "static": [1000, 2000], "dynamic": [125, 250, 500, 1000, 2000, 4000]},
        "static_switch": "at the first batch end with num_timesteps >= 0.5 * timesteps_per_run",
        "dynamic_rule": "advance when more than round(2N/3) of a batch's N episodes ran the full limit",
        "trpo": {
            "gamma": 0.995,
            "gae_lambda": 0.98,
            "target_kl": args.target_kl,
            "normalize_advantage": True,
            "cg_max_steps": 15,
            "cg_damping": 0.1,
            "line_search_shrinking_factor": 0.8,
            "line_search_max_iter": 10,
            "n_critic_updates": 10,
            "critic_batch_size": 256,
            "critic_learning_rate": args.critic_lr,
            "critic_optimizer": "Adam (fused)",
        },
        "policy": {
            "obs_dim": obs_dim,
            "act_dim": act_dim,
            "net_arch": network_sizes(obs_dim, act_dim),
            "activation": "tanh",
            "log_std_init": -0.5,
            "ortho_init": False,
        },
        "env": {
            "time_feature": args.time_feature,
            "truncation_as_terminal": not args.bootstrap_limit,
            "vecnormalize": {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0, "gamma": 0.995},
        },
        "evaluation": {
            "seeds": list(range(args.eval_seeds)),
            "eval_limit": None,
            "safety_cap": args.safety_cap,
            "deterministic": True,
            "distance_rule": "product_of_means",
        },
        "torch_threads": 1,
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "stable_baselines3": __import__("stable_baselines3").__version__,
            "sb3_contrib": __import__("sb3_contrib").__version__,
            "gymnasium": __import__("gymnasium").__version__,
            "mujoco": __import__("mujoco").__version__,
            "sb3_safe": sb3_safe.__version__,
        },
    }


class Progress(BaseCallback):
    """Prints one line every ``every`` env steps: steps/s, curriculum limit, mean episode length."""

    def __init__(self, label: str, every: int = 250_000) -> None:
        super().__init__()
        self.label, self.every = label, every
        self._next = every
        self._start = 0.0

    def _on_training_start(self) -> None:
        self._start = time.time()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            lengths = [e["l"] for e in self.model.ep_info_buffer]
            limit = self.training_env.env_method("get_step_limit", indices=[0])[0]
            rate = self.num_timesteps / max(time.time() - self._start, 1e-9)
            print(
                f"  {self.label}: {self.num_timesteps:,} steps, {rate:,.0f} steps/s, limit {limit}, "
                f"N {getattr(self.model, 'episodes_per_batch', '-')}, mean ep length {np.mean(lengths):.0f}, "
                f"updates {self.model._n_updates}",
                flush=True,
            )
        return True


def train_run(method: str, seed: int, config: dict[str, Any], run_dir: str) -> dict[str, Any]:
    """Train one run and save its checkpoints into ``run_dir``; returns the training record."""
    env_cfg, trpo, pol = config["env"], config["trpo"], config["policy"]
    initial_limit = {"baseline": 1000, "static": 1000, "dynamic": 125}[method]

    def make() -> Any:
        return make_marathon_env(
            config["env_id"],
            initial_limit,
            truncation_as_terminal=env_cfg["truncation_as_terminal"],
            time_feature=env_cfg["time_feature"],
        )

    env = make_vec_env(make, n_envs=config["n_envs"], seed=seed)
    env = VecNormalize(env, **env_cfg["vecnormalize"])
    policy_kwargs = {
        "net_arch": pol["net_arch"],
        "activation_fn": torch.nn.Tanh,
        "log_std_init": pol["log_std_init"],
        "ortho_init": pol["ortho_init"],
        "optimizer_kwargs": {"fused": True},
    }
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="You have specified a mini-batch size")
        model = EpisodeBatchTRPO(
            "MlpPolicy",
            env,
            n_steps=config["capacity_steps_per_env"],
            episodes_per_batch=20,
            gamma=trpo["gamma"],
            gae_lambda=trpo["gae_lambda"],
            target_kl=trpo["target_kl"],
            normalize_advantage=trpo["normalize_advantage"],
            cg_max_steps=trpo["cg_max_steps"],
            cg_damping=trpo["cg_damping"],
            line_search_shrinking_factor=trpo["line_search_shrinking_factor"],
            line_search_max_iter=trpo["line_search_max_iter"],
            n_critic_updates=trpo["n_critic_updates"],
            batch_size=trpo["critic_batch_size"],
            learning_rate=trpo["critic_learning_rate"],
            policy_kwargs=policy_kwargs,
            seed=seed,
            device="cpu",
            verbose=0,
        )
    timesteps = config["timesteps_per_run"]
    curriculum = None
    if method == "dynamic":
        curriculum = DynamicLimitCurriculum()  # (160, 125) ... (5, 4000), advance if > round(2N/3) reached
    elif method == "static":
        curriculum = StaticLimitCurriculum(switch_fraction=0.5, total_timesteps=timesteps)  # (20, 1000) -> (10, 2000)
    callbacks: list[BaseCallback] = [] if curriculum is None else [curriculum]
    checkpoints = EvenCheckpointCallback(timesteps, n_checkpoints=N_CHECKPOINTS, save_path=run_dir, method=method)
    callbacks += [checkpoints, Progress(f"{method}_s{seed}")]
    start_wall, start_cpu = time.time(), time.process_time()
    model.learn(timesteps, callback=callbacks)
    wall, cpu = time.time() - start_wall, time.process_time() - start_cpu
    record: dict[str, Any] = {
        "method": method,
        "seed": seed,
        "num_timesteps": int(model.num_timesteps),
        "n_updates": int(model._n_updates),
        "episodes": int(checkpoints.n_episodes),
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "steps_per_second_wall": model.num_timesteps / wall,
        "steps_per_second_cpu": model.num_timesteps / cpu,
    }
    if curriculum is not None:
        record["final_state"] = curriculum.schedule.index
        record["final_limit"] = curriculum.schedule.step_limit
        record["history"] = [list(h) for h in curriculum.history]
    else:
        record["final_state"], record["final_limit"], record["history"] = 0, 1000, [[0, 0]]
    env.close()
    return record


def evaluate_run(run_dir: str, config: dict[str, Any], out_dir: str) -> float:
    """``CheckpointSelection`` on one run (what ``sb3-safe select RUN_DIR`` does); returns the seconds it took."""
    ev = config["evaluation"]
    start = time.time()
    selection = CheckpointSelection(
        [run_dir],
        env_id=config["env_id"],
        seeds=ev["seeds"],
        eval_limit=ev["eval_limit"],
        safety_cap=ev["safety_cap"],
        deterministic=ev["deterministic"],
        distance_rule=ev["distance_rule"],
        n_bootstrap=0,
        progress_bar=False,
    )
    selection.run(out_dir)
    return time.time() - start


def run_names(config: dict[str, Any]) -> list[tuple[str, int, str]]:
    """``(method, seed, name)`` interleaved by seed: seed 0 of every method, then seed 1, ..."""
    return [(m, s, f"{m}_s{s}") for s in config["train_seeds"] for m in METHODS]


def aggregate(out: str) -> dict[str, Any] | None:
    """Tables and plot from the per-run files under ``out``; returns the summary (None if no run is complete)."""
    with open(os.path.join(out, "config.json")) as fh:
        config = json.load(fh)
    episodes, records = [], {}
    for _, _, name in run_names(config):
        sel_dir = os.path.join(out, "selection", name)
        training = os.path.join(out, "selection", name, "training.json")
        if not (os.path.exists(os.path.join(sel_dir, "selection.json")) and os.path.exists(training)):
            continue
        episodes.append(pd.read_csv(os.path.join(sel_dir, "episodes.csv")))
        with open(training) as fh:
            records[name] = json.load(fh)
    if not episodes:
        return None
    table_inputs = recompute(pd.concat(episodes, ignore_index=True))
    checkpoints, selection, table = table_inputs["checkpoints"], table_inputs["selection"], table_inputs["table"]
    table.to_csv(os.path.join(out, "table.csv"), index=False)
    comparisons = method_comparisons(selection)
    comparisons.to_csv(os.path.join(out, "comparisons.csv"), index=False)
    with open(os.path.join(out, "table.md"), "w") as fh:
        fh.write(table_markdown(table, comparisons))
    per_run = per_run_table(selection, records, checkpoints)
    per_run.to_csv(os.path.join(out, "per_run.csv"), index=False)
    plot_methods(
        checkpoints,
        selection,
        os.path.join(out, "distance_vs_speed.png"),
        title=f"{config['env_id']}, TRPO, {config['timesteps_per_run']:,} steps/run: Distance vs Speed per checkpoint "
        "(square: Last, star: BestDistance, x: some seeds capped)",
    )
    steps = sum(r["num_timesteps"] for r in records.values())
    summary = {
        "complete_runs": sorted(records),
        "missing_runs": [n for _, _, n in run_names(config) if n not in records],
        "total_env_steps": steps,
        "train_wall_seconds": sum(r["wall_seconds"] for r in records.values()),
        "train_cpu_seconds": sum(r["cpu_seconds"] for r in records.values()),
        "eval_wall_seconds": sum(r.get("eval_seconds", 0.0) for r in records.values()),
        "steps_per_second_wall": steps / sum(r["wall_seconds"] for r in records.values()),
        "steps_per_second_cpu": steps / sum(r["cpu_seconds"] for r in records.values()),
        "eval_episodes": int(sum(len(e) for e in episodes)),
        "capped_eval_episodes": int(sum(int(e["capped"].sum()) for e in episodes)),
    }
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    write_digests(out, RAW_FILES)
    return summary


#: what table.md says about its statistics
STATISTICS_NOTE = (
    "Statistics over the runs of a method (one value per run: the metric of the checkpoint the rule selects). The "
    "paper's layout: median (min–max). Below it: mean ± sample std (ddof 1) [95 % Student-t interval of the mean, "
    "mean ± t(0.975, n − 1)·sd/√n]. Comparisons: Welch's two-sided t-test over runs of the difference of the means "
    "A − B with its 95 % interval; **bold**: p < 0.05, every other difference is within noise. Hopper has no cost "
    "limit here (its cost is 0), so there is no feasibility verdict."
)


def table_markdown(table: pd.DataFrame, comparisons: pd.DataFrame) -> str:
    """``table.md``: the paper's layout, the statistics over runs and the comparisons of the methods."""
    return (
        "\n\n".join(
            [
                STATISTICS_NOTE,
                "Median (min–max) over runs:\n\n" + format_paper_table(table),
                "Mean ± sd [95 % CI] over runs:\n\n" + format_statistics_table(table),
                "Comparisons (Welch's t-test over runs):\n\n" + format_comparisons(comparisons),
            ]
        )
        + "\n"
    )


def recompute(episodes: pd.DataFrame) -> dict[str, Any]:
    """Checkpoint aggregates, per-run selection and the paper-layout table from the evaluation episodes."""
    checkpoints = aggregate_checkpoints(episodes, "product_of_means")
    selection = select_checkpoints(checkpoints, N_CHECKPOINTS)
    return {"checkpoints": checkpoints, "selection": selection, "table": paper_table(selection)}


def per_run_table(selection: dict[str, Any], records: dict[str, Any], checkpoints: pd.DataFrame) -> pd.DataFrame:
    """One row per run: budget, curriculum progress and the four selections (checkpoint, Speed, Distance, Steps)."""
    rows = []
    for name, run in selection.items():
        record = records.get(name, {})
        row: dict[str, Any] = {
            "run": name,
            "method": run["method"],
            "seed": record.get("seed"),
            "num_timesteps": record.get("num_timesteps"),
            "n_updates": record.get("n_updates"),
            "train_episodes": record.get("episodes"),
            "final_limit": record.get("final_limit"),
            "limit_reached_at": " ".join(f"{t}" for t, _ in record.get("history", [])[1:]),
            "train_minutes": round(record.get("wall_seconds", float("nan")) / 60, 1),
            "eval_minutes": round(record.get("eval_seconds", float("nan")) / 60, 1),
            "capped_eval_episodes": int(checkpoints.loc[checkpoints["run"] == name, "n_capped"].sum()),
        }
        for rule, picked in run["rules"].items():
            for key in ("checkpoint", "Speed", "Distance", "Steps"):
                row[f"{rule}_{key}"] = None if picked is None else picked[key]
        rows.append(row)
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--timesteps", type=int, default=3_000_000, help="env steps per run (all methods)")
    parser.add_argument("--train-seeds", type=int, default=3, help="training runs per method")
    parser.add_argument("--eval-seeds", type=int, default=10, help="evaluation seeds per checkpoint")
    parser.add_argument("--safety-cap", type=int, default=10_000, help="step cap of the unlimited evaluation episodes")
    parser.add_argument("--n-envs", type=int, default=16, help="envs stepped together (one batched policy forward)")
    parser.add_argument("--capacity", type=int, default=4000, help="buffer capacity in steps per env")
    parser.add_argument("--target-kl", type=float, default=0.003, help="TRPO step size (KL target)")
    parser.add_argument("--critic-lr", type=float, default=2e-3, help="Adam learning rate of the value function")
    parser.add_argument("--time-feature", type=float, default=1e-3, help="step-count observation scale (0: none)")
    parser.add_argument("--bootstrap-limit", action="store_true", help="bootstrap at the limit (SB3) instead of terminal")
    parser.add_argument("--out", default="benchmarks/results/marathon_hopper_trpo")
    parser.add_argument("--aggregate-only", action="store_true", help="only rebuild the tables from the per-run files")
    args = parser.parse_args()
    args.time_feature = args.time_feature or None
    torch.set_num_threads(1)
    config_path = os.path.join(args.out, "config.json")
    if args.aggregate_only and not os.path.exists(config_path):
        raise SystemExit(f"--aggregate-only: no benchmark results in {args.out} ({config_path} not found)")
    os.makedirs(args.out, exist_ok=True)
    if not args.aggregate_only:
        config = make_config(args)
        if os.path.exists(config_path):
            with open(config_path) as fh:
                previous = json.load(fh)
            changed = {k for k in config if k not in ("versions", "train_seeds") and previous.get(k) != config[k]}
            if changed:
                raise SystemExit(f"{config_path} holds other settings ({sorted(changed)}): use another --out")
            config["train_seeds"] = sorted(set(previous["train_seeds"]) | set(config["train_seeds"]))
        with open(config_path, "w") as fh:
            json.dump(config, fh, indent=2)
        print(f"sb3_safe from {os.path.dirname(sb3_safe.__file__)}; config: {config_path}", flush=True)
        for method, seed, name in run_names(config):
            if seed >= args.train_seeds:
                continue
            run_dir = os.path.join(args.out, "runs", name)
            sel_dir = os.path.join(args.out, "selection", name)
            training_path = os.path.join(sel_dir, "training.json")
            if os.path.exists(os.path.join(sel_dir, "selection.json")) and os.path.exists(training_path):
                print(f"{name}: done, skipped", flush=True)
                continue
            record_path = os.path.join(run_dir, "training.json")
            if not os.path.exists(record_path):
                shutil.rmtree(run_dir, ignore_errors=True)  # an interrupted run restarts from scratch
                print(f"{name}: training {config['timesteps_per_run']:,} steps", flush=True)
                record = train_run(method, seed, config, run_dir)
                with open(record_path, "w") as fh:
                    json.dump(record, fh, indent=2)
            with open(record_path) as fh:
                record = json.load(fh)
            print(
                f"{name}: trained in {record['wall_seconds'] / 60:.1f} min ({record['steps_per_second_wall']:,.0f} "
                f"steps/s wall, {record['steps_per_second_cpu']:,.0f} CPU), final limit {record['final_limit']}; evaluating",
                flush=True,
            )
            shutil.rmtree(sel_dir, ignore_errors=True)
            record["eval_seconds"] = evaluate_run(run_dir, config, sel_dir)
            with open(training_path, "w") as fh:  # written last: marks the run as complete
                json.dump(record, fh, indent=2)
            print(f"{name}: evaluated in {record['eval_seconds'] / 60:.1f} min", flush=True)
            aggregate(args.out)
    summary = aggregate(args.out)
    if summary is None:
        print("no complete run yet")
        return
    with open(os.path.join(args.out, "table.md")) as fh:
        print(fh.read())
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
