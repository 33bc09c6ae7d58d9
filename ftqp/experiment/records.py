"""The typed records of a run: what the run loop writes each step and the plots, CSV and summary read.

Their own module so that :mod:`ftqp.experiment.runner` (which fills them) and
:mod:`ftqp.viz.run_plots` (which draws them) both import it and neither imports the other.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def summary_head(cfg, config_path, final, completed: bool, reason: str | None) -> dict:
    """The first keys of every run's ``summary.json`` (arm and whole-body runs alike): name,
    description, config, out folder, completed, reason, and the verdict slots filled in last."""
    return {
        "name": cfg.name or cfg.stem,
        "description": cfg.description,
        "config": str(Path(config_path).resolve()),
        "out": str(final),
        "completed": completed,
        "reason": reason,
        "verdict": None,  # filled in from the whole summary
        "verdict_reasons": [],
    }


class Records:
    """Pre-allocated per-step arrays; ``rows`` of them are filled."""

    def __init__(self, steps: int, n: int):
        self.rows = 0
        self.t = np.zeros(steps)
        self.q = np.zeros((steps, n))
        self.qd = np.zeros((steps, n))
        self.x = np.zeros((steps, 3))
        self.task_error = np.zeros(steps)
        self.position_error = np.zeros(steps)  #: m, the tracked position axes
        self.rotation_error = np.zeros(steps)  #: rad, the tracked rotation axes
        self.f = np.zeros(steps)
        self.s = np.zeros(steps)
        self.step_us = np.zeros(steps)
        self.infeasible = np.zeros(steps, dtype=bool)

    def view(self, name: str) -> np.ndarray:
        return getattr(self, name)[: self.rows]
