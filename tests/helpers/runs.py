"""Helpers for closed-loop run tests."""

from __future__ import annotations

import ftqp.experiment.run as runmod


def patch_step(monkeypatch, fail_at: int, exc: BaseException) -> None:
    """Make every run built from now on raise `exc` at controller step `fail_at` (0-based)."""
    real = runmod.build

    def build(config, *args, **kw):
        setup = real(config, *args, **kw)
        inner = setup.controller.step
        calls = {"n": 0}

        def step(q, t, qd=None):
            if calls["n"] == fail_at:
                raise exc
            calls["n"] += 1
            return inner(q, t, qd=qd)

        setup.controller.step = step
        return setup

    monkeypatch.setattr(runmod, "build", build)


def run_steps(setup, steps: int):
    """The :class:`ftqp.experiment.loop.Run` of `setup` over its first `steps` control steps (no
    files written); an exception stays in ``run.failure``."""
    from ftqp.experiment.loop import Run, loop

    setup.steps = int(steps)
    setup.horizon = (steps - 1) * setup.config.dt
    return loop(Run(setup))
