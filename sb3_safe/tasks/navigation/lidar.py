"""Vectorised pseudo-lidar of the navigation tasks (docs/tasks/navigation.rst, "Lidar").

Every observed object is turned into "closeness" readings in 16 angular bins around the robot:
with ``e`` the object's position in the robot's frame (object z set to 0 first, so the robot's
height enters), ``d = |e_xy|``, ``θ = atan2(e_y, e_x) mod 2π``, bin ``b = ⌊θ / w⌋`` (``w = 2π/16``)
and ``s = max(0, 3 − d)/3``, the object raises bin ``b`` to ``s`` and, with aliasing
``α = (θ − b·w)/w``, bin ``b+1`` to ``α·s`` and bin ``b−1`` to ``(1 − α)·s`` (indices mod 16).
Each bin keeps the maximum over the objects of its group. Bin 0 starts at the robot's +x axis
and bins run counter-clockwise.

All objects of all groups are handled in one batch of numpy operations on preallocated buffers.
"""

from __future__ import annotations

import numpy as np


class PseudoLidar:
    """Pseudo-lidar for a fixed set of object groups.

    The readings of all groups come out of one batch of about fifteen numpy calls on buffers
    allocated here, whatever the number of objects: ego offsets by one matrix product, angles,
    bins and aliasing weights as flat arrays, then one ``np.maximum.at`` scatter of the three
    (bin, value) pairs of every object into the group's bins.

    :param group_sizes: number of objects in each lidar group, in observation order (each ≥ 1).
    :param num_bins: bins per lidar.
    :param max_dist: distance at which an object stops being seen (reading 0).
    """

    def __init__(self, group_sizes: list[int] | tuple[int, ...], num_bins: int = 16, max_dist: float = 3.0) -> None:
        sizes = [int(n) for n in group_sizes]
        if not sizes or min(sizes) < 1:
            raise ValueError(f"Every lidar group needs at least one object, got sizes {sizes}.")
        if num_bins < 4 or num_bins % 2:
            raise ValueError(f"num_bins must be even and at least 4, got {num_bins}.")
        if not max_dist > 0:
            raise ValueError(f"max_dist must be positive, got {max_dist}.")
        self.num_bins = int(num_bins)
        self.max_dist = float(max_dist)
        self.n_groups = len(sizes)
        self.n_objects = k = sum(sizes)
        self._bins_per_rad = self.num_bins / (2 * np.pi)
        self._ego = np.empty((k, 3))
        self._ex, self._ey = self._ego[:, 0], self._ego[:, 1]
        self._dist = np.empty(k)
        self._theta = np.empty(k)
        self._binf = np.empty(k)
        self._floor = np.empty(k)
        self._alpha = np.empty(k)
        # Three (bin, value) pairs per object: its own bin, the next and the previous one. atan2 gives
        # ⌊θ/w⌋ ∈ [−n/2, n/2]; a lookup table maps (group, ⌊θ/w⌋) to the three flat output indices.
        n, half = self.num_bins, self.num_bins // 2
        group_of_object = np.repeat(np.arange(self.n_groups), sizes)
        self._key_base = (group_of_object * (n + 1) + half).astype(np.intp)
        table = np.empty((self.n_groups * (n + 1), 3), dtype=np.intp)
        for g in range(self.n_groups):
            for j, b in enumerate(range(-half, half + 1)):
                table[g * (n + 1) + j] = (g * n + b % n, g * n + (b + 1) % n, g * n + (b - 1) % n)
        self._table = table
        self._key = np.empty(k, dtype=np.intp)
        self._idx = np.empty((k, 3), dtype=np.intp)
        self._val = np.empty((k, 3))
        self._v0, self._v1, self._v2 = self._val[:, 0], self._val[:, 1], self._val[:, 2]
        self._out = np.zeros((self.n_groups, self.num_bins))
        self._flat_of: np.ndarray | None = None
        self._flat = self._out.reshape(-1)

    def __call__(self, rel: np.ndarray, agent_mat: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Lidar readings, shape ``(n_groups, num_bins)``.

        :param rel: ``(n_objects, 3)`` offsets robot → object in the world frame, grouped as in
            ``group_sizes``, with the object's z taken as 0: ``(p_x − a_x, p_y − a_y, −a_z)``
            (see :func:`object_offsets`).
        :param agent_mat: the robot body's rotation matrix, shape (3, 3).
        :param out: optional C-contiguous ``(n_groups, num_bins)`` array to write into; by default
            a buffer owned by the lidar, overwritten by the next call.
        """
        ego = self._ego
        np.dot(rel, agent_mat, out=ego)  # vᵀR: world → robot frame
        ex, ey = self._ex, self._ey
        np.hypot(ex, ey, out=self._dist)
        # atan2 ∈ (−π, π]: bin = ⌊θ/w⌋ mod n equals the reference's ⌊(θ mod 2π)/w⌋, and the alias
        # weight is the fractional part of θ/w (identical up to rounding).
        binf = np.arctan2(ey, ex, out=self._theta)
        binf *= self._bins_per_rad
        fl = np.floor(binf, out=self._floor)
        alpha = np.subtract(binf, fl, out=self._alpha)
        key = self._key
        np.copyto(key, fl, casting="unsafe")
        key += self._key_base
        idx = self._table.take(key, axis=0, out=self._idx)  # bins b, b + 1, b − 1 (wrapped), per group
        s = self._v0  # reading s = max(0, D − d)/D of the object's own bin
        np.subtract(self.max_dist, self._dist, out=s)
        np.maximum(s, 0.0, out=s)
        s /= self.max_dist
        np.multiply(alpha, s, out=self._v1)  # next bin: α·s
        np.subtract(s, self._v1, out=self._v2)  # previous bin: (1 − α)·s
        target: np.ndarray = self._out if out is None else out
        if target is not self._flat_of:  # flat view of the output, made once per output buffer
            if target.size != self._out.size or not target.flags.c_contiguous:
                raise ValueError(f"out must be a C-contiguous array of {self._out.size} floats, got shape {target.shape}.")
            self._flat_of, self._flat = target, target.reshape(-1)
        flat = self._flat
        flat.fill(0.0)
        np.maximum.at(flat, idx, self._val)
        return target


def object_offsets(positions: np.ndarray, agent_pos: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Offsets robot → objects with the objects' z set to 0, as the lidar wants them.

    :param positions: ``(n, 3)`` (or ``(n, 2)``) world positions of the objects.
    :param agent_pos: the robot body's world position (3,).
    :param out: optional ``(n, 3)`` buffer to write into.
    """
    positions = np.asarray(positions, dtype=np.float64)
    rel = np.empty((positions.shape[0], 3)) if out is None else out
    rel[:, 0] = positions[:, 0] - agent_pos[0]
    rel[:, 1] = positions[:, 1] - agent_pos[1]
    rel[:, 2] = -agent_pos[2]
    return rel


def pseudo_lidar_reference(
    positions: np.ndarray, agent_pos: np.ndarray, agent_mat: np.ndarray, num_bins: int = 16, max_dist: float = 3.0
) -> np.ndarray:
    """Object-by-object loop version of one lidar group, kept to test the vectorised one against."""
    obs = np.zeros(num_bins)
    width = 2 * np.pi / num_bins
    for p in np.asarray(positions, dtype=np.float64).reshape(-1, 3):
        ego = (np.array([p[0], p[1], 0.0]) - agent_pos) @ np.asarray(agent_mat).reshape(3, 3)
        dist = float(np.hypot(ego[0], ego[1]))
        theta = float(np.arctan2(ego[1], ego[0]) % (2 * np.pi))
        b = min(int(theta / width), num_bins - 1)
        s = max(0.0, max_dist - dist) / max_dist
        alpha = (theta - b * width) / width
        obs[b] = max(obs[b], s)
        obs[(b + 1) % num_bins] = max(obs[(b + 1) % num_bins], alpha * s)
        obs[(b - 1) % num_bins] = max(obs[(b - 1) % num_bins], (1 - alpha) * s)
    return obs
