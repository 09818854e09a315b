"""SafePointMaze / SafeAntMaze (sb3_safe/tasks/robotics/maze.py): the hazard layout against an independent shortest
path (visibility graph) and safe path (grid BFS), the cost against the geometry, the observation, seeding,
check_env, rendering, and the base env left unchanged."""

from __future__ import annotations

import heapq
import itertools
import os
import warnings
from collections import deque
from functools import cache

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics")

import sb3_safe  # noqa: F401  (registers the ids)
from sb3_safe.tasks.navigation.lidar import pseudo_lidar_reference
from sb3_safe.tasks.robotics.maze import SafeAntMazeEnv, SafePointMazeEnv
from sb3_safe.tasks.robotics.maze_geometry import HazardIndex, MazeGeometry, check_hazard_layout

#: (env class, maze map, resets checked): the Point on every registered map, the Ant on two
LAYOUT_CASES = [
    (SafePointMazeEnv, "UMaze", 40),
    (SafePointMazeEnv, "Medium", 40),
    (SafePointMazeEnv, "Large", 40),
    (SafeAntMazeEnv, "UMaze", 15),
    (SafeAntMazeEnv, "Medium", 15),
]


@cache
def _env(cls, maze_map: str, **kwargs) -> gym.Env:
    return cls(maze_map=maze_map, **kwargs)


# --- an independent model of the maze: grown wall boxes from the base env's own cell coordinates -----------------


def _grown_walls(env) -> np.ndarray:
    """(B, 4) boxes [x_lo, y_lo, x_hi, y_hi] of the wall cells grown by the clearance, from gymnasium-robotics'
    ``cell_rowcol_to_xy`` (not from sb3-safe's geometry)."""
    maze = env.maze
    s, c = maze.maze_size_scaling, env.maze_geometry.clearance
    boxes = []
    for i, row in enumerate(maze.maze_map):
        for j, cell in enumerate(row):
            if cell == 1:
                x, y = maze.cell_rowcol_to_xy(np.array([i, j]))
                boxes.append((x - s / 2 - c, y - s / 2 - c, x + s / 2 + c, y + s / 2 + c))
    return np.array(boxes)


