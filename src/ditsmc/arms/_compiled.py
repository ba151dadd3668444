"""Compiled rigid-body dynamics over an exported kinematic tree (numba; pinocchio is the oracle).

pinocchio cannot be called from numba-compiled code, so :meth:`ditsmc.arms.RigidBodyArm.tree`
exports the tree as plain arrays and :func:`pack_tree` lays them out as one float64 table that
the kernels below read.  They belong to the model stage (beside the loader that exports the
tree): the controllers' compiled n-joint law (``controllers/_compiled_arm.py``) computes the
model's M(q_r) with them, the engine (``engine/_arm_kernel.py``) the plant's forward dynamics.
The algorithms are Featherstone's (*Rigid Body Dynamics Algorithms*, 2008), written with
3-vectors and 3x3 rotations instead of 6x6 matrices:

* :func:`rnea` -- recursive Newton-Euler, tau = M(q) qdd + C(q, qd) qd + G(q) (paper eq. 1),
  armature included as pinocchio's ``rnea`` includes it (``+ a * qdd``);
* :func:`crba` -- composite-rigid-body algorithm, M(q) + diag(armature) (pinocchio ``crba``);
* :func:`forward_dynamics` -- qdd of eq. 1 with damping and dry friction exactly as
  :meth:`~ditsmc.arms.RigidBodyArm.forward_dynamics` defines them,
  (M + diag a) qdd = tau - C qd - G - b qd - f sign(qd), solved by a Cholesky factorization of
  M + diag a (the controllers' law needs M itself, so it keeps these kernels);
* :func:`aba` -- the same qdd by the articulated-body algorithm (Featherstone ch. 7, pinocchio
  ``aba``), three O(n) passes instead of the CRBA's O(n^2) and the Cholesky's O(n^3); the
  engine's plant uses it: measured 6-13 % cheaper per call than :func:`forward_dynamics` on
  the Panda, 5-15 % on the paper's arm and an 8-joint chain, about equal on planar3
  (``benchmarks/arm_bench.py``, ``benchmarks/RESULTS.md``).

Conventions: body i's frame is joint i's frame after the joint's motion; ``R_i`` maps frame-i
coordinates to the parent's, ``p_i`` is frame i's origin in the parent.  Spatial motion vectors
are (angular, linear) at the frame origin in frame coordinates; gravity enters as a base
acceleration -g (Featherstone §5.3).  Each joint's axis is a unit vector in its own frame.

All kernels take a workspace (:func:`workspace`) so that a closed loop allocates nothing per
evaluation.  RNEA, CRBA and the Cholesky solve compile with LLVM's fused multiply-add and
reassociation (``_FM``; about 10 % faster here) but not with the no-NaN/no-inf assumptions, so a
NaN or inf still propagates to the engine's divergence checks.  :func:`kinematics` and
:func:`aba` (the engine's plant) compile with contraction only (``_FMC``: fused multiply-add,
no reassociation) and take sin and cos from fdlibm's kernels (:func:`ditsmc._fastmath.sincos`),
because a batch integrates the plant by :func:`ditsmc.arms._compiled_soa.aba_lanes`, many runs
per vector instruction, and a run must give the same bits alone (here) and in a batch (there):
with the same expressions in the written order on both sides they do (``tests/test_soa.py``,
bit for bit on every shipped arm and random chains); reassociation would let LLVM order the
scalar and the vector code differently.  The cost against ``_FM`` and libm: 2-5 % of a Panda
single run (without contraction too: 13-15 %; ``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._fastmath import sincos
from .._vectorize import pin_256_bit_vectors
from .rigid_body import RigidBodyArm

_FM = {"contract", "reassoc", "nsz", "arcp"}  # no nnan/ninf: NaN and inf must still propagate
_FMC = {"contract"}  # kinematics and aba: fused multiply-add only, as the lane kernel (module docstring)

__all__ = [
    "NT",
    "CompiledDynamics",
    "aba",
    "aba_x",
    "cholesky_solve",
    "crba",
    "forward_dynamics",
    "is_stock_rigid_body",
    "kinematics",
    "pack_tree",
    "packed_tree",
    "rnea",
    "workspace",
]

# columns of the packed tree, one row per joint (then one row holding gravity in its first 3)
(T_PARENT, T_TYPE) = (0, 1)
T_AXIS = 2  # 3
T_R0 = 5  # 9, row-major: the joint frame in its parent's at q = 0
T_P0 = 14  # 3
T_MASS = 17
T_H = 18  # 3: first moment m * com, joint frame
T_IO = 21  # 9: rotational inertia about the joint frame's origin
T_ARM, T_DAMP, T_FRIC = 30, 31, 32
T_PRINC = 33  # revolute about a principal axis: +-(k + 1) for +-e_k exactly, 0 otherwise
NT = 34
# workspace columns, one row per joint
K_R, K_P = 0, 9  # rotation to parent (9), origin in parent (3)
K_W, K_V, K_DW, K_DV = 12, 15, 18, 21  # angular/linear velocity, angular/linear acceleration
K_N, K_F = 24, 27  # moment and force on the body from its parent
K_CM, K_CH, K_CI = 30, 31, 34  # composite inertia: mass, first moment (3), rotational inertia (9)
# articulated-body algorithm: articulated inertia [[A, B], [B^T, C]] (angular-angular A, coupling B,
# linear-linear C, 9 each, row-major), bias force pA (in K_N, K_F), velocity product c (6),
# U = IA S (6), D = S^T U + armature, u = tau - S^T pA - passive; accelerations in K_DW, K_DV
K_IA, K_IB, K_IC = 43, 52, 61
K_C, K_U, K_D, K_UU = 70, 76, 82, 83
NK = 84


def pack_tree(tree) -> np.ndarray:
    """The packed table of an :class:`~ditsmc.arms.rigid_body.ArmTree`, shape (n + 1, NT).

    Row i < n is joint i (parent, type 0 revolute / 1 prismatic, axis, placement, mass, first
    moment, inertia about the joint origin, armature, damping, friction); row n holds gravity.
    """
    n = len(tree.masses)
    T = np.zeros((n + 1, NT))
    for i in range(n):
        T[i, T_PARENT] = tree.parents[i]
        kind = tree.joint_types[i]
        if kind not in ("revolute", "prismatic"):
            raise ValueError(f"tree.joint_types[{i}] must be 'revolute' or 'prismatic', got {kind!r}")
        T[i, T_TYPE] = 0.0 if kind == "revolute" else 1.0
        T[i, T_AXIS:T_AXIS + 3] = tree.axes[i]
        axis = np.asarray(tree.axes[i], dtype=float)
        k = int(np.argmax(np.abs(axis)))
        if kind == "revolute" and abs(axis[k]) == 1.0 and np.count_nonzero(axis) == 1:
            T[i, T_PRINC] = (k + 1) * np.sign(axis[k])
        T[i, T_R0:T_R0 + 9] = np.asarray(tree.placements[i])[:3, :3].ravel()
        T[i, T_P0:T_P0 + 3] = np.asarray(tree.placements[i])[:3, 3]
        m, c = float(tree.masses[i]), np.asarray(tree.coms[i], dtype=float)
        T[i, T_MASS] = m
        T[i, T_H:T_H + 3] = m * c
        # parallel-axis theorem: I_o = I_c + m (|c|^2 1 - c c^T)
        T[i, T_IO:T_IO + 9] = (np.asarray(tree.inertias[i]) + m * (c @ c * np.eye(3) - np.outer(c, c))).ravel()
        T[i, T_ARM] = tree.armature[i]
        T[i, T_DAMP] = tree.damping[i]
        T[i, T_FRIC] = tree.friction[i]
    T[n, :3] = tree.gravity
    return T


_DYNAMICS = ("mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics", "tree", "passive_torque")


def is_stock_rigid_body(arm: object) -> bool:
    """A RigidBodyArm (or subclass) whose dynamics are RigidBodyArm's own, so that the exported
    tree is exactly what it computes with."""
    if not isinstance(arm, RigidBodyArm):
        return False
    return all(getattr(type(arm), name) is getattr(RigidBodyArm, name) for name in _DYNAMICS)


def packed_tree(arm: RigidBodyArm) -> np.ndarray:
    """The packed tree of ``arm`` (read-only), kept on the arm (its joints are immutable once built)."""
    T = getattr(arm, "_ditsmc_packed_tree", None)
    if T is None:
        T = pack_tree(arm.tree())
        T.setflags(write=False)
        arm._ditsmc_packed_tree = T
    return T


def workspace(n: int) -> np.ndarray:
    """A workspace for the kernels below, shape (n, NK)."""
    return np.zeros((n, NK))


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FMC, no_cfunc_wrapper=True)
def kinematics(T, q, K):
    """Fill K[:, K_R] and K[:, K_P]: each joint frame's rotation to and origin in its parent."""
    n = T.shape[0] - 1
    for i in range(n):
        ax = T[i, T_AXIS]
        ay = T[i, T_AXIS + 1]
        az = T[i, T_AXIS + 2]
        princ = T[i, T_PRINC]
        if princ != 0.0:
            # about +-e_k (the Panda's joints, about local z): R = R0 Rk(+-q) changes two
            # columns of R0, (i, j) the axes after k in cyclic order -- 12 products, not 45
            k = int(abs(princ)) - 1
            ci = (k + 1) % 3
            cj = (k + 2) % 3
            s, c = sincos(q[i])
            s = s if princ > 0.0 else -s
            for r in range(3):
                a_i = T[i, T_R0 + 3 * r + ci]
                a_j = T[i, T_R0 + 3 * r + cj]
                K[i, K_R + 3 * r + ci] = c * a_i + s * a_j
                K[i, K_R + 3 * r + cj] = c * a_j - s * a_i
                K[i, K_R + 3 * r + k] = T[i, T_R0 + 3 * r + k]
                K[i, K_P + r] = T[i, T_P0 + r]
        elif T[i, T_TYPE] == 0.0:
            # Rodrigues: Rj = c 1 + s [a]x + (1 - c) a a^T; R = R0 Rj
            s, c = sincos(q[i])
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
            for r in range(3):
                a0 = T[i, T_R0 + 3 * r]
                a1 = T[i, T_R0 + 3 * r + 1]
                a2 = T[i, T_R0 + 3 * r + 2]
                K[i, K_R + 3 * r] = a0 * j00 + a1 * j10 + a2 * j20
                K[i, K_R + 3 * r + 1] = a0 * j01 + a1 * j11 + a2 * j21
                K[i, K_R + 3 * r + 2] = a0 * j02 + a1 * j12 + a2 * j22
                K[i, K_P + r] = T[i, T_P0 + r]
        else:
            for r in range(3):
                a0 = T[i, T_R0 + 3 * r]
                a1 = T[i, T_R0 + 3 * r + 1]
                a2 = T[i, T_R0 + 3 * r + 2]
                K[i, K_R + 3 * r] = a0
                K[i, K_R + 3 * r + 1] = a1
                K[i, K_R + 3 * r + 2] = a2
                K[i, K_P + r] = T[i, T_P0 + r] + (a0 * ax + a1 * ay + a2 * az) * q[i]


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM, no_cfunc_wrapper=True)
def _rnea_after_kinematics(T, qd, qdd, gravity, K, tau):
    """RNEA with the rotations already in K: tau = M qdd + C qd + (G if gravity) + a qdd."""
    pin_256_bit_vectors()  # reassociated sums: their bits must not follow the CPU's width
    n = T.shape[0] - 1
    gx = T[n, 0] if gravity else 0.0
    gy = T[n, 1] if gravity else 0.0
    gz = T[n, 2] if gravity else 0.0
    for i in range(n):
        par = int(T[i, T_PARENT])
        if par < 0:
            pw0 = pw1 = pw2 = 0.0
            pv0 = pv1 = pv2 = 0.0
            pdw0 = pdw1 = pdw2 = 0.0
            pdv0, pdv1, pdv2 = -gx, -gy, -gz  # base acceleration -g
        else:
            pw0, pw1, pw2 = K[par, K_W], K[par, K_W + 1], K[par, K_W + 2]
            pv0, pv1, pv2 = K[par, K_V], K[par, K_V + 1], K[par, K_V + 2]
            pdw0, pdw1, pdw2 = K[par, K_DW], K[par, K_DW + 1], K[par, K_DW + 2]
            pdv0, pdv1, pdv2 = K[par, K_DV], K[par, K_DV + 1], K[par, K_DV + 2]
        p0, p1, p2 = K[i, K_P], K[i, K_P + 1], K[i, K_P + 2]
        # v at the child's origin: v + w x p (and the same for the acceleration)
        lv0 = pv0 + (pw1 * p2 - pw2 * p1)
        lv1 = pv1 + (pw2 * p0 - pw0 * p2)
        lv2 = pv2 + (pw0 * p1 - pw1 * p0)
        la0 = pdv0 + (pdw1 * p2 - pdw2 * p1)
        la1 = pdv1 + (pdw2 * p0 - pdw0 * p2)
        la2 = pdv2 + (pdw0 * p1 - pdw1 * p0)
        # rotate into frame i: x_i = R^T x
        r00, r01, r02 = K[i, K_R], K[i, K_R + 1], K[i, K_R + 2]
        r10, r11, r12 = K[i, K_R + 3], K[i, K_R + 4], K[i, K_R + 5]
        r20, r21, r22 = K[i, K_R + 6], K[i, K_R + 7], K[i, K_R + 8]
        w0 = r00 * pw0 + r10 * pw1 + r20 * pw2
        w1 = r01 * pw0 + r11 * pw1 + r21 * pw2
        w2 = r02 * pw0 + r12 * pw1 + r22 * pw2
        v0 = r00 * lv0 + r10 * lv1 + r20 * lv2
        v1 = r01 * lv0 + r11 * lv1 + r21 * lv2
        v2 = r02 * lv0 + r12 * lv1 + r22 * lv2
        dw0 = r00 * pdw0 + r10 * pdw1 + r20 * pdw2
        dw1 = r01 * pdw0 + r11 * pdw1 + r21 * pdw2
        dw2 = r02 * pdw0 + r12 * pdw1 + r22 * pdw2
        dv0 = r00 * la0 + r10 * la1 + r20 * la2
        dv1 = r01 * la0 + r11 * la1 + r21 * la2
        dv2 = r02 * la0 + r12 * la1 + r22 * la2
        ax, ay, az = T[i, T_AXIS], T[i, T_AXIS + 1], T[i, T_AXIS + 2]
        sd0, sd1, sd2 = ax * qd[i], ay * qd[i], az * qd[i]
        sa0, sa1, sa2 = ax * qdd[i], ay * qdd[i], az * qdd[i]
        if T[i, T_TYPE] == 0.0:  # S = (a, 0)
            w0 += sd0
            w1 += sd1
            w2 += sd2
            # + S qdd + v x (S qd) = (w x sd, v x sd)
            dw0 += sa0 + (w1 * sd2 - w2 * sd1)
            dw1 += sa1 + (w2 * sd0 - w0 * sd2)
            dw2 += sa2 + (w0 * sd1 - w1 * sd0)
            dv0 += v1 * sd2 - v2 * sd1
            dv1 += v2 * sd0 - v0 * sd2
            dv2 += v0 * sd1 - v1 * sd0
        else:  # S = (0, a)
            v0 += sd0
            v1 += sd1
            v2 += sd2
            dv0 += sa0 + (w1 * sd2 - w2 * sd1)
            dv1 += sa1 + (w2 * sd0 - w0 * sd2)
            dv2 += sa2 + (w0 * sd1 - w1 * sd0)
        K[i, K_W], K[i, K_W + 1], K[i, K_W + 2] = w0, w1, w2
        K[i, K_V], K[i, K_V + 1], K[i, K_V + 2] = v0, v1, v2
        K[i, K_DW], K[i, K_DW + 1], K[i, K_DW + 2] = dw0, dw1, dw2
        K[i, K_DV], K[i, K_DV + 1], K[i, K_DV + 2] = dv0, dv1, dv2
        # f = I a + v x* (I v), with I x = (Io w + h x v, m v - h x w)
        m = T[i, T_MASS]
        h0, h1, h2 = T[i, T_H], T[i, T_H + 1], T[i, T_H + 2]
        i00, i01, i02 = T[i, T_IO], T[i, T_IO + 1], T[i, T_IO + 2]
        i10, i11, i12 = T[i, T_IO + 3], T[i, T_IO + 4], T[i, T_IO + 5]
        i20, i21, i22 = T[i, T_IO + 6], T[i, T_IO + 7], T[i, T_IO + 8]
        # I a
        an0 = i00 * dw0 + i01 * dw1 + i02 * dw2 + (h1 * dv2 - h2 * dv1)
        an1 = i10 * dw0 + i11 * dw1 + i12 * dw2 + (h2 * dv0 - h0 * dv2)
        an2 = i20 * dw0 + i21 * dw1 + i22 * dw2 + (h0 * dv1 - h1 * dv0)
        af0 = m * dv0 - (h1 * dw2 - h2 * dw1)
        af1 = m * dv1 - (h2 * dw0 - h0 * dw2)
        af2 = m * dv2 - (h0 * dw1 - h1 * dw0)
        # I v
        bn0 = i00 * w0 + i01 * w1 + i02 * w2 + (h1 * v2 - h2 * v1)
        bn1 = i10 * w0 + i11 * w1 + i12 * w2 + (h2 * v0 - h0 * v2)
        bn2 = i20 * w0 + i21 * w1 + i22 * w2 + (h0 * v1 - h1 * v0)
        bf0 = m * v0 - (h1 * w2 - h2 * w1)
        bf1 = m * v1 - (h2 * w0 - h0 * w2)
        bf2 = m * v2 - (h0 * w1 - h1 * w0)
        # v x* (n, f) = (w x n + v x f, w x f)
        K[i, K_N] = an0 + (w1 * bn2 - w2 * bn1) + (v1 * bf2 - v2 * bf1)
        K[i, K_N + 1] = an1 + (w2 * bn0 - w0 * bn2) + (v2 * bf0 - v0 * bf2)
        K[i, K_N + 2] = an2 + (w0 * bn1 - w1 * bn0) + (v0 * bf1 - v1 * bf0)
        K[i, K_F] = af0 + (w1 * bf2 - w2 * bf1)
        K[i, K_F + 1] = af1 + (w2 * bf0 - w0 * bf2)
        K[i, K_F + 2] = af2 + (w0 * bf1 - w1 * bf0)
    for i in range(n - 1, -1, -1):
        ax, ay, az = T[i, T_AXIS], T[i, T_AXIS + 1], T[i, T_AXIS + 2]
        n0, n1, n2 = K[i, K_N], K[i, K_N + 1], K[i, K_N + 2]
        f0, f1, f2 = K[i, K_F], K[i, K_F + 1], K[i, K_F + 2]
        if T[i, T_TYPE] == 0.0:
            tau[i] = ax * n0 + ay * n1 + az * n2 + T[i, T_ARM] * qdd[i]
        else:
            tau[i] = ax * f0 + ay * f1 + az * f2 + T[i, T_ARM] * qdd[i]
        par = int(T[i, T_PARENT])
        if par >= 0:
            # to the parent: f' = R f, n' = R n + p x f'
            r00, r01, r02 = K[i, K_R], K[i, K_R + 1], K[i, K_R + 2]
            r10, r11, r12 = K[i, K_R + 3], K[i, K_R + 4], K[i, K_R + 5]
            r20, r21, r22 = K[i, K_R + 6], K[i, K_R + 7], K[i, K_R + 8]
            p0, p1, p2 = K[i, K_P], K[i, K_P + 1], K[i, K_P + 2]
            g0 = r00 * f0 + r01 * f1 + r02 * f2
            g1 = r10 * f0 + r11 * f1 + r12 * f2
            g2 = r20 * f0 + r21 * f1 + r22 * f2
            K[par, K_F] += g0
            K[par, K_F + 1] += g1
            K[par, K_F + 2] += g2
            K[par, K_N] += r00 * n0 + r01 * n1 + r02 * n2 + (p1 * g2 - p2 * g1)
            K[par, K_N + 1] += r10 * n0 + r11 * n1 + r12 * n2 + (p2 * g0 - p0 * g2)
            K[par, K_N + 2] += r20 * n0 + r21 * n1 + r22 * n2 + (p0 * g1 - p1 * g0)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM, no_cfunc_wrapper=True)
