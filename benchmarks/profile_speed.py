"""Steps/s of ``X("MlpPolicy", env, **X.paper_profile)`` before and after a change of the code, side by side.

The two code trees are a git revision of this repository (``--before``, checked out into a temporary worktree)
and the working tree (after). Runs alternate before, after, before, after, ... each in a fresh subprocess with
one torch thread and the same seed, so drifts of the machine's speed hit both sides alike; every run trains
``--iterations`` full iterations (rollout + update) and reports env steps per second of CPU time of its process
and of wall time. The figure is the median over repeats of the paired ratio after / before.

    python benchmarks/profile_speed.py --before 15e8b9f --algo P2BPO --env SafePointGoal1-v0 --iterations 2 --repeats 3
    python benchmarks/profile_speed.py --before 15e8b9f --n-envs 10 ...   # the rollout of the zoo configs
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys, time
import torch as th
th.set_num_threads(1)
import sb3_safe
from stable_baselines3.common.env_util import make_vec_env
algo, env_id, iterations, seed, n_envs = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
cls = getattr(sb3_safe, algo)
profile = dict(cls.paper_profile)
profile["n_steps"] = profile["n_steps"] // n_envs  # the same rollout, split over n_envs envs (as the zoo configs)
model = cls("MlpPolicy", make_vec_env(env_id, n_envs=n_envs, seed=seed), seed=seed, **profile)
steps = iterations * model.n_steps * model.n_envs
start, start_cpu = time.perf_counter(), time.process_time()
model.learn(steps)
cpu, wall = time.process_time() - start_cpu, time.perf_counter() - start
print(json.dumps({"steps": steps, "cpu": cpu, "wall": wall, "file": sb3_safe.__file__}))
"""


def run(tree: Path, algo: str, env_id: str, iterations: int, seed: int, n_envs: int) -> dict[str, float]:
    """Train in a subprocess that imports ``sb3_safe`` from ``tree``; return its steps and times."""
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", WORKER, algo, env_id, str(iterations), str(seed), str(n_envs)],
        env=env, cwd=tree, capture_output=True, text=True, check=True,
    )  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(result["file"]).resolve().is_relative_to(tree.resolve()), result["file"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--before", required=True, help="git revision of the code before the change")
    parser.add_argument("--algo", default="P2BPO")
    parser.add_argument("--env", default="SafePointGoal1-v0")
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=1, help="envs of the rollout (the zoo configs use 10)")
    parser.add_argument("--out", default=None, help="write the raw times and the ratios as JSON here")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        before = Path(tmp) / "before"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(before), args.before], check=True,
                       capture_output=True)  # fmt: skip
        try:
            runs = []
            for repeat in range(args.repeats):
                pair = {}
                for side, tree in (("before", before), ("after", REPO)):
                    pair[side] = run(tree, args.algo, args.env, args.iterations, args.seed, args.n_envs)
                    r = pair[side]
                    cpu_rate, wall_rate = r["steps"] / r["cpu"], r["steps"] / r["wall"]
                    print(f"repeat {repeat} {side:6s}: {cpu_rate:7.0f} steps/s CPU, {wall_rate:7.0f} wall", flush=True)
                runs.append(pair)
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(before)], check=False)
    summary = {}
    for clock in ("cpu", "wall"):
        rates = {side: statistics.median(p[side]["steps"] / p[side][clock] for p in runs) for side in ("before", "after")}
        ratio = statistics.median(p["before"][clock] / p["after"][clock] for p in runs)
        summary[clock] = {"before_steps_per_s": rates["before"], "after_steps_per_s": rates["after"], "speedup": ratio}
        print(f"{clock:4s}: before {rates['before']:7.0f} steps/s, after {rates['after']:7.0f} steps/s, "
              f"paired speed-up (median) {ratio:.2f}x")  # fmt: skip
    if args.out:
        Path(args.out).write_text(json.dumps({"args": vars(args), "runs": runs, "summary": summary}, indent=2))


if __name__ == "__main__":
    main()
