"""The arm controllers' kinematics chain in one compiled call (:meth:`ftqp.control.controllers.Controller._kinematics`).

Per control step the controller needs, at the measured q: q in its robot's ``qpos`` and MuJoCo's
kinematics (with the measures when the criterion wants them: ``compute_into``, else ``set_qpos``
and ``mj_kinematics``), ``mj_comPos``, the frame's Jacobian (``mj_jacSite`` / ``mj_jacBody`` into
its 6 × n buffer) and :func:`ftqp.measures.kernels.assemble` (the step QP's data, the task
errors and the criterion). :func:`kinematics` calls the same C functions and kernels in the same
order from compiled code (MuJoCo's entry points by address, :mod:`ftqp.mjc`), so the numbers
are the Python chain's bit for bit, with one call from Python instead of five.

``iv`` (int64, slots ``K_*``): the entry points, the robot's ``mjModel`` / ``mjData``, the
Jacobian rows' addresses, the frame id and whether the measures are wanted; :func:`slots` makes it
(None when an entry point or struct cannot be reached: the controller keeps its Python chain).
"""

from __future__ import annotations

import mujoco
import numba as nb
import numpy as np

from ftqp.measures import kernels
from ftqp.measures.general_kernels import compute_into, set_qpos
from ftqp.mjc import address, call2, call_jac, struct_address

_OPTS = dict(cache=True, fastmath=False, nogil=True)

(K_KIN, K_COMPOS, K_JAC, K_RM, K_RD, K_JACP, K_JACR, K_FRAME, K_WANT) = range(9)
N_SLOTS = 9
#: False: the Python chain (the loop before issue 16: the failure-loop benchmark's "python" mode)
ENABLED = True


def slots(ctrl) -> np.ndarray | None:
    """The ``iv`` of controller `ctrl` (see the module docstring), or None."""
    site = ctrl.task.obj == mujoco.mjtObj.mjOBJ_SITE
    fns = [address(n) for n in ("mj_kinematics", "mj_comPos", "mj_jacSite" if site else "mj_jacBody")]
    structs = [struct_address(ctrl.robot.model), struct_address(ctrl.robot.data)]
    if not (all(fns) and all(structs) and ctrl._jac.flags.c_contiguous and (ctrl._ws.fused or not ctrl.want)):
        return None
    iv = np.zeros(N_SLOTS, dtype=np.int64)
    iv[K_KIN], iv[K_COMPOS], iv[K_JAC] = fns
    iv[K_RM], iv[K_RD] = structs
    iv[K_JACP], iv[K_JACR] = ctrl._jacp.ctypes.data, ctrl._jacr.ctypes.data
    iv[K_FRAME] = int(ctrl._frame_id)
    iv[K_WANT] = 1 if ctrl.want else 0
    return iv


@nb.njit(**_OPTS)
def kinematics(iv, ws_ptr, ws_dims, q, block, ctrl_q, step):
    """The chain at q (see the module docstring); 0, or −1 (nothing assembled) if q is not finite."""
    if iv[K_WANT]:
        if compute_into(ws_ptr, ws_dims, q, block) != 0:
            return -1
    else:
        if set_qpos(ws_ptr, ws_dims, q) != 0:
            return -1
        call2(iv[K_KIN], iv[K_RM], iv[K_RD])
    for j in range(ctrl_q.shape[0]):
        ctrl_q[j] = q[j]
    call2(iv[K_COMPOS], iv[K_RM], iv[K_RD])
    call_jac(iv[K_JAC], iv[K_RM], iv[K_RD], iv[K_JACP], iv[K_JACR], iv[K_FRAME])
    kernels.assemble(step)
    return 0


__all__ = ["kinematics", "slots"]
