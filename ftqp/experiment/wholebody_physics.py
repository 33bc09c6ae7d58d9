"""Plants and joint failures in ``tasks:`` (whole-body) runs: the plant loop of
:mod:`ftqp.experiment.failures` driving a :class:`~ftqp.control.wholebody.WholeBodyController`.

The loop, the failure instants, the responses (``hold``, ``brake_then_continue``, ``continue``)
and the metrics are those of :class:`ftqp.experiment.failures.FailureRun`; this module supplies
what differs for a whole-body controller:

* **the plant**: :class:`ftqp.sim.plants.MujocoPlant` (or the kinematic one), whose servo
  reference is the controller's qvel. Fixed-base robots only (nq = nv): on a floating base the
  base is unactuated, so the controller's base velocity is no servo reference, and the controller
  has no model of the contact forces that would balance it (refused by :func:`check_wholebody_plant`).
* **the end effector** of the metrics (``peak_ee_displacement``, ``settled_ee_displacement``,
  the plots): the frames of the hard frame tasks that are not contacts (all frame tasks when no
  hard one is), in a MuJoCo data of the run's own; the displacement is the largest over those
  frames, ‖x_f − x_f(onset)‖ maximised over f.
* **after a hold**: the task errors at the measured q against the tasks' references at the hold
  (``controller.build(q, t_hold)``), the controller not stepping.
* **the records**: every row also keeps each task's errors, the stuck flag and the CoM margins, so
  :func:`ftqp.experiment.wholebody_run.write_csv` and ``summarize`` write a physics run as a
  kinematic one (the rates are the measured qvel).

The controller learns of a failure through
:meth:`~ftqp.control.wholebody.WholeBodyController.fail_joint` (the failed dof fixed at its
measured rate, or 0 when locked; the measures over the remaining joints).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from ftqp.errors import ConfigError
from ftqp.experiment.failures import FailureRun, _Rows, check_failures, make_plant

#: the message (after "plant.type: ...") for a floating-base tasks: config with physics or failures
FLOATING_REFUSED = (
    "physics for floating-base tasks: runs is not available yet: the base is unactuated and the controller "
    "has no balance (contact-force) model"
)


@dataclass
class _WBRows(_Rows):
    """The rows of :class:`ftqp.experiment.failures._Rows` plus the whole-body ones."""

    err: list = field(default_factory=list)  # per row: (n_tasks, 2) errors (joint tasks: [e, 0])
    stuck: list = field(default_factory=list)
    com_margin: list = field(default_factory=list)


class _Stack:
    """``view(name)``: the rows of one field as an array (what the failure plots read)."""

    def __init__(self, rows: _Rows):
        self._rows = rows

    def view(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self._rows, name), dtype=float)


class WholeBodyFailureRun(FailureRun):
    """A :class:`~ftqp.experiment.failures.FailureRun` of a ``tasks:`` setup
    (:class:`~ftqp.experiment.wholebody_config.WholeBodySetup`); see the module text."""

    def __init__(self, setup, plant, events=(), *, horizon: float, steps: int, settle_timeout: float = 30.0):
        ctrl = setup.controller
        frames = [t for t in ctrl.hard if not t.is_contact and hasattr(t, "point")]
        frames = frames or [t for t in ctrl.tasks if hasattr(t, "point")]
        self._frames = [(t.point.obj == mujoco.mjtObj.mjOBJ_SITE, t.point.id) for t in frames]
        self._model = setup.wb.model
        self._data = mujoco.MjData(self._model)
        super().__init__(setup, plant, events, horizon=horizon, steps=steps, settle_timeout=settle_timeout)
        self.rows = _WBRows()

    def _ee(self, q) -> np.ndarray:
        """The frames' positions at q, stacked (3 per frame)."""
        d = self._data
        d.qpos[:] = q
        mujoco.mj_kinematics(self._model, d)
        if not self._frames:
            return np.zeros(0)
        return np.concatenate([(d.site_xpos if site else d.xpos)[i] for site, i in self._frames])

    @staticmethod
    def displacement(x, x_on):
        """The largest distance of a frame from where it was at the onset (m), per row."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1] == 0:
            return np.zeros(x.shape[:-1]) if x.ndim > 1 else 0.0
        d = np.linalg.norm((x - x_on).reshape(*x.shape[:-1], -1, 3), axis=-1)
        return d.max(axis=-1)

    def _held(self, q, qd) -> None:
        ctrl = self.ctrl
        ctrl.build(q, self.held_at, qd)
        ctrl._errors()
        ctrl.info.stuck = False

    def _record(self, t: float, q, qd, x, info, us: float) -> None:
        super()._record(t, q, qd, x, info, us)
        ctrl, r = self.ctrl, self.rows
        e = np.zeros((len(ctrl.tasks), 2))
        for j, task in enumerate(ctrl.tasks):
            e[j] = (task.position_error, task.rotation_error) if task.error_kind == "frame" else (task.joint_error, 0)
        r.err.append(e)
        r.stuck.append(bool(info.stuck))
        r.com_margin.append([lim.inside_margin() for lim in ctrl.limits])

    def records(self):
        return _Stack(self.rows)

    def wb_records(self):
        """The rows as :class:`ftqp.experiment.wholebody_run.WBRecords` (the measured q and qvel)."""
        from ftqp.experiment.wholebody_run import WBRecords

        ctrl, wb, r = self.ctrl, self.setup.wb, self.rows
        n = len(r.t)
        rec = WBRecords(n, wb.nq, wb.nv, ctrl.tasks, len(ctrl.limits))
        rec.rows = n
        if not n:
            return rec
        rec.t[:], rec.q[:], rec.qd[:] = r.t, r.q, r.qd
        rec.f[:], rec.s[:], rec.infeasible[:], rec.stuck[:] = r.f, r.s, r.infeasible, r.stuck
        rec.step_us[:] = r.step_us
        err = np.asarray(r.err)
        for j, task in enumerate(ctrl.tasks):
            rec.err[task.name][:] = err[:, j, : rec.err[task.name].shape[1]]
        if ctrl.limits:
            rec.com_margin[:] = np.asarray(r.com_margin)
        return rec


def check_wholebody_plant(setup) -> None:
    """A ``tasks:`` config with a mujoco plant or failures needs a fixed-base robot with hinge and
    slide joints only (nq = nv): a ConfigError naming ``plant.type`` (or ``failures``) otherwise."""
    cfg, wb = setup.config, setup.wb
    if wb.free_dof >= 0 or wb.nq != wb.nv or len(wb.joint_names) != wb.nv:
        fld = "plant.type" if cfg.plant.type != "kinematic" else "failures"
        what = f"plant: {cfg.plant.type}" if cfg.plant.type != "kinematic" else "failures"
        raise ConfigError(
            f"{FLOATING_REFUSED} ({what} asked for on {wb.name}, nq = {wb.nq}, nv = {wb.nv}); allowed: plant: "
            "kinematic with no failures on this robot, or a fixed-base robot",
            file=cfg.source,
            field=fld,
        )


def plant_run(setup, horizon: float, steps: int, events=None) -> WholeBodyFailureRun:
    """The :class:`WholeBodyFailureRun` of a built ``tasks:`` config: the robot checked
    (:func:`check_wholebody_plant`), the failures checked against it and the horizon
    (:func:`ftqp.experiment.failures.check_failures`), its plant."""
    cfg = setup.config
    check_wholebody_plant(setup)
    events = check_failures(cfg, setup.robot, events, horizon=horizon)
    plant = make_plant(cfg, setup.robot)
    return WholeBodyFailureRun(setup, plant, events, horizon=horizon, steps=steps, settle_timeout=cfg.settle_timeout)


__all__ = ["FLOATING_REFUSED", "WholeBodyFailureRun", "check_wholebody_plant", "plant_run"]
