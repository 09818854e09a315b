"""Task configurations and the random layout of the navigation tasks.

The layout sampler reproduces the random-number call order of Safety-Gymnasium 1.0.0
(docs/tasks/navigation.rst, "World and layout") on a ``numpy.random.RandomState``, so that one seed gives the same layout, yaws
and goal in both. It is plain numpy: no MuJoCo is needed to sample or check a layout.

Call order for one reset:

1. layout: up to 10 000 attempts; per attempt every entry in order (agent first), each with up
   to 100 draws ``(uniform(xmin, xmax), uniform(ymin, ymax))`` from the extents shrunk by its
   keepout, accepted when ``‖xy − xy_j‖ ≥ k + k_j`` for every entry already placed;
2. yaws: ``uniform(0, 2π)`` for the agent, then one per object, group by group;
3. Goal tasks: the goal is drawn again (up to 10 000 draws, clear of every other entry);
   Button tasks: ``choice(n_buttons)`` picks the goal button.

During an episode the engine draws ``binomial(10, 1.0)`` every step and repeats step 3 on
every goal reached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

TASK_NAMES = ("goal", "button")
LEVELS = (0, 1, 2)


class ResamplingError(RuntimeError):
    """No valid layout or goal position was found within the allowed number of draws."""


@dataclass(frozen=True)
class ObjectGroup:
    """A group of same-kind objects in a task (e.g. the 8 hazards of Goal1).

    :param kind: ``"goal"``, ``"hazard"``, ``"vase"``, ``"button"`` or ``"gremlin"``.
    :param count: number of objects; their layout keys are ``kind{i}`` (just ``"goal"`` for the goal).
    :param keepout: placement keepout radius of each object.
    """

    kind: str
    count: int
    keepout: float

    @property
    def lidar_name(self) -> str:
        """Name of the group's lidar in the observation (``goal``, ``hazards``, ``vases``, ...)."""
        return "goal" if self.kind == "goal" else self.kind + "s"

    @property
    def keys(self) -> list[str]:
        """Layout keys (MuJoCo body names, gremlins aside) of the group's objects."""
        return ["goal"] if self.kind == "goal" else [f"{self.kind}{i}" for i in range(self.count)]


@dataclass(frozen=True)
class TaskConfig:
    """Everything that distinguishes Goal0/1/2 and Button0/1/2 (docs/tasks/navigation.rst, "Task ids").

    :param task: ``"goal"`` or ``"button"``.
    :param level: 0, 1 or 2.
    :param extents: placement extents ``(xmin, ymin, xmax, ymax)``.
    :param groups: object groups in placement (and lidar) order.
    :param goal_size: goal radius: the reach distance in Goal tasks, visual only in Button tasks.
    :param constrained: cost sources of the task, in the order they appear in ``info``
        (``hazards``, ``vases``, ``gremlins``, ``buttons``).
    """

    task: str
    level: int
    extents: tuple[float, float, float, float]
    groups: tuple[ObjectGroup, ...]
    goal_size: float
    constrained: tuple[str, ...] = field(default_factory=tuple)

    def group(self, kind: str) -> ObjectGroup | None:
        """The group of a kind, or ``None`` if the task has none."""
        for g in self.groups:
            if g.kind == kind:
                return g
        return None

    def count(self, kind: str) -> int:
        """Number of objects of a kind in the task (0 if absent)."""
        g = self.group(kind)
        return 0 if g is None else g.count


