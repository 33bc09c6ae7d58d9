"""TSID 1.10's step on the peers' problem, run by ``ftqp bench wbc --tsid-python PY`` in TSID's own
venv (it imports pinocchio and tsid, not ftqp): Talos (example-robot-data talos_reduced.urdf) or G1
(``ROBOT=g1``), two 6D contacts with friction pyramids, a CoM task, a posture task, a right-hand
SE3 task, actuation bounds; ``N`` closed-loop steps, the medians of ``computeProblemData``, the
solve and both printed. Mirrors stack-of-tasks/tsid exercizes/tsid_biped.py + talos_conf.py (no
viewer); the script that measured the reference page's TSID step times
(``shared/reference/wbc/tsid_talos_bench.py``), shipped so that the bench needs only TSID's python.
"""

import os
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import tsid

if not hasattr(tsid, "RobotWrapper"):  # tsid 1.7.1 wheel ships __init__.py at tsid/tsid/ (packaging bug)
    import tsid.tsid_pywrap as tsid
import importlib.metadata as _im

TSID_VERSION = _im.version("tsid")

ROOT = Path(pin.__file__).parents[4] / "share" / "example-robot-data" / "robots"
ROBOT = os.environ.get("ROBOT", "talos")
path = str(ROOT / "..")  # so that package://example-robot-data/... resolves
USE_HAND = "--nohand" not in sys.argv
N = int(os.environ.get("N", 1000))
dt = 0.002
mu, fMin, fMax = 0.3, 5.0, 1000.0
normal = np.array([0.0, 0.0, 1.0])
if ROBOT == "talos":
    urdf = str(ROOT / "talos_data/robots/talos_reduced.urdf")
    srdf = str(ROOT / "talos_data/srdf/talos.srdf")
    lxp = lxn = 0.10
    lyp = lyn = 0.065
    lz = 0.0
    rf, lf = "leg_right_sole_fix_joint", "leg_left_sole_fix_joint"
    P = np.ones((3, 4)) * (-lz)
    P[0, :] = [-lxn, -lxn, lxp, lxp]
    P[1, :] = [-lyn, lyp, -lyn, lyp]
    hand_frame = "gripper_right_joint"
    TAU_SCALE = 1.45
else:  # Unitree G1 29-dof (example-robot-data g1_description), contact points = the 4 foot collision spheres
    urdf = str(ROOT / "g1_description/urdf/g1_29dof_rev_1_0.urdf")
    srdf = None
    lz = 0.035
    rf, lf = "right_ankle_roll_link", "left_ankle_roll_link"
    P = np.array([[-0.05, -0.05, 0.12, 0.12], [0.025, -0.025, 0.03, -0.03], [-lz] * 4])
    hand_frame = "right_wrist_yaw_link"
    TAU_SCALE = 1.0
robot = tsid.RobotWrapper(urdf, [path], pin.JointModelFreeFlyer(), False)
model = robot.model()
if srdf:
    pin.loadReferenceConfigurations(model, srdf, False)
    q = model.referenceConfigurations["half_sitting"].copy()
else:
    q = pin.neutral(model)
    for side in ("left", "right"):
        for j, val in (("hip_pitch", -0.312), ("knee", 0.669), ("ankle_pitch", -0.363), ("elbow", 0.6)):
            q[model.joints[model.getJointId(f"{side}_{j}_joint")].idx_q] = val
    q[model.joints[model.getJointId("left_shoulder_roll_joint")].idx_q] = 0.2
    q[model.joints[model.getJointId("right_shoulder_roll_joint")].idx_q] = -0.2
v = np.zeros(robot.nv)
form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
form.computeProblemData(0.0, q, v)
data = form.data()

contacts = []
RF = model.getFrameId(rf)
H = robot.framePosition(data, RF)
q[2] -= H.translation[2] - lz
form.computeProblemData(0.0, q, v)
data = form.data()
for name, fr in (("contact_rfoot", rf), ("contact_lfoot", lf)):
    c = tsid.Contact6d(name, robot, fr, P, normal, mu, fMin, fMax)
    c.setKp(10.0 * np.ones(6))
    c.setKd(2 * np.sqrt(10.0) * np.ones(6))
    c.setReference(robot.framePosition(data, model.getFrameId(fr)))
    form.addRigidContact(c, 1e-5)  # hard contact constraint, force regularisation 1e-5
    contacts.append(c)

com = tsid.TaskComEquality("task-com", robot)
com.setKp(10.0 * np.ones(3))
com.setKd(2 * np.sqrt(10.0) * np.ones(3))
form.addMotionTask(com, 1.0, 1, 0.0)
com_ref = robot.com(data)
trajCom = tsid.TrajectoryEuclidianConstant("traj_com", com_ref)

