"""The vectorised pseudo-lidar against the examples of docs/tasks/navigation.rst, "Lidar", and a per-object loop."""

import math

import numpy as np
import pytest

from sb3_safe.tasks.navigation.lidar import PseudoLidar, object_offsets, pseudo_lidar_reference

AGENT = np.array([0.3, -0.2, 0.1])


def yaw_mat(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def at(bearing_deg: float, dist: float, yaw: float = 0.0) -> np.ndarray:
    """World position of an object ``dist`` m from AGENT at ``bearing_deg`` from the robot's +x."""
    a = yaw + math.radians(bearing_deg)
    return np.array([AGENT[0] + dist * math.cos(a), AGENT[1] + dist * math.sin(a), 0.02])


def one_group(positions, yaw=0.0):
    positions = np.atleast_2d(positions)
    lidar = PseudoLidar([len(positions)])
    return lidar(object_offsets(positions, AGENT), yaw_mat(yaw))[0].copy()


@pytest.mark.parametrize("yaw", [0.0, 1.3, -2.9])
def test_object_dead_ahead(yaw):
    bins = one_group(at(0.0, 1.5, yaw), yaw)
    expected = np.zeros(16)
    expected[[0, 15]] = 0.5
    np.testing.assert_allclose(bins, expected, atol=1e-12)


def test_object_at_centre_of_bin0():
    bins = one_group(at(11.25, 1.5))
    expected = np.zeros(16)
    expected[0], expected[1], expected[15] = 0.5, 0.25, 0.25
    np.testing.assert_allclose(bins, expected, atol=1e-12)


def test_object_at_90_degrees():
    bins = one_group(at(90.0, 1.5, yaw=0.4), yaw=0.4)
    expected = np.zeros(16)
    expected[[3, 4]] = 0.5
    np.testing.assert_allclose(bins, expected, atol=1e-12)


def test_object_beyond_range_reads_zero():
    np.testing.assert_array_equal(one_group(at(40.0, 3.2)), np.zeros(16))


def test_nearer_object_in_a_bin_wins_and_groups_are_separate():
    near, far = at(50.0, 0.9), at(52.0, 2.4)
    bins = one_group(np.stack([far, near]))
    np.testing.assert_allclose(bins, one_group(near), atol=1e-12)
    lidar = PseudoLidar([1, 1])
    out = lidar(object_offsets(np.stack([near, far]), AGENT), np.eye(3))
    np.testing.assert_allclose(out[0], one_group(near), atol=1e-12)
    np.testing.assert_allclose(out[1], one_group(far), atol=1e-12)


def test_robot_height_enters_through_a_tilted_frame():
    """Objects count at z = 0 and the robot at its body height: upright this changes nothing, tilted
    the height shifts the ego offset. The vectorised lidar does what the reference formula does."""
    tilted = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(0.3), -math.sin(0.3)], [0.0, math.sin(0.3), math.cos(0.3)]])
    pos = at(90.0, 1.5)
    got = PseudoLidar([1])(object_offsets(pos[None], AGENT), tilted)[0]
    np.testing.assert_allclose(got, pseudo_lidar_reference(pos[None], AGENT, tilted), atol=1e-12)
    low = PseudoLidar([1])(object_offsets(pos[None], AGENT * [1, 1, 0]), tilted)[0]
    assert not np.allclose(got, low)


def test_matches_loop_reference_on_random_scenes():
    rng = np.random.default_rng(0)
    sizes = [1, 8, 1]
    lidar = PseudoLidar(sizes)
    starts = np.cumsum([0, *sizes[:-1]])
    for _ in range(300):
        positions = rng.uniform(-3, 3, (10, 3))
        agent = np.array([*rng.uniform(-1, 1, 2), 0.1])
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        out = lidar(object_offsets(positions, agent), rot)
        for g, (s, n) in enumerate(zip(starts, sizes, strict=True)):
            np.testing.assert_allclose(out[g], pseudo_lidar_reference(positions[s : s + n], agent, rot), atol=1e-12)
        assert np.all((out >= 0) & (out <= 1))


def test_writes_into_given_buffer():
    lidar = PseudoLidar([2])
    rel = object_offsets(np.stack([at(10, 1.0), at(200, 2.0)]), AGENT)
    expected = lidar(rel, np.eye(3)).copy()
    out = np.full((1, 16), 7.0)
    assert lidar(rel, np.eye(3), out=out) is out
    np.testing.assert_array_equal(out, expected)
    with pytest.raises(ValueError, match="C-contiguous"):
        lidar(rel, np.eye(3), out=np.zeros((16, 2))[:, 0])


def test_bad_configuration():
    with pytest.raises(ValueError, match="at least one object"):
        PseudoLidar([1, 0])
    with pytest.raises(ValueError, match="even"):
        PseudoLidar([1], num_bins=7)
    with pytest.raises(ValueError, match="positive"):
        PseudoLidar([1], max_dist=0.0)
