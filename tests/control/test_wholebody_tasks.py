"""Whole-body tasks: every task's Jacobian against central differences along mj_integratePos, on
the dual arm (14 hinges) and the floating humanoid (nq = 35, nv = 34)."""

import mujoco
import numpy as np
import pytest

from ftqp.control.state import WholeBodyModel
from ftqp.control.tasks import TASK_TYPES, make_task
from tests.conftest import ROOT

ROBOTS = ROOT / "configs" / "robots"


def _model(name):
    return WholeBodyModel(mujoco.MjModel.from_xml_path(str(ROBOTS / f"{name}.xml")))


def _q(wb, key, seed=0):
    rng = np.random.default_rng(seed)
    q = wb.keyframe(key)
    v = rng.normal(scale=0.2, size=wb.nv)
    q = wb.integrate(q, v, 1.0)
    q[wb.joint_qpos] = np.clip(q[wb.joint_qpos], wb.lower + 0.05, wb.upper - 0.05)
    return q


CASES = {
    "dual_arm": (
        "ready",
        [
            ("frame", dict(frame="right_hand", track="pose")),
            ("frame", dict(frame="left_hand", track=["x", "rz"])),
            ("relative_frame", dict(frame="left_hand", relative_to="right_hand", track="pose")),
            ("com", dict(axes=["x", "y", "z"])),
            ("posture", {}),
            ("joint", dict(joints=["left_elbow_joint", "right_wrist_roll_joint"])),
            ("contact", dict(frame="left_hand")),
        ],
    ),
    "humanoid": (
        "stand",
        [
            ("frame", dict(frame="right_hand", track="pose")),
            ("frame", dict(frame="pelvis", track="pose")),
            ("relative_frame", dict(frame="right_hand", relative_to="left_foot", track="pose")),
            ("com", dict(axes=["x", "y", "z"])),
            ("posture", {}),
            ("joint", dict(joints=["right_knee_joint", "waist_yaw_joint"])),
            ("contact", dict(frame="left_foot")),
            ("contact", dict(frame="right_foot", track="position")),
        ],
    ),
}


def test_registry_has_every_type():
    assert set(TASK_TYPES) == {"frame", "relative_frame", "com", "posture", "joint", "contact"}


@pytest.mark.parametrize("robot", sorted(CASES))
def test_task_jacobians_match_finite_differences(robot):
    """With the target at the current state (e = 0) and K = 1, v(q) = e(q) and de/dε along
    integrate(q, ε e_k) is −J e_k, for rotation parts too (the log map has unit derivative at I)."""
    key, specs = CASES[robot]
    wb = _model(robot)
    q = _q(wb, key)
    checked = 0
    for typ, fields in specs:
        extra = {} if typ == "contact" else {"hard": True}
        task = make_task(typ, name=typ, gain=1.0, **extra, **fields)
        task.bind(wb, 1.0, 0.01)
        wb.kinematics(q)
        task.reset(q)
        task.update(q, 0.0)
        J = task.J.copy()
        assert J.shape == (task.rows, wb.nv)
        assert np.max(np.abs(task.v)) < 1e-12  # on target
        eps = 1e-6
        Jfd = np.zeros_like(J)
        for k in range(wb.nv):
            vals = []
            for s in (1, -1):
                dq = np.zeros(wb.nv)
                dq[k] = s * eps
                qk = wb.integrate(q, dq, 1.0)
                wb.kinematics(qk)
                task.update(qk, 0.0)
                vals.append(task.v.copy())
            Jfd[:, k] = -(vals[0] - vals[1]) / (2 * eps)
        err = np.max(np.abs(J - Jfd))
        assert err < 1e-6 * max(1.0, np.max(np.abs(J))), (robot, typ, fields, err)
        checked += 1
    assert checked == len(specs)


def test_floating_base_columns_are_nonzero_and_u_coordinates_rotate_them():
    """On the humanoid the hand's Jacobian has base columns; in u (base-frame linear velocity)
    the linear columns are J_lin R."""
    wb = _model("humanoid")
    q = _q(wb, "stand", seed=3)
    task = make_task("frame", name="h", frame="right_hand", hard=True)
    task.bind(wb, 1.0, 0.01)
    wb.kinematics(q)
    task.reset(q)
    task.update(q, 0.0)
    J = task.J.copy()
    a = wb.free_dof
    assert np.allclose(J[:, a : a + 3], np.eye(3))  # a point moves with the base's world translation
    Ju = J.copy()
    wb.to_u_jacobian(Ju)
    R = wb.base_rotation()
    assert np.allclose(Ju[:, a : a + 3], R)
    u = np.random.default_rng(1).normal(size=wb.nv)
    assert np.allclose(Ju @ u, J @ wb.to_qvel(u))


def test_names_cover_positions_and_velocities():
    wb = _model("humanoid")
    assert len(wb.qpos_names) == wb.nq == 35 and len(wb.dof_names) == wb.nv == 34
    assert wb.qpos_names[:7] == [f"floating_base_{s}" for s in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    assert wb.dof_names[:6] == [f"floating_base_{s}" for s in ("vx", "vy", "vz", "wx", "wy", "wz")]
    assert np.all(np.isinf(wb.dof_lower[:6])) and np.all(np.isinf(wb.dof_upper[:6]))
    q = _q(wb, "stand")
    v = np.random.default_rng(2).normal(scale=0.3, size=wb.nv)  # base rotation < π: no wrap
    assert np.allclose(wb.difference(q, wb.integrate(q, v, 1.0)), v, atol=1e-9)