def _crba_after_kinematics(T, K, M):
    """CRBA with the rotations already in K: M = M(q) + diag(armature), full (symmetric)."""
    pin_256_bit_vectors()  # reassociated sums: their bits must not follow the CPU's width
    n = T.shape[0] - 1
    for i in range(n):
        K[i, K_CM] = T[i, T_MASS]
        for j in range(3):
            K[i, K_CH + j] = T[i, T_H + j]
        for j in range(9):
            K[i, K_CI + j] = T[i, T_IO + j]
    for i in range(n - 1, -1, -1):
        par = int(T[i, T_PARENT])
        if par < 0:
            continue
        # composite inertia of i in the parent's frame: rotate (h' = R h, I' = R I R^T), then
        # move the origin by p: h'' = h' + m p, I'' = I' + (2 h'.p + m|p|^2) 1 - h'p^T - p h'^T - m p p^T
        m = K[i, K_CM]
        p0, p1, p2 = K[i, K_P], K[i, K_P + 1], K[i, K_P + 2]
        r00, r01, r02 = K[i, K_R], K[i, K_R + 1], K[i, K_R + 2]
        r10, r11, r12 = K[i, K_R + 3], K[i, K_R + 4], K[i, K_R + 5]
        r20, r21, r22 = K[i, K_R + 6], K[i, K_R + 7], K[i, K_R + 8]
        c0, c1, c2 = K[i, K_CH], K[i, K_CH + 1], K[i, K_CH + 2]
        h0 = r00 * c0 + r01 * c1 + r02 * c2
        h1 = r10 * c0 + r11 * c1 + r12 * c2
        h2 = r20 * c0 + r21 * c1 + r22 * c2
        # A = R I (I symmetric), then R I R^T
        i00, i01, i02 = K[i, K_CI], K[i, K_CI + 1], K[i, K_CI + 2]
        i11, i12, i22 = K[i, K_CI + 4], K[i, K_CI + 5], K[i, K_CI + 8]
        a00 = r00 * i00 + r01 * i01 + r02 * i02
        a01 = r00 * i01 + r01 * i11 + r02 * i12
        a02 = r00 * i02 + r01 * i12 + r02 * i22
        a10 = r10 * i00 + r11 * i01 + r12 * i02
        a11 = r10 * i01 + r11 * i11 + r12 * i12
        a12 = r10 * i02 + r11 * i12 + r12 * i22
        a20 = r20 * i00 + r21 * i01 + r22 * i02
        a21 = r20 * i01 + r21 * i11 + r22 * i12
        a22 = r20 * i02 + r21 * i12 + r22 * i22
        diag = 2.0 * (h0 * p0 + h1 * p1 + h2 * p2) + m * (p0 * p0 + p1 * p1 + p2 * p2)
        b00 = a00 * r00 + a01 * r01 + a02 * r02 - (2.0 * h0 * p0 + m * p0 * p0) + diag
        b11 = a10 * r10 + a11 * r11 + a12 * r12 - (2.0 * h1 * p1 + m * p1 * p1) + diag
        b22 = a20 * r20 + a21 * r21 + a22 * r22 - (2.0 * h2 * p2 + m * p2 * p2) + diag
        b01 = a00 * r10 + a01 * r11 + a02 * r12 - (h0 * p1 + p0 * h1 + m * p0 * p1)
        b02 = a00 * r20 + a01 * r21 + a02 * r22 - (h0 * p2 + p0 * h2 + m * p0 * p2)
        b12 = a10 * r20 + a11 * r21 + a12 * r22 - (h1 * p2 + p1 * h2 + m * p1 * p2)
        K[par, K_CI] += b00
        K[par, K_CI + 1] += b01
        K[par, K_CI + 2] += b02
        K[par, K_CI + 3] += b01
        K[par, K_CI + 4] += b11
        K[par, K_CI + 5] += b12
        K[par, K_CI + 6] += b02
        K[par, K_CI + 7] += b12
        K[par, K_CI + 8] += b22
        K[par, K_CM] += m
        K[par, K_CH] += h0 + m * p0
        K[par, K_CH + 1] += h1 + m * p1
        K[par, K_CH + 2] += h2 + m * p2
    for i in range(n):
        ax, ay, az = T[i, T_AXIS], T[i, T_AXIS + 1], T[i, T_AXIS + 2]
        m = K[i, K_CM]
        h0, h1, h2 = K[i, K_CH], K[i, K_CH + 1], K[i, K_CH + 2]
        if T[i, T_TYPE] == 0.0:  # F = Ic (a, 0) = (Io a, a x h)
            n0 = K[i, K_CI] * ax + K[i, K_CI + 1] * ay + K[i, K_CI + 2] * az
            n1 = K[i, K_CI + 3] * ax + K[i, K_CI + 4] * ay + K[i, K_CI + 5] * az
            n2 = K[i, K_CI + 6] * ax + K[i, K_CI + 7] * ay + K[i, K_CI + 8] * az
            f0 = ay * h2 - az * h1
            f1 = az * h0 - ax * h2
            f2 = ax * h1 - ay * h0
            M[i, i] = ax * n0 + ay * n1 + az * n2 + T[i, T_ARM]
        else:  # F = Ic (0, a) = (h x a, m a)
            n0 = h1 * az - h2 * ay
            n1 = h2 * ax - h0 * az
            n2 = h0 * ay - h1 * ax
            f0, f1, f2 = m * ax, m * ay, m * az
            M[i, i] = ax * f0 + ay * f1 + az * f2 + T[i, T_ARM]
        j = i
        par = int(T[j, T_PARENT])
        while par >= 0:
            r00, r01, r02 = K[j, K_R], K[j, K_R + 1], K[j, K_R + 2]
            r10, r11, r12 = K[j, K_R + 3], K[j, K_R + 4], K[j, K_R + 5]
            r20, r21, r22 = K[j, K_R + 6], K[j, K_R + 7], K[j, K_R + 8]
            p0, p1, p2 = K[j, K_P], K[j, K_P + 1], K[j, K_P + 2]
            g0 = r00 * f0 + r01 * f1 + r02 * f2
            g1 = r10 * f0 + r11 * f1 + r12 * f2
            g2 = r20 * f0 + r21 * f1 + r22 * f2
            m0 = r00 * n0 + r01 * n1 + r02 * n2 + (p1 * g2 - p2 * g1)
            m1 = r10 * n0 + r11 * n1 + r12 * n2 + (p2 * g0 - p0 * g2)
            m2 = r20 * n0 + r21 * n1 + r22 * n2 + (p0 * g1 - p1 * g0)
            f0, f1, f2, n0, n1, n2 = g0, g1, g2, m0, m1, m2
            j = par
            bx, by, bz = T[j, T_AXIS], T[j, T_AXIS + 1], T[j, T_AXIS + 2]
            if T[j, T_TYPE] == 0.0:
                val = bx * n0 + by * n1 + bz * n2
            else:
                val = bx * f0 + by * f1 + bz * f2
            M[i, j] = val
            M[j, i] = val
            par = int(T[j, T_PARENT])


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM, no_cfunc_wrapper=True)
def rnea(T, q, qd, qdd, gravity, K, tau):
    """Inverse dynamics into ``tau`` (n,): M(q) qdd + C(q, qd) qd + G(q) + armature * qdd
    (pinocchio ``rnea``); ``gravity=False`` leaves G out.  No damping or friction."""
    pin_256_bit_vectors()  # reassociated sums: their bits must not follow the CPU's width
    kinematics(T, q, K)
    _rnea_after_kinematics(T, qd, qdd, gravity, K, tau)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM, no_cfunc_wrapper=True)
