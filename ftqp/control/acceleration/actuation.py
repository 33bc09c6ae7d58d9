"""Which dofs a model actuates, their torque limits, and τ → the model's controls (issue 14 §§1–2).

* **Plain motors** (every actuator: joint transmission, fixed gain, no bias, no dynamics —
  MJCF ``<motor>``): the dof of each is actuated with the joint torque τ = gear · ctrl, limits
  ``ctrlrange`` · gear (when ``ctrllimited``) ∩ ``forcerange`` (when ``forcelimited``) ∩ the joint's
  ``actuatorfrcrange`` (when ``actfrclimited``); dofs without a motor are passive.
* **No actuators** (a URDF import): every hinge/slide dof is actuated through ``qfrc_applied``,
  limits the joint's ``actuatorfrcrange`` (MuJoCo's URDF import writes ``<limit effort>`` there),
  else unlimited (:attr:`Actuation.torque_limited` False: the pipeline's warning).
* **Other actuators** (position/velocity servos, tendons): every hinge/slide dof actuated through
  ``qfrc_applied`` with the model's actuation switched off in the plant; limits ``forcerange`` of
  a joint actuator on the dof (× gear) and ``actuatorfrcrange``, else unlimited.

Free and ball dofs are never actuated (the floating base's rows are the dynamics equalities).
"""

from __future__ import annotations

import mujoco
import numpy as np

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def _is_motor(m: mujoco.MjModel, a: int) -> bool:
    return (
        int(m.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
        and int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
        and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
        and int(m.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
        and float(m.actuator_gainprm[a, 0]) == 1.0
        and float(m.actuator_gear[a, 0]) != 0.0
    )


class Actuation:
    """Per dof: actuated, torque limits, the motor driving it (see the module text)."""

    def __init__(self, m: mujoco.MjModel):
        nv = int(m.nv)
        self.nv = nv
        self.lower = np.full(nv, -np.inf)
        self.upper = np.full(nv, np.inf)
        self.actuated = np.zeros(nv, dtype=bool)
        self.motor = np.full(nv, -1, dtype=np.int64)
        self.gear = np.ones(nv)
        hinge_dofs = [int(m.jnt_dofadr[j]) for j in range(m.njnt) if int(m.jnt_type[j]) in (_HINGE, _SLIDE)]
        dof_jnt = np.array(m.dof_jntid, dtype=np.int64)
        motors = m.nu > 0 and all(_is_motor(m, a) for a in range(m.nu))
        self.mode = "motors" if motors else ("applied" if m.nu == 0 else "applied_actuation_off")
        if motors:
            for a in range(m.nu):
                j = int(m.actuator_trnid[a, 0])
                dof = int(m.jnt_dofadr[j])
                if self.motor[dof] >= 0 or int(m.jnt_type[j]) not in (_HINGE, _SLIDE):
                    self.mode = "applied_actuation_off"  # two motors on one dof, or a ball: use qfrc_applied
                    break
                g = float(m.actuator_gear[a, 0])
                self.motor[dof], self.gear[dof], self.actuated[dof] = a, g, True
                lo, hi = -np.inf, np.inf
                if m.actuator_ctrllimited[a]:
                    lo, hi = sorted(g * np.asarray(m.actuator_ctrlrange[a], dtype=float))
                if m.actuator_forcelimited[a]:
                    flo, fhi = sorted(g * np.asarray(m.actuator_forcerange[a], dtype=float))  # force on the joint
                    lo, hi = max(lo, flo), min(hi, fhi)
                self.lower[dof], self.upper[dof] = lo, hi
        if self.mode != "motors":
            self.motor[:] = -1
            self.gear[:] = 1.0
            self.actuated[:] = False
            self.lower[:], self.upper[:] = -np.inf, np.inf
            for dof in hinge_dofs:
                self.actuated[dof] = True
            for a in range(m.nu):
                if int(m.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT) and m.actuator_forcelimited[a]:
                    dof = int(m.jnt_dofadr[int(m.actuator_trnid[a, 0])])
                    g = abs(float(m.actuator_gear[a, 0])) or 1.0
                    lo, hi = g * np.asarray(m.actuator_forcerange[a], dtype=float)
                    self.lower[dof], self.upper[dof] = max(self.lower[dof], lo), min(self.upper[dof], hi)
        for dof in hinge_dofs:
            j = int(dof_jnt[dof])
            if m.jnt_actfrclimited[j]:
                lo, hi = np.asarray(m.jnt_actfrcrange[j], dtype=float)
                self.lower[dof], self.upper[dof] = max(self.lower[dof], lo), min(self.upper[dof], hi)
        act = self.actuated
        #: every actuated dof has finite torque limits
        self.torque_limited = bool(np.all(np.isfinite(self.lower[act])) and np.all(np.isfinite(self.upper[act])))

    def to_ctrl(self, tau: np.ndarray, ctrl: np.ndarray) -> None:
        """ctrl of the plain motors for joint torques τ (nv): ctrl_a = τ_dof / gear."""
        has = self.motor >= 0
        ctrl[self.motor[has]] = tau[has] / self.gear[has]


__all__ = ["Actuation"]
