"""sin and cos in plain arithmetic, so that a compiled loop over runs can vectorize them.

LLVM does not vectorize calls to libm's sin/cos (and numba's SVML path is not available in
every build), so the engine uses the fdlibm kernels: Cody-Waite reduction by pi/2 with a
two-part constant, then degree-13/14 minimax polynomials on [-pi/4, pi/4], quadrant selected
without branches.  Error below 1 ulp on |x| < 1e5 (``tests/test_engine.py`` checks 2 ulp
against ``numpy`` over [-1e3, 1e3], the engine's state bound); beyond 2^20 pi/2 the
two-part reduction loses accuracy -- runs are stopped as diverged long before.
"""

from __future__ import annotations

import math

from numba import njit

# fdlibm (k_sin.c, k_cos.c, e_rem_pio2.c)
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2: n * _PIO2_1 is exact for |n| < 2^20
_PIO2_1T = 6.07710050650619224932e-11  # pi/2 - _PIO2_1
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@njit(inline="always", cache=True, nogil=True)
def sincos(x: float) -> tuple[float, float]:
    """Return (sin x, cos x) in double precision (see the module docstring for accuracy)."""
    n = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - n * _PIO2_1) - n * _PIO2_1T
    z = r * r
    v = z * r
    ps = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    s = r + v * (_S1 + z * ps)
    pc = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * pc)
    q = int(n) & 3
    sin_x = s if q == 0 else (c if q == 1 else (-s if q == 2 else -c))
    cos_x = c if q == 0 else (-s if q == 1 else (-c if q == 2 else s))
    return sin_x, cos_x
