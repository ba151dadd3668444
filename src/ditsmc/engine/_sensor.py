"""The sensor model in compiled code: what :meth:`ditsmc.sensors.SensorStream.measure` does to
one run's measured state, for both compiled engines.

The equations are the module docstring of :mod:`ditsmc.sensors` (applied after the
Disturbance's own measurement noise, which the kernels add first), term for term as
``measure`` computes them, so a compiled run sees the Python engine's measurements bit for bit:

    q_n  = q + nu                                (nu: pre-drawn, ``SensorStream.draw_into``)
    q_m  = Delta floor(q_n / Delta + 1/2)        (with an encoder, Delta = 2 pi / counts_per_rev)
    qd_m = qd + eta                              (velocity="measured")
    qd_m = v(k) = a v(k-1) + (1 - a) (q_m(k) - q_m(k-1)) / Ts,  v(0) = 0   (velocity="difference")

A run's sensor is three arrays, one row per run: its row ``SP`` (:data:`ditsmc.sensors.SENSOR_ROW`:
noise on, Delta, differenced, a), its memory ``SS`` (``1 + 2n``: an earlier angle taken, q_m(k-1),
v(k-1)) and the chunk's noise ``SN`` (R, K, 2n), read only for a run whose noise is on.  A row
of zeros is the ideal sensor: the measured state is left exactly as it is (no operation on it),
so a run without a sensor keeps its bits in a block with sensor runs.

The kernels take the three as one optional argument ``sensor=(SP, SS, SN)``; without it
(``None``, the default) numba prunes every sensor branch before typing, so the kernels without a
sensor are the code they were (their bits and compile time); a sensor run compiles a second
specialization of the kernel, once.

Numba's cache keys a compiled function on its own file only (numba/numba#1833): the kernels
inline :func:`sense`, so after editing this file clear the ``__pycache__`` directories.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# the sensor row (ditsmc.sensors.SENSOR_ROW) and the memory row
SP_NOISY, SP_DELTA, SP_DIFF, SP_A, N_SP = 0, 1, 2, 3, 4
SS_HASPREV = 0  # then q_m(k-1) (n), v(k-1) (n)


def n_ss(n: int) -> int:
    """Width of a run's sensor memory row for ``n`` joints."""
    return 1 + 2 * n


@njit(inline="always", cache=True, nogil=True, error_model="numpy")
def sense(m, r, j, SP, SS, SN, Ts):
    """Apply run ``r``'s sensor to its measured state ``m`` (2n,) in place, at chunk row ``j``
    (module docstring); its memory ``SS[r]`` updated.  ``Ts`` in s."""
    n = m.shape[0] // 2
    if SP[r, SP_NOISY] != 0.0:
        # measure(): q + angle_sd * z, qd + velocity_sd * z (SN holds the products)
        for i in range(2 * n):
            m[i] = m[i] + SN[r, j, i]
    delta = SP[r, SP_DELTA]
    if delta != 0.0:
        for i in range(n):
            m[i] = delta * np.floor(m[i] / delta + 0.5)  # quantize(): the nearest count, ties upwards
    if SP[r, SP_DIFF] != 0.0:
        a = SP[r, SP_A]
        if SS[r, SS_HASPREV] == 0.0:  # no earlier angle: v(0) = 0
            for i in range(n):
                SS[r, 1 + n + i] = 0.0
            SS[r, SS_HASPREV] = 1.0
        else:
            for i in range(n):
                raw = (m[i] - SS[r, 1 + i]) / Ts
                SS[r, 1 + n + i] = a * SS[r, 1 + n + i] + (1.0 - a) * raw
        for i in range(n):
            SS[r, 1 + i] = m[i]
            m[n + i] = SS[r, 1 + n + i]


def sensor_arrays(streams, R: int, n: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(SP, SS, noisy)`` of a block: ``SP`` (R, N_SP) the runs' kernel rows (zeros, the ideal
    sensor, for a ``None`` stream), ``SS`` (R, 1 + 2n) zeroed memory, and whether any run draws
    noise (else the kernels take an empty ``SN``)."""
    SP = np.zeros((R, N_SP))
    for r, s in enumerate(streams):
        if s is not None:
            SP[r] = s.kernel_row()
    return SP, np.zeros((R, n_ss(n))), bool(SP[:, SP_NOISY].any())


def sensor_chunk(streams, k0: int, count: int, n: int, SN: np.ndarray | None) -> np.ndarray:
    """The block's sensor noise for samples k0 .. k0 + count - 1, shape (R, count, 2n): each
    noisy run's rows drawn from its stream (the others are never read); ``SN`` reused when it has
    that shape."""
    R = len(streams)
    if SN is None or SN.shape != (R, count, 2 * n):
        SN = np.zeros((R, count, 2 * n))
    for r, s in enumerate(streams):
        if s is not None and s.has_noise:
            s.draw_into(k0, SN[r])
    return SN
