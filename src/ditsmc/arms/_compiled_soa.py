"""The articulated-body algorithm over W <= 32 runs at once (structure of arrays, issue 10).

:func:`ditsmc.arms._compiled.aba` evaluates one run's forward dynamics in scalars; a batch of
1,000 Panda runs then costs what 1,000 single runs cost.  :func:`aba_lanes` evaluates the same
algorithm (Featherstone 2008, Table 7.1, with the same 3-vector / 3x3 form, armature, damping
and dry friction) for W runs ("lanes") together: every scalar of the scalar kernel becomes a
length-W vector, the joint loops and the tree's branches (joint type, principal axis, parent)
stay outside, and the loop over lanes is innermost, so that LLVM computes four lanes per AVX2
instruction, or eight per AVX-512 instruction where the CPU has it (every function here and the
engine's advance_lanes ask for 512-bit vectors: :func:`ditsmc._vectorize.prefer_512_bit_vectors`).  The lanes share the tree's structure (parents, joint types, which revolute joints
turn about a principal axis); every number of the tree (placements, axes, inertias, armature,
damping, friction, gravity) is per lane, so runs whose plants differ only in their numbers
(a payload sweep) share a block.  :func:`structure_key` says which trees can share one.

The same bits as the scalar kernel: both compile with contraction only (fused multiply-add; no
reassociation, so LLVM keeps the order written, and a vector instruction rounds each lane as the
scalar one rounds it), the expressions here are the scalar kernel's, term for term, and both take sin and cos from
:func:`ditsmc._fastmath.sincos`.  So a run's qdd is the same bits in any lane of any width as
from :func:`ditsmc.arms._compiled.aba` alone (``tests/test_soa.py``: every shipped arm, random
chains, every lane and width); the engine runs single runs on the scalar kernel, batches on this.

Why the layout is what it is: each lane block is a fixed ``LANES`` (32) wide, fields
``LANES`` apart, and indices unsigned.  numba passes arrays to LLVM without ``noalias``, so a
loop that writes some fields and reads others vectorizes only where LLVM can prove (or check
at run time) that they do not overlap: with a constant stride the fields of one joint are at
constant distances (proved), and with unsigned indices numba emits no negative-index
wraparound (which LLVM cannot analyse).  What one joint reads from or hands to its parent (a row
at a run-time distance) goes through the scratch rows ``X`` in loops of their own, so that no
big loop needs a run-time check per pair of pointers; field offsets that depend on a run-time
joint property (the principal axis k) are made literal by one inline copy of the loop per k, for
the same reason (with k at run time the kinematics loop needed 48 lanes before its vector path
ran).  The lane loops run over W rounded up to a multiple of V = 8, so that no lane takes a scalar
remainder loop (a block of 31 runs cost a third more per run than one of 32): q, qd, tau come in
and qdd goes out through workspace fields, and the unused lanes compute tree 0 at rest
(:func:`lane_trees` fills them so).  K and X are used from a 64-byte boundary (the arrays have a
field to spare), and lane tables are allocated on one, so that a 512-bit access of lanes 8j..8j+7
touches one cache line.  A joint's articulated inertia starts as its body's inertia where its
first child hands it on (or, for a joint without children, just before its pivot), not stored in
pass 1 and read back.

sin and cos are fdlibm's kernels (below 1 ulp for |q| < 1e5), not libm's: a call to libm stops
LLVM from vectorizing the loop.

Layouts (lane last, flattened): tree ``(n + 1, NT, LANES)`` (:func:`lane_trees`), workspace
``(n + 1, NKS, LANES)`` (:func:`lane_workspace`), scratch ``(NX, LANES)`` (:func:`lane_scratch`);
joint vectors ``(n, W)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._fastmath import sincos
from .._vectorize import prefer_512_bit_vectors
from ._compiled import (
    NT,
    T_ARM,
    T_AXIS,
    T_DAMP,
    T_FRIC,
    T_H,
    T_IO,
    T_MASS,
    T_P0,
    T_PARENT,
    T_PRINC,
    T_R0,
    T_TYPE,
)

__all__ = ["NKS", "aba_lanes", "lane_trees", "lane_workspace", "structure_key"]

# contraction only, as the scalar aba (_compiled._FMC): the order written, so that a lane
# computes what the scalar kernel computes, bit for bit (see the module docstring)
_J = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract"}, "no_cfunc_wrapper": True}

# workspace fields, one (n, W) plane each: rotation to parent (9), origin in parent (3), angular
# and linear velocity, angular and linear acceleration, bias force pA (moment, force), velocity
# product c (6), articulated inertia blocks A, B, C (9 each), U (6), D, u
S_R, S_P = 0, 9
S_W, S_V, S_DW, S_DV = 12, 15, 18, 21
S_N, S_F = 24, 27
S_C = 30
S_IA, S_IB, S_IC = 36, 45, 54
S_U, S_D, S_UU = 63, 69, 70
S_Q, S_QD, S_TAU, S_QDD = 71, 72, 73, 74  # the lanes' q, qd, tau, qdd (padded, see aba_lanes)
S_INIT = 75  # lane 0 only: 1.0 once the row's IA holds the body's inertia (pass 2)
NKS = 77  # field 76 unused: room to start the rows on a 64-byte boundary (see aba_lanes)
X_OK = 33  # scratch row: 0.0 where a pivot D is not positive
NX = 35  # scratch fields (the last unused: room for the 64-byte boundary)
LANES = 32  # the most lanes of a block, the layout's constant stride (W = 32 measured best, RESULTS.md)
L = LANES
V = 8  # the lane loops run over W rounded up to a multiple of V (no scalar remainder; see aba_lanes)
U = np.uint64  # unsigned indices: numba adds no negative-index wraparound, LLVM sees affine addresses


def structure_key(T: np.ndarray) -> tuple:
    """What lanes of one block must share: per joint (parent, type, principal axis)."""
    n = T.shape[0] - 1
    return tuple((int(T[i, T_PARENT]), int(T[i, T_TYPE]), int(T[i, T_PRINC])) for i in range(n))


def lane_trees(trees) -> np.ndarray:
    """Packed trees (each (n + 1, NT), :func:`ditsmc.arms._compiled.pack_tree`) of one structure
    as one lane table (n + 1, NT, W)."""
    trees = [np.asarray(t, dtype=float) for t in trees]
    key = structure_key(trees[0])
    for j, t in enumerate(trees[1:], 1):
        if t.shape != trees[0].shape or structure_key(t) != key:
            raise ValueError(f"trees[{j}] has another structure (parents, joint types, axes) than trees[0]")
    W = len(trees)
    if not 1 <= W <= LANES:
        raise ValueError(f"a lane table holds 1 to LANES = {LANES} trees, got {W}")
    size = trees[0].size * LANES
    buf = np.empty(size + 8)
    start = (-buf.ctypes.data % 64) // 8
    out = buf[start:start + size].reshape(trees[0].shape + (LANES,))  # on a 64-byte boundary, as K in aba_lanes
    out[...] = trees[0][..., None]  # unused lanes: tree 0 (finite arithmetic)
    out[..., :W] = np.stack(trees, axis=-1)
    return out.reshape(-1)


def lane_scratch() -> np.ndarray:
    """The scratch rows of :func:`aba_lanes` (what one joint hands to its parent), (NX LANES,)."""
    return np.zeros(NX * LANES)


def lane_workspace(n: int) -> np.ndarray:
    """A workspace for :func:`aba_lanes`: (n + 1, NKS, LANES) flattened, a row per joint and the base's."""
    return np.zeros((n + 1) * NKS * LANES)