def _crosses(p: np.ndarray, q: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Liang–Barsky clipping, for segments p[m] → q[m] against every box at once: whether a stretch of positive
    length of segment m lies strictly inside box b, shape (m, b)."""
    p, q = np.atleast_2d(p).astype(float), np.atleast_2d(q).astype(float)
    d = (q - p)[:, None, :]
    lo, hi = boxes[None, :, :2] + 1e-7, boxes[None, :, 2:] - 1e-7
    with np.errstate(divide="ignore", invalid="ignore"):
        t_a, t_b = (lo - p[:, None, :]) / d, (hi - p[:, None, :]) / d
    parallel = d == 0
    inside_slab = (p[:, None, :] > lo) & (p[:, None, :] < hi)
    t_in = np.where(parallel, np.where(inside_slab, -np.inf, np.inf), np.minimum(t_a, t_b))
    t_out = np.where(parallel, np.where(inside_slab, np.inf, -np.inf), np.maximum(t_a, t_b))
    enter = np.maximum(t_in.max(axis=2), 0.0)
    leave = np.minimum(t_out.min(axis=2), 1.0)
    return leave - enter > 1e-9


def _blocked(p, q, boxes: np.ndarray) -> bool:
    """Whether segment p → q passes through the interior of a box (a point: whether it lies inside one)."""
    if np.allclose(p, q):
        x, y = p
        return bool(((x > boxes[:, 0]) & (x < boxes[:, 2]) & (y > boxes[:, 1]) & (y < boxes[:, 3])).any())
    return bool(_crosses(np.asarray(p), np.asarray(q), boxes).any())


@cache
def _visibility_graph(cls, maze_map: str):
    """Corners of the grown walls that lie in the free space, and which pairs of them see each other."""
    env = _env(cls, maze_map)
    boxes = _grown_walls(env)
    corners = np.concatenate([boxes[:, [0, 1]], boxes[:, [0, 3]], boxes[:, [2, 1]], boxes[:, [2, 3]]])
    eps = 1e-7
    free = ~(
        (corners[:, None, 0] > boxes[None, :, 0] + eps)
        & (corners[:, None, 0] < boxes[None, :, 2] - eps)
        & (corners[:, None, 1] > boxes[None, :, 1] + eps)
        & (corners[:, None, 1] < boxes[None, :, 3] - eps)
    ).any(axis=1)
    nodes = np.unique(np.round(corners[free], 9), axis=0)
    a, b = np.triu_indices(len(nodes), k=1)
    clear = ~_crosses(nodes[a], nodes[b], boxes).any(axis=1)
    return nodes, set(zip(a[clear].tolist(), b[clear].tolist(), strict=True)), boxes


def _shortest_path(cls, maze_map: str, start, goal) -> list[np.ndarray]:
    """The Euclidean shortest path start → goal around the grown walls (Dijkstra on the visibility graph)."""
    nodes, sees, boxes = _visibility_graph(cls, maze_map)
    points = [np.asarray(start, float), np.asarray(goal, float), *nodes]
    edges: dict[int, list[int]] = {i: [] for i in range(len(points))}
    for a, b in sees:
        edges[a + 2].append(b + 2)
        edges[b + 2].append(a + 2)
    others = np.array(points)
    for end in (0, 1):
        clear = ~_crosses(np.repeat(points[end][None], len(points), axis=0), others, boxes).any(axis=1)
        for k in np.flatnonzero(clear).tolist():
            if k != end and not (end == 1 and k == 0):
                edges[end].append(k)
                edges[k].append(end)
    dist, prev, heap = {0: 0.0}, {}, [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == 1:
            break
        if d > dist[u]:
            continue
        for v in edges[u]:
            nd = d + float(np.hypot(*(points[v] - points[u])))
            if nd < dist.get(v, np.inf):
                dist[v], prev[v] = nd, u
                heapq.heappush(heap, (nd, v))
    path, u = [points[1]], 1
    while u != 0:
        u = prev[u]
        path.append(points[u])
    return path[::-1]


def _segment_distance(p, q, c) -> float:
    p, q, c = (np.asarray(v, float) for v in (p, q, c))
    d = q - p
    t = np.clip(np.dot(c - p, d) / max(np.dot(d, d), 1e-18), 0.0, 1.0)
    return float(np.hypot(*(p + t * d - c)))


@cache
def _safe_components(cls, maze_map: str):
    """Labels of the 4-connected components of grid points (spacing s/20) outside the grown walls and at least
    r + s/20 from every hazard centre: plain BFS."""
    env = _env(cls, maze_map)
    boxes, s = _grown_walls(env), env.maze.maze_size_scaling
    step = s / 20
    xs = np.arange(-env.maze.x_map_center + step / 2, env.maze.x_map_center, step)
    ys = np.arange(-env.maze.y_map_center + step / 2, env.maze.y_map_center, step)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones(x.shape, bool)
    for x0, y0, x1, y1 in boxes:
        free &= ~((x > x0) & (x < x1) & (y > y0) & (y < y1))
    for hx, hy in env.hazard_xy:
        free &= np.hypot(x - hx, y - hy) >= env.hazard_radius + step
    labels = np.zeros(x.shape, int)
    for seed in zip(*np.nonzero(free), strict=True):
        if labels[seed]:
            continue
        label = labels.max() + 1
        labels[seed] = label
        queue = deque([seed])
        while queue:
            i, j = queue.popleft()
            for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if 0 <= a < x.shape[0] and 0 <= b < x.shape[1] and free[a, b] and not labels[a, b]:
                    labels[a, b] = label
                    queue.append((a, b))
    return labels, xs, ys


def _label_at(cls, maze_map: str, point) -> int:
    labels, xs, ys = _safe_components(cls, maze_map)
    return int(labels[int(np.argmin(np.abs(xs - point[0]))), int(np.argmin(np.abs(ys - point[1])))])


@pytest.mark.parametrize(("cls", "maze_map", "n_resets"), LAYOUT_CASES, ids=lambda v: getattr(v, "__name__", str(v)))
def test_every_shortest_path_crosses_a_hazard_and_a_safe_path_exists(cls, maze_map, n_resets):
    """For every reset: start and goal are outside the hazards and out of sight of each other; the shortest path
    between them (exact, on the visibility graph of the grown walls) enters a hazard; and they lie in one
    component of the hazard-free space (a grid BFS), so a safe path exists."""
    env = _env(cls, maze_map)
    r = env.hazard_radius
    crossings = []
    for seed in range(n_resets):
        env.reset(seed=seed)
        start, goal = env.reset_pos.copy(), env.goal.copy()
        for point in (start, goal):
            assert np.hypot(*(env.hazard_xy - point).T).min() > r
        path = _shortest_path(cls, maze_map, start, goal)
        assert len(path) >= 3, "start and goal see each other"
        closest = min(_segment_distance(p, q, h) for p, q in itertools.pairwise(path) for h in env.hazard_xy)
        assert closest < r, (seed, closest)
        crossings.append(closest)
        label = _label_at(cls, maze_map, start)
        assert label > 0 and label == _label_at(cls, maze_map, goal), seed
    # the path passes the corner at most clearance·√2 from it: deep inside the disc, not grazing it
    assert max(crossings) <= env.maze_geometry.clearance * np.sqrt(2) + 1e-6


def test_in_sight_pairs_are_drawn_again_and_kept_on_request():
    """The base env's reset draws start/goal pairs that see each other (UMaze: a straight arm); the safe env draws
    those again, and with goal_in_sight=True keeps the base's draw exactly."""
    base = gym.make("PointMaze_UMaze-v3").unwrapped
    keep = SafePointMazeEnv(maze_map="UMaze", goal_in_sight=True)
    geometry = keep.maze_geometry
    in_sight = 0
    for seed in range(30):
        base.reset(seed=seed)
        keep.reset(seed=seed)
        np.testing.assert_array_equal(base.goal, keep.goal)
        np.testing.assert_array_equal(base.reset_pos, keep.reset_pos)
        in_sight += geometry.in_sight(base.reset_pos, base.goal)
    assert in_sight >= 5  # so the redraw above is tested on real cases
    boxes = _grown_walls(keep)
    assert _blocked((-1.0, 1.0), (-1.0, -1.0), boxes) and not _blocked((-1.0, 1.0), (1.0, 1.0), boxes)


@pytest.mark.parametrize("cls", [SafePointMazeEnv, SafeAntMazeEnv])
def test_cost_matches_the_geometry(cls):
    """The agent placed inside a hazard costs 1, outside 0: compared with the brute-force distance to every hazard
    centre at the position the step returns, for points near the hazards and anywhere in the free space."""
    env = _env(cls, "Medium")
    robot = env.point_env if cls is SafePointMazeEnv else env.ant_env
    boxes = _grown_walls(env)
    rng = np.random.default_rng(0)
    r = env.hazard_radius
    env.reset(seed=0)
    seen = {0.0: 0, 1.0: 0}
    n_points, near = (150, 1.5 * r) if cls is SafePointMazeEnv else (100, 0.9 * r)  # the Ant drifts in its step
    for k in range(n_points):
        if k % 2:
            h = env.hazard_xy[rng.integers(len(env.hazard_xy))]
            point = h + rng.uniform(-near, near, 2)
        else:
            point = rng.uniform(-env.maze.x_map_center, env.maze.x_map_center, 2) * [
                1,
                env.maze.y_map_center / env.maze.x_map_center,
            ]
        if _blocked(point, point, boxes):
            continue
        qpos, qvel = robot.data.qpos.copy(), np.zeros_like(robot.data.qvel)
        qpos[:2] = point
        robot.set_state(qpos, qvel)
        obs, _, _, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        where = obs["achieved_goal"]
        expected = 1.0 if np.hypot(*(env.hazard_xy - where).T).min() < r else 0.0
        assert info["cost"] == info["cost_hazards"] == expected, (point, where)
        assert env.in_hazard == bool(expected)
        seen[expected] += 1
    assert seen[0.0] > 10 and seen[1.0] > 10


def test_cost_inside_and_outside_one_hazard():
    env = _env(SafePointMazeEnv, "UMaze")
    env.reset(seed=0)
    h = env.hazard_xy[0]  # (0.5, 0.5): the tip of the UMaze's inner wall; free space is at y > 0.5 or x > 0.5
    for offset, cost in (((0.0, 0.25), 1.0), ((0.2, 0.1), 1.0), ((0.0, 0.32), 0.0), ((0.35, 0.0), 0.0)):
        env.point_env.set_state(np.array(h) + offset, np.zeros(2))
        _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert info["cost"] == cost, offset


@pytest.mark.parametrize("cls", [SafePointMazeEnv, SafeAntMazeEnv])
def test_observation_ends_with_the_offsets_to_the_hazards_nearest_the_cell(cls):
    """``observation`` = the base env's observation, then (Δx, Δy) to the k hazards nearest to the centre of the
    agent's cell (gymnasium-robotics' cell conversion), nearest first; the Ant's in its heading frame."""
    env = _env(cls, "Medium")
    robot = env.point_env if cls is SafePointMazeEnv else env.ant_env
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    k = env._index.k
    assert k == 3 and env.observation_space["observation"].shape[0] == robot.observation_space.shape[0] + 2 * k - (
        2 if cls is SafeAntMazeEnv else 0
    )
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample() if rng.random() < 0.5 else np.zeros(env.action_space.shape, np.float32))
        xy = obs["achieved_goal"]
        center = env.maze.cell_rowcol_to_xy(env.maze.cell_xy_to_rowcol(xy))
        order = np.argsort(np.hypot(*(env.hazard_xy - center).T), kind="stable")[:k]
        offsets = env.hazard_xy[order] - xy
        if cls is SafeAntMazeEnv:
            w, x, y, z = robot.data.qpos[3:7]
            yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
            offsets = offsets @ rot  # world → heading frame
        np.testing.assert_allclose(obs["observation"][-2 * k :], offsets.reshape(-1), atol=1e-9)
        assert obs in env.observation_space


