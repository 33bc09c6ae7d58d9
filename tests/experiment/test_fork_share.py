"""A sweep's ``hold`` branch shares the arm controller instead of copying it (``Run.fork``,
``Controller.share``/``unshare``): with a detection delay the branch steps the shared controller,
and both the branch and the main run after it still equal fresh runs bit for bit; a branch told
of its failure (``continue``) gets its own copy then."""

from __future__ import annotations

import pytest

from ftqp.experiment.build import FailureEvent
from ftqp.experiment.config import load_config
from ftqp.experiment.loop import METRICS
from ftqp.experiment.sweep import failure_sweep, fresh_failure_run


@pytest.mark.parametrize(
    "controller, response", [("qp", "hold"), ("gradient_projection", "hold"), ("minimum_norm", "continue")]
)
def test_shared_controller_branches_equal_fresh_runs(controller, response):
    cfg = load_config("fig6")
    cfg.settle_timeout = 1.0
    times = [2.003, 2.5, 4.0]  # the first branch steps the controller for 50 ms before its hold
    rows = failure_sweep(cfg, "q2", times, controllers=[controller], response=response, detect_delay=0.05, horizon=5.0)
    for r in rows:
        e = FailureEvent("q2", r["time"], "free_swinging", 0.0, 0.05, response)
        m = fresh_failure_run(cfg, e, controller, horizon=5.0).metrics()[0]
        for key in METRICS:
            if key not in ("joint", "at", "mode", "response"):
                assert r[key] == m[key], key


def test_restore_puts_the_shared_controllers_state_back():
    import dataclasses

    from ftqp.experiment.build import build
    from ftqp.experiment.loop import Run

    cfg = load_config("fig6")
    cfg.plant.type, cfg.failures, cfg.settle_timeout = "mujoco", [], 1.0
    main = Run(build(cfg, 5.0), ())
    main.run_to(2.0)
    ctrl, snap = main.ctrl, main.snapshot()
    before = (dataclasses.replace(ctrl.info), ctrl.infeasible_steps, ctrl.solver_failures)
    main.fork()
    assert main.ctrl is ctrl  # shared: daqp keeps no solver state
    main.add(FailureEvent("q2", 2.0, "free_swinging", 0.0, 0.2, "hold"))
    for _ in range(10):  # the controller steps before the hold
        main.step()
    ctrl.infeasible_steps += 3  # as a branch's scaled steps would
    main.restore(snap)
    assert main.ctrl is ctrl and (ctrl.info, ctrl.infeasible_steps, ctrl.solver_failures) == before
    assert ctrl.info is not before[0]