_I = _J


@njit(inline="always", **_J)
def _rotate_principal(T, K, ti, ki, k, ci, cj, sg, W):
    """K[i, S_R], K[i, S_P] of a revolute joint about +-e_k, (ci, cj) the columns after k in cyclic
    order.  Called with literal k, ci, cj (:func:`_kinematics_lanes`): field offsets that LLVM sees as
    constants, so that the lane loop vectorizes without run-time alias checks per field (with k a
    run-time value it needed 48 lanes before its vector path ran, so it never did)."""
    for l in range(W):
        s, c = sincos(K[ki + U(S_Q * L) + l])
        s = sg * s
        a_i, a_j = T[ti + U((T_R0 + ci) * L) + l], T[ti + U((T_R0 + cj) * L) + l]
        K[ki + U((S_R + ci) * L) + l] = c * a_i + s * a_j
        K[ki + U((S_R + cj) * L) + l] = c * a_j - s * a_i
        K[ki + U((S_R + k) * L) + l] = T[ti + U((T_R0 + k) * L) + l]
        a_i, a_j = T[ti + U((T_R0 + 3 + ci) * L) + l], T[ti + U((T_R0 + 3 + cj) * L) + l]
        K[ki + U((S_R + 3 + ci) * L) + l] = c * a_i + s * a_j
        K[ki + U((S_R + 3 + cj) * L) + l] = c * a_j - s * a_i
        K[ki + U((S_R + 3 + k) * L) + l] = T[ti + U((T_R0 + 3 + k) * L) + l]
        a_i, a_j = T[ti + U((T_R0 + 6 + ci) * L) + l], T[ti + U((T_R0 + 6 + cj) * L) + l]
        K[ki + U((S_R + 6 + ci) * L) + l] = c * a_i + s * a_j
        K[ki + U((S_R + 6 + cj) * L) + l] = c * a_j - s * a_i
        K[ki + U((S_R + 6 + k) * L) + l] = T[ti + U((T_R0 + 6 + k) * L) + l]
        K[ki + U((S_P) * L) + l] = T[ti + U((T_P0) * L) + l]
        K[ki + U((S_P + 1) * L) + l] = T[ti + U((T_P0 + 1) * L) + l]
        K[ki + U((S_P + 2) * L) + l] = T[ti + U((T_P0 + 2) * L) + l]


@njit(**_J)
def _kinematics_lanes(T, K, W):
    """K[:, S_R], K[:, S_P] of every lane (as ``_compiled.kinematics``)."""
    prefer_512_bit_vectors()
    n = T.shape[0] // (NT * L) - 1
    for i in range(n):
        princ = T[(i * NT + T_PRINC) * L]
        ti = U(i * NT * L)
        ki = U(i * NKS * L)
        if princ != 0.0:
            # about +-e_k: R = R0 Rk(+-q) changes two columns of R0, (ci, cj) after k in cyclic order
            k = int(abs(princ)) - 1
            sg = 1.0 if princ > 0.0 else -1.0
            if k == 0:
                _rotate_principal(T, K, ti, ki, 0, 1, 2, sg, W)
            elif k == 1:
                _rotate_principal(T, K, ti, ki, 1, 2, 0, sg, W)
            else:
                _rotate_principal(T, K, ti, ki, 2, 0, 1, sg, W)
        elif T[(i * NT + T_TYPE) * L] == 0.0:
            for l in range(W):
                # Rodrigues: Rj = c 1 + s [a]x + (1 - c) a a^T; R = R0 Rj
                ax, ay, az = T[ti + U((T_AXIS) * L) + l], T[ti + U((T_AXIS + 1) * L) + l], T[ti + U((T_AXIS + 2) * L) + l]
                s, c = sincos(K[ki + U(S_Q * L) + l])
                t = 1.0 - c
                j00 = c + t * ax * ax
                j01 = t * ax * ay - s * az
                j02 = t * ax * az + s * ay
                j10 = t * ax * ay + s * az
                j11 = c + t * ay * ay
                j12 = t * ay * az - s * ax
                j20 = t * ax * az - s * ay
                j21 = t * ay * az + s * ax
                j22 = c + t * az * az
                a0, a1, a2 = T[ti + U((T_R0) * L) + l], T[ti + U((T_R0 + 1) * L) + l], T[ti + U((T_R0 + 2) * L) + l]
                K[ki + U((S_R) * L) + l] = a0 * j00 + a1 * j10 + a2 * j20
                K[ki + U((S_R + 1) * L) + l] = a0 * j01 + a1 * j11 + a2 * j21
                K[ki + U((S_R + 2) * L) + l] = a0 * j02 + a1 * j12 + a2 * j22
                a0, a1, a2 = T[ti + U((T_R0 + 3) * L) + l], T[ti + U((T_R0 + 4) * L) + l], T[ti + U((T_R0 + 5) * L) + l]
                K[ki + U((S_R + 3) * L) + l] = a0 * j00 + a1 * j10 + a2 * j20
                K[ki + U((S_R + 4) * L) + l] = a0 * j01 + a1 * j11 + a2 * j21
                K[ki + U((S_R + 5) * L) + l] = a0 * j02 + a1 * j12 + a2 * j22
                a0, a1, a2 = T[ti + U((T_R0 + 6) * L) + l], T[ti + U((T_R0 + 7) * L) + l], T[ti + U((T_R0 + 8) * L) + l]
                K[ki + U((S_R + 6) * L) + l] = a0 * j00 + a1 * j10 + a2 * j20
                K[ki + U((S_R + 7) * L) + l] = a0 * j01 + a1 * j11 + a2 * j21
                K[ki + U((S_R + 8) * L) + l] = a0 * j02 + a1 * j12 + a2 * j22
                K[ki + U((S_P) * L) + l] = T[ti + U((T_P0) * L) + l]
                K[ki + U((S_P + 1) * L) + l] = T[ti + U((T_P0 + 1) * L) + l]
                K[ki + U((S_P + 2) * L) + l] = T[ti + U((T_P0 + 2) * L) + l]
        else:
            for l in range(W):
                ax, ay, az = T[ti + U((T_AXIS) * L) + l], T[ti + U((T_AXIS + 1) * L) + l], T[ti + U((T_AXIS + 2) * L) + l]
                x = K[ki + U(S_Q * L) + l]
                a0, a1, a2 = T[ti + U((T_R0) * L) + l], T[ti + U((T_R0 + 1) * L) + l], T[ti + U((T_R0 + 2) * L) + l]
                K[ki + U((S_R) * L) + l], K[ki + U((S_R + 1) * L) + l], K[ki + U((S_R + 2) * L) + l] = a0, a1, a2
                K[ki + U((S_P) * L) + l] = T[ti + U((T_P0) * L) + l] + (a0 * ax + a1 * ay + a2 * az) * x
                a0, a1, a2 = T[ti + U((T_R0 + 3) * L) + l], T[ti + U((T_R0 + 4) * L) + l], T[ti + U((T_R0 + 5) * L) + l]
                K[ki + U((S_R + 3) * L) + l], K[ki + U((S_R + 4) * L) + l], K[ki + U((S_R + 5) * L) + l] = a0, a1, a2
                K[ki + U((S_P + 1) * L) + l] = T[ti + U((T_P0 + 1) * L) + l] + (a0 * ax + a1 * ay + a2 * az) * x
                a0, a1, a2 = T[ti + U((T_R0 + 6) * L) + l], T[ti + U((T_R0 + 7) * L) + l], T[ti + U((T_R0 + 8) * L) + l]
                K[ki + U((S_R + 6) * L) + l], K[ki + U((S_R + 7) * L) + l], K[ki + U((S_R + 8) * L) + l] = a0, a1, a2
                K[ki + U((S_P + 2) * L) + l] = T[ti + U((T_P0 + 2) * L) + l] + (a0 * ax + a1 * ay + a2 * az) * x