def crba(T, q, K, M):
    """M(q) + diag(armature) into ``M`` (n, n), both triangles (pinocchio ``crba``)."""
    pin_256_bit_vectors()  # reassociated sums: their bits must not follow the CPU's width
    kinematics(T, q, K)
    _crba_after_kinematics(T, K, M)


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM, no_cfunc_wrapper=True)
def cholesky_solve(M, b):
    """Solve M y = b in place (b becomes y) for a symmetric positive-definite M, which is
    overwritten by its Cholesky factor L (lower triangle, M = L L^T).  Returns False when M is
    not positive definite in floating point (b is then meaningless)."""
    pin_256_bit_vectors()  # reassociated sums: their bits must not follow the CPU's width
    n = M.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        M[j, j] = d
        inv = 1.0 / d  # one division per column, not one per entry
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s * inv
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= M[i, k] * b[k]
        b[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= M[k, i] * b[k]
        b[i] = s / M[i, i]
    return True


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM, no_cfunc_wrapper=True)
def forward_dynamics(T, q, qd, tau, K, M, zero, qdd):
    """qdd of eq. 1 into ``qdd`` (n,): (M + diag a) qdd = tau - C qd - G - b qd - f sign(qd)
    (as :meth:`~ditsmc.arms.RigidBodyArm.forward_dynamics`).  ``zero`` is an (n,) array of
    zeros (scratch for the RNEA's qdd), ``M`` (n, n) scratch.  Returns False when M + diag a
    is not positive definite (qdd is then meaningless)."""
    pin_256_bit_vectors()  # reassociated sums: their bits must not follow the CPU's width
    n = T.shape[0] - 1
    kinematics(T, q, K)
    _rnea_after_kinematics(T, qd, zero, True, K, qdd)  # qdd holds the bias C qd + G for now
    _crba_after_kinematics(T, K, M)
    for i in range(n):
        w = qd[i]
        sgn = (w > 0.0) - (w < 0.0)
        qdd[i] = tau[i] - qdd[i] - T[i, T_DAMP] * w - T[i, T_FRIC] * sgn
    return cholesky_solve(M, qdd)


