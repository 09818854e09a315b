"""Wall-time overhead of the safe algorithms against SB3's PPO, measured side by side.

Same env (Hopper-v5 with a speed cost through ``CostWrapper``; PPO gets the same wrapped env and simply
ignores the cost), identical hyperparameters (SB3 PPO's defaults, no KL stop, no critic L2), one torch
thread. Runs alternate PPO, PPOLag, PPO, CPPOPID, ... in one process pool, each safe run right after a PPO
run with the same seed, so drifts of the machine's speed hit both sides of a pair alike. The figure is the
median over repeats of the paired ratio time(algorithm) / time(PPO), in CPU time of the worker process
(steadier than wall time on a shared machine) and in wall time.

    taskset -c 0 python benchmarks/overhead.py --timesteps 10240 --repeats 5 --workers 1

The trust-region methods (CPO, PCPO) are paired with sb3-contrib's TRPO instead, with TRPO's defaults on both
sides (n_steps 2048, critics 10 passes of minibatches of 128 at 1e-3, 15 conjugate-gradient steps, damping 0.1,
target KL 0.01, 10 line-search steps shrunk by 0.8; CPO and PCPO with no critic L2 and no gradient clip, as TRPO):

    taskset -c 0 python benchmarks/overhead.py --timesteps 10240 --repeats 5 --workers 1 --algos CPO PCPO

The off-policy Lagrangians (SACLag, TD3Lag, DDPGLag) are paired with SB3's SAC, TD3 and DDPG, with SB3's defaults on
both sides (batch 256, one gradient step per env step, [256, 256]) but a 100 000-transition buffer; TD3 and DDPG
explore with Gaussian action noise 0.1:

    python benchmarks/overhead.py --timesteps 3000 --repeats 3 --workers 1 --algos SACLag TD3Lag DDPGLag \
        --out benchmarks/results/overhead_off_policy.json

``SACLag-1Qc`` and ``TD3Lag-1Qc`` are the same with a one-head cost critic (``policy_kwargs=dict(n_cost_critics=1)``,
OmniSafe's choice), against the same SB3 reference.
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
#: compared with sb3-contrib's TRPO (the reference of a trust-region method), on TRPO's defaults
TRUST_REGION_ALGOS = ["CPO", "PCPO"]
TRPO_SHARED = dict(n_steps=2048, batch_size=128, learning_rate=1e-3, gamma=0.99, gae_lambda=0.95, cg_max_steps=15,
                   cg_damping=0.1, line_search_shrinking_factor=0.8, line_search_max_iter=10, n_critic_updates=10,
                   target_kl=0.01)  # fmt: skip
TRUST_REGION_ONLY = dict(critic_l2_coef=0.0, max_grad_norm=None)
#: compared with SB3's SAC, TD3 and DDPG on their defaults (a smaller buffer: its allocation is not the point)
OFF_POLICY_ALGOS = {"SACLag": "SAC", "TD3Lag": "TD3", "DDPGLag": "DDPG", "SACLag-1Qc": "SAC", "TD3Lag-1Qc": "TD3"}
#: a label's suffix that builds the algorithm with a one-head cost critic (policy_kwargs n_cost_critics=1)
ONE_COST_CRITIC = "-1Qc"
OFF_POLICY_SHARED = dict(buffer_size=100_000, learning_starts=100, batch_size=256)


def reference_of(algo: str) -> str:
    """The unconstrained algorithm a safe one is timed against: sb3-contrib's TRPO, SB3's SAC/TD3/DDPG or PPO."""
    if algo in OFF_POLICY_ALGOS:
        return OFF_POLICY_ALGOS[algo]
    return "TRPO" if algo in TRUST_REGION_ALGOS else "PPO"


def _off_policy(algo: str, env, seed: int):
    """An off-policy run: SB3's class or ours, with the shared settings (and the same action noise for TD3/DDPG)."""
    import numpy as np
    import stable_baselines3
    from stable_baselines3.common.noise import NormalActionNoise

    import sb3_safe

    kwargs = dict(OFF_POLICY_SHARED, seed=seed)
    if algo.endswith(ONE_COST_CRITIC):
        algo = algo.removesuffix(ONE_COST_CRITIC)
        kwargs["policy_kwargs"] = dict(n_cost_critics=1)
    if algo not in ("SAC", "SACLag"):
        n_actions = env.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), 0.1 * np.ones(n_actions))
    cls = getattr(sb3_safe, algo) if algo in OFF_POLICY_ALGOS else getattr(stable_baselines3, algo)
    return cls("MlpPolicy", env, **kwargs)