@njit(**_J)
def _pass1(T, K, X, W):
    """Root to tips: velocities, c, pA = v x* (I v).  Row n of K is the base: zero velocity,
    acceleration -g.  (IA starts as the body's own inertia in :func:`_pass2`.)"""
    prefer_512_bit_vectors()
    n = T.shape[0] // (NT * L) - 1
    kb = U(n * NKS * L)
    tg = U(n * NT * L)
    for l in range(W):
        K[kb + U((S_W) * L) + l] = K[kb + U((S_W + 1) * L) + l] = K[kb + U((S_W + 2) * L) + l] = 0.0
        K[kb + U((S_V) * L) + l] = K[kb + U((S_V + 1) * L) + l] = K[kb + U((S_V + 2) * L) + l] = 0.0
        K[kb + U((S_DW) * L) + l] = K[kb + U((S_DW + 1) * L) + l] = K[kb + U((S_DW + 2) * L) + l] = 0.0
        K[kb + U((S_DV) * L) + l], K[kb + U((S_DV + 1) * L) + l], K[kb + U((S_DV + 2) * L) + l] = -T[tg + U((0) * L) + l], -T[tg + U((1) * L) + l], -T[tg + U((2) * L) + l]
    for i in range(n):
        par = int(T[(i * NT + T_PARENT) * L])
        revolute = T[(i * NT + T_TYPE) * L] == 0.0
        ti = U(i * NT * L)
        ki = U(i * NKS * L)
        kp = U((par if par >= 0 else n) * NKS * L)
        for j in range(6):  # the parent's W and V (see _handoff on why a copy)
            a = kp + U((S_W + j) * L)
            b = U(j * L)
            for l in range(W):
                X[b + l] = K[a + l]
        for l in range(W):
            pw0, pw1, pw2 = X[U(0 * L) + l], X[U(1 * L) + l], X[U(2 * L) + l]
            pv0, pv1, pv2 = X[U(3 * L) + l], X[U(4 * L) + l], X[U(5 * L) + l]
            p0, p1, p2 = K[ki + U((S_P) * L) + l], K[ki + U((S_P + 1) * L) + l], K[ki + U((S_P + 2) * L) + l]
            lv0 = pv0 + (pw1 * p2 - pw2 * p1)
            lv1 = pv1 + (pw2 * p0 - pw0 * p2)
            lv2 = pv2 + (pw0 * p1 - pw1 * p0)
            r00, r01, r02 = K[ki + U((S_R) * L) + l], K[ki + U((S_R + 1) * L) + l], K[ki + U((S_R + 2) * L) + l]
            r10, r11, r12 = K[ki + U((S_R + 3) * L) + l], K[ki + U((S_R + 4) * L) + l], K[ki + U((S_R + 5) * L) + l]
            r20, r21, r22 = K[ki + U((S_R + 6) * L) + l], K[ki + U((S_R + 7) * L) + l], K[ki + U((S_R + 8) * L) + l]
            w0 = r00 * pw0 + r10 * pw1 + r20 * pw2
            w1 = r01 * pw0 + r11 * pw1 + r21 * pw2
            w2 = r02 * pw0 + r12 * pw1 + r22 * pw2
            v0 = r00 * lv0 + r10 * lv1 + r20 * lv2
            v1 = r01 * lv0 + r11 * lv1 + r21 * lv2
            v2 = r02 * lv0 + r12 * lv1 + r22 * lv2
            ax, ay, az = T[ti + U((T_AXIS) * L) + l], T[ti + U((T_AXIS + 1) * L) + l], T[ti + U((T_AXIS + 2) * L) + l]
            w = K[ki + U(S_QD * L) + l]
            sd0, sd1, sd2 = ax * w, ay * w, az * w
            if revolute:  # S = (a, 0): c = (w x sd, v x sd)
                w0 += sd0
                w1 += sd1
                w2 += sd2
                K[ki + U((S_C) * L) + l] = w1 * sd2 - w2 * sd1
                K[ki + U((S_C + 1) * L) + l] = w2 * sd0 - w0 * sd2
                K[ki + U((S_C + 2) * L) + l] = w0 * sd1 - w1 * sd0
                K[ki + U((S_C + 3) * L) + l] = v1 * sd2 - v2 * sd1
                K[ki + U((S_C + 4) * L) + l] = v2 * sd0 - v0 * sd2
                K[ki + U((S_C + 5) * L) + l] = v0 * sd1 - v1 * sd0
            else:  # S = (0, a): c = (0, w x sd)
                v0 += sd0
                v1 += sd1
                v2 += sd2
                K[ki + U((S_C) * L) + l] = 0.0
                K[ki + U((S_C + 1) * L) + l] = 0.0
                K[ki + U((S_C + 2) * L) + l] = 0.0
                K[ki + U((S_C + 3) * L) + l] = w1 * sd2 - w2 * sd1
                K[ki + U((S_C + 4) * L) + l] = w2 * sd0 - w0 * sd2
                K[ki + U((S_C + 5) * L) + l] = w0 * sd1 - w1 * sd0
            K[ki + U((S_W) * L) + l], K[ki + U((S_W + 1) * L) + l], K[ki + U((S_W + 2) * L) + l] = w0, w1, w2
            K[ki + U((S_V) * L) + l], K[ki + U((S_V + 1) * L) + l], K[ki + U((S_V + 2) * L) + l] = v0, v1, v2
            m = T[ti + U((T_MASS) * L) + l]
            h0, h1, h2 = T[ti + U((T_H) * L) + l], T[ti + U((T_H + 1) * L) + l], T[ti + U((T_H + 2) * L) + l]
            i00, i01, i02 = T[ti + U((T_IO) * L) + l], T[ti + U((T_IO + 1) * L) + l], T[ti + U((T_IO + 2) * L) + l]
            i10, i11, i12 = T[ti + U((T_IO + 3) * L) + l], T[ti + U((T_IO + 4) * L) + l], T[ti + U((T_IO + 5) * L) + l]
            i20, i21, i22 = T[ti + U((T_IO + 6) * L) + l], T[ti + U((T_IO + 7) * L) + l], T[ti + U((T_IO + 8) * L) + l]
            # pA = v x* (I v), I x = (Io w + h x v, m v - h x w)
            bn0 = i00 * w0 + i01 * w1 + i02 * w2 + (h1 * v2 - h2 * v1)
            bn1 = i10 * w0 + i11 * w1 + i12 * w2 + (h2 * v0 - h0 * v2)
            bn2 = i20 * w0 + i21 * w1 + i22 * w2 + (h0 * v1 - h1 * v0)
            bf0 = m * v0 - (h1 * w2 - h2 * w1)
            bf1 = m * v1 - (h2 * w0 - h0 * w2)
            bf2 = m * v2 - (h0 * w1 - h1 * w0)
            K[ki + U((S_N) * L) + l] = (w1 * bn2 - w2 * bn1) + (v1 * bf2 - v2 * bf1)
            K[ki + U((S_N + 1) * L) + l] = (w2 * bn0 - w0 * bn2) + (v2 * bf0 - v0 * bf2)
            K[ki + U((S_N + 2) * L) + l] = (w0 * bn1 - w1 * bn0) + (v0 * bf1 - v1 * bf0)
            K[ki + U((S_F) * L) + l] = w1 * bf2 - w2 * bf1
            K[ki + U((S_F + 1) * L) + l] = w2 * bf0 - w0 * bf2
            K[ki + U((S_F + 2) * L) + l] = w0 * bf1 - w1 * bf0