# ---- articulated-body algorithm: 3x3 blocks as row-major 9-tuples (small functions LLVM inlines,
# so the blocks stay in registers instead of round-tripping through the workspace)
_J = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": _FMC, "no_cfunc_wrapper": True}


@njit(**_J)
def _ld9(K, i, c):
    return (K[i, c], K[i, c + 1], K[i, c + 2], K[i, c + 3], K[i, c + 4], K[i, c + 5],
            K[i, c + 6], K[i, c + 7], K[i, c + 8])


@njit(**_J)
def _add9(K, i, c, a):
    # written out: a loop would index the tuple at run time (a switch per entry in numba's IR)
    K[i, c] += a[0]
    K[i, c + 1] += a[1]
    K[i, c + 2] += a[2]
    K[i, c + 3] += a[3]
    K[i, c + 4] += a[4]
    K[i, c + 5] += a[5]
    K[i, c + 6] += a[6]
    K[i, c + 7] += a[7]
    K[i, c + 8] += a[8]


@njit(**_J)
def _rot(R, S):
    """R S R^T for a general S."""
    a = (R[0] * S[0] + R[1] * S[3] + R[2] * S[6], R[0] * S[1] + R[1] * S[4] + R[2] * S[7],
         R[0] * S[2] + R[1] * S[5] + R[2] * S[8],
         R[3] * S[0] + R[4] * S[3] + R[5] * S[6], R[3] * S[1] + R[4] * S[4] + R[5] * S[7],
         R[3] * S[2] + R[4] * S[5] + R[5] * S[8],
         R[6] * S[0] + R[7] * S[3] + R[8] * S[6], R[6] * S[1] + R[7] * S[4] + R[8] * S[7],
         R[6] * S[2] + R[7] * S[5] + R[8] * S[8])
    return (a[0] * R[0] + a[1] * R[1] + a[2] * R[2], a[0] * R[3] + a[1] * R[4] + a[2] * R[5],
            a[0] * R[6] + a[1] * R[7] + a[2] * R[8],
            a[3] * R[0] + a[4] * R[1] + a[5] * R[2], a[3] * R[3] + a[4] * R[4] + a[5] * R[5],
            a[3] * R[6] + a[4] * R[7] + a[5] * R[8],
            a[6] * R[0] + a[7] * R[1] + a[8] * R[2], a[6] * R[3] + a[7] * R[4] + a[8] * R[5],
            a[6] * R[6] + a[7] * R[7] + a[8] * R[8])


