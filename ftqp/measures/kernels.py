"""Compiled kernels (numba) of the control step, the criterion and the servo plant.

* :func:`criterion`: f = kᵀWk (2) and ∇f = 2[Dk]ᵀWk (3);
* :func:`assemble`: the step QP of a frame task with the measure terms, from MuJoCo's kinematics
  and the Jointwise block (written by the general kernel, :mod:`ftqp.measures.general_kernels`);
* :func:`accept`, :func:`box_scale`, :func:`box_alpha` (rate caps of the closed-form steps),
  :func:`servo_into`.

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

from ftqp.measures.tables import Buffer, Output, TableSpec, Value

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

COST_NONE, COST_GRADIENT, COST_GAUSS_NEWTON = 0, 1, 2
F8, I8 = np.float64, np.int64


def _n(d):
    return (d["n"],)


#: The record :func:`assemble` reads (one field per buffer and number; the controller builds it,
#: :class:`ftqp.control.controllers.Controller`). Sizes: n joints, m tracked axes, T measure terms.
STEP_TABLE = TableSpec(
    "step",
    (
        Value("n", I8, "joints (columns of A, size of q̇)"),
        Value("m", I8, "tracked task axes (rows of A)"),
        Value("T", I8, "measure terms (0: no fault term)"),
        # inputs: kinematics at q, the measures, the task reference
        Buffer("site_pos", F8, lambda d: (3,), "frame position x (MuJoCo's site_xpos / xpos row)"),
        Buffer("site_mat", F8, lambda d: (9,), "frame rotation R, row-major"),
        Buffer("jac", F8, lambda d: (6, d["n"]), "frame Jacobian: 3 position rows, 3 rotation rows"),
        Buffer("q", F8, _n, "joint positions"),
        Buffer("lower", F8, _n, "joint position limits (-inf: none)"),
        Buffer("upper", F8, _n),
        Buffer("caps", F8, _n, "per-joint rate caps, rad/s (m/s); inf where a joint is not capped"),
        Buffer("block", F8, lambda d: (4 * d["n"] + 4 * d["n"] ** 2,), "the measures block (GeneralJointwise)"),
        Buffer("ref", F8, lambda d: (18,), "reference: x_d 3, ẋ_d 3, R_d 9 (row-major), ω_d 3"),
        Buffer("axes", I8, lambda d: (d["m"],), "tracked axes of the 6-vector error (0-2 position, 3-5 rotation)"),
        Buffer("W", F8, lambda d: (d["T"], d["n"], d["n"]), "weight matrix of each term (2)"),
        Buffer("kinds", I8, lambda d: (d["T"],), "each term's measure: its slot in the block"),
        Buffer("scales", F8, lambda d: (d["T"],), "each term's scale"),
        # parameters
        Value("feedback_gain", F8, "K of ẋ_d + K e"),
        Value("gain", F8, "signed cost gain: +k minimises f, -k maximises"),
        Value("dt", F8, "control period, s"),
        Value("damping", F8, "λ of the Gauss-Newton H"),
        Value("cost", I8, "COST_NONE, COST_GRADIENT or COST_GAUSS_NEWTON"),
        Value("has_rot", I8, "1 if the task tracks orientation"),
        # outputs: the step QP (ftqp.control.qp.StepQP), ∇f and the scalar results
        Buffer("H", F8, lambda d: (d["n"], d["n"])),
        Buffer("c", F8, _n),
        Buffer("A", F8, lambda d: (d["m"], d["n"])),
        Buffer("b", F8, lambda d: (d["m"],)),
        Buffer("lb", F8, _n),
        Buffer("ub", F8, _n),
        Buffer("grad", F8, _n, "∇f (3)"),
        Buffer(
            "tmp", F8, lambda d: (4 * d["n"] + 18,), "scratch: [gt n | wk n | GN n | · n | e 6 | rotvec 3 | R_d Rᵀ 9]"
        ),
        Output("task_error", F8, "‖e‖ on the tracked axes (m and rad mixed)"),
        Output("f", F8, "the measure f at q (2)"),
        Output("position_error", F8, "‖e‖ of the tracked position axes, m"),
        Output("rotation_error", F8, "‖e‖ of the tracked rotation axes, rad"),
    ),
)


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
def assemble(table):
    """The step QP from the current kinematics and measures (math.md §5), written in place:

    A = J (tracked rows), b = ẋ_d + K (x_d − x), lb/ub = per-joint rate caps ∩ joint limits,
    f = Σ scale kᵀWk (2), ∇f (3), and H, c of the chosen cost form. `table`: a
    :data:`STEP_TABLE` record (its fields are documented there).
    """
    rec = table[0]
    n = rec.n
    m = rec.m
    T = rec.T
    pos = _f1(rec.site_pos, 3)
    mat = _f1(rec.site_mat, 9)
    jac = _f2(rec.jac, 6, n)
    q = _f1(rec.q, n)
    lower = _f1(rec.lower, n)
    upper = _f1(rec.upper, n)
    H = _f2(rec.H, n, n)
    c = _f1(rec.c, n)
    A = _f2(rec.A, m, n)
    b = _f1(rec.b, m)
    lb = _f1(rec.lb, n)
    ub = _f1(rec.ub, n)
    W = nb.carray(_voidptr(rec.W), (T, n, n), dtype=np.float64)
    block = _f1(rec.block, 4 * n + 4 * n * n)
    ref = _f1(rec.ref, 18)  # pos 3, vel 3, rot 9, omega 3
    axes = _i1(rec.axes, m)
    kinds = _i1(rec.kinds, T)
    scales = _f1(rec.scales, T)
    grad = _f1(rec.grad, n)
    tmp = _f1(rec.tmp, 4 * n + 18)  # [gt n | wk n | GN n | · n | e 6 | rotvec 3 | R_d Rᵀ 9]
    caps = _f1(rec.caps, n)
    K = rec.feedback_gain
    dt = rec.dt
    # task error e (6) and commanded velocity on the tracked axes
    e6 = tmp[4 * n : 4 * n + 6]
    e6[0] = ref[0] - pos[0]
    e6[1] = ref[1] - pos[1]
    e6[2] = ref[2] - pos[2]
    if rec.has_rot != 0:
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
    rec.task_error = math.sqrt(pos2 + rot2)
    rec.position_error = math.sqrt(pos2)
    rec.rotation_error = math.sqrt(rot2)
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
    rec.f = f
    cost = rec.cost
    gain = rec.gain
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
            H[j, j] += rec.damping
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


@nb.njit(**_OPTS)
def box_scale(x, caps):
    """Largest s ∈ [0, 1] with |s·x_i| ≤ cap_i for every i."""
    s = 1.0
    for i in range(x.shape[0]):
        xi = abs(x[i])
        if xi > caps[i]:
            s = min(s, caps[i] / xi)
    return s


@nb.njit(**_OPTS)
def box_alpha(p, d, caps):
    """Largest α ∈ [0, 1] with |p_i + α d_i| ≤ cap_i for every i, given |p_i| ≤ cap_i."""
    alpha = 1.0
    for i in range(p.shape[0]):
        pi = p[i]
        di = d[i]
        ci = caps[i]
        if di > 0.0 and pi + di > ci:
            alpha = min(alpha, (ci - pi) / di)
        elif di < 0.0 and pi + di < -ci:
            alpha = min(alpha, (-ci - pi) / di)
    return max(alpha, 0.0)


#: The record :func:`servo_into` reads: MjData buffers and the plant's own (ftqp.sim.plants.MujocoPlant)
SERVO_TABLE = TableSpec(
    "servo",
    (
        Value("n", I8, "joints (nq = nv)"),
        Buffer("qfrc", F8, _n, "out: MjData.qfrc_applied"),
        Buffer("qpos", F8, _n, "MjData.qpos"),
        Buffer("bias", F8, _n, "MjData.qfrc_bias"),
        Buffer("ref", F8, _n, "the servo reference r (moves on by hqd each step)"),
        Buffer("hqd", F8, _n, "h·q̇_ref"),
        Buffer("kp", F8, _n, "K_p where servoed, 0 elsewhere"),
        Buffer("kdqd", F8, _n, "K_d·q̇_ref where servoed, 0 elsewhere"),
        Buffer("on", F8, _n, "1 for servoed joints, 0 for failed or locked ones"),
    ),
)


@nb.njit(**_OPTS)
def servo_into(table):
    """The servo torque of one physics step, into ``qfrc_applied`` (see :mod:`ftqp.sim.plants`):
    τ = on·qfrc_bias + K_p,on (r − q) + K_d,on q̇_ref (the −K_d q̇ part is MuJoCo's implicit joint
    damping); then the reference moves on, r ← r + h·q̇_ref. ``on`` is 1 for servoed joints, 0 for
    failed or locked ones (whose K_p,on and K_d,on q̇_ref are 0 too). `table`: a
    :data:`SERVO_TABLE` record."""
    rec = table[0]
    n = rec.n
    f = _f1(rec.qfrc, n)
    q = _f1(rec.qpos, n)
    bias = _f1(rec.bias, n)
    r = _f1(rec.ref, n)
    hqd = _f1(rec.hqd, n)
    kp = _f1(rec.kp, n)
    kdqd = _f1(rec.kdqd, n)
    on = _f1(rec.on, n)
    for i in range(n):
        f[i] = on[i] * bias[i] + kp[i] * (r[i] - q[i]) + kdqd[i]
        r[i] += hqd[i]