@njit(**_I)
def _handoff(K, X, ki, W):
    """From U, D, u of joint i (in K), hand its articulated inertia
    Ia = IA - U U^T / D and bias force pa = pA + Ia c + U u / D to the parent, in the parent's
    frame: R X R^T, then the origin moved by p (C' = C, B' = B + [p]x C,
    A' = A - B[p]x - (B[p]x)^T - [p]x C [p]x), f' = R f, n' = R n + p x f'.  What goes to the
    parent is written to X (A, B, C, n, f: 33 fields) and added to the parent's row by
    :func:`_pass2` in a loop of its own: a loop that wrote the parent's row (at a run-time
    distance from joint i's) would need a run-time alias check for every pair of pointers."""
    prefer_512_bit_vectors()
    for l in range(W):
        un0, un1, un2 = K[ki + U(S_U * L) + l], K[ki + U((S_U + 1) * L) + l], K[ki + U((S_U + 2) * L) + l]
        uf0, uf1, uf2 = K[ki + U((S_U + 3) * L) + l], K[ki + U((S_U + 4) * L) + l], K[ki + U((S_U + 5) * L) + l]
        d = K[ki + U(S_D * L) + l]
        ui = K[ki + U(S_UU * L) + l]
        inv = 1.0 / d
        sn0, sn1, sn2 = un0 * inv, un1 * inv, un2 * inv
        sf0, sf1, sf2 = uf0 * inv, uf1 * inv, uf2 * inv
        a0 = K[ki + U(S_IA * L) + l] - sn0 * un0
        a1 = K[ki + U((S_IA + 1) * L) + l] - sn0 * un1
        a2 = K[ki + U((S_IA + 2) * L) + l] - sn0 * un2
        a3 = K[ki + U((S_IA + 3) * L) + l] - sn1 * un0
        a4 = K[ki + U((S_IA + 4) * L) + l] - sn1 * un1
        a5 = K[ki + U((S_IA + 5) * L) + l] - sn1 * un2
        a6 = K[ki + U((S_IA + 6) * L) + l] - sn2 * un0
        a7 = K[ki + U((S_IA + 7) * L) + l] - sn2 * un1
        a8 = K[ki + U((S_IA + 8) * L) + l] - sn2 * un2
        b0 = K[ki + U((S_IB) * L) + l] - sn0 * uf0
        b1 = K[ki + U((S_IB + 1) * L) + l] - sn0 * uf1
        b2 = K[ki + U((S_IB + 2) * L) + l] - sn0 * uf2
        b3 = K[ki + U((S_IB + 3) * L) + l] - sn1 * uf0
        b4 = K[ki + U((S_IB + 4) * L) + l] - sn1 * uf1
        b5 = K[ki + U((S_IB + 5) * L) + l] - sn1 * uf2
        b6 = K[ki + U((S_IB + 6) * L) + l] - sn2 * uf0
        b7 = K[ki + U((S_IB + 7) * L) + l] - sn2 * uf1
        b8 = K[ki + U((S_IB + 8) * L) + l] - sn2 * uf2
        c0 = K[ki + U((S_IC) * L) + l] - sf0 * uf0
        c1 = K[ki + U((S_IC + 1) * L) + l] - sf0 * uf1
        c2 = K[ki + U((S_IC + 2) * L) + l] - sf0 * uf2
        c3 = K[ki + U((S_IC + 3) * L) + l] - sf1 * uf0
        c4 = K[ki + U((S_IC + 4) * L) + l] - sf1 * uf1
        c5 = K[ki + U((S_IC + 5) * L) + l] - sf1 * uf2
        c6 = K[ki + U((S_IC + 6) * L) + l] - sf2 * uf0
        c7 = K[ki + U((S_IC + 7) * L) + l] - sf2 * uf1
        c8 = K[ki + U((S_IC + 8) * L) + l] - sf2 * uf2
        e0, e1, e2 = K[ki + U((S_C) * L) + l], K[ki + U((S_C + 1) * L) + l], K[ki + U((S_C + 2) * L) + l]
        e3, e4, e5 = K[ki + U((S_C + 3) * L) + l], K[ki + U((S_C + 4) * L) + l], K[ki + U((S_C + 5) * L) + l]
        pn0 = K[ki + U((S_N) * L) + l] + a0 * e0 + a1 * e1 + a2 * e2 + b0 * e3 + b1 * e4 + b2 * e5 + sn0 * ui
        pn1 = K[ki + U((S_N + 1) * L) + l] + a3 * e0 + a4 * e1 + a5 * e2 + b3 * e3 + b4 * e4 + b5 * e5 + sn1 * ui
        pn2 = K[ki + U((S_N + 2) * L) + l] + a6 * e0 + a7 * e1 + a8 * e2 + b6 * e3 + b7 * e4 + b8 * e5 + sn2 * ui
        pf0 = K[ki + U((S_F) * L) + l] + b0 * e0 + b3 * e1 + b6 * e2 + c0 * e3 + c1 * e4 + c2 * e5 + sf0 * ui
        pf1 = K[ki + U((S_F + 1) * L) + l] + b1 * e0 + b4 * e1 + b7 * e2 + c3 * e3 + c4 * e4 + c5 * e5 + sf1 * ui
        pf2 = K[ki + U((S_F + 2) * L) + l] + b2 * e0 + b5 * e1 + b8 * e2 + c6 * e3 + c7 * e4 + c8 * e5 + sf2 * ui
        R0, R1, R2 = K[ki + U((S_R) * L) + l], K[ki + U((S_R + 1) * L) + l], K[ki + U((S_R + 2) * L) + l]
        R3, R4, R5 = K[ki + U((S_R + 3) * L) + l], K[ki + U((S_R + 4) * L) + l], K[ki + U((S_R + 5) * L) + l]
        R6, R7, R8 = K[ki + U((S_R + 6) * L) + l], K[ki + U((S_R + 7) * L) + l], K[ki + U((S_R + 8) * L) + l]
        p0, p1, p2 = K[ki + U((S_P) * L) + l], K[ki + U((S_P + 1) * L) + l], K[ki + U((S_P + 2) * L) + l]
        # R A R^T (A symmetric: six entries)
        t0 = R0 * a0 + R1 * a3 + R2 * a6
        t1 = R0 * a1 + R1 * a4 + R2 * a7
        t2 = R0 * a2 + R1 * a5 + R2 * a8
        t3 = R3 * a0 + R4 * a3 + R5 * a6
        t4 = R3 * a1 + R4 * a4 + R5 * a7
        t5 = R3 * a2 + R4 * a5 + R5 * a8
        t6 = R6 * a0 + R7 * a3 + R8 * a6
        t7 = R6 * a1 + R7 * a4 + R8 * a7
        t8 = R6 * a2 + R7 * a5 + R8 * a8
        A00 = t0 * R0 + t1 * R1 + t2 * R2
        A01 = t0 * R3 + t1 * R4 + t2 * R5
        A02 = t0 * R6 + t1 * R7 + t2 * R8
        A11 = t3 * R3 + t4 * R4 + t5 * R5
        A12 = t3 * R6 + t4 * R7 + t5 * R8
        A22 = t6 * R6 + t7 * R7 + t8 * R8
        # R B R^T
        t0 = R0 * b0 + R1 * b3 + R2 * b6
        t1 = R0 * b1 + R1 * b4 + R2 * b7
        t2 = R0 * b2 + R1 * b5 + R2 * b8
        t3 = R3 * b0 + R4 * b3 + R5 * b6
        t4 = R3 * b1 + R4 * b4 + R5 * b7
        t5 = R3 * b2 + R4 * b5 + R5 * b8
        t6 = R6 * b0 + R7 * b3 + R8 * b6
        t7 = R6 * b1 + R7 * b4 + R8 * b7
        t8 = R6 * b2 + R7 * b5 + R8 * b8
        B0 = t0 * R0 + t1 * R1 + t2 * R2
        B1 = t0 * R3 + t1 * R4 + t2 * R5
        B2 = t0 * R6 + t1 * R7 + t2 * R8
        B3 = t3 * R0 + t4 * R1 + t5 * R2
        B4 = t3 * R3 + t4 * R4 + t5 * R5
        B5 = t3 * R6 + t4 * R7 + t5 * R8
        B6 = t6 * R0 + t7 * R1 + t8 * R2
        B7 = t6 * R3 + t7 * R4 + t8 * R5
        B8 = t6 * R6 + t7 * R7 + t8 * R8
        # R C R^T (C symmetric)
        t0 = R0 * c0 + R1 * c3 + R2 * c6
        t1 = R0 * c1 + R1 * c4 + R2 * c7
        t2 = R0 * c2 + R1 * c5 + R2 * c8
        t3 = R3 * c0 + R4 * c3 + R5 * c6
        t4 = R3 * c1 + R4 * c4 + R5 * c7
        t5 = R3 * c2 + R4 * c5 + R5 * c8
        t6 = R6 * c0 + R7 * c3 + R8 * c6
        t7 = R6 * c1 + R7 * c4 + R8 * c7
        t8 = R6 * c2 + R7 * c5 + R8 * c8
        C00 = t0 * R0 + t1 * R1 + t2 * R2
        C01 = t0 * R3 + t1 * R4 + t2 * R5
        C02 = t0 * R6 + t1 * R7 + t2 * R8
        C11 = t3 * R3 + t4 * R4 + t5 * R5
        C12 = t3 * R6 + t4 * R7 + t5 * R8
        C22 = t6 * R6 + t7 * R7 + t8 * R8
        # Y = B [p]x (row r of B, m, becomes m x p)
        Y0 = B1 * p2 - B2 * p1
        Y1 = B2 * p0 - B0 * p2
        Y2 = B0 * p1 - B1 * p0
        Y3 = B4 * p2 - B5 * p1
        Y4 = B5 * p0 - B3 * p2
        Y5 = B3 * p1 - B4 * p0
        Y6 = B7 * p2 - B8 * p1
        Y7 = B8 * p0 - B6 * p2
        Y8 = B6 * p1 - B7 * p0
        # X = C [p]x, Z = [p]x X (the entries of the symmetric result)
        X1 = C02 * p0 - C00 * p2
        X2 = C00 * p1 - C01 * p0
        X3 = C11 * p2 - C12 * p1
        X4 = C12 * p0 - C01 * p2
        X5 = C01 * p1 - C11 * p0
        X6 = C12 * p2 - C22 * p1
        X7 = C22 * p0 - C02 * p2
        X8 = C02 * p1 - C12 * p0
        Z0 = p1 * X6 - p2 * X3
        Z1 = p1 * X7 - p2 * X4
        Z2 = p1 * X8 - p2 * X5
        Z4 = p2 * X1 - p0 * X7
        Z5 = p2 * X2 - p0 * X8
        Z8 = p0 * X5 - p1 * X2
        a00 = A00 - 2.0 * Y0 - Z0
        a01 = A01 - Y1 - Y3 - Z1
        a02 = A02 - Y2 - Y6 - Z2
        a11 = A11 - 2.0 * Y4 - Z4
        a12 = A12 - Y5 - Y7 - Z5
        a22 = A22 - 2.0 * Y8 - Z8
        X[U(0 * L) + l] = a00
        X[U(1 * L) + l] = a01
        X[U(2 * L) + l] = a02
        X[U(3 * L) + l] = a01
        X[U(4 * L) + l] = a11
        X[U(5 * L) + l] = a12
        X[U(6 * L) + l] = a02
        X[U(7 * L) + l] = a12
        X[U(8 * L) + l] = a22
        # B + [p]x C (column c of C, m, becomes p x m)
        X[U(9 * L) + l] = B0 + (p1 * C02 - p2 * C01)
        X[U(10 * L) + l] = B1 + (p1 * C12 - p2 * C11)
        X[U(11 * L) + l] = B2 + (p1 * C22 - p2 * C12)
        X[U(12 * L) + l] = B3 + (p2 * C00 - p0 * C02)
        X[U(13 * L) + l] = B4 + (p2 * C01 - p0 * C12)
        X[U(14 * L) + l] = B5 + (p2 * C02 - p0 * C22)
        X[U(15 * L) + l] = B6 + (p0 * C01 - p1 * C00)
        X[U(16 * L) + l] = B7 + (p0 * C11 - p1 * C01)
        X[U(17 * L) + l] = B8 + (p0 * C12 - p1 * C02)
        X[U(18 * L) + l] = C00
        X[U(19 * L) + l] = C01
        X[U(20 * L) + l] = C02
        X[U(21 * L) + l] = C01
        X[U(22 * L) + l] = C11
        X[U(23 * L) + l] = C12
        X[U(24 * L) + l] = C02
        X[U(25 * L) + l] = C12
        X[U(26 * L) + l] = C22
        g0 = R0 * pf0 + R1 * pf1 + R2 * pf2
        g1 = R3 * pf0 + R4 * pf1 + R5 * pf2
        g2 = R6 * pf0 + R7 * pf1 + R8 * pf2
        X[U(30 * L) + l] = g0
        X[U(31 * L) + l] = g1
        X[U(32 * L) + l] = g2
        X[U(27 * L) + l] = R0 * pn0 + R1 * pn1 + R2 * pn2 + (p1 * g2 - p2 * g1)
        X[U(28 * L) + l] = R3 * pn0 + R4 * pn1 + R5 * pn2 + (p2 * g0 - p0 * g2)
        X[U(29 * L) + l] = R6 * pn0 + R7 * pn1 + R8 * pn2 + (p0 * g1 - p1 * g0)


