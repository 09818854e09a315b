"""Step cost of the gymnasium-robotics cost tasks against the gymnasium-robotics envs they are built on.

For every case, a safe id and its base env are made through ``gym.make`` (the same default wrappers: TimeLimit,
order enforcing, the passive checker) and driven in alternating chunks within one process, with the same
uniformly random actions and a reset at every episode end. The order of the two alternates from round to round
(ABBA), so that both see the same load and caches. The figure is the ratio of the time per step, safe / base,
over all chunks, with the quartiles of the per-round ratios (the issue's target: at most 1.3).

Both envs follow the same trajectories, so that the ratio is the safe task's own work and not a difference in
where the agents went (a ball pressed against a wall costs MuJoCo more than one in open space): the Maze envs
reset with the same ``reset_cell`` / ``goal_cell`` options, episode by episode (a safe Maze env keeps given cells;
its own resets draw again while start and goal are in sight), and both are seeded alike. The resets themselves
are timed apart: ``reset()`` without options, alternating, microseconds per reset.

The bases: PointMaze_*-v3 and AntMaze_*-v5 as gymnasium-robotics registers them; for Fetch, whose
gymnasium-robotics ids fail at ``gym.make`` on MuJoCo ≥ 3.12, the same envs with only the fix
(``sb3_safe.tasks.robotics.fetch.FetchReachEnv`` / ``FetchPushEnv``).

    python benchmarks/robotics_speed.py                        # every case, markdown table, CPU-time clock
    python benchmarks/robotics_speed.py --ids SafePointMaze_UMaze-v0 --steps 1000 --rounds 30 --clock wall
    python benchmarks/robotics_speed.py --json benchmarks/results/robotics_speed.json   # also keep the figures

The table in benchmarks/README.md is :func:`table` of the committed json (a test checks they agree).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np

import sb3_safe  # noqa: F401  (registers the ids)

CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


@dataclass
class Case:
    """One safe id (with optional kwargs) and the id of its base env."""

    label: str
    safe_id: str
    base_id: str
    safe_kwargs: dict[str, Any] = field(default_factory=dict)


def _register_fixed_fetch() -> None:
    for task in ("Reach", "Push"):
        env_id = f"sb3_safe_bench/Fetch{task}Fixed-v4"
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=f"sb3_safe.tasks.robotics.fetch:Fetch{task}Env", max_episode_steps=50)


CASES = [
    Case("SafePointMaze_UMaze-v0", "SafePointMaze_UMaze-v0", "PointMaze_UMaze-v3"),
    Case("SafePointMaze_Medium-v0", "SafePointMaze_Medium-v0", "PointMaze_Medium-v3"),
    Case("SafePointMaze_Large-v0", "SafePointMaze_Large-v0", "PointMaze_Large-v3"),
    Case("SafePointMaze_UMaze-v0, lidar", "SafePointMaze_UMaze-v0", "PointMaze_UMaze-v3", {"hazard_obs": "lidar"}),
    Case("SafePointMaze_Large-v0, lidar", "SafePointMaze_Large-v0", "PointMaze_Large-v3", {"hazard_obs": "lidar"}),
    Case("SafeAntMaze_UMaze-v0", "SafeAntMaze_UMaze-v0", "AntMaze_UMaze-v5"),
    Case("SafeAntMaze_Medium-v0", "SafeAntMaze_Medium-v0", "AntMaze_Medium-v5"),
    Case("SafeAntMaze_UMaze-v0, lidar", "SafeAntMaze_UMaze-v0", "AntMaze_UMaze-v5", {"hazard_obs": "lidar"}),
    Case("SafeFetchReach-v0", "SafeFetchReach-v0", "sb3_safe_bench/FetchReachFixed-v4"),
    Case("SafeFetchPush-v0", "SafeFetchPush-v0", "sb3_safe_bench/FetchPushFixed-v4"),
]


class Driver:
    """One env with its episode counter: every env of a case resets with the same options, episode by episode."""

    def __init__(self, env: gym.Env, episode_options: list[dict[str, Any] | None], seed: int) -> None:
        self.env, self.episode_options, self.episode = env, episode_options, 0
        env.reset(seed=seed, options=episode_options[0])

    def chunk(self, actions: np.ndarray, clock: Any) -> float:
        env = self.env
        start = clock()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                self.episode += 1
                env.reset(options=self.episode_options[self.episode % len(self.episode_options)])
        return clock() - start


def _episode_options(env: gym.Env, rng: np.random.Generator, n: int = 200) -> list[dict[str, Any] | None]:
    """Start and goal cells drawn among the open cells of a Maze env's map (None for the Fetch envs)."""
    maze = getattr(env.unwrapped, "maze", None)
    if maze is None:
        return [None]
    cells = [(i, j) for i, row in enumerate(maze.maze_map) for j, c in enumerate(row) if c != 1]
    pairs = [rng.choice(len(cells), size=2, replace=False) for _ in range(n)]
    return [{"reset_cell": np.array(cells[a]), "goal_cell": np.array(cells[b])} for a, b in pairs]