@njit(**_J)
def _rot_sym(R, S):
    """R S R^T for a symmetric S (six entries computed)."""
    a = (R[0] * S[0] + R[1] * S[3] + R[2] * S[6], R[0] * S[1] + R[1] * S[4] + R[2] * S[7],
         R[0] * S[2] + R[1] * S[5] + R[2] * S[8],
         R[3] * S[0] + R[4] * S[3] + R[5] * S[6], R[3] * S[1] + R[4] * S[4] + R[5] * S[7],
         R[3] * S[2] + R[4] * S[5] + R[5] * S[8],
         R[6] * S[0] + R[7] * S[3] + R[8] * S[6], R[6] * S[1] + R[7] * S[4] + R[8] * S[7],
         R[6] * S[2] + R[7] * S[5] + R[8] * S[8])
    b00 = a[0] * R[0] + a[1] * R[1] + a[2] * R[2]
    b01 = a[0] * R[3] + a[1] * R[4] + a[2] * R[5]
    b02 = a[0] * R[6] + a[1] * R[7] + a[2] * R[8]
    b11 = a[3] * R[3] + a[4] * R[4] + a[5] * R[5]
    b12 = a[3] * R[6] + a[4] * R[7] + a[5] * R[8]
    b22 = a[6] * R[6] + a[7] * R[7] + a[8] * R[8]
    return (b00, b01, b02, b01, b11, b12, b02, b12, b22)


@njit(**_J)
def _times_skew(M, p0, p1, p2):
    """M [p]x: row r of M, m, becomes m x p."""
    return (M[1] * p2 - M[2] * p1, M[2] * p0 - M[0] * p2, M[0] * p1 - M[1] * p0,
            M[4] * p2 - M[5] * p1, M[5] * p0 - M[3] * p2, M[3] * p1 - M[4] * p0,
            M[7] * p2 - M[8] * p1, M[8] * p0 - M[6] * p2, M[6] * p1 - M[7] * p0)