@njit(inline="always", **_J)
def _pivot_principal(T, K, X, ti, ki, k, sg, W):
    """U, D, u of a revolute joint about +-e_k: U = +-(column k of A, row k of B).  Called with a
    literal k (:func:`_pass2`), so that every field offset is a constant to LLVM."""
    for l in range(W):
        w = K[ki + U(S_QD * L) + l]
        sgn = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
        d = K[ki + U((S_IA + 4 * k) * L) + l] + T[ti + U(T_ARM * L) + l]
        ui = K[ki + U(S_TAU * L) + l] - sg * K[ki + U((S_N + k) * L) + l]
        ui -= T[ti + U(T_DAMP * L) + l] * w + T[ti + U(T_FRIC * L) + l] * sgn
        X[U(X_OK * L) + l] = X[U(X_OK * L) + l] if d > 0.0 else 0.0
        K[ki + U(S_U * L) + l] = sg * K[ki + U((S_IA + k) * L) + l]
        K[ki + U((S_U + 1) * L) + l] = sg * K[ki + U((S_IA + 3 + k) * L) + l]
        K[ki + U((S_U + 2) * L) + l] = sg * K[ki + U((S_IA + 6 + k) * L) + l]
        K[ki + U((S_U + 3) * L) + l] = sg * K[ki + U((S_IB + 3 * k) * L) + l]
        K[ki + U((S_U + 4) * L) + l] = sg * K[ki + U((S_IB + 3 * k + 1) * L) + l]
        K[ki + U((S_U + 5) * L) + l] = sg * K[ki + U((S_IB + 3 * k + 2) * L) + l]
        K[ki + U(S_D * L) + l] = d
        K[ki + U(S_UU * L) + l] = ui