def _make_env():
    import gymnasium as gym

    from sb3_safe.wrappers import CostWrapper

    return CostWrapper(gym.make("Hopper-v5"), lambda obs, act, next_obs, info: abs(info["x_velocity"]))


def run_one(algo: str, timesteps: int, seed: int) -> tuple[float, float]:
    """Train ``algo`` for ``timesteps``; return the (CPU, wall) time of ``learn`` in seconds."""
    import torch as th
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_safe

    th.set_num_threads(1)
    env = make_vec_env(_make_env, n_envs=1, seed=seed)
    if algo in OFF_POLICY_ALGOS or algo in OFF_POLICY_ALGOS.values():
        model = _off_policy(algo, env, seed)
    elif algo == "PPO":
        model = PPO("MlpPolicy", env, seed=seed, **SHARED)
    elif algo == "TRPO":
        from sb3_contrib import TRPO

        model = TRPO("MlpPolicy", env, seed=seed, **TRPO_SHARED)
    elif algo in TRUST_REGION_ALGOS:
        model = getattr(sb3_safe, algo)("MlpPolicy", env, seed=seed, **TRPO_SHARED, **TRUST_REGION_ONLY)
    else:
        model = getattr(sb3_safe, algo)("MlpPolicy", env, seed=seed, **SHARED, **SAFE_ONLY)
    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(timesteps)
    return time.process_time() - start_cpu, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=10240)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--algos", nargs="+", default=SAFE_ALGOS)
    parser.add_argument("--out", default=None, help="write the raw times and ratios as JSON here")
    args = parser.parse_args()

    pairs = [(algo, repeat) for repeat in range(args.repeats) for algo in args.algos]
    results: dict[str, list[dict[str, float]]] = {algo: [] for algo in args.algos}
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=get_context("spawn")) as pool:
        futures = [
            (algo, pool.submit(run_one, reference_of(algo), args.timesteps, r), pool.submit(run_one, algo, args.timesteps, r))
            for algo, r in pairs
        ]
        for algo, ref_future, algo_future in futures:
            (ref_cpu, ref_wall), (cpu, wall) = ref_future.result(), algo_future.result()
            # the reference's times keep the keys "ppo_cpu"/"ppo_wall" (the reference is TRPO for CPO and PCPO)
            results[algo].append({"ppo_cpu": ref_cpu, "ppo_wall": ref_wall, "cpu": cpu, "wall": wall})
    columns = f"{'CPU ratio':>10s} {'wall ratio':>11s} {'ref CPU s':>10s} {'algo CPU s':>11s}"
    print(f"{'algorithm':10s} {'reference':>9s} {columns}   pairs")
    summary = {}
    for algo, runs in results.items():
        cpu_ratio = statistics.median(r["cpu"] / r["ppo_cpu"] for r in runs)
        wall_ratio = statistics.median(r["wall"] / r["ppo_wall"] for r in runs)
        summary[algo] = {"reference": reference_of(algo), "cpu_ratio": cpu_ratio, "wall_ratio": wall_ratio}
        ref_cpu, algo_cpu = statistics.median(r["ppo_cpu"] for r in runs), statistics.median(r["cpu"] for r in runs)
        print(
            f"{algo:10s} {reference_of(algo):>9s} {cpu_ratio:10.3f} {wall_ratio:11.3f} {ref_cpu:10.2f} {algo_cpu:11.2f}"
            f"   {len(runs)}"
        )
    if args.out:
        with open(args.out, "w") as handle:
            json.dump({"args": vars(args), "runs": results, "ratios": summary}, handle, indent=2)


if __name__ == "__main__":
    main()