@njit(**_J)
def _skew_times(p0, p1, p2, M):
    """[p]x M: column c of M, m, becomes p x m."""
    return (p1 * M[6] - p2 * M[3], p1 * M[7] - p2 * M[4], p1 * M[8] - p2 * M[5],
            p2 * M[0] - p0 * M[6], p2 * M[1] - p0 * M[7], p2 * M[2] - p0 * M[8],
            p0 * M[3] - p1 * M[0], p0 * M[4] - p1 * M[1], p0 * M[5] - p1 * M[2])


@njit(**_J)
def aba(T, q, qd, tau, K, qdd):
    """qdd of eq. 1 into ``qdd`` (n,) by the articulated-body algorithm (Featherstone 2008,
    Table 7.1; pinocchio ``aba``): the same equation as :func:`forward_dynamics`,
    (M + diag a) qdd = tau - C qd - G - b qd - f sign(qd), in three O(n) passes instead of
    RNEA + CRBA + Cholesky.  The armature enters each joint's D = S^T IA S + a (the rotor's
    inertia about its own axis, as pinocchio adds ``model.armature``); gravity as the base
    acceleration -g.  Returns False when a pivot D is not positive (M + diag a then is not
    positive definite; qdd is meaningless).  (:func:`aba_x` with q and qd in one array.)"""
    n = T.shape[0] - 1
    x = np.empty(2 * n)
    for i in range(n):
        x[i] = q[i]
        x[n + i] = qd[i]
    return aba_x(T, x, tau, K, qdd, 0)