@njit(**_J)
def _pivot_general(T, K, X, ti, ki, revolute, W):
    """U, D, u of a revolute joint about any axis a, U = (A a, B^T a), or a prismatic one,
    U = (B a, C a)."""
    prefer_512_bit_vectors()
    for l in range(W):
        ax, ay, az = T[ti + U(T_AXIS * L) + l], T[ti + U((T_AXIS + 1) * L) + l], T[ti + U((T_AXIS + 2) * L) + l]
        w = K[ki + U(S_QD * L) + l]
        sgn = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
        if revolute:
            un0 = K[ki + U(S_IA * L) + l] * ax + K[ki + U((S_IA + 1) * L) + l] * ay + K[ki + U((S_IA + 2) * L) + l] * az
            un1 = K[ki + U((S_IA + 3) * L) + l] * ax + K[ki + U((S_IA + 4) * L) + l] * ay + K[ki + U((S_IA + 5) * L) + l] * az
            un2 = K[ki + U((S_IA + 6) * L) + l] * ax + K[ki + U((S_IA + 7) * L) + l] * ay + K[ki + U((S_IA + 8) * L) + l] * az
            uf0 = K[ki + U(S_IB * L) + l] * ax + K[ki + U((S_IB + 3) * L) + l] * ay + K[ki + U((S_IB + 6) * L) + l] * az
            uf1 = K[ki + U((S_IB + 1) * L) + l] * ax + K[ki + U((S_IB + 4) * L) + l] * ay + K[ki + U((S_IB + 7) * L) + l] * az
            uf2 = K[ki + U((S_IB + 2) * L) + l] * ax + K[ki + U((S_IB + 5) * L) + l] * ay + K[ki + U((S_IB + 8) * L) + l] * az
            d = ax * un0 + ay * un1 + az * un2 + T[ti + U(T_ARM * L) + l]
            ui = K[ki + U(S_TAU * L) + l] - (ax * K[ki + U(S_N * L) + l] + ay * K[ki + U((S_N + 1) * L) + l] + az * K[ki + U((S_N + 2) * L) + l])
        else:
            un0 = K[ki + U(S_IB * L) + l] * ax + K[ki + U((S_IB + 1) * L) + l] * ay + K[ki + U((S_IB + 2) * L) + l] * az
            un1 = K[ki + U((S_IB + 3) * L) + l] * ax + K[ki + U((S_IB + 4) * L) + l] * ay + K[ki + U((S_IB + 5) * L) + l] * az
            un2 = K[ki + U((S_IB + 6) * L) + l] * ax + K[ki + U((S_IB + 7) * L) + l] * ay + K[ki + U((S_IB + 8) * L) + l] * az
            uf0 = K[ki + U(S_IC * L) + l] * ax + K[ki + U((S_IC + 1) * L) + l] * ay + K[ki + U((S_IC + 2) * L) + l] * az
            uf1 = K[ki + U((S_IC + 3) * L) + l] * ax + K[ki + U((S_IC + 4) * L) + l] * ay + K[ki + U((S_IC + 5) * L) + l] * az
            uf2 = K[ki + U((S_IC + 6) * L) + l] * ax + K[ki + U((S_IC + 7) * L) + l] * ay + K[ki + U((S_IC + 8) * L) + l] * az
            d = ax * uf0 + ay * uf1 + az * uf2 + T[ti + U(T_ARM * L) + l]
            ui = K[ki + U(S_TAU * L) + l] - (ax * K[ki + U(S_F * L) + l] + ay * K[ki + U((S_F + 1) * L) + l] + az * K[ki + U((S_F + 2) * L) + l])
        ui -= T[ti + U(T_DAMP * L) + l] * w + T[ti + U(T_FRIC * L) + l] * sgn
        X[U(X_OK * L) + l] = X[U(X_OK * L) + l] if d > 0.0 else 0.0
        K[ki + U(S_U * L) + l], K[ki + U((S_U + 1) * L) + l], K[ki + U((S_U + 2) * L) + l] = un0, un1, un2
        K[ki + U((S_U + 3) * L) + l], K[ki + U((S_U + 4) * L) + l], K[ki + U((S_U + 5) * L) + l] = uf0, uf1, uf2
        K[ki + U(S_D * L) + l] = d
        K[ki + U(S_UU * L) + l] = ui


@njit(**_J)
def _body_inertia(T, K, ti, ki, W):
    """IA = [[Io, [h]x], [[h]x^T, m 1]], the body's own spatial inertia (a joint without children)."""
    prefer_512_bit_vectors()
    for l in range(W):
        m = T[ti + U(T_MASS * L) + l]
        h0, h1, h2 = T[ti + U(T_H * L) + l], T[ti + U((T_H + 1) * L) + l], T[ti + U((T_H + 2) * L) + l]
        K[ki + U((S_IA + 0) * L) + l] = T[ti + U((T_IO + 0) * L) + l]
        K[ki + U((S_IA + 1) * L) + l] = T[ti + U((T_IO + 1) * L) + l]
        K[ki + U((S_IA + 2) * L) + l] = T[ti + U((T_IO + 2) * L) + l]
        K[ki + U((S_IA + 3) * L) + l] = T[ti + U((T_IO + 3) * L) + l]
        K[ki + U((S_IA + 4) * L) + l] = T[ti + U((T_IO + 4) * L) + l]
        K[ki + U((S_IA + 5) * L) + l] = T[ti + U((T_IO + 5) * L) + l]
        K[ki + U((S_IA + 6) * L) + l] = T[ti + U((T_IO + 6) * L) + l]
        K[ki + U((S_IA + 7) * L) + l] = T[ti + U((T_IO + 7) * L) + l]
        K[ki + U((S_IA + 8) * L) + l] = T[ti + U((T_IO + 8) * L) + l]
        K[ki + U((S_IB) * L) + l], K[ki + U((S_IB + 1) * L) + l], K[ki + U((S_IB + 2) * L) + l] = 0.0, -h2, h1
        K[ki + U((S_IB + 3) * L) + l], K[ki + U((S_IB + 4) * L) + l], K[ki + U((S_IB + 5) * L) + l] = h2, 0.0, -h0
        K[ki + U((S_IB + 6) * L) + l], K[ki + U((S_IB + 7) * L) + l], K[ki + U((S_IB + 8) * L) + l] = -h1, h0, 0.0
        K[ki + U((S_IC) * L) + l], K[ki + U((S_IC + 1) * L) + l], K[ki + U((S_IC + 2) * L) + l] = m, 0.0, 0.0
        K[ki + U((S_IC + 3) * L) + l], K[ki + U((S_IC + 4) * L) + l], K[ki + U((S_IC + 5) * L) + l] = 0.0, m, 0.0
        K[ki + U((S_IC + 6) * L) + l], K[ki + U((S_IC + 7) * L) + l], K[ki + U((S_IC + 8) * L) + l] = 0.0, 0.0, m


