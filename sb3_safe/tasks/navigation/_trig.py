"""``sin`` / ``cos`` rounded as NumPy 1.23 rounds them on CPUs with AVX-512.

NumPy 1.22-1.2x evaluates float64 ``np.sin`` / ``np.cos`` with Intel's SVML vector routines
(``__svml_sin8`` / ``__svml_cos8``, the "LA" variants bundled in ``numpy/SVML``) when the CPU has
AVX-512; elsewhere, and in NumPy 2, it calls the C library. The two differ in the last bit for
about 60 % of arguments. Safety-Gymnasium 1.0.0 builds the yaw quaternions of its layouts with
``np.cos`` / ``np.sin``, and that last bit decides whether a body that rests exactly on the floor
(gremlins, the Car's wheels) touches it in the first physics step; see ``docs/tasks/navigation.rst``,
section "Floating-point details".

This module reproduces those routines' results for arguments up to 2^24 in magnitude (their
main path: a three-part Cody-Waite reduction by pi and an odd polynomial, every step a fused
multiply-add), written from the routines' published algorithm and coefficients. Fused
multiply-adds are evaluated exactly with an error-free product and ``math.fsum``, so the results do
not depend on the machine. Larger arguments fall back to the C library (never needed here); NaN and infinities give NaN.
"""

from __future__ import annotations

import math

# Reduction constants: 1/pi and pi split into three parts (pi = P1 + P2 + P3 to ~160 bits).
_INV_PI = 0.3183098861837907  # 0x3FD45F306DC9C883
_P1 = 3.141592653589793  # 0x400921FB54442D18
_P2 = 1.224646799147353e-16  # 0x3CA1A62633145C06
_P3 = 2.165713347843828e-32  # 0x395C1CD129024E09

# Odd polynomial for sin(r) on |r| <= pi/2: r + r^3 (C1 + r^2 (C2 + ...)). The cos and sin routines
# carry slightly different fits.
_COS_POLY = (
    -0.16666666666666183,  # 0xBFC55555555554A7
    0.00833333333328519,  # 0x3F8111111110A4A8
    -0.00019841269824944275,  # 0xBF2A01A019A5B87B
    2.755731658449074e-06,  # 0x3EC71DE38030FEA0
    -2.505187912674299e-08,  # 0xBE5AE63546002231
    1.6048055576979365e-10,  # 0x3DE60E6857A2F220
    -7.37280909726507e-13,  # 0xBD69F0D60811AAC8
)
_SIN_POLY = (
    -0.16666666666666186,  # 0xBFC55555555554A8
    0.008333333333285542,  # 0x3F8111111110A573
    -0.00019841269825056256,  # 0xBF2A01A019A659DD
    2.7557316600552628e-06,  # 0x3EC71DE3806ADD1A
    -2.505188027386288e-08,  # 0xBE5AE6355AAA4A53
    1.6048095404959637e-10,  # 0x3DE60E6BEE01D83E
    -7.373344533110665e-13,  # 0xBD69F1517E9F65F0
)
_MAIN_PATH_LIMIT = 16777216.0  # 2^24: inside both routines' main path
_COS_TINY = 7.450580596923828e-09  # 2^-27: cos returns 1.0 below it
_SPLIT = 134217729.0  # 2^27 + 1 (Veltkamp splitting)


def _two_product(a: float, b: float) -> tuple[float, float]:
    """``a * b`` as an unevaluated sum ``p + e`` (exact, Dekker's algorithm)."""
    p = a * b
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


def _fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` with a single rounding (to nearest)."""
    p, e = _two_product(a, b)
    return math.fsum((p, e, c))


def _poly(r2: float, coeffs: tuple[float, ...]) -> float:
    p = _fma(r2, coeffs[6], coeffs[5])
    for c in coeffs[4::-1]:
        p = _fma(r2, p, c)
    return p


def svml_cos(x: float) -> float:
    """``cos(x)`` rounded as NumPy 1.23's AVX-512 ``np.cos`` (float64)."""
    x = float(x)
    a = abs(x)
    if not a < _MAIN_PATH_LIMIT:
        return math.cos(x) if math.isfinite(x) else math.nan
    if a < _COS_TINY:
        return 1.0
    # cos(x) = sin(x + pi/2): reduce by n + 1/2 half-turns, n = floor(|x| / pi).
    p, e = _two_product(a, _INV_PI)
    n = math.floor(p)
    if p == n and e < 0.0:
        n -= 1
    dn = n + 0.5
    r = _fma(dn, _P1, -a)
    r = _fma(dn, _P2, r)
    r2 = r * r
    r = _fma(_P3, dn, r)
    if n & 1:
        r = -r
    return _fma(r2 * r, _poly(r2, _COS_POLY), r)


def svml_sin(x: float) -> float:
    """``sin(x)`` rounded as NumPy 1.23's AVX-512 ``np.sin`` (float64)."""
    x = float(x)
    if not abs(x) < _MAIN_PATH_LIMIT:
        return math.sin(x) if math.isfinite(x) else math.nan
    if x == 0.0:
        return x
    # Nearest multiple of pi: x * (1/pi) rounded to an integer (one rounding, as a fused add of 1.5 * 2^52).
    shifted = _fma(x, _INV_PI, 6755399441055744.0)
    n = shifted - 6755399441055744.0
    r = _fma(-n, _P1, x)
    r = _fma(-n, _P2, r)
    r2 = r * r
    r = _fma(-_P3, n, r)
    res = _fma(r * r2, _poly(r2, _SIN_POLY), r)
    return -res if int(n) & 1 else res