@njit(**_J)
def aba_x(T, x, tau, K, out, o):
    """:func:`aba` on a state x = [q, qd] (2n,), qdd into ``out[o:o + n]``: the engine's call,
    with whole arrays and offsets (a slice passed to a compiled function costs a reference
    count up and down, about 0.1 us per ABA call on the Panda).  Returns False when a pivot
    is not positive."""
    n = T.shape[0] - 1
    kinematics(T, x, K)  # reads q = x[:n]
    # pass 1 (root to tips): velocities, velocity-product accelerations c, bias forces pA,
    # articulated inertias initialised to the body's own
    for i in range(n):
        par = int(T[i, T_PARENT])
        if par < 0:
            pw0 = pw1 = pw2 = 0.0
            pv0 = pv1 = pv2 = 0.0
        else:
            pw0, pw1, pw2 = K[par, K_W], K[par, K_W + 1], K[par, K_W + 2]
            pv0, pv1, pv2 = K[par, K_V], K[par, K_V + 1], K[par, K_V + 2]
        p0, p1, p2 = K[i, K_P], K[i, K_P + 1], K[i, K_P + 2]
        lv0 = pv0 + (pw1 * p2 - pw2 * p1)
        lv1 = pv1 + (pw2 * p0 - pw0 * p2)
        lv2 = pv2 + (pw0 * p1 - pw1 * p0)
        r00, r01, r02 = K[i, K_R], K[i, K_R + 1], K[i, K_R + 2]
        r10, r11, r12 = K[i, K_R + 3], K[i, K_R + 4], K[i, K_R + 5]
        r20, r21, r22 = K[i, K_R + 6], K[i, K_R + 7], K[i, K_R + 8]
        w0 = r00 * pw0 + r10 * pw1 + r20 * pw2
        w1 = r01 * pw0 + r11 * pw1 + r21 * pw2
        w2 = r02 * pw0 + r12 * pw1 + r22 * pw2
        v0 = r00 * lv0 + r10 * lv1 + r20 * lv2
        v1 = r01 * lv0 + r11 * lv1 + r21 * lv2
        v2 = r02 * lv0 + r12 * lv1 + r22 * lv2
        ax, ay, az = T[i, T_AXIS], T[i, T_AXIS + 1], T[i, T_AXIS + 2]
        sd0, sd1, sd2 = ax * x[n + i], ay * x[n + i], az * x[n + i]
        if T[i, T_TYPE] == 0.0:  # S = (a, 0): c = v x S qd = (w x sd, v x sd)
            w0 += sd0
            w1 += sd1
            w2 += sd2
            K[i, K_C] = w1 * sd2 - w2 * sd1
            K[i, K_C + 1] = w2 * sd0 - w0 * sd2
            K[i, K_C + 2] = w0 * sd1 - w1 * sd0
            K[i, K_C + 3] = v1 * sd2 - v2 * sd1
            K[i, K_C + 4] = v2 * sd0 - v0 * sd2
            K[i, K_C + 5] = v0 * sd1 - v1 * sd0
        else:  # S = (0, a): c = (0, w x sd)
            v0 += sd0
            v1 += sd1
            v2 += sd2
            K[i, K_C] = 0.0
            K[i, K_C + 1] = 0.0
            K[i, K_C + 2] = 0.0
            K[i, K_C + 3] = w1 * sd2 - w2 * sd1
            K[i, K_C + 4] = w2 * sd0 - w0 * sd2
            K[i, K_C + 5] = w0 * sd1 - w1 * sd0
        K[i, K_W], K[i, K_W + 1], K[i, K_W + 2] = w0, w1, w2
        K[i, K_V], K[i, K_V + 1], K[i, K_V + 2] = v0, v1, v2
        m = T[i, T_MASS]
        h0, h1, h2 = T[i, T_H], T[i, T_H + 1], T[i, T_H + 2]
        i00, i01, i02 = T[i, T_IO], T[i, T_IO + 1], T[i, T_IO + 2]
        i10, i11, i12 = T[i, T_IO + 3], T[i, T_IO + 4], T[i, T_IO + 5]
        i20, i21, i22 = T[i, T_IO + 6], T[i, T_IO + 7], T[i, T_IO + 8]
        # pA = v x* (I v), I x = (Io w + h x v, m v - h x w)
        bn0 = i00 * w0 + i01 * w1 + i02 * w2 + (h1 * v2 - h2 * v1)
        bn1 = i10 * w0 + i11 * w1 + i12 * w2 + (h2 * v0 - h0 * v2)
        bn2 = i20 * w0 + i21 * w1 + i22 * w2 + (h0 * v1 - h1 * v0)
        bf0 = m * v0 - (h1 * w2 - h2 * w1)
        bf1 = m * v1 - (h2 * w0 - h0 * w2)
        bf2 = m * v2 - (h0 * w1 - h1 * w0)
        K[i, K_N] = (w1 * bn2 - w2 * bn1) + (v1 * bf2 - v2 * bf1)
        K[i, K_N + 1] = (w2 * bn0 - w0 * bn2) + (v2 * bf0 - v0 * bf2)
        K[i, K_N + 2] = (w0 * bn1 - w1 * bn0) + (v0 * bf1 - v1 * bf0)
        K[i, K_F] = w1 * bf2 - w2 * bf1
        K[i, K_F + 1] = w2 * bf0 - w0 * bf2
        K[i, K_F + 2] = w0 * bf1 - w1 * bf0
        # IA = [[Io, [h]x], [[h]x^T, m 1]]
        for j in range(9):
            K[i, K_IA + j] = T[i, T_IO + j]
            K[i, K_IC + j] = 0.0
        K[i, K_IB], K[i, K_IB + 1], K[i, K_IB + 2] = 0.0, -h2, h1
        K[i, K_IB + 3], K[i, K_IB + 4], K[i, K_IB + 5] = h2, 0.0, -h0
        K[i, K_IB + 6], K[i, K_IB + 7], K[i, K_IB + 8] = -h1, h0, 0.0
        K[i, K_IC] = m
        K[i, K_IC + 4] = m
        K[i, K_IC + 8] = m
    # pass 2 (tips to root): U, D, u; the articulated inertia and bias force handed to the parent
    for i in range(n - 1, -1, -1):
        A = _ld9(K, i, K_IA)
        B = _ld9(K, i, K_IB)
        C = _ld9(K, i, K_IC)
        ax, ay, az = T[i, T_AXIS], T[i, T_AXIS + 1], T[i, T_AXIS + 2]
        w = x[n + i]
        sgn = (w > 0.0) - (w < 0.0)
        princ = T[i, T_PRINC]
        if princ != 0.0:  # revolute about +-e_k: U = +-(column k of A, row k of B)
            k = int(abs(princ)) - 1
            sg = 1.0 if princ > 0.0 else -1.0
            # read from K (still IA): the tuples indexed by a run-time k would compile to switches
            un0, un1, un2 = sg * K[i, K_IA + k], sg * K[i, K_IA + 3 + k], sg * K[i, K_IA + 6 + k]
            uf0, uf1, uf2 = sg * K[i, K_IB + 3 * k], sg * K[i, K_IB + 3 * k + 1], sg * K[i, K_IB + 3 * k + 2]
            d = K[i, K_IA + 4 * k] + T[i, T_ARM]
            ui = tau[i] - sg * K[i, K_N + k]
        elif T[i, T_TYPE] == 0.0:  # U = (A a, B^T a)
            un0 = A[0] * ax + A[1] * ay + A[2] * az
            un1 = A[3] * ax + A[4] * ay + A[5] * az
            un2 = A[6] * ax + A[7] * ay + A[8] * az
            uf0 = B[0] * ax + B[3] * ay + B[6] * az
            uf1 = B[1] * ax + B[4] * ay + B[7] * az
            uf2 = B[2] * ax + B[5] * ay + B[8] * az
            d = ax * un0 + ay * un1 + az * un2 + T[i, T_ARM]
            ui = tau[i] - (ax * K[i, K_N] + ay * K[i, K_N + 1] + az * K[i, K_N + 2])
        else:  # U = (B a, C a)
            un0 = B[0] * ax + B[1] * ay + B[2] * az
            un1 = B[3] * ax + B[4] * ay + B[5] * az
            un2 = B[6] * ax + B[7] * ay + B[8] * az
            uf0 = C[0] * ax + C[1] * ay + C[2] * az
            uf1 = C[3] * ax + C[4] * ay + C[5] * az
            uf2 = C[6] * ax + C[7] * ay + C[8] * az
            d = ax * uf0 + ay * uf1 + az * uf2 + T[i, T_ARM]
            ui = tau[i] - (ax * K[i, K_F] + ay * K[i, K_F + 1] + az * K[i, K_F + 2])
        ui -= T[i, T_DAMP] * w + T[i, T_FRIC] * sgn
        if not d > 0.0:
            return False
        K[i, K_U], K[i, K_U + 1], K[i, K_U + 2] = un0, un1, un2
        K[i, K_U + 3], K[i, K_U + 4], K[i, K_U + 5] = uf0, uf1, uf2
        K[i, K_D] = d
        K[i, K_UU] = ui
        par = int(T[i, T_PARENT])
        if par < 0:
            continue
        inv = 1.0 / d
        # Ia = IA - U U^T / D
        sn0, sn1, sn2 = un0 * inv, un1 * inv, un2 * inv
        sf0, sf1, sf2 = uf0 * inv, uf1 * inv, uf2 * inv
        A = (A[0] - sn0 * un0, A[1] - sn0 * un1, A[2] - sn0 * un2,
             A[3] - sn1 * un0, A[4] - sn1 * un1, A[5] - sn1 * un2,
             A[6] - sn2 * un0, A[7] - sn2 * un1, A[8] - sn2 * un2)
        B = (B[0] - sn0 * uf0, B[1] - sn0 * uf1, B[2] - sn0 * uf2,
             B[3] - sn1 * uf0, B[4] - sn1 * uf1, B[5] - sn1 * uf2,
             B[6] - sn2 * uf0, B[7] - sn2 * uf1, B[8] - sn2 * uf2)
        C = (C[0] - sf0 * uf0, C[1] - sf0 * uf1, C[2] - sf0 * uf2,
             C[3] - sf1 * uf0, C[4] - sf1 * uf1, C[5] - sf1 * uf2,
             C[6] - sf2 * uf0, C[7] - sf2 * uf1, C[8] - sf2 * uf2)
        # pa = pA + Ia c + U u / D
        c0, c1, c2 = K[i, K_C], K[i, K_C + 1], K[i, K_C + 2]
        c3, c4, c5 = K[i, K_C + 3], K[i, K_C + 4], K[i, K_C + 5]
        pn0 = K[i, K_N] + A[0] * c0 + A[1] * c1 + A[2] * c2 + B[0] * c3 + B[1] * c4 + B[2] * c5 + sn0 * ui
        pn1 = K[i, K_N + 1] + A[3] * c0 + A[4] * c1 + A[5] * c2 + B[3] * c3 + B[4] * c4 + B[5] * c5 + sn1 * ui
        pn2 = K[i, K_N + 2] + A[6] * c0 + A[7] * c1 + A[8] * c2 + B[6] * c3 + B[7] * c4 + B[8] * c5 + sn2 * ui
        pf0 = K[i, K_F] + B[0] * c0 + B[3] * c1 + B[6] * c2 + C[0] * c3 + C[1] * c4 + C[2] * c5 + sf0 * ui
        pf1 = K[i, K_F + 1] + B[1] * c0 + B[4] * c1 + B[7] * c2 + C[3] * c3 + C[4] * c4 + C[5] * c5 + sf1 * ui
        pf2 = K[i, K_F + 2] + B[2] * c0 + B[5] * c1 + B[8] * c2 + C[6] * c3 + C[7] * c4 + C[8] * c5 + sf2 * ui
        # to the parent's frame: rotate the blocks (R X R^T), then move the origin by p:
        # C' = C, B' = B + [p]x C, A' = A - B[p]x - (B[p]x)^T - [p]x C [p]x
        R = _ld9(K, i, K_R)
        p0, p1, p2 = K[i, K_P], K[i, K_P + 1], K[i, K_P + 2]
        A = _rot_sym(R, A)
        B = _rot(R, B)
        C = _rot_sym(R, C)
        Y = _times_skew(B, p0, p1, p2)
        Z = _skew_times(p0, p1, p2, _times_skew(C, p0, p1, p2))
        a00 = A[0] - 2.0 * Y[0] - Z[0]
        a01 = A[1] - Y[1] - Y[3] - Z[1]
        a02 = A[2] - Y[2] - Y[6] - Z[2]
        a11 = A[4] - 2.0 * Y[4] - Z[4]
        a12 = A[5] - Y[5] - Y[7] - Z[5]
        a22 = A[8] - 2.0 * Y[8] - Z[8]
        _add9(K, par, K_IA, (a00, a01, a02, a01, a11, a12, a02, a12, a22))
        PC = _skew_times(p0, p1, p2, C)
        _add9(K, par, K_IB, (B[0] + PC[0], B[1] + PC[1], B[2] + PC[2], B[3] + PC[3], B[4] + PC[4],
                             B[5] + PC[5], B[6] + PC[6], B[7] + PC[7], B[8] + PC[8]))
        _add9(K, par, K_IC, C)
        g0 = R[0] * pf0 + R[1] * pf1 + R[2] * pf2
        g1 = R[3] * pf0 + R[4] * pf1 + R[5] * pf2
        g2 = R[6] * pf0 + R[7] * pf1 + R[8] * pf2
        K[par, K_F] += g0
        K[par, K_F + 1] += g1
        K[par, K_F + 2] += g2
        K[par, K_N] += R[0] * pn0 + R[1] * pn1 + R[2] * pn2 + (p1 * g2 - p2 * g1)
        K[par, K_N + 1] += R[3] * pn0 + R[4] * pn1 + R[5] * pn2 + (p2 * g0 - p0 * g2)
        K[par, K_N + 2] += R[6] * pn0 + R[7] * pn1 + R[8] * pn2 + (p0 * g1 - p1 * g0)
    # pass 3 (root to tips): accelerations, base acceleration -g
    gx, gy, gz = T[n, 0], T[n, 1], T[n, 2]
    for i in range(n):
        par = int(T[i, T_PARENT])
        if par < 0:
            pdw0 = pdw1 = pdw2 = 0.0
            pdv0, pdv1, pdv2 = -gx, -gy, -gz
        else:
            pdw0, pdw1, pdw2 = K[par, K_DW], K[par, K_DW + 1], K[par, K_DW + 2]
            pdv0, pdv1, pdv2 = K[par, K_DV], K[par, K_DV + 1], K[par, K_DV + 2]
        p0, p1, p2 = K[i, K_P], K[i, K_P + 1], K[i, K_P + 2]
        la0 = pdv0 + (pdw1 * p2 - pdw2 * p1)
        la1 = pdv1 + (pdw2 * p0 - pdw0 * p2)
        la2 = pdv2 + (pdw0 * p1 - pdw1 * p0)
        r00, r01, r02 = K[i, K_R], K[i, K_R + 1], K[i, K_R + 2]
        r10, r11, r12 = K[i, K_R + 3], K[i, K_R + 4], K[i, K_R + 5]
        r20, r21, r22 = K[i, K_R + 6], K[i, K_R + 7], K[i, K_R + 8]
        dw0 = r00 * pdw0 + r10 * pdw1 + r20 * pdw2 + K[i, K_C]
        dw1 = r01 * pdw0 + r11 * pdw1 + r21 * pdw2 + K[i, K_C + 1]
        dw2 = r02 * pdw0 + r12 * pdw1 + r22 * pdw2 + K[i, K_C + 2]
        dv0 = r00 * la0 + r10 * la1 + r20 * la2 + K[i, K_C + 3]
        dv1 = r01 * la0 + r11 * la1 + r21 * la2 + K[i, K_C + 4]
        dv2 = r02 * la0 + r12 * la1 + r22 * la2 + K[i, K_C + 5]
        acc = (K[i, K_UU] - (K[i, K_U] * dw0 + K[i, K_U + 1] * dw1 + K[i, K_U + 2] * dw2
                             + K[i, K_U + 3] * dv0 + K[i, K_U + 4] * dv1 + K[i, K_U + 5] * dv2)) / K[i, K_D]
        out[o + i] = acc
        ax, ay, az = T[i, T_AXIS], T[i, T_AXIS + 1], T[i, T_AXIS + 2]
        if T[i, T_TYPE] == 0.0:
            dw0 += ax * acc
            dw1 += ay * acc
            dw2 += az * acc
        else:
            dv0 += ax * acc
            dv1 += ay * acc
            dv2 += az * acc
        K[i, K_DW], K[i, K_DW + 1], K[i, K_DW + 2] = dw0, dw1, dw2
        K[i, K_DV], K[i, K_DV + 1], K[i, K_DV + 2] = dv0, dv1, dv2
    return True