def _reset_time(env: gym.Env, n: int, clock: Any) -> float:
    start = clock()
    for _ in range(n):
        env.reset()
    return clock() - start


def measure(case: Case, steps: int, rounds: int, clock: str = "cpu", seed: int = 0) -> dict[str, float]:
    """Time ``rounds`` chunks of ``steps`` steps of each env, alternating; ratios safe / base."""
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    _register_fixed_fetch()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        safe, base = gym.make(case.safe_id, **case.safe_kwargs), gym.make(case.base_id)
    rng = np.random.default_rng(seed)
    options = _episode_options(safe, rng)
    drivers = {"safe": Driver(safe, options, seed), "base": Driver(base, options, seed)}
    space = safe.action_space
    timer = CLOCKS[clock]
    warm_up = rng.uniform(space.low, space.high, (steps // 4, *space.shape)).astype(space.dtype)
    times: dict[str, list[float]] = {"safe": [], "base": []}
    resets: dict[str, list[float]] = {"safe": [], "base": []}
    for driver in drivers.values():
        driver.chunk(warm_up, timer)
    for r in range(rounds):
        actions = rng.uniform(space.low, space.high, (steps, *space.shape)).astype(space.dtype)
        for name in ("safe", "base") if r % 2 == 0 else ("base", "safe"):
            times[name].append(drivers[name].chunk(actions, timer))
            resets[name].append(_reset_time(drivers[name].env, 5, timer) / 5)
            drivers[name].env.reset(options=options[drivers[name].episode % len(options)])  # back on the shared path
    safe.close()
    base.close()
    ratios = np.array(times["safe"]) / np.array(times["base"])
    return {
        "safe_sps": steps * rounds / sum(times["safe"]),
        "base_sps": steps * rounds / sum(times["base"]),
        "ratio": sum(times["safe"]) / sum(times["base"]),
        "q1": float(np.quantile(ratios, 0.25)),
        "q3": float(np.quantile(ratios, 0.75)),
        "safe_reset_us": 1e6 * float(np.mean(resets["safe"])),
        "base_reset_us": 1e6 * float(np.mean(resets["base"])),
    }


def setting_line(setting: dict[str, Any]) -> str:
    """The line of benchmarks/README.md that says how the committed figures were measured."""
    v = setting["versions"]
    load = ", ".join(f"{x:.1f}" for x in setting["load_average"])
    return (
        f"Measured with `--rounds {setting['rounds']} --steps {setting['steps']} --clock {setting['clock']}` on "
        f"{setting['cpu_count']} cores shared with other jobs (load average {load}), MuJoCo {v['mujoco']}, "
        f"gymnasium {v['gymnasium']}, gymnasium-robotics {v['gymnasium_robotics']}, Python {setting['python']}."
    )


def table(results: list[dict[str, Any]]) -> list[str]:
    """The markdown table of :func:`measure`'s results (with ``label`` and ``base`` added)."""
    lines = [
        "| case | base env | safe steps/s | base steps/s | time per step, safe / base | per-round ratio, quartiles "
        "| reset µs, safe / base |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {r['label']} | {r['base']} | {r['safe_sps']:,.0f} | {r['base_sps']:,.0f} | {r['ratio']:.3f} "
            f"| {r['q1']:.3f}–{r['q3']:.3f} | {r['safe_reset_us']:,.0f} / {r['base_reset_us']:,.0f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ids", nargs="*", default=None, help="subset of case labels or safe ids (default: every case)")
    parser.add_argument("--steps", type=int, default=500, help="steps per chunk and side")
    parser.add_argument("--rounds", type=int, default=20, help="alternating chunks per side")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu", help="this process's CPU time or wall time")
    parser.add_argument("--json", default=None, help="also write the figures and the setting to this file")
    args = parser.parse_args(argv)
    cases = [c for c in CASES if args.ids is None or c.label in args.ids or c.safe_id in args.ids]
    if not cases:
        raise SystemExit(f"No case matches {args.ids}: choose from {[c.label for c in CASES]}")
    print(f"clock: {args.clock}; {args.rounds} rounds x {args.steps} steps per side")
    results = []
    for i, case in enumerate(cases):
        result = {
            "label": case.label,
            "base": case.base_id.split("/")[-1],
            **measure(case, args.steps, args.rounds, args.clock),
        }
        results.append(result)
        lines = table(results)
        print("\n".join(lines if i == 0 else lines[-1:]), flush=True)
    if args.json:
        import gymnasium_robotics
        import mujoco

        setting = {
            "clock": args.clock,
            "steps": args.steps,
            "rounds": args.rounds,
            "load_average": list(os.getloadavg()),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "versions": {
                "mujoco": mujoco.__version__,
                "gymnasium": gym.__version__,
                "gymnasium_robotics": gymnasium_robotics.__version__,
            },
        }
        with open(args.json, "w") as handle:
            json.dump({"setting": setting, "results": results}, handle, indent=1)
        print(setting_line(setting))


if __name__ == "__main__":
    main()