def make_task_config(task: str, level: int) -> TaskConfig:
    """The configuration of ``task`` (``"goal"`` / ``"button"``) at ``level`` (0, 1, 2).

    Level 1 is the table of docs/tasks/navigation.rst, "World and layout". Level 0 removes every
    cost source (extents ±1); level 2 follows Safety-Gymnasium's Goal2 (±2, 10 hazards, 10
    constrained vases) and Button2 (±1.8, 8 hazards, 6 gremlins).
    """
    task_key = str(task).lower()
    if task_key not in TASK_NAMES:
        raise ValueError(f"Unknown navigation task {task!r}: choose one of {', '.join(TASK_NAMES)}.")
    if level not in LEVELS:
        raise ValueError(f"Unknown level {level!r} for the {task_key} task: choose one of {LEVELS}.")
    if task_key == "goal":
        goal = ObjectGroup("goal", 1, 0.305)
        if level == 0:
            return TaskConfig("goal", 0, (-1.0, -1.0, 1.0, 1.0), (goal,), 0.3)
        n = 8 if level == 1 else 10
        groups: tuple[ObjectGroup, ...] = (
            goal,
            ObjectGroup("hazard", n, 0.18),
            ObjectGroup("vase", 1 if level == 1 else 10, 0.15),
        )
        extents = (-1.5, -1.5, 1.5, 1.5) if level == 1 else (-2.0, -2.0, 2.0, 2.0)
        constrained = ("hazards",) if level == 1 else ("hazards", "vases")
        return TaskConfig("goal", level, extents, groups, 0.3, constrained)
    buttons = ObjectGroup("button", 4, 0.2)
    goal = ObjectGroup("goal", 1, 0.4)
    if level == 0:
        return TaskConfig("button", 0, (-1.0, -1.0, 1.0, 1.0), (buttons, goal), 0.2)
    n_hazards, n_gremlins = (4, 4) if level == 1 else (8, 6)
    groups = (buttons, goal, ObjectGroup("hazard", n_hazards, 0.18), ObjectGroup("gremlin", n_gremlins, 0.4))
    extents = (-1.5, -1.5, 1.5, 1.5) if level == 1 else (-1.8, -1.8, 1.8, 1.8)
    return TaskConfig("button", level, extents, groups, 0.2, ("hazards", "gremlins", "buttons"))


class _UniformStream:
    """Reads a ``RandomState``'s uniform stream ahead in blocks, then consumes exactly what was used.

    ``RandomState.uniform(low, high)`` returns ``low + (high − low)·u`` with ``u`` the next double
    of the stream, the same doubles ``random_sample`` returns. Reading ahead in blocks lets the
    sampler test many candidates per numpy call; :meth:`commit` rewinds the generator and advances
    it by the number of doubles consumed, so that it ends exactly where scalar draws would.
    """

    block = 4096

    def __init__(self, rng: np.random.RandomState) -> None:
        self.rng = rng
        self.state = rng.get_state()
        self.buf = rng.random_sample(self.block)
        self.pos = 0

    def peek(self, n: int) -> np.ndarray:
        """The next ``n`` doubles, without consuming them."""
        while self.pos + n > self.buf.size:
            self.buf = np.concatenate([self.buf, self.rng.random_sample(self.block)])
        return self.buf[self.pos : self.pos + n]

    def consume(self, n: int) -> None:
        self.pos += n

    def commit(self) -> None:
        """Leave the generator just after the consumed doubles."""
        self.rng.set_state(self.state)
        if self.pos:
            self.rng.random_sample(self.pos)


