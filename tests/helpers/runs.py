"""Helpers for closed-loop run tests."""

from __future__ import annotations

import ftqp.experiment.runner as runmod


def patch_step(monkeypatch, fail_at: int, exc: BaseException) -> None:
    """Make every run built from now on raise `exc` at controller step `fail_at` (0-based)."""
    real = runmod.build

    def build(config):
        setup = real(config)
        inner = setup.controller.step
        calls = {"n": 0}

        def step(q, t):
            if calls["n"] == fail_at:
                raise exc
            calls["n"] += 1
            return inner(q, t)

        setup.controller.step = step
        return setup

    monkeypatch.setattr(runmod, "build", build)
