"""The scale of the cost advantages against the reward advantages under a run's final policy.

For each finished PPO-loop run of a benchmark folder (``<out>/runs/<env>/<label>/seed_<s>/model.zip``), collect one
rollout of the run's own size with its final policy (seeded: 1000 + the run's seed) and record the sample std of the
raw GAE advantages, reward and cost, before any normalisation, and the mean cost per step. With the reward
advantages standardised and the cost advantages only centred (``cost_adv_norm="center"``), the mixed advantage
``(A_r / σ_r − λ A_c) / (1 + λ)`` balances its two terms (the same std) at ``λ = 1 / σ_c``; with both standardised at
``λ = 1`` (``benchmarks/tuning/README.md``, "The cost advantages' scale and the bound on J_c"). The models are not
committed (2.5 MB each); the record this writes is.

    python benchmarks/tuning/penalty_scale/advantage_scale.py <out> [<out> ...] --json <record.json>
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.env_util import make_vec_env

import sb3_safe.tasks  # noqa: F401  (registers the ids)
from sb3_safe.config.algos import get_algo


def measure(run: Path) -> dict:
    config = json.loads((run / "config.json").read_text())
    seed = int(config["seed"])
    hyperparams = config["hyperparams"]
    env = make_vec_env(config["env"], n_envs=int(hyperparams["n_envs"]), seed=1000 + seed)
    model = get_algo(config["algo"]).load(run / "model.zip", env=env, device="cpu")
    model.set_random_seed(1000 + seed)
    model._setup_learn(model.n_steps * model.n_envs, None, reset_num_timesteps=True)
    callback = CallbackList([])
    callback.init_callback(model)
    model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=model.n_steps)
    buffer = model.rollout_buffer
    sigma_r, sigma_c = float(np.std(buffer.advantages)), float(np.std(buffer.cost_advantages))
    return {
        "env": config["env"],
        "label": run.parent.name,
        "seed": seed,
        "cost_adv_norm": hyperparams.get("cost_adv_norm", "center"),
        "sigma_reward_adv": sigma_r,
        "sigma_cost_adv": sigma_c,
        "balance_weight_centred": 1.0 / sigma_c,
        "cost_per_step": float(np.mean(buffer.costs)),
        "final_cost_weight": float(model.lagrange_multiplier),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="+", type=Path, help="benchmark output folders")
    parser.add_argument("--json", type=Path, required=True, help="the record to write")
    parser.add_argument("--labels", nargs="*", default=None, help="only these labels")
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = []
    for out in args.out:
        for run in sorted(out.glob("runs/*/*/seed_*")):
            if (run / "model.zip").is_file() and (args.labels is None or run.parent.name in args.labels):
                rows.append({"folder": out.name, **measure(run)})
                print(rows[-1])
    args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