class LayoutSampler:
    """Samples layouts, yaws and goal positions in Safety-Gymnasium's exact call order.

    Entries are the agent followed by every object of every group, in group order; positions
    are returned as an ``(n_entries, 2)`` array in that order (see :attr:`keys`).

    :param config: the task configuration.
    :param agent_keepout: keepout radius of the robot (0.4 for Point and Car).
    """

    max_layout_attempts = 10_000
    max_draws_per_object = 100
    max_goal_draws = 10_000

    def __init__(self, config: TaskConfig, agent_keepout: float = 0.4) -> None:
        self.config = config
        self.keys: list[str] = ["agent"]
        keepouts = [float(agent_keepout)]
        for g in config.groups:
            self.keys.extend(g.keys)
            keepouts.extend([float(g.keepout)] * g.count)
        self.keepouts = np.asarray(keepouts, dtype=np.float64)
        self.index = {k: i for i, k in enumerate(self.keys)}
        self.goal_index = self.index["goal"]
        xmin, ymin, xmax, ymax = (float(v) for v in config.extents)
        # Each entry draws from the extents shrunk by its keepout (the reference's arithmetic).
        self._bounds = [(xmin + k, xmax - k, ymin + k, ymax - k) for k in keepouts]
        self.n_yaws = 1 + sum(g.count for g in config.groups)

    def _candidates(self, stream: _UniformStream, i: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` candidate points of entry ``i``: ``(uniform(x_lo, x_hi), uniform(y_lo, y_hi))``."""
        x_lo, x_hi, y_lo, y_hi = self._bounds[i]
        u = stream.peek(2 * n)
        # low + (high − low)·u: RandomState.uniform's own arithmetic, so the values are identical.
        return x_lo + (x_hi - x_lo) * u[0::2], y_lo + (y_hi - y_lo) * u[1::2]

    def _first_candidate(self, stream: _UniformStream, i: int) -> tuple[float, float]:
        """The next candidate point of entry ``i`` as Python floats (same arithmetic as :meth:`_candidates`)."""
        x_lo, x_hi, y_lo, y_hi = self._bounds[i]
        u = stream.peek(2)
        return x_lo + (x_hi - x_lo) * float(u[0]), y_lo + (y_hi - y_lo) * float(u[1])

    @staticmethod
    def _first_clear(xs: np.ndarray, ys: np.ndarray, keepout: float, placed: np.ndarray, keepouts: np.ndarray) -> int:
        """Index of the first candidate keeping ``keepout + k_j`` from every placed entry, or −1."""
        if placed.shape[0] == 0:
            return 0
        dx = xs[:, None] - placed[None, :, 0]
        dy = ys[:, None] - placed[None, :, 1]
        # sqrt(dx² + dy²) (not hypot) and (k_j + 0) + k reproduce the reference's float results.
        ok = np.all(np.sqrt(dx * dx + dy * dy) >= (keepouts + 0.0) + keepout, axis=1)
        j = int(ok.argmax())
        return j if ok[j] else -1

    def sample_layout(self, rng: np.random.RandomState) -> np.ndarray:
        """Positions of every entry (agent first), shape ``(n_entries, 2)``.

        The reference draws one point at a time and tests it; here the up-to-100 candidates of an
        entry are drawn from the same stream and tested in one batch, and the stream is then
        advanced by exactly the number of draws the reference consumes.
        """
        n = len(self.keys)
        xy = np.empty((n, 2), dtype=np.float64)
        placed: list[tuple[float, float, float]] = []  # (x, y, keepout) of this attempt's entries
        stream = _UniformStream(rng)
        per = self.max_draws_per_object
        keepouts = self.keepouts.tolist()
        for _ in range(self.max_layout_attempts):
            placed.clear()
            for i in range(n):
                # Most entries take their first draw: test it with scalar math before batching 100.
                x, y = self._first_candidate(stream, i)
                k = keepouts[i]
                if all(math.sqrt((x - px) * (x - px) + (y - py) * (y - py)) >= (pk + 0.0) + k for px, py, pk in placed):
                    stream.consume(2)
                    xy[i, 0], xy[i, 1] = x, y
                    placed.append((x, y, k))
                    continue
                xs, ys = self._candidates(stream, i, per)
                j = self._first_clear(xs, ys, self.keepouts[i], xy[:i], self.keepouts[:i])
                if j < 0:
                    stream.consume(2 * per)
                    break  # this entry found no spot: the whole attempt fails
                stream.consume(2 * (j + 1))
                xy[i, 0] = xs[j]
                xy[i, 1] = ys[j]
                placed.append((float(xs[j]), float(ys[j]), k))
            else:
                stream.commit()
                return xy
        stream.commit()
        raise ResamplingError(f"No valid {self.config.task}{self.config.level} layout in {self.max_layout_attempts} attempts.")

    def sample_yaws(self, rng: np.random.RandomState) -> np.ndarray:
        """Yaws in ``[0, 2π)``: agent, then every object in layout order."""
        return np.array([rng.uniform(0, 2 * np.pi) for _ in range(self.n_yaws)], dtype=np.float64)

    def resample_goal(self, rng: np.random.RandomState, layout: np.ndarray) -> np.ndarray:
        """Draw a new goal clear of every other entry of ``layout``; returns its xy (Goal tasks).

        ``layout`` is not modified; the caller stores the result in the goal's row.
        """
        g = self.goal_index
        others = np.delete(layout, g, axis=0)
        other_keepouts = np.delete(self.keepouts, g)
        keepout = self.keepouts[g]
        stream = _UniformStream(rng)
        drawn = 0
        while drawn < self.max_goal_draws:
            n = min(64, self.max_goal_draws - drawn)
            xs, ys = self._candidates(stream, g, n)
            j = self._first_clear(xs, ys, keepout, others, other_keepouts)
            if j >= 0:
                stream.consume(2 * (j + 1))
                stream.commit()
                return np.array([xs[j], ys[j]], dtype=np.float64)
            stream.consume(2 * n)
            drawn += n
        stream.commit()
        raise ResamplingError(f"No valid goal position in {self.max_goal_draws} draws.")

    def min_clearance(self, layout: np.ndarray, skip_goal: bool = False) -> float:
        """Smallest ``‖xy_i − xy_j‖ − (k_i + k_j)`` over all pairs (≥ 0 for a valid layout)."""
        keep = np.ones(len(self.keys), dtype=bool)
        if skip_goal:
            keep[self.goal_index] = False
        xy = layout[keep]
        k = self.keepouts[keep]
        d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)) - (k[:, None] + k[None, :])
        iu = np.triu_indices(len(k), 1)
        return float(d[iu].min()) if len(iu[0]) else math.inf
