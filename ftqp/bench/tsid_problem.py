"""TSID's solution of the ``ftqp bench wbc`` problem at its first state (run in TSID's own venv).

Not imported by ftqp: :mod:`ftqp.bench.wbc` runs it with the TSID venv's python (``--tsid-python``)
for the same-problem check. It builds the problem of ``shared/reference/wbc/tsid_talos_bench.py``
(TSID 1.10: ``InverseDynamicsFormulationAccForce`` + ``SolverHQuadProgFast``; two 6D sole contacts
as 4 corner points, μ = 0.3, f_min = 5 N, force regularisation 1e-5; CoM K_p 10 weight 1; posture
K_p 1, K_d 2, weight 0.1; right-hand SE3 task 10 cm forward and up, K_p 30, weight 1; actuation
bounds 1.45 × effort; joint velocity bounds 0.8 × the limits) at Talos' half-sitting with v = 0
and t = 0, solves it once and prints one JSON object: the joint names (Pinocchio order), q (the
free flyer as x y z qx qy qz qw), v̇, τ, the contact forces (per contact, 3 per corner in the
corner order of the script, world = the sole's frame at half-sitting) and the model's mass.
"""

import json
import os
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import tsid

ROOT = Path(pin.__file__).parents[4] / "share" / "example-robot-data" / "robots"
dt = 0.002
mu, f_min, f_max = 0.3, 5.0, 1000.0
urdf = str(ROOT / "talos_data/robots/talos_reduced.urdf")
srdf = str(ROOT / "talos_data/srdf/talos.srdf")
HAND = os.environ.get("HAND_FRAME", "gripper_right_joint")
robot = tsid.RobotWrapper(urdf, [str(ROOT / "..")], pin.JointModelFreeFlyer(), False)
model = robot.model()
pin.loadReferenceConfigurations(model, srdf, False)
q = model.referenceConfigurations["half_sitting"].copy()
v = np.zeros(robot.nv)
form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
form.computeProblemData(0.0, q, v)
data = form.data()
P = np.zeros((3, 4))
P[0, :] = [-0.10, -0.10, 0.10, 0.10]
P[1, :] = [-0.065, 0.065, -0.065, 0.065]
rf, lf = "leg_right_sole_fix_joint", "leg_left_sole_fix_joint"
q[2] -= robot.framePosition(data, model.getFrameId(rf)).translation[2]
form.computeProblemData(0.0, q, v)
data = form.data()
contacts = []
for name, fr in (("contact_rfoot", rf), ("contact_lfoot", lf)):
    c = tsid.Contact6d(name, robot, fr, P, np.array([0.0, 0.0, 1.0]), mu, f_min, f_max)
    c.setKp(10.0 * np.ones(6))
    c.setKd(2 * np.sqrt(10.0) * np.ones(6))
    c.setReference(robot.framePosition(data, model.getFrameId(fr)))
    form.addRigidContact(c, 1e-5)
    contacts.append(c)
com = tsid.TaskComEquality("task-com", robot)
com.setKp(10.0 * np.ones(3))
com.setKd(2 * np.sqrt(10.0) * np.ones(3))
form.addMotionTask(com, 1.0, 1, 0.0)
com.setReference(tsid.TrajectoryEuclidianConstant("traj_com", robot.com(data)).computeNext())
posture = tsid.TaskJointPosture("task-posture", robot)
posture.setKp(1.0 * np.ones(robot.na))
posture.setKd(2.0 * np.ones(robot.na))
form.addMotionTask(posture, 1e-1, 1, 0.0)
posture.setReference(tsid.TrajectoryEuclidianConstant("traj_joint", q[7:].copy()).computeNext())
hand = tsid.TaskSE3Equality("task-rhand", robot, HAND)
hand.setKp(30.0 * np.ones(6))
hand.setKd(2 * np.sqrt(30.0) * np.ones(6))
Hh = robot.framePosition(data, model.getFrameId(HAND)).copy()
Hh.translation = Hh.translation + np.array([0.1, 0.0, 0.1])
form.addMotionTask(hand, 1.0, 1, 0.0)
hand.setReference(tsid.TrajectorySE3Constant("traj-rhand", Hh).computeNext())
act = tsid.TaskActuationBounds("task-actuation-bounds", robot)
tau_max = 1.45 * model.effortLimit[-robot.na :]
act.setBounds(-tau_max, tau_max)
form.addActuationTask(act, 1.0, 0, 0.0)
jb = tsid.TaskJointBounds("task-joint-bounds", robot, dt)
vmax = 0.8 * model.velocityLimit[-robot.na :]
jb.setVelocityBounds(-vmax, vmax)
form.addMotionTask(jb, 1.0, 0, 0.0)
solver = tsid.SolverHQuadProgFast("qp solver")
solver.resize(form.nVar, form.nEq, form.nIn)
HQP = form.computeProblemData(0.0, q, v)
sol = solver.solve(HQP)
if sol.status != 0:
    print(json.dumps({"error": f"TSID's QP failed (status {sol.status})"}, allow_nan=False))
    sys.exit(1)
names = [model.names[j] for j in range(2, model.njoints)]
out = {
    "tsid": tsid.__version__ if hasattr(tsid, "__version__") else "1.10",
    "joints": names,
    "q": q.tolist(),
    "vdot": form.getAccelerations(sol).tolist(),
    "tau": form.getActuatorForces(sol).tolist(),
    "forces": {c.name: form.getContactForce(c.name, sol).tolist() for c in contacts},
    "mass": float(pin.computeTotalMass(model)),
    "hand_frame": HAND,
    "qp": {"variables": form.nVar, "equalities": form.nEq, "inequalities": form.nIn},
}
print(json.dumps(out, allow_nan=False))
