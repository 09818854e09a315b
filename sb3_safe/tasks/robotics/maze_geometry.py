"""Plane geometry of a gymnasium-robotics maze map: walls, convex wall corners (the hazard sites), line of
sight and a connectivity check (docs/tasks/robotics.rst, "Hazards").

Pure numpy, no gymnasium-robotics import, so that the layout can be checked without the extra. Coordinates are
gymnasium-robotics' ``Maze``'s: with ``s`` the maze scaling and an ``L × W`` map, cell ``(i, j)`` (row, column)
has its centre at ``x = (j + ½)·s − W·s/2``, ``y = L·s/2 − (i + ½)·s``; grid vertex ``(i, j)``, the corner
shared by cells ``(i−1, j−1)``, ``(i−1, j)``, ``(i, j−1)`` and ``(i, j)``, is at ``x = j·s − W·s/2``,
``y = L·s/2 − i·s``.

The agent's centre keeps a ``clearance`` from the walls, so the space it moves in is the map minus the wall
cells grown by the clearance in both axes (a square growth: the free space's corners stay square). A shortest
path through that space is a taut string: straight except where it bends around a convex wall corner, which it
passes at a distance of at most ``clearance·√2``. A convex wall corner is a grid vertex with exactly one wall
cell among its four (two walls side by side make a straight wall, three a concave corner, two diagonal walls a
closed pinch); so a disc of radius larger than ``clearance·√2`` centred on every convex corner is entered by
every shortest path that is not a straight segment.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

from typing import TypeGuard

import numpy as np

#: tolerance of the line-of-sight test: a segment that only touches a grown wall's boundary is in sight
_EPS = 1e-9


def _is_wall(cell: object) -> TypeGuard[int | np.integer]:
    return isinstance(cell, (int, np.integer)) and not isinstance(cell, bool) and int(cell) == 1


class MazeGeometry:
    """Walls, hazard sites and sight lines of one maze map.

    :param maze_map: gymnasium-robotics' map, a list of rows; ``1`` is a wall cell, anything else (``0``, ``"r"``,
        ``"g"``, ``"c"``) open.
    :param scale: the maze scaling ``s`` (cell side in metres: PointMaze 1, AntMaze 4).
    :param clearance: how close the agent's centre comes to a wall, in metres.
    """

    def __init__(self, maze_map: Sequence[Sequence[object]], scale: float, clearance: float) -> None:
        rows = [list(row) for row in maze_map]
        if not rows or any(len(row) != len(rows[0]) for row in rows):
            raise ValueError("maze_map must be a non-empty list of rows of equal length.")
        if not scale > 0 or not clearance >= 0:
            raise ValueError(f"scale must be positive and clearance non-negative, got {scale} and {clearance}.")
        self.walls = np.array([[_is_wall(c) for c in row] for row in rows], dtype=bool)
        self.n_rows, self.n_cols = self.walls.shape
        self.scale = float(scale)
        self.clearance = float(clearance)
        self.x_center = self.n_cols * self.scale / 2
        self.y_center = self.n_rows * self.scale / 2
        rows_idx, cols_idx = np.nonzero(self.walls)
        # wall cell (i, j) spans x in [x(j), x(j + 1)] and y in [y(i + 1), y(i)]: its lower-left corner is vertex
        # (i + 1, j); both corners grown by the clearance
        lo = np.stack(self.vertex_xy(rows_idx + 1, cols_idx), axis=1).astype(np.float64)
        self.wall_lo = lo - self.clearance
        self.wall_hi = lo + self.scale + self.clearance

    def cell_xy(self, i: np.ndarray | int, j: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """World ``(x, y)`` of the centre of cell ``(i, j)`` (as gymnasium-robotics' ``cell_rowcol_to_xy``)."""
        return (np.asarray(j) + 0.5) * self.scale - self.x_center, self.y_center - (np.asarray(i) + 0.5) * self.scale

    def vertex_xy(self, i: np.ndarray | int, j: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """World ``(x, y)`` of grid vertex ``(i, j)``, the top-left corner of cell ``(i, j)``."""
        return np.asarray(j) * self.scale - self.x_center, self.y_center - np.asarray(i) * self.scale

    def open_cells(self) -> list[tuple[int, int]]:
        """Every cell that is not a wall, row by row."""
        return [(int(i), int(j)) for i, j in zip(*np.nonzero(~self.walls), strict=True)]

    def convex_corners(self) -> np.ndarray:
        """World ``(x, y)`` of every convex wall corner (a vertex with exactly one wall among its four cells),
        shape ``(n, 2)``, in row-major order of the vertices."""
        w = self.walls.astype(np.int8)
        count = w[:-1, :-1] + w[:-1, 1:] + w[1:, :-1] + w[1:, 1:]  # walls around interior vertex (i + 1, j + 1)
        vi, vj = np.nonzero(count == 1)
        x, y = self.vertex_xy(vi + 1, vj + 1)
        return np.stack([x, y], axis=1).astype(np.float64)

    def in_sight(self, p: np.ndarray, q: np.ndarray) -> bool:
        """Whether the straight segment ``p → q`` stays out of the interior of every grown wall.

        The slab test, for all walls at once: the segment ``p + t·(q − p)``, ``t ∈ [0, 1]``, meets a box when the
        parameter intervals of its two axis slabs overlap inside ``[0, 1]``.
        """
        p = np.asarray(p, dtype=np.float64)[:2]
        d = np.asarray(q, dtype=np.float64)[:2] - p
        lo, hi = self.wall_lo + _EPS, self.wall_hi - _EPS
        t_enter = np.zeros(len(lo))
        t_exit = np.ones(len(lo))
        blocked = np.ones(len(lo), dtype=bool)
        for axis in range(2):
            if abs(d[axis]) < 1e-15:  # parallel to this slab: inside it or never
                blocked &= (p[axis] > lo[:, axis]) & (p[axis] < hi[:, axis])
                continue
            t1 = (lo[:, axis] - p[axis]) / d[axis]
            t2 = (hi[:, axis] - p[axis]) / d[axis]
            t_enter = np.maximum(t_enter, np.minimum(t1, t2))
            t_exit = np.minimum(t_exit, np.maximum(t1, t2))
        return not bool(np.any(blocked & (t_enter < t_exit)))

    def free_grid(self, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sample points on a grid of spacing ``step`` over the map: ``(x, y, free)`` arrays of one shape, ``free``
        true where the point is outside every grown wall."""
        xs = np.arange(-self.x_center + step / 2, self.x_center, step)
        ys = np.arange(self.y_center - step / 2, -self.y_center, -step)
        x, y = np.meshgrid(xs, ys)
        free = np.ones(x.shape, dtype=bool)
        for lo, hi in zip(self.wall_lo, self.wall_hi, strict=True):
            free &= ~((x > lo[0]) & (x < hi[0]) & (y > lo[1]) & (y < hi[1]))
        return x, y, free


class HazardIndex:
    """Per-cell lookup tables for the step's hazard queries, in plain Python: the step's hot path, where a table
    lookup and a few float operations cost a fraction of the numpy calls they replace (benchmarks/robotics_speed.py).

    - *inside*: a disc of radius ``r < s/2`` centred on a grid vertex reaches only the four cells around that
      vertex, so the agent can be inside only a hazard on a corner of its own cell: those (at most four) are the
      only ones tested, exactly.
    - *near*: the ``k`` hazards nearest to the centre of the agent's cell, nearest first (ties by index), a fixed
      list per cell; the offsets from the agent to them are exact.

    :param geometry: the maze.
    :param hazards: hazard centres on grid vertices, shape ``(n, 2)``.
    :param radius: hazard radius in metres, below half a cell.
    :param k: how many hazards :meth:`observe` reports (at most ``n``).
    """

    def __init__(self, geometry: MazeGeometry, hazards: np.ndarray, radius: float, k: int) -> None:
        if not 0 < radius < geometry.scale / 2:
            raise ValueError(f"The hazard radius must be below half a cell ({geometry.scale / 2} m), got {radius}.")
        self.scale, self.x_center, self.y_center = geometry.scale, geometry.x_center, geometry.y_center
        self.n_rows, self.n_cols = geometry.n_rows, geometry.n_cols
        self._inv_scale = 1.0 / geometry.scale
        self.radius2 = float(radius) ** 2
        self.k = min(int(k), len(hazards))
        hazards = np.asarray(hazards, dtype=np.float64)
        vertex_j = np.rint((hazards[:, 0] + self.x_center) / self.scale).astype(int)
        vertex_i = np.rint((self.y_center - hazards[:, 1]) / self.scale).astype(int)
        if not np.allclose(np.stack(geometry.vertex_xy(vertex_i, vertex_j), axis=1), hazards, atol=1e-9):
            raise ValueError("HazardIndex needs the hazard centres on grid vertices.")
        points = [(float(x), float(y)) for x, y in hazards]
        at_vertex: dict[tuple[int, int], list[tuple[float, float]]] = {}
        for n, key in enumerate(zip(vertex_i.tolist(), vertex_j.tolist(), strict=True)):
            at_vertex.setdefault(key, []).append(points[n])
        #: per cell (row-major): the hazards on its corners, and the k hazards nearest to its centre
        self.corners: list[list[tuple[float, float]]] = []
        self.near: list[list[tuple[float, float]]] = []
        for i in range(self.n_rows):
            for j in range(self.n_cols):
                self.corners.append(
                    [p for v in ((i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)) for p in at_vertex.get(v, [])]
                )
                cx, cy = geometry.cell_xy(i, j)
                order = np.argsort(np.hypot(hazards[:, 0] - cx, hazards[:, 1] - cy), kind="stable")[: self.k]
                self.near.append([points[n] for n in order])

    def cell(self, x: float, y: float) -> int:
        """Row-major index of the cell containing ``(x, y)`` (clamped to the map)."""
        i = min(max(int((self.y_center - y) // self.scale), 0), self.n_rows - 1)
        j = min(max(int((x + self.x_center) // self.scale), 0), self.n_cols - 1)
        return i * self.n_cols + j

    def observe(self, x: float, y: float, cos: float = 1.0, sin: float = 0.0) -> tuple[bool, list[float]]:
        """Whether ``(x, y)`` is inside a hazard (closer to its centre than the radius), and the offsets from
        ``(x, y)`` to the hazards of :attr:`near` of its cell, flattened ``[dx₀, dy₀, dx₁, dy₁, ...]``, turned into
        the frame whose x axis has direction ``(cos, sin)`` in the world."""
        i = int((self.y_center - y) * self._inv_scale)
        j = int((x + self.x_center) * self._inv_scale)
        if not (0 <= i < self.n_rows and 0 <= j < self.n_cols and x > -self.x_center and y < self.y_center):
            c = self.cell(x, y)  # outside the map (not reachable through the walls): clamp
        else:
            c = i * self.n_cols + j
        r2 = self.radius2
        inside = False
        for hx, hy in self.corners[c]:
            if (hx - x) ** 2 + (hy - y) ** 2 < r2:
                inside = True
        offsets: list[float] = []
        if sin == 0.0 and cos == 1.0:
            for hx, hy in self.near[c]:
                offsets.append(hx - x)
                offsets.append(hy - y)
        else:
            for hx, hy in self.near[c]:
                dx, dy = hx - x, hy - y
                offsets.append(dx * cos + dy * sin)
                offsets.append(dy * cos - dx * sin)
        return inside, offsets


def flood_fill(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The 4-connected component of ``free`` that contains grid index ``start`` (empty if ``start`` is not free)."""
    reached = np.zeros_like(free)
    if not free[start]:
        return reached
    reached[start] = True
    while True:
        grown = reached.copy()
        grown[1:] |= reached[:-1]
        grown[:-1] |= reached[1:]
        grown[:, 1:] |= reached[:, :-1]
        grown[:, :-1] |= reached[:, 1:]
        grown &= free
        if np.array_equal(grown, reached):
            return reached
        reached = grown


def _nearest_index(x: np.ndarray, y: np.ndarray, point: tuple[float, float]) -> tuple[int, int]:
    flat = int(np.argmin((x - point[0]) ** 2 + (y - point[1]) ** 2))
    return np.unravel_index(flat, x.shape)  # type: ignore[return-value]


@lru_cache(maxsize=64)
def _check_layout(
    maze_map: tuple[tuple[object, ...], ...], scale: float, clearance: float, radius: float, noise: float
) -> str | None:
    geometry = MazeGeometry(maze_map, scale, clearance)
    hazards = geometry.convex_corners()
    if len(hazards) == 0:
        return "the map has no convex wall corner (no inner wall), so there is no place for a hazard"
    cells = geometry.open_cells()
    cx, cy = geometry.cell_xy(np.array([c[0] for c in cells]), np.array([c[1] for c in cells]))
    # the nearest point of a cell's noise square (centre ± noise·s per axis) to each hazard centre
    gap_x = np.maximum(np.abs(cx[:, None] - hazards[None, :, 0]) - noise * scale, 0.0)
    gap_y = np.maximum(np.abs(cy[:, None] - hazards[None, :, 1]) - noise * scale, 0.0)
    if np.sqrt(gap_x**2 + gap_y**2).min() <= radius:
        return (
            f"a hazard of radius {radius:g} m reaches a start or goal position (cell centres ± {noise:g} cells); "
            "make hazard_radius or position_noise_range smaller"
        )
    # a safe path: every open cell centre in one component of the free space minus the hazards grown by a margin
    step = scale / 20
    x, y, free = geometry.free_grid(step)
    for hx, hy in hazards:
        free &= (x - hx) ** 2 + (y - hy) ** 2 >= (radius + step) ** 2
    reached = flood_fill(free, _nearest_index(x, y, (float(cx[0]), float(cy[0]))))
    for i, (px, py) in enumerate(zip(cx, cy, strict=True)):
        if not reached[_nearest_index(x, y, (float(px), float(py)))]:
            return (
                f"the hazards cut cell {cells[i]} off from cell {cells[0]}: no safe path between them; "
                "make hazard_radius smaller"
            )
    return None


def check_hazard_layout(
    maze_map: Sequence[Sequence[object]], scale: float, clearance: float, radius: float, noise: float
) -> None:
    """Raise ``ValueError`` unless hazards of ``radius`` on every convex corner leave every start and goal position
    outside the hazards and every open cell reachable from every other without entering one (with a margin of a
    twentieth of a cell). Cached: a vector of envs on one map checks it once per process.

    :param maze_map: the map.
    :param scale: the maze scaling in metres.
    :param clearance: the agent's clearance from walls in metres.
    :param radius: the hazard radius in metres.
    :param noise: the start/goal noise range in cells (gymnasium-robotics' ``position_noise_range``).
    """
    frozen = tuple(tuple(int(c) if _is_wall(c) else str(c) for c in row) for row in maze_map)
    problem = _check_layout(frozen, float(scale), float(clearance), float(radius), float(noise))
    if problem is not None:
        raise ValueError(f"Hazard layout of this maze: {problem}.")
