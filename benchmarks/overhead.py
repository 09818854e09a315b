"""Wall-time overhead of the safe algorithms against SB3's PPO, measured side by side.

Same env (Hopper-v5 with a speed cost through ``CostWrapper``; PPO gets the same wrapped env and simply
ignores the cost), identical hyperparameters (SB3 PPO's defaults, no KL stop, no critic L2), one torch
thread. Runs alternate PPO, PPOLag, PPO, CPPOPID, ... in one process pool, so drifts of the machine's
speed hit every algorithm alike; the figure is median(algorithm) / median(PPO).

    python benchmarks/overhead.py --timesteps 20480 --repeats 3 --workers 1
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

SAFE_ALGOS = ["PPOLag", "CPPOPID", "IPO", "P3O", "P2BPO"]
SHARED = dict(n_steps=2048, batch_size=64, n_epochs=10, learning_rate=3e-4, gamma=0.99, gae_lambda=0.95, clip_range=0.2,
              ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5, target_kl=None)  # fmt: skip
SAFE_ONLY = dict(critic_l2_coef=0.0)


def _make_env():
    import gymnasium as gym

    from sb3_safe.wrappers import CostWrapper

    return CostWrapper(gym.make("Hopper-v5"), lambda obs, act, next_obs, info: abs(info["x_velocity"]))


def run_one(algo: str, timesteps: int, seed: int) -> float:
    """Train ``algo`` for ``timesteps`` and return the wall time of ``learn`` in seconds."""
    import torch as th
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_safe

    th.set_num_threads(1)
    env = make_vec_env(_make_env, n_envs=1, seed=seed)
    if algo == "PPO":
        model = PPO("MlpPolicy", env, seed=seed, **SHARED)
    else:
        model = getattr(sb3_safe, algo)("MlpPolicy", env, seed=seed, **SHARED, **SAFE_ONLY)
    start = time.perf_counter()
    model.learn(timesteps)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=20480)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--algos", nargs="+", default=SAFE_ALGOS)
    parser.add_argument("--out", default=None, help="write the raw times and ratios as JSON here")
    args = parser.parse_args()

    order = []
    for repeat in range(args.repeats):
        for algo in args.algos:
            order += [("PPO", repeat), (algo, repeat)]
    times: dict[str, list[float]] = {}
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=get_context("spawn")) as pool:
        futures = [(algo, pool.submit(run_one, algo, args.timesteps, repeat)) for algo, repeat in order]
        for algo, future in futures:
            times.setdefault(algo, []).append(future.result())
    ppo = statistics.median(times["PPO"])
    print(f"{'algorithm':10s} {'median s':>9s} {'ratio vs PPO':>13s}   runs")
    print(f"{'PPO':10s} {ppo:9.2f} {1.0:13.3f}   {len(times['PPO'])}")
    ratios = {}
    for algo in args.algos:
        ratios[algo] = statistics.median(times[algo]) / ppo
        print(f"{algo:10s} {statistics.median(times[algo]):9.2f} {ratios[algo]:13.3f}   {len(times[algo])}")
    if args.out:
        with open(args.out, "w") as handle:
            json.dump({"args": vars(args), "times": times, "ratios": ratios}, handle, indent=2)


if __name__ == "__main__":
    main()