@njit(**_J)
def _accumulate_first(T, K, X, tp, kp, W):
    """The parent's IA = its body's inertia (as :func:`_body_inertia`) + what its first child hands
    it (X), written in one go; n, f += X.  The sums the scalar kernel forms (the body's inertia
    stored, then the child's added: x + 0.0 is not folded without fast-math), without storing the
    body's inertia in pass 1 first (27 stores per joint and lane, a third of pass 1's time)."""
    prefer_512_bit_vectors()
    for l in range(W):
        m = T[tp + U(T_MASS * L) + l]
        h0, h1, h2 = T[tp + U(T_H * L) + l], T[tp + U((T_H + 1) * L) + l], T[tp + U((T_H + 2) * L) + l]
        K[kp + U((S_IA + 0) * L) + l] = T[tp + U((T_IO + 0) * L) + l] + X[U(0 * L) + l]
        K[kp + U((S_IA + 1) * L) + l] = T[tp + U((T_IO + 1) * L) + l] + X[U(1 * L) + l]
        K[kp + U((S_IA + 2) * L) + l] = T[tp + U((T_IO + 2) * L) + l] + X[U(2 * L) + l]
        K[kp + U((S_IA + 3) * L) + l] = T[tp + U((T_IO + 3) * L) + l] + X[U(3 * L) + l]
        K[kp + U((S_IA + 4) * L) + l] = T[tp + U((T_IO + 4) * L) + l] + X[U(4 * L) + l]
        K[kp + U((S_IA + 5) * L) + l] = T[tp + U((T_IO + 5) * L) + l] + X[U(5 * L) + l]
        K[kp + U((S_IA + 6) * L) + l] = T[tp + U((T_IO + 6) * L) + l] + X[U(6 * L) + l]
        K[kp + U((S_IA + 7) * L) + l] = T[tp + U((T_IO + 7) * L) + l] + X[U(7 * L) + l]
        K[kp + U((S_IA + 8) * L) + l] = T[tp + U((T_IO + 8) * L) + l] + X[U(8 * L) + l]
        K[kp + U((S_IB) * L) + l] = 0.0 + X[U(9 * L) + l]
        K[kp + U((S_IB + 1) * L) + l] = -h2 + X[U(10 * L) + l]
        K[kp + U((S_IB + 2) * L) + l] = h1 + X[U(11 * L) + l]
        K[kp + U((S_IB + 3) * L) + l] = h2 + X[U(12 * L) + l]
        K[kp + U((S_IB + 4) * L) + l] = 0.0 + X[U(13 * L) + l]
        K[kp + U((S_IB + 5) * L) + l] = -h0 + X[U(14 * L) + l]
        K[kp + U((S_IB + 6) * L) + l] = -h1 + X[U(15 * L) + l]
        K[kp + U((S_IB + 7) * L) + l] = h0 + X[U(16 * L) + l]
        K[kp + U((S_IB + 8) * L) + l] = 0.0 + X[U(17 * L) + l]
        K[kp + U((S_IC) * L) + l] = m + X[U(18 * L) + l]
        K[kp + U((S_IC + 1) * L) + l] = 0.0 + X[U(19 * L) + l]
        K[kp + U((S_IC + 2) * L) + l] = 0.0 + X[U(20 * L) + l]
        K[kp + U((S_IC + 3) * L) + l] = 0.0 + X[U(21 * L) + l]
        K[kp + U((S_IC + 4) * L) + l] = m + X[U(22 * L) + l]
        K[kp + U((S_IC + 5) * L) + l] = 0.0 + X[U(23 * L) + l]
        K[kp + U((S_IC + 6) * L) + l] = 0.0 + X[U(24 * L) + l]
        K[kp + U((S_IC + 7) * L) + l] = 0.0 + X[U(25 * L) + l]
        K[kp + U((S_IC + 8) * L) + l] = m + X[U(26 * L) + l]
    for j in range(6):
        a = kp + U((S_N + j) * L)
        b = U((27 + j) * L)
        for l in range(W):
            K[a + l] += X[b + l]


@njit(**_J)
def _accumulate(K, X, kp, W):
    """The parent's row += what joint i hands it (X: A, B, C, then n, f)."""
    prefer_512_bit_vectors()
    for j in range(27):
        a = kp + U((S_IA + j) * L)
        b = U(j * L)
        for l in range(W):
            K[a + l] += X[b + l]
    for j in range(6):
        a = kp + U((S_N + j) * L)
        b = U((27 + j) * L)
        for l in range(W):
            K[a + l] += X[b + l]


@njit(**_J)
def _pass2(T, K, X, W):
    """Tips to root: U, D, u of each joint, its articulated inertia and bias force handed to the
    parent (:func:`_handoff`, :func:`_accumulate`).  Scratch row ``X_OK`` becomes 0 where a pivot D is
    not positive."""
    prefer_512_bit_vectors()
    n = T.shape[0] // (NT * L) - 1
    for i in range(n):
        K[U((i * NKS + S_INIT) * L)] = 0.0
    for i in range(n - 1, -1, -1):
        par = int(T[(i * NT + T_PARENT) * L])
        princ = T[(i * NT + T_PRINC) * L]
        ti = U(i * NT * L)
        ki = U(i * NKS * L)
        kp = U((par if par >= 0 else n) * NKS * L)
        if K[ki + U(S_INIT * L)] == 0.0:  # no child has handed it anything
            _body_inertia(T, K, ti, ki, W)
        if princ != 0.0:
            k = int(abs(princ)) - 1
            sg = 1.0 if princ > 0.0 else -1.0
            if k == 0:  # literal k: constant field offsets (see _rotate_principal)
                _pivot_principal(T, K, X, ti, ki, 0, sg, W)
            elif k == 1:
                _pivot_principal(T, K, X, ti, ki, 1, sg, W)
            else:
                _pivot_principal(T, K, X, ti, ki, 2, sg, W)
        else:
            _pivot_general(T, K, X, ti, ki, T[(i * NT + T_TYPE) * L] == 0.0, W)
        _handoff(K, X, ki, W)
        if par < 0:
            continue  # the base's articulated inertia is not needed
        if K[kp + U(S_INIT * L)] == 0.0:
            _accumulate_first(T, K, X, U(par * NT * L), kp, W)
            K[kp + U(S_INIT * L)] = 1.0
        else:
            _accumulate(K, X, kp, W)