class CompiledDynamics:
    """The compiled kernels for one arm, called from Python (tests, benchmarks).

    Parameters
    ----------
    arm : RigidBodyArm
        Anything with a ``tree()`` returning an :class:`~ditsmc.arms.rigid_body.ArmTree`.
    """

    def __init__(self, arm) -> None:
        self.T = pack_tree(arm.tree())
        self.n_joints = n = self.T.shape[0] - 1
        self._K = workspace(n)
        self._M = np.zeros((n, n))
        self._zero = np.zeros(n)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) + diag(armature), shape (n, n)."""
        M = np.zeros((self.n_joints, self.n_joints))
        crba(self.T, np.asarray(q, dtype=float), self._K, M)
        return M

    def inverse_dynamics(self, q, qd, qdd, *, gravity: bool = True) -> np.ndarray:
        """M qdd + C qd + G (+ armature qdd), shape (n,); ``gravity=False`` leaves G out."""
        tau = np.zeros(self.n_joints)
        rnea(self.T, np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
             np.asarray(qdd, dtype=float), gravity, self._K, tau)
        return tau

    def bias(self, q, qd) -> np.ndarray:
        """C(q, qd) qd + G(q), shape (n,)."""
        return self.inverse_dynamics(q, qd, self._zero)

    def gravity(self, q) -> np.ndarray:
        """G(q), shape (n,)."""
        return self.inverse_dynamics(q, self._zero, self._zero)

    def forward_dynamics(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``[qd, qdd]``, shape (2n,), as :meth:`~ditsmc.arms.RigidBodyArm.forward_dynamics`."""
        n = self.n_joints
        x = np.asarray(x, dtype=float)
        out = np.empty(2 * n)
        out[:n] = x[n:]
        qdd = np.empty(n)
        if not forward_dynamics(self.T, x[:n].copy(), x[n:].copy(), np.asarray(tau, dtype=float),
                                self._K, self._M, self._zero, qdd):
            raise ValueError("the mass matrix is not positive definite at this q")
        out[n:] = qdd
        return out

    def aba(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``[qd, qdd]``, shape (2n,), by the articulated-body algorithm (:func:`aba`)."""
        n = self.n_joints
        x = np.asarray(x, dtype=float)
        out = np.empty(2 * n)
        out[:n] = x[n:]
        qdd = np.empty(n)
        if not aba(self.T, x[:n].copy(), x[n:].copy(), np.asarray(tau, dtype=float), self._K, qdd):
            raise ValueError("an articulated inertia's pivot is not positive at this q")
        out[n:] = qdd
        return out
