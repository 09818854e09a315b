"""The cost of TD3Lag's final actor with and without its exploration noise, on the runs of a benchmark folder.

TD3Lag's multiplier is driven by the training episodes, which act with the Gaussian exploration noise of the
config (``noise_std``); the benchmark evaluates the actor without noise (TD3's policy is deterministic, so its
"stochastic" evaluation has no noise either). This script evaluates each run's final model both ways on the same
env seeds: ``n`` episodes with the actor's action, and ``n`` with that action plus the config's noise (in the
actor's scaled action space, clipped, as SB3 explores), and writes the per-run means and standard errors.

    python benchmarks/exploration_noise_eval.py benchmarks/offpolicy300k/runs/SafeBallCircle-v1/TD3Lag \\
        --json benchmarks/results/td3lag_exploration_noise.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env

import sb3_safe
from sb3_safe.common.evaluation import evaluate_safe_policy


class NoisyActor:
    """``model``'s deterministic action plus Gaussian noise of ``std`` in the scaled action space, clipped."""

    def __init__(self, model: Any, std: float, seed: int):
        self.model, self.std, self.rng = model, std, np.random.default_rng(seed)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False):
        action, state = self.model.predict(observation, state, episode_start, deterministic=True)
        scaled = self.model.policy.scale_action(action)
        noisy = np.clip(scaled + self.rng.normal(0.0, self.std, size=scaled.shape), -1.0, 1.0)
        return self.model.policy.unscale_action(noisy), state


def summary(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {"mean": float(array.mean()), "se": float(array.std(ddof=1) / math.sqrt(len(array)))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("label_dir", help="a benchmark folder's runs/<env>/<label> (its seed_<s>/model.zip)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--json", required=True)
    args = parser.parse_args()
    th.set_num_threads(1)
    out: dict[str, Any] = {"label_dir": Path(args.label_dir).as_posix().split("runs/", 1)[-1], "runs": {}}
    for run in sorted(Path(args.label_dir).glob("seed_*")):
        if not (run / "model.zip").is_file() or not (run / "result.json").is_file():
            continue
        config = json.loads((run / "config.json").read_text())
        std = float(config["hyperparams"].get("noise_std", 0.1))
        seed = int(config["seed"])
        model = getattr(sb3_safe, config["label"]).load(run / "model.zip", device="cpu")
        results = {}
        for mode, actor in (("without_noise", model), ("with_noise", NoisyActor(model, std, seed))):
            env = make_vec_env(config["env"], n_envs=1, seed=10_000 + seed)  # the same episodes for both
            evaluation = evaluate_safe_policy(actor, env, n_eval_episodes=args.episodes, deterministic=True)
            env.close()
            results[mode] = {"return": summary(evaluation.returns), "cost": summary(evaluation.costs)}
        out["runs"][str(seed)] = {"noise_std": std, "episodes": args.episodes, **results}
        print(run.name, json.dumps(results))
    Path(args.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
