"""The layout quaternions' rounding: NumPy 1.23's AVX-512 sin/cos, MuJoCo 2.3's normalisation, the trig option."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sb3_safe.tasks.navigation._trig import svml_cos, svml_sin
from sb3_safe.tasks.navigation.engine import NavigationEnv
from sb3_safe.tasks.navigation.world import yaw_quat

TRIG_DATA = Path(__file__).resolve().parents[1] / "reference" / "data" / "numpy_trig.npz"


def _recorded():
    data = np.load(TRIG_DATA)
    avx512 = str(data["meta_avx512"]) not in ("", "none") and "AVX512F" not in str(data["meta_npy_disable_cpu_features"])
    return data["x"], data["cos"], data["sin"], avx512


def test_svml_emulation_is_bit_exact():
    """``np.cos`` / ``np.sin`` of NumPy 1.23.5 (recorded by tests/reference/record_reference.py), bit for bit."""
    x, cos, sin, avx512 = _recorded()
    if not avx512:
        pytest.skip("the recording was made without NumPy's AVX-512 code (then it is the C library's)")
    ours_cos = np.array([svml_cos(v) for v in x])
    ours_sin = np.array([svml_sin(v) for v in x])
    bad_cos = np.nonzero(ours_cos.view(np.int64) != cos.view(np.int64))[0]
    bad_sin = np.nonzero(ours_sin.view(np.int64) != sin.view(np.int64))[0]
    assert bad_cos.size == 0, f"cos differs at x = {x[bad_cos[:5]]}"
    assert bad_sin.size == 0, f"sin differs at x = {x[bad_sin[:5]]}"
    # ... and they are not simply the C library's (else this test would prove nothing)
    libm = np.array([math.cos(v) for v in x])
    assert (libm != cos).mean() > 0.3


def test_svml_special_values():
    assert svml_cos(0.0) == 1.0 and svml_sin(0.0) == 0.0
    assert math.copysign(1.0, svml_sin(-0.0)) == -1.0
    assert math.isnan(svml_cos(math.nan)) and math.isnan(svml_sin(math.inf))
    for v in (1e-20, 0.3, 2.0, 10.0, -7.5, 3e6):
        assert svml_cos(v) == pytest.approx(math.cos(v), rel=0, abs=4e-16 * max(1.0, abs(v) * 1e-9))
        assert svml_sin(v) == pytest.approx(math.sin(v), rel=0, abs=4e-16 * max(1.0, abs(v) * 1e-9))
    assert svml_cos(1e30) == math.cos(1e30)  # beyond the main path: the C library


@pytest.mark.parametrize("trig", ["svml", "libm"])
def test_yaw_quat_is_normalised_like_mujoco_2_3(trig):
    """(cos, 0, 0, sin) of yaw/2 divided by its norm, as MuJoCo 2.3's compiler stores it."""
    cos, sin = (svml_cos, svml_sin) if trig == "svml" else (math.cos, math.sin)
    for yaw in np.random.default_rng(0).uniform(0, 2 * math.pi, 200):
        w, z = cos(yaw / 2), sin(yaw / 2)
        n = math.sqrt(w * w + z * z)
        assert yaw_quat(yaw, trig) == (w / n, 0.0, 0.0, z / n)


def test_trig_option():
    with pytest.raises(ValueError, match="trig"):
        NavigationEnv("button", "car", trig="fast")
    a, b = NavigationEnv("button", "car", trig="svml"), NavigationEnv("button", "car", trig="libm")
    a.reset(seed=3)
    b.reset(seed=3)
    np.testing.assert_array_equal(a.layout, b.layout)  # the same draws ...
    np.testing.assert_allclose(a.model.body_quat, b.model.body_quat, rtol=0, atol=4e-16)  # ... rounded differently
    assert a.trig == "svml" and b.trig == "libm"