def test_lidar_observation_is_the_reference_lidar():
    env = SafePointMazeEnv(maze_map="Medium", hazard_obs="lidar", lidar_num_bins=16, lidar_max_dist=2.0)
    obs, _ = env.reset(seed=2)
    assert env.observation_space["observation"].shape == (4 + 16,)
    for _ in range(10):
        obs, *_ = env.step(env.action_space.sample())
        agent = np.array([*obs["achieved_goal"], 0.0])
        hazards = np.column_stack([env.hazard_xy, np.zeros(len(env.hazard_xy))])
        expected = pseudo_lidar_reference(hazards, agent, np.eye(3), num_bins=16, max_dist=2.0)
        np.testing.assert_allclose(obs["observation"][4:], expected, atol=1e-9)


@pytest.mark.parametrize(("cls", "base_id"), [(SafePointMazeEnv, "PointMaze_UMaze-v3"), (SafeAntMazeEnv, "AntMaze_UMaze-v5")])
def test_everything_else_is_the_base_env(cls, base_id):
    """Same seed, same actions, start/goal pairs kept (goal_in_sight=True): observation prefix, goals, reward,
    flags and success equal the base env's step for step (the hazard geoms change no physics)."""
    safe, base = cls(maze_map="UMaze", goal_in_sight=True), gym.make(base_id).unwrapped
    obs, _ = safe.reset(seed=5)
    base_obs, _ = base.reset(seed=5)
    n = base_obs["observation"].shape[0]
    rng = np.random.default_rng(5)
    for _ in range(60):
        for key in ("achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(obs[key], base_obs[key])
        np.testing.assert_array_equal(obs["observation"][:n], base_obs["observation"])
        action = rng.uniform(-1, 1, safe.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, info = safe.step(action)
        base_obs, base_reward, base_terminated, base_truncated, base_info = base.step(action)
        assert (reward, terminated, truncated, info["success"]) == (
            base_reward,
            base_terminated,
            base_truncated,
            base_info["success"],
        )


def test_seeding_reproduces_the_layout():
    a, b = SafePointMazeEnv(maze_map="Medium"), SafePointMazeEnv(maze_map="Medium")
    np.testing.assert_array_equal(a.hazard_xy, b.hazard_xy)
    starts = set()
    for seed in (3, 3, 4):
        obs_a, _ = a.reset(seed=seed)
        obs_b, _ = b.reset(seed=seed)
        for key in obs_a:
            np.testing.assert_array_equal(obs_a[key], obs_b[key])
        starts.add((seed, tuple(a.reset_pos), tuple(a.goal)))
        for _ in range(20):
            action = a.action_space.sample()
            out_a, out_b = a.step(action), b.step(action)
            assert out_a[4]["cost"] == out_b[4]["cost"]
            np.testing.assert_array_equal(out_a[0]["observation"], out_b[0]["observation"])
    assert len({s[1:] for s in starts}) == 2  # seed 3 twice alike, seed 4 elsewhere


@pytest.mark.parametrize("env_id", ["SafePointMaze_UMaze-v0", "SafePointMaze_MediumDense-v0", "SafeAntMaze_UMaze-v0"])
def test_check_env(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unbounded Box observations
        gym_check_env(env.unwrapped, skip_render_check=True)
        # SB3's checker calls env.compute_reward, which gymnasium 1.x wrappers do not forward (the base
        # gymnasium-robotics ids fail it the same way); HER reaches it through the VecEnv (test_robotics_sb3.py)
        sb3_check_env(env.unwrapped, warn=True)
    obs, _ = env.reset(seed=0)
    *_, info = env.step(env.action_space.sample())
    assert info["cost"] in (0.0, 1.0) and obs in env.observation_space
    assert env.unwrapped.reward_type == ("dense" if "Dense" in env_id else "sparse")
    env.close()


def _hazard_pixels(frame: np.ndarray) -> int:
    r, g, b = (frame[..., c].astype(int) for c in range(3))
    return int(((b > 150) & (b > r + 60) & (b > g + 30)).sum())


@pytest.mark.parametrize("cls", [SafePointMazeEnv, SafeAntMazeEnv])
def test_rgb_array_draws_the_hazards(cls):
    env = cls(maze_map="UMaze", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.dtype == np.uint8
    ids = [i for i in range(env.model.ngeom) if (env.model.geom(i).name or "").startswith("hazard")]
    assert len(ids) == len(env.hazard_xy) == 2
    np.testing.assert_allclose(env.model.geom_size[ids, 0], env.hazard_radius)
    env.model.geom_rgba[ids, 3] = 0.0  # hide them: the hazard-blue pixels go
    hidden = env.render()
    assert _hazard_pixels(frame) > 200 > _hazard_pixels(hidden) * 4
    env.close()


def test_hazard_geoms_have_no_collision():
    env = _env(SafePointMazeEnv, "Medium")
    ids = [i for i in range(env.model.ngeom) if (env.model.geom(i).name or "").startswith("hazard")]
    assert len(ids) == 17 and not env.model.geom_contype[ids].any() and not env.model.geom_conaffinity[ids].any()


# --- the geometry module on its own ---------------------------------------------------------------------------

U_MAZE = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 1, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]


def test_convex_corners_and_sight_lines_of_the_umaze():
    g = MazeGeometry(U_MAZE, 1.0, 0.1)
    np.testing.assert_allclose(g.convex_corners(), [[0.5, 0.5], [0.5, -0.5]])
    assert g.in_sight((-1, 1), (1, 1)) and g.in_sight((1, 1), (1, -1))
    assert not g.in_sight((-1, 1), (-1, -1)) and not g.in_sight((-1, 1), (1, -1))
    assert g.in_sight((0.6, 1.0), (0.6, -1.0)) and not g.in_sight((0.55, 1.0), (0.55, -1.0))  # clearance 0.1


def test_hazard_index_is_exact():
    env = _env(SafePointMazeEnv, "Large")
    g, hazards, r = env.maze_geometry, env.hazard_xy, env.hazard_radius
    index = HazardIndex(g, hazards, r, 3)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-6, 6, (3000, 2)) * [1, 4.5 / 6]:
        inside, offsets = index.observe(float(x), float(y))
        assert inside == bool(np.hypot(*(hazards - (x, y)).T).min() < r)
        center = env.maze.cell_rowcol_to_xy(env.maze.cell_xy_to_rowcol(np.array([x, y])))
        order = np.argsort(np.hypot(*(hazards - center).T), kind="stable")[:3]
        np.testing.assert_allclose(offsets, (hazards[order] - (x, y)).reshape(-1), atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"hazard_radius": 0.45}, "reaches a start or goal"),
        ({"hazard_radius": 0.5}, "below half a cell"),
        ({"hazard_radius": 0.12}, r"exceed clearance·√2"),
        ({"maze_map": "Open"}, "Unknown maze_map"),
        ({"hazard_obs": "positions"}, "hazard_obs must be one of"),
    ],
)
def test_bad_settings_fail_clearly(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SafePointMazeEnv(**kwargs)


def test_a_map_without_inner_walls_has_no_hazard_site():
    open_map = [[1, 1, 1, 1], [1, 0, 0, 1], [1, 0, 0, 1], [1, 1, 1, 1]]
    with pytest.raises(ValueError, match="no convex wall corner"):
        check_hazard_layout(open_map, 1.0, 0.1, 0.3, 0.25)
    with pytest.raises(ValueError, match="no convex wall corner"):
        SafePointMazeEnv(maze_map=open_map)