posture = tsid.TaskJointPosture("task-posture", robot)
posture.setKp(1.0 * np.ones(robot.na))
posture.setKd(2.0 * np.ones(robot.na))
if os.environ.get("FAIL") and os.environ.get("MASK_FAILED"):
    m = np.ones(robot.na)
    m[model.joints[model.getJointId(os.environ["FAIL"])].idx_v - 6] = 0.0
    posture.setMask(m)  # failed joint removed from the posture task
form.addMotionTask(posture, 1e-1, 1, 0.0)
trajPost = tsid.TrajectoryEuclidianConstant("traj_joint", q[7:].copy())

if USE_HAND:
    hand = tsid.TaskSE3Equality("task-rhand", robot, hand_frame)
    hand.setKp(30.0 * np.ones(6))
    hand.setKd(2 * np.sqrt(30.0) * np.ones(6))
    Hh = robot.framePosition(data, model.getFrameId(hand_frame)).copy()
    Hh.translation = Hh.translation + np.array([0.1, 0.0, 0.1])
    trajHand = tsid.TrajectorySE3Constant("traj-rhand", Hh)
    form.addMotionTask(hand, 1.0, 1, 0.0)

tau_max = TAU_SCALE * model.effortLimit[-robot.na :]
act = tsid.TaskActuationBounds("task-actuation-bounds", robot)
FAIL = os.environ.get("FAIL")  # name of a joint whose motor has failed: tau_i = 0 (free-swinging)
if FAIL:
    kf = model.joints[model.getJointId(FAIL)].idx_v - 6
    tau_max[kf] = 0.0
    print("failed joint:", FAIL, "actuator index", kf, "-> bounds [0, 0]")
act.setBounds(-tau_max, tau_max)
form.addActuationTask(act, 1.0, 0, 0.0)  # priority 0 = hard constraint

jb = tsid.TaskJointBounds("task-joint-bounds", robot, dt)
vmax = 0.8 * model.velocityLimit[-robot.na :]
if FAIL and os.environ.get("RELAX_FAILED_BOUNDS"):
    vmax[kf] = 1e3  # velocity bound of a free-swinging joint cannot be enforced by the controller
jb.setVelocityBounds(-vmax, vmax)
form.addMotionTask(jb, 1.0, 0, 0.0)

solver = tsid.SolverHQuadProgFast("qp solver")
solver.resize(form.nVar, form.nEq, form.nIn)
print("robot", ROBOT, "tsid", TSID_VERSION, "pinocchio", pin.__version__)
print(f"robot nq={robot.nq} nv={robot.nv} na={robot.na}")
print(f"QP: nVar={form.nVar} nEq={form.nEq} nIn={form.nIn}  (hand task={USE_HAND})")

t = 0.0
t_all, t_cpd, t_sol = [], [], []
for i in range(N):
    com.setReference(trajCom.computeNext())
    posture.setReference(trajPost.computeNext())
    if USE_HAND:
        hand.setReference(trajHand.computeNext())
    t0 = time.perf_counter()
    HQP = form.computeProblemData(t, q, v)
    t1 = time.perf_counter()
    sol = solver.solve(HQP)
    t2 = time.perf_counter()
    if sol.status != 0:
        print("QP failed at", i, sol.status)
        break
    t_cpd.append(t1 - t0)
    t_sol.append(t2 - t1)
    t_all.append(t2 - t0)
    dv = form.getAccelerations(sol)
    tau = form.getActuatorForces(sol)
    vm = v + 0.5 * dt * dv
    v = v + dt * dv
    q = pin.integrate(model, q, dt * vm)
    t += dt

if USE_HAND:
    print(
        "hand pos error [m]:",
        np.linalg.norm(robot.framePosition(form.data(), model.getFrameId(hand_frame)).translation - Hh.translation),
    )
if FAIL:
    print(f"tau[{FAIL}] = {tau[kf]:.2e} Nm, qdot = {v[6 + kf]:.3f} rad/s")
f = np.concatenate([form.getContactForce(c.name, sol) for c in contacts])
print(
    f"ran {len(t_all)} steps (closed loop, dt={dt}); final |tau|max={np.abs(tau).max():.1f} Nm, "
    f"sum normal force={contacts[0].getNormalForce(form.getContactForce('contact_rfoot', sol)) + contacts[1].getNormalForce(form.getContactForce('contact_lfoot', sol)):.1f} N, "
    f"mass*g={pin.computeTotalMass(model) * 9.81:.1f} N"
)
for name, arr in (("computeProblemData", t_cpd), ("solve", t_sol), ("total", t_all)):
    a = np.array(arr[50:]) * 1e6
    print(
        f"{name:20s} median {np.median(a):8.1f} us  p10 {np.percentile(a, 10):8.1f}  p90 {np.percentile(a, 90):8.1f}  (n={a.size})"
    )
print("solver.getSolverTime? ", getattr(solver, "qpData", None) is not None)
print(os.popen("uptime").read().strip())