@njit(**_J)
def _pass3(T, K, X, W):
    """Root to tips: accelerations (the base row n holds -g)."""
    prefer_512_bit_vectors()
    n = T.shape[0] // (NT * L) - 1
    for i in range(n):
        par = int(T[(i * NT + T_PARENT) * L])
        revolute = T[(i * NT + T_TYPE) * L] == 0.0
        ti = U(i * NT * L)
        ki = U(i * NKS * L)
        kp = U((par if par >= 0 else n) * NKS * L)
        for j in range(6):  # the parent's DW and DV (see _handoff on why a copy)
            a = kp + U((S_DW + j) * L)
            b = U(j * L)
            for l in range(W):
                X[b + l] = K[a + l]
        for l in range(W):
            pdw0, pdw1, pdw2 = X[U(0 * L) + l], X[U(1 * L) + l], X[U(2 * L) + l]
            pdv0, pdv1, pdv2 = X[U(3 * L) + l], X[U(4 * L) + l], X[U(5 * L) + l]
            p0, p1, p2 = K[ki + U((S_P) * L) + l], K[ki + U((S_P + 1) * L) + l], K[ki + U((S_P + 2) * L) + l]
            la0 = pdv0 + (pdw1 * p2 - pdw2 * p1)
            la1 = pdv1 + (pdw2 * p0 - pdw0 * p2)
            la2 = pdv2 + (pdw0 * p1 - pdw1 * p0)
            r00, r01, r02 = K[ki + U((S_R) * L) + l], K[ki + U((S_R + 1) * L) + l], K[ki + U((S_R + 2) * L) + l]
            r10, r11, r12 = K[ki + U((S_R + 3) * L) + l], K[ki + U((S_R + 4) * L) + l], K[ki + U((S_R + 5) * L) + l]
            r20, r21, r22 = K[ki + U((S_R + 6) * L) + l], K[ki + U((S_R + 7) * L) + l], K[ki + U((S_R + 8) * L) + l]
            dw0 = r00 * pdw0 + r10 * pdw1 + r20 * pdw2 + K[ki + U((S_C) * L) + l]
            dw1 = r01 * pdw0 + r11 * pdw1 + r21 * pdw2 + K[ki + U((S_C + 1) * L) + l]
            dw2 = r02 * pdw0 + r12 * pdw1 + r22 * pdw2 + K[ki + U((S_C + 2) * L) + l]
            dv0 = r00 * la0 + r10 * la1 + r20 * la2 + K[ki + U((S_C + 3) * L) + l]
            dv1 = r01 * la0 + r11 * la1 + r21 * la2 + K[ki + U((S_C + 4) * L) + l]
            dv2 = r02 * la0 + r12 * la1 + r22 * la2 + K[ki + U((S_C + 5) * L) + l]
            acc = (K[ki + U((S_UU) * L) + l] - (K[ki + U((S_U) * L) + l] * dw0 + K[ki + U((S_U + 1) * L) + l] * dw1 + K[ki + U((S_U + 2) * L) + l] * dw2
                                  + K[ki + U((S_U + 3) * L) + l] * dv0 + K[ki + U((S_U + 4) * L) + l] * dv1 + K[ki + U((S_U + 5) * L) + l] * dv2)) / K[ki + U((S_D) * L) + l]
            K[ki + U(S_QDD * L) + l] = acc
            ax, ay, az = T[ti + U((T_AXIS) * L) + l], T[ti + U((T_AXIS + 1) * L) + l], T[ti + U((T_AXIS + 2) * L) + l]
            if revolute:
                dw0 += ax * acc
                dw1 += ay * acc
                dw2 += az * acc
            else:
                dv0 += ax * acc
                dv1 += ay * acc
                dv2 += az * acc
            K[ki + U((S_DW) * L) + l], K[ki + U((S_DW + 1) * L) + l], K[ki + U((S_DW + 2) * L) + l] = dw0, dw1, dw2
            K[ki + U((S_DV) * L) + l], K[ki + U((S_DV + 1) * L) + l], K[ki + U((S_DV + 2) * L) + l] = dv0, dv1, dv2


@njit(**_J)
def _lanes_in(q, qd, tau, K, X, W, Wp):
    """q, qd, tau of the W lanes into the workspace, lanes W..Wp zero (a valid state of the padding
    lanes' trees, see :func:`lane_trees`), and the scratch row X_OK to 1."""
    prefer_512_bit_vectors()
    n = q.shape[0]
    for i in range(n):
        ki = U(i * NKS * L)
        qi, qdi, ti = q[i], qd[i], tau[i]
        for l in range(W):
            K[ki + U(S_Q * L) + l] = qi[l]
            K[ki + U(S_QD * L) + l] = qdi[l]
            K[ki + U(S_TAU * L) + l] = ti[l]
        for l in range(W, Wp):
            K[ki + U(S_Q * L) + l] = 0.0
            K[ki + U(S_QD * L) + l] = 0.0
            K[ki + U(S_TAU * L) + l] = 0.0
    for l in range(Wp):
        X[U(X_OK * L) + l] = 1.0


@njit(**_J)
def _lanes_out(K, X, qdd, ok, W):
    """qdd and ok of the W lanes from the workspace."""
    prefer_512_bit_vectors()
    n = qdd.shape[0]
    for i in range(n):
        ki = U(i * NKS * L)
        qddi = qdd[i]
        for l in range(W):
            qddi[l] = K[ki + U(S_QDD * L) + l]
    for l in range(W):
        ok[l] = ok[l] if X[U(X_OK * L) + l] != 0.0 else 0.0


@njit(**_J)
def aba_lanes(T, q, qd, tau, K, X, qdd, ok):
    """qdd of eq. 1 for W runs, (M + diag a) qdd = tau - C qd - G - b qd - f sign(qd), by the
    articulated-body algorithm (as :func:`ditsmc.arms._compiled.aba`, one run per lane).

    Parameters
    ----------
    T : ((n + 1) NT LANES,) -- lane table of packed trees of one structure (:func:`lane_trees`)
    q, qd, tau : (n, LANES) -- rad (m), rad/s (m/s), N*m (N)
    K : ((n + 1) NKS LANES,) -- workspace (:func:`lane_workspace`; row n is the base)
    X : (NX LANES,) -- scratch (:func:`lane_scratch`)
    qdd : (n, LANES) -- out
    ok : (LANES,) -- set to 0.0 in the lanes where a pivot D is not positive (M + diag a is not
        positive definite there; that lane's qdd is meaningless); other lanes left as they were
    """
    prefer_512_bit_vectors()
    W = U(q.shape[1])
    Wp = (W + U(V - 1)) // U(V) * U(V)
    # every field of K and X starts on a 64-byte boundary (a cache line; a 512-bit load or store
    # of lanes 8j..8j+7 then touches one line, not two); the arrays have a field to spare
    K = K[U((64 - K.ctypes.data % 64) % 64 // 8):]
    X = X[U((64 - X.ctypes.data % 64) % 64 // 8):]
    _lanes_in(q, qd, tau, K, X, W, Wp)
    _kinematics_lanes(T, K, Wp)
    _pass1(T, K, X, Wp)
    _pass2(T, K, X, Wp)
    _pass3(T, K, X, Wp)
    _lanes_out(K, X, qdd, ok, W)
