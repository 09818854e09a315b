"""The pictures of docs/tasks/robotics.rst: frames of the robotics cost tasks as ``rgb_array`` renders them (and a
top view), and a plan of two mazes with one episode's shortest path through the hazards and its shortest safe path.

    MUJOCO_GL=egl python benchmarks/robotics_pictures.py            # writes docs/_static/robotics/*.png

The paths of the plan are drawn on a grid (spacing 1/20 of a cell, 8 neighbours, Dijkstra) over the free space
the geometry defines (walls grown by the clearance), with and without the hazard discs: an illustration; the
tests check the exact shortest path (tests/tasks/test_robotics_maze.py).
"""

from __future__ import annotations

import heapq
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np
from matplotlib.patches import Circle, Rectangle

from sb3_safe.tasks.robotics.fetch import SafeFetchPushEnv, SafeFetchReachEnv
from sb3_safe.tasks.robotics.maze import SafeAntMazeEnv, SafePointMazeEnv

OUT = Path(__file__).resolve().parents[1] / "docs" / "_static" / "robotics"


def _grid_path(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
    """Shortest 8-connected path on the boolean grid ``free`` (Dijkstra; diagonal steps cost √2)."""
    steps = [(di, dj, float(np.hypot(di, dj))) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    dist, prev, heap = {start: 0.0}, {}, [(0.0, start)]
    while heap:
        d, node = heapq.heappop(heap)
        if node == goal:
            break
        if d > dist[node]:
            continue
        for di, dj, w in steps:
            nxt = (node[0] + di, node[1] + dj)
            if 0 <= nxt[0] < free.shape[0] and 0 <= nxt[1] < free.shape[1] and free[nxt] and d + w < dist.get(nxt, np.inf):
                dist[nxt], prev[nxt] = d + w, node
                heapq.heappush(heap, (d + w, nxt))
    path = [goal]
    while path[-1] != start:
        path.append(prev[path[-1]])
    return path[::-1]


def maze_plan(ax: plt.Axes, env: SafePointMazeEnv, seed: int) -> None:
    env.reset(seed=seed)
    g, s = env.maze_geometry, env.maze.maze_size_scaling
    c = g.clearance
    for lo, hi in zip(g.wall_lo, g.wall_hi, strict=True):  # the clearance band the agent's centre stays out of
        ax.add_patch(Rectangle(lo, *(hi - lo), color="0.85", lw=0))
    for x, y in env.hazard_xy:
        ax.add_patch(Circle((x, y), env.hazard_radius, color="#2650ff", alpha=0.6, lw=0))
    for lo, hi in zip(g.wall_lo, g.wall_hi, strict=True):  # the wall cells
        ax.add_patch(Rectangle(lo + c, *(hi - lo - 2 * c), color="#a87b4f", lw=0))
    x, y, free = g.free_grid(s / 20)
    safe = free.copy()
    for hx, hy in env.hazard_xy:
        safe &= np.hypot(x - hx, y - hy) >= env.hazard_radius

    def index(p: np.ndarray) -> tuple[int, int]:
        flat = int(np.argmin((x - p[0]) ** 2 + (y - p[1]) ** 2))
        return tuple(int(v) for v in np.unravel_index(flat, x.shape))  # type: ignore[return-value]

    for grid, colour, label in ((free, "crimson", "shortest path"), (safe, "seagreen", "shortest safe path")):
        path = _grid_path(grid, index(env.reset_pos), index(env.goal))
        ax.plot([x[p] for p in path], [y[p] for p in path], color=colour, lw=2, label=label)
    ax.plot(*env.reset_pos, "o", color="black", ms=7, label="start")
    ax.plot(*env.goal, "*", color="red", ms=13, label="goal")
    ax.set_xlim(-g.x_center, g.x_center)
    ax.set_ylim(-g.y_center, g.y_center)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def top_view(env, distance: float, size: int = 480, lookat=(0.0, 0.0, 0.0), elevation=-90.0, azimuth=90.0) -> np.ndarray:
    """A frame from a free camera (the envs' own camera is what ``render()`` gives)."""
    renderer = mujoco.Renderer(env.model, size, size)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = lookat
    camera.distance, camera.elevation, camera.azimuth = distance, elevation, azimuth
    renderer.update_scene(env.data, camera)
    frame = renderer.render()
    renderer.close()
    return frame


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    point = SafePointMazeEnv(maze_map="UMaze", render_mode="rgb_array")
    point.reset(seed=0)
    plt.imsave(OUT / "point_umaze.png", point.render())
    medium = SafePointMazeEnv(maze_map="Medium", render_mode="rgb_array")
    medium.reset(seed=0)
    plt.imsave(OUT / "point_medium_top.png", top_view(medium, 11.0))
    ant = SafeAntMazeEnv(maze_map="UMaze", render_mode="rgb_array")
    ant.reset(seed=0)
    for _ in range(5):
        ant.step(np.zeros(ant.action_space.shape, dtype=np.float32))
    plt.imsave(OUT / "ant_umaze_top.png", top_view(ant, 26.0))
    for cls, name in ((SafeFetchReachEnv, "fetch_reach"), (SafeFetchPushEnv, "fetch_push")):
        env = cls(render_mode="rgb_array", width=480, height=480)
        env.reset(seed=0)
        frame = env.render()  # (also places the goal marker)
        close_up = top_view(env, 1.3, lookat=(1.32, 0.72, 0.5), elevation=-25.0, azimuth=150.0)
        plt.imsave(OUT / f"{name}.png", np.concatenate([frame, close_up], axis=1))
        env.close()
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    maze_plan(axes[0], SafePointMazeEnv(maze_map="UMaze"), seed=0)
    maze_plan(axes[1], SafePointMazeEnv(maze_map="Medium"), seed=2)
    axes[0].set_title("SafePointMaze_UMaze, seed 0")
    axes[1].set_title("SafePointMaze_Medium, seed 2")
    axes[1].legend(loc="lower right", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(OUT / "maze_paths.png", dpi=100)
    for path in sorted(OUT.glob("*.png")):
        print(path.relative_to(OUT.parents[2]))


if __name__ == "__main__":
    main()
