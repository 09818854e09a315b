"""Why PPOLag's paper profile stays at zero return after its cost collapse: continue a collapsed run with the cost
advantages standardised (the paper profile, SafePO-legacy) or only centred (OmniSafe), everything else equal.

The benchmark's PPOLag run on SafeBallCircle-v1 (``sb3-safe benchmark paper``, benchmarks/README.md, "Learning
benchmark") drives its cost to 0 and keeps a return near 0 for the rest of the budget while λ decays slowly. With
every cost of a rollout at 0, the cost advantages are only the cost critic's residual errors; standardising
scales them to unit variance, and with λ/(1 + λ) ≈ 0.6 the actor follows them. This script loads the final model
of such a run (λ and the critics included), and for each normalisation continues it with a fresh schedule (std
0.509 → 0.01 and lr 3e-4 → 0 over the continuation) on the same seed, then prints λ and the last 100 training
episodes' return and cost:

    python benchmarks/lagrangian_recovery.py RUN_DIR/model.zip --timesteps 150000 --modes standardize center \
        --out benchmarks/results/lagrangian_recovery.json

``--out`` writes the figures it prints (and the settings) as JSON; benchmarks/README.md quotes that file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env

import sb3_safe


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model", help="model.zip of a PPOLag run (the benchmark's runs/<env>/PPOLag/seed_<s>/)")
    parser.add_argument("--env", default="SafeBallCircle-v1")
    parser.add_argument("--n-envs", type=int, default=10)
    parser.add_argument("--timesteps", type=int, default=150_000, help="env steps of each continuation")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--modes", nargs="+", default=["standardize", "center"], help="cost_adv_norm values to try")
    parser.add_argument("--out", default=None, help="write the results as JSON to this file")
    args = parser.parse_args()
    th.set_num_threads(1)
    results = []
    for mode in args.modes:
        env = make_vec_env(args.env, n_envs=args.n_envs, seed=args.seed)
        model = sb3_safe.PPOLag.load(args.model, env=env, device="cpu")
        model.cost_adv_norm = mode
        model.set_random_seed(args.seed)
        start = model.penalty_state.value
        started = time.process_time()
        model.learn(args.timesteps, reset_num_timesteps=True)
        returns = [e["r"] for e in model.ep_info_buffer]
        result = {
            "cost_adv_norm": mode,
            "lambda_start": start,
            "lambda_end": model.penalty_state.value,
            "train_return_last_100": float(np.mean(returns)),
            "train_cost_last_100": float(np.mean(list(model.ep_cost_buffer))),
            "n_episodes_averaged": len(returns),
            "cpu_seconds": round(time.process_time() - started, 1),
        }
        results.append(result)
        print(
            f"cost_adv_norm={mode}: lambda {start:.3f} -> {result['lambda_end']:.3f}; last 100 training episodes: "
            f"return {result['train_return_last_100']:.1f}, cost {result['train_cost_last_100']:.2f}",
            flush=True,
        )
    if args.out:
        settings = {k: v for k, v in vars(args).items() if k != "out"}
        command = " ".join(["python", "benchmarks/lagrangian_recovery.py", *sys.argv[1:]])
        with open(args.out, "w") as fh:
            json.dump({"command": command, "settings": settings, "results": results}, fh, indent=2)


if __name__ == "__main__":
    main()
