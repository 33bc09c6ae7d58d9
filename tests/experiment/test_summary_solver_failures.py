"""summary.json reports the solver failures of a run, and says nothing of them when there were none."""

from __future__ import annotations

import json

from ftqp.cli.main import main
from tests.conftest import ROOT

# -- solver failures in the summary -------------------------------------------------------------------


def test_summary_reports_solver_failures(tmp_path, monkeypatch, capsys):
    from ftqp.experiment import run as runner

    cfg = ROOT / "configs" / "fig5.yaml"
    real_build = runner.build

    def build_with_failures(c, *args, **kw):
        setup = real_build(c, *args, **kw)
        ctrl = setup.controller
        step = ctrl.step

        def failing_step(q, t, qd=None):
            out = step(q, t, qd=qd)
            ctrl.solver_failures = getattr(ctrl, "solver_failures", 0) + (1 if t < 0.05 else 0)
            return out

        ctrl.step = failing_step
        return setup

    monkeypatch.setattr(runner, "build", build_with_failures)
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "--horizon", "0.1", "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    dt = summary["dt"]
    assert summary["solver_failures"] == sum(1 for k in range(summary["steps"]) if k * dt < 0.05)
    assert summary["solver_failures"] > 0
    assert "solver failures" in capsys.readouterr().out


def test_summary_solver_failures_zero_not_shown(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["run", str(ROOT / "configs" / "fig5.yaml"), "--out", str(out), "--horizon", "0.05", "--no-progress"]) == 0
    )
    assert json.loads((out / "summary.json").read_text())["solver_failures"] == 0
    assert "solver failures" not in capsys.readouterr().out
