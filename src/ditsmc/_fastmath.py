"""sin, cos and |x|^alpha in plain arithmetic, so that a compiled loop over runs can vectorize them
(used by the compiled laws in :mod:`ditsmc.controllers._compiled` and the engine's plant).

LLVM does not vectorize calls to libm's sin/cos (and numba's SVML path is not available in
every build), so the engine uses the fdlibm kernels: Cody-Waite reduction by pi/2 with a
two-part constant, then degree-13/14 minimax polynomials on [-pi/4, pi/4], quadrant selected
without branches.  Error below 1 ulp on |x| < 1e5 (``tests/test_engine.py`` checks 2 ulp
against ``numpy`` over [-1e3, 1e3], the engine's state bound); beyond 2^20 pi/2 the
two-part reduction loses accuracy -- runs are stopped as diverged long before.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

# (importing _vectorize also sets LLVM's alias-check limit, before anything compiles)
from ._vectorize import prefer_512_bit_vectors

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


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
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
    # quadrant q = n mod 4: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s); written as
    # selects so that LLVM vectorizes a loop that calls this
    q = int(n) & 3
    swap = q & 1
    a = c if swap else s
    b = s if swap else c
    sin_x = -a if (q >> 1) & 1 else a
    cos_x = -b if ((q + 1) >> 1) & 1 else b
    return sin_x, cos_x


# fdlibm e_log.c / e_exp.c
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08
_SQRT2 = 1.41421356237309504880
_TINY = 2.2250738585072014e-308  # smallest normal double


@intrinsic
def _bits(typingctx, x):
    """The bit pattern of a float64 as an int64 (what ``view(np.int64)`` gives an array)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, b):
    """The float64 whose bit pattern is the int64 ``b``."""
    if b != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


_MANTISSA = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _exp_alpha_log(m, e, alpha):
    """exp(alpha (e ln2 + log m)) for m in [1, 2) as (r, n) with the result r 2^n: fdlibm's
    log and exp kernels, the arithmetic of both :func:`abs_pow` and :func:`abs_pow1`."""
    big = m > _SQRT2
    m = 0.5 * m if big else m
    e = e + 1.0 if big else e
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    hfsq = 0.5 * f * f
    log_m = f - (hfsq - s * (hfsq + (t1 + t2)))
    y = alpha * (e * _LN2_HI + (log_m + e * _LN2_LO))
    n = math.floor(y * _INV_LN2 + 0.5)
    hi = y - n * _LN2_HI
    lo = n * _LN2_LO
    r = hi - lo
    rr = r * r
    c = r - rr * (_P1 + rr * (_P2 + rr * (_P3 + rr * (_P4 + rr * _P5))))
    return 1.0 - ((lo - (r * c) / (2.0 - c)) - hi), n


@njit(cache=True, nogil=True, error_model="numpy")
def abs_pow(x, alpha, out, work_f, work_i):
    """out[i] = |x[i]| ** alpha for 0 < alpha < 1, vectorizable (see :func:`sincos`).

    fdlibm's log and exp kernels with the exponent split by integer operations on the bit
    pattern (arrays viewed as int64, so the loops stay free of calls).  Relative error about
    3e-15 against ``numpy.power`` (``tests/test_engine.py``); |x| below the smallest normal
    double gives 0.  :func:`abs_pow1` is the same arithmetic for one number (the same bits).

    Parameters
    ----------
    x, alpha, out : ndarray (R,) float64
    work_f : ndarray (R,) float64, scratch
    work_i : ndarray (R,) int64, scratch -- ``work_f.view(np.int64)``
    """
    prefer_512_bit_vectors()
    R = x.shape[0]
    # 1. |x| = m 2^e with m in [1, 2): exponent and mantissa from the bits
    for i in range(R):
        work_f[i] = abs(x[i])
    for i in range(R):
        b = work_i[i]
        out[i] = float(((b >> 52) & 0x7FF) - 1023)
        work_i[i] = (b & _MANTISSA) | _ONE_BITS
    # 2. y = alpha (e ln2 + log m); the exponent n of exp(y) = 2^n exp(r)
    for i in range(R):
        out[i], work_f[i] = _exp_alpha_log(work_f[i], out[i], alpha[i])
    # 3. scale by 2^n through the exponent bits; |x| tiny or zero gives 0
    for i in range(R):
        n = int(work_f[i])
        work_i[i] = (n + 1023) << 52
    for i in range(R):
        v = out[i] * work_f[i]
        out[i] = v if abs(x[i]) >= _TINY else 0.0


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def abs_pow1(x, alpha):
    """|x| ** alpha for one float: :func:`abs_pow`'s steps on the bits of one number (the
    single-run kernel's; inline, no arrays), bit for bit what :func:`abs_pow` gives."""
    b = _bits(abs(x))
    e = float(((b >> 52) & 0x7FF) - 1023)
    r, n = _exp_alpha_log(_from_bits((b & _MANTISSA) | _ONE_BITS), e, alpha)
    v = r * _from_bits((int(n) + 1023) << 52)
    return v if abs(x) >= _TINY else 0.0
