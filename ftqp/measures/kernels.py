"""Compiled kernels (numba) of the control step, the criterion and the servo plant.

* :func:`criterion`: f = kᵀWk (2) and ∇f = 2[Dk]ᵀWk (3);
* :func:`assemble`: the step QP of a frame task with the measure terms, from MuJoCo's kinematics
  and the Jointwise block (written by the general kernel, :mod:`ftqp.measures.general_kernels`);
* :func:`accept`, :func:`servo_into`.

Outputs go into caller-owned buffers, so a call allocates nothing. (The fixed-base arm kernel of
the measures that lived here is retired: :mod:`ftqp.measures.general` computes the same numbers,
to 1e-12, on any tree, ``tests/test_floating_robot.py``.)
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# cache=True: compiled code goes to NUMBA_CACHE_DIR, which ftqp/_numba_cache.py points at a per-user folder
_OPTS = dict(cache=True, fastmath=False, nogil=True)


@nb.njit(**_OPTS)
def criterion(k, dk, W, grad, tmp):
    """f = kᵀWk (2) and ∇f = 2[Dk]ᵀWk (3); returns f, writes ∇f into `grad`."""
    n = k.shape[0]
    f = 0.0
    for r in range(n):
        acc = 0.0
        for c in range(n):
            acc += W[r, c] * k[c]
        tmp[r] = acc
        f += k[r] * acc
    for c in range(n):
        acc = 0.0
        for r in range(n):
            acc += dk[r, c] * tmp[r]
        grad[c] = 2.0 * acc
    return f


@intrinsic
def _voidptr(typingctx, addr):
    """An integer address as a ``void*`` (to view caller-owned buffers without passing them)."""
    sig = types.voidptr(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@nb.njit(**_OPTS)
def _f1(addr, n):
    return nb.carray(_voidptr(addr), (n,), dtype=np.float64)


@nb.njit(**_OPTS)
def _f2(addr, n, m):
    return nb.carray(_voidptr(addr), (n, m), dtype=np.float64)


@nb.njit(**_OPTS)
def _i1(addr, n):
    return nb.carray(_voidptr(addr), (n,), dtype=np.int64)


@nb.njit(**_OPTS)
def _i2(addr, n, m):
    return nb.carray(_voidptr(addr), (n, m), dtype=np.int64)


# ---- the control step (ftqp.control.controllers) ---------------------------------------------------------

S_SITEPOS, S_SITEMAT, S_JAC, S_Q, S_LOWER, S_UPPER, S_H, S_C, S_A, S_B, S_LB, S_UB = range(12)
S_W, S_BLOCK, S_REF, S_AXES, S_KINDS, S_SCALES, S_PARAMS, S_OUT, S_GRAD, S_TMP = range(12, 22)
S_CAPS = 22  #: per-joint rate caps (n), rad/s (m/s); inf where a joint is not capped
N_SPTR = 23
# S_PARAMS entries (PR_CAP is unused: the caps are per joint, in S_CAPS)
PR_K, PR_GAIN, PR_DT, PR_CAP, PR_DAMPING, PR_COST, PR_HASROT = range(7)
COST_NONE, COST_GRADIENT, COST_GAUSS_NEWTON = 0, 1, 2
# S_OUT entries: ‖e‖ on the tracked axes, f, and ‖e‖ of the tracked position (m) and rotation
# (rad) axes apart (the run's tolerance compares each with its own unit)
OUT_TASK_ERROR, OUT_F, OUT_POS_ERROR, OUT_ROT_ERROR = range(4)
N_OUT = 4


@nb.njit(**_OPTS)
def rotation_vector(E, out):
    """Rotation vector (axis × angle, angle in [0, π]) of a rotation matrix E (row-major 9)."""
    # matrix -> unit quaternion (Shepperd), then angle = 2 atan2(|v|, w)
    tr = E[0] + E[4] + E[8]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w = 0.25 * s
        x = (E[7] - E[5]) / s
        y = (E[2] - E[6]) / s
        z = (E[3] - E[1]) / s
    elif E[0] > E[4] and E[0] > E[8]:
        s = 2.0 * math.sqrt(1.0 + E[0] - E[4] - E[8])
        w = (E[7] - E[5]) / s
        x = 0.25 * s
        y = (E[1] + E[3]) / s
        z = (E[2] + E[6]) / s
    elif E[4] > E[8]:
        s = 2.0 * math.sqrt(1.0 + E[4] - E[0] - E[8])
        w = (E[2] - E[6]) / s
        x = (E[1] + E[3]) / s
        y = 0.25 * s
        z = (E[5] + E[7]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + E[8] - E[0] - E[4])
        w = (E[3] - E[1]) / s
        x = (E[2] + E[6]) / s
        y = (E[5] + E[7]) / s
        z = 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    vn = math.sqrt(x * x + y * y + z * z)
    if vn < 1e-300:
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 0.0
        return
    angle = 2.0 * math.atan2(vn, w)
    f = angle / vn
    out[0] = f * x
    out[1] = f * y
    out[2] = f * z


@nb.njit(**_OPTS)
def assemble(ptr, dims):
    """The step QP from the current kinematics and measures (math.md §5), written in place:

    A = J (tracked rows), b = ẋ_d + K (x_d − x), lb/ub = per-joint rate caps ∩ joint limits,
    f = Σ scale kᵀWk (2), ∇f (3), and H, c of the chosen cost form.
    """
    n = dims[0]
    m = dims[1]
    T = dims[2]
    pos = _f1(ptr[S_SITEPOS], 3)
    mat = _f1(ptr[S_SITEMAT], 9)
    jac = _f2(ptr[S_JAC], 6, n)
    q = _f1(ptr[S_Q], n)
    lower = _f1(ptr[S_LOWER], n)
    upper = _f1(ptr[S_UPPER], n)
    H = _f2(ptr[S_H], n, n)
    c = _f1(ptr[S_C], n)
    A = _f2(ptr[S_A], m, n)
    b = _f1(ptr[S_B], m)
    lb = _f1(ptr[S_LB], n)
    ub = _f1(ptr[S_UB], n)
    W = nb.carray(_voidptr(ptr[S_W]), (T, n, n), dtype=np.float64)
    block = _f1(ptr[S_BLOCK], 4 * n + 4 * n * n)
    ref = _f1(ptr[S_REF], 18)  # pos 3, vel 3, rot 9, omega 3
    axes = _i1(ptr[S_AXES], m)
    kinds = _i1(ptr[S_KINDS], T)
    scales = _f1(ptr[S_SCALES], T)
    prm = _f1(ptr[S_PARAMS], 8)
    out = _f1(ptr[S_OUT], N_OUT)
    grad = _f1(ptr[S_GRAD], n)
    tmp = _f1(ptr[S_TMP], 4 * n + 18)  # [gt n | wk n | GN n | · n | e 6 | rotvec 3 | R_d Rᵀ 9]
    caps = _f1(ptr[S_CAPS], n)
    K = prm[PR_K]
    dt = prm[PR_DT]
    # task error e (6) and commanded velocity on the tracked axes
    e6 = tmp[4 * n : 4 * n + 6]
    e6[0] = ref[0] - pos[0]
    e6[1] = ref[1] - pos[1]
    e6[2] = ref[2] - pos[2]
    if prm[PR_HASROT] != 0.0:
        E = tmp[4 * n + 9 : 4 * n + 18]  # R_d Rᵀ (its own slot: gt/wk/e must not overlap it)
        for r in range(3):
            for cc in range(3):
                E[3 * r + cc] = (
                    ref[6 + 3 * r] * mat[3 * cc]
                    + ref[6 + 3 * r + 1] * mat[3 * cc + 1]
                    + ref[6 + 3 * r + 2] * mat[3 * cc + 2]
                )
        rotation_vector(E, tmp[4 * n + 6 : 4 * n + 9])
        for k in range(3):
            e6[3 + k] = tmp[4 * n + 6 + k]
    else:
        e6[3] = 0.0
        e6[4] = 0.0
        e6[5] = 0.0
    pos2 = 0.0
    rot2 = 0.0
    for r in range(m):
        ax = axes[r]
        er = e6[ax]
        if ax < 3:
            pos2 += er * er
        else:
            rot2 += er * er
        ff = ref[3 + ax] if ax < 3 else ref[15 + ax - 3]
        b[r] = ff + K * er
        for j in range(n):
            A[r, j] = jac[ax, j]
    out[OUT_TASK_ERROR] = math.sqrt(pos2 + rot2)
    out[OUT_POS_ERROR] = math.sqrt(pos2)
    out[OUT_ROT_ERROR] = math.sqrt(rot2)
    # bounds: lb = max(-cap_j, (q_min - q)/dt), ub = min(cap_j, (q_max - q)/dt), never excluding 0
    for j in range(n):
        lo = (lower[j] - q[j]) / dt
        hi = (upper[j] - q[j]) / dt
        if lo > 0.0:
            lo = 0.0
        if hi < 0.0:
            hi = 0.0
        cap = caps[j]  # > 0; inf: not capped
        if lo < -cap:
            lo = -cap
        if hi > cap:
            hi = cap
        lb[j] = lo
        ub[j] = hi
    # measure f and gradient (2, 3)
    f = 0.0
    for j in range(n):
        grad[j] = 0.0
    gt = tmp[:n]
    wk = tmp[n : 2 * n]
    nn = n * n
    for t in range(T):
        kind = kinds[t]  # 0 torque, 2 acceleration, 3 swing: slot in the block
        k = block[kind * n : (kind + 1) * n]
        dk = block[4 * n + kind * nn : 4 * n + (kind + 1) * nn]
        ft = criterion(k, dk.reshape((n, n)), W[t], gt, wk)
        f += scales[t] * ft
        for j in range(n):
            grad[j] += scales[t] * gt[j]
    out[OUT_F] = f
    cost = prm[PR_COST]
    gain = prm[PR_GAIN]
    for r in range(n):
        for cc in range(n):
            H[r, cc] = 0.0
    if cost == COST_GRADIENT:
        for j in range(n):
            H[j, j] = 1.0
            c[j] = gain * grad[j]
    elif cost == COST_GAUSS_NEWTON:
        # H = k dt² Σ scale DkᵀWDk + λ1, c = k dt Σ scale DkᵀWk = ½ k dt ∇f
        for t in range(T):
            kind = kinds[t]
            dk = block[4 * n + kind * nn : 4 * n + (kind + 1) * nn].reshape((n, n))
            w = W[t]
            sc = scales[t] * gain * dt * dt
            for a in range(n):
                for r in range(n):
                    # (W Dk)[r, a]
                    acc = 0.0
                    for s in range(n):
                        acc += w[r, s] * dk[s, a]
                    tmp[2 * n + r] = acc
                for bb in range(a, n):
                    acc = 0.0
                    for r in range(n):
                        acc += dk[r, bb] * tmp[2 * n + r]
                    H[a, bb] += sc * acc
                    if bb != a:
                        H[bb, a] += sc * acc
        for j in range(n):
            H[j, j] += prm[PR_DAMPING]
            c[j] = 0.5 * gain * dt * grad[j]
    else:
        for j in range(n):
            H[j, j] = 1.0
            c[j] = 0.0


@nb.njit(**_OPTS)
def accept(A, b, lb, ub, x, tol_eq, tol_box):
    """True if x meets A x = b and the box to tolerance; then x is projected onto the box."""
    m, n = A.shape
    bmax = 0.0
    for r in range(m):
        if abs(b[r]) > bmax:
            bmax = abs(b[r])
    for r in range(m):
        acc = -b[r]
        for j in range(n):
            acc += A[r, j] * x[j]
        if abs(acc) > tol_eq * (1.0 + bmax):
            return False
    for j in range(n):
        if x[j] < lb[j] - tol_box or x[j] > ub[j] + tol_box:
            return False
    for j in range(n):
        if x[j] < lb[j]:
            x[j] = lb[j]
        elif x[j] > ub[j]:
            x[j] = ub[j]
    return True


# Slots of the address table built by ftqp.sim.plants.MujocoPlant (MjData buffers and the plant's own)
V_QFRC, V_QPOS, V_BIAS, V_REF, V_HQD, V_KP, V_KDQD, V_ON = range(8)
N_SERVO = 8


@nb.njit(**_OPTS)
def servo_into(ptr, n):
    """The servo torque of one physics step, into ``qfrc_applied`` (see :mod:`ftqp.sim.plants`):
    τ = on·qfrc_bias + K_p,on (r − q) + K_d,on q̇_ref (the −K_d q̇ part is MuJoCo's implicit joint
    damping); then the reference moves on, r ← r + h·q̇_ref. ``on`` is 1 for servoed joints, 0 for
    failed or locked ones (whose K_p,on and K_d,on q̇_ref are 0 too)."""
    f = _f1(ptr[V_QFRC], n)
    q = _f1(ptr[V_QPOS], n)
    bias = _f1(ptr[V_BIAS], n)
    r = _f1(ptr[V_REF], n)
    hqd = _f1(ptr[V_HQD], n)
    kp = _f1(ptr[V_KP], n)
    kdqd = _f1(ptr[V_KDQD], n)
    on = _f1(ptr[V_ON], n)
    for i in range(n):
        f[i] = on[i] * bias[i] + kp[i] * (r[i] - q[i]) + kdqd[i]
        r[i] += hqd[i]
