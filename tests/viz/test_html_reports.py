"""report.html of a campaign, a failure sweep and a run, opened in headless Chromium (issue 17 §2).

Each page must load without a console error or uncaught exception, every plot must have rendered
(a Plotly graph div with an SVG and one drawn ``g.trace`` per trace, the traces' count being the
one this test expects from the input data), the data tables must sort and filter, and a
screenshot is saved (``tmp_path``; with FTQP_REPORT_SCREENSHOTS=DIR also into DIR, how
``docs/reports/`` was made). Skipped, with the reason, when no Chromium is installed.

The campaign is a real store written by the campaign code with the fake runner of
tests/helpers/campaign_fakes.py (2 controllers × 2 joints × 3 times, the runs at t = 0.3 error
rows); the sweep rows go through ``sweep.csv`` and back; the run is a real 1 s run on the MuJoCo
plant with a failure of q2.
"""

from __future__ import annotations

import csv
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.helpers.browser import Chromium, find_chromium

EXE, WHY = find_chromium()
browser = pytest.mark.skipif(EXE is None, reason=WHY)

#: per plot div: the traces it was given, rendered, drawn (a non-empty path), and its SVGs
RENDERED = """(() => Array.from(document.querySelectorAll('div.plot')).map(div => {
  const traces = Array.from(div.querySelectorAll('g.trace'));
  const drawn = traces.filter(g => Array.from(g.querySelectorAll('path'))
      .some(p => (p.getAttribute('d') || '').length > 4));
  return {id: div.id, expected: Number(div.dataset.traces), data: div.data ? div.data.length : -1,
          plotly: div.classList.contains('js-plotly-plot'), svg: div.querySelectorAll('svg.main-svg').length,
          traces: traces.length, drawn: drawn.length,
          names: div.data ? div.data.map(t => t.name || '') : []};
}))()"""


def visible_rows(table: str) -> str:
    return f"""Array.from(document.querySelector('table.data[data-name="{table}"]').tBodies[0].rows)
               .filter(r => r.style.display !== 'none').map(r => Array.from(r.cells).map(c => c.textContent))"""


def column(b: Chromium, table: str, name: str) -> int:
    heads = b.eval(f"""Array.from(document.querySelectorAll('table.data[data-name="{table}"] tr.heads th'))
                       .map(t => t.textContent)""")
    return heads.index(name)


def type_filter(b: Chromium, table: str, col: int, text: str) -> None:
    b.eval(f"""(() => {{ const i = document.querySelectorAll('table.data[data-name="{table}"] tr.filters input')[{col}];
                i.value = {text!r}; i.dispatchEvent(new Event('input')); }})()""")


def open_and_check(b: Chromium, page: Path, shot: Path) -> list[dict]:
    """Open `page`; no console errors; every plot rendered; a screenshot. The plots' records."""
    b.open(page.resolve().as_uri())
    assert b.eval("window.ftqpReady.then(() => true)") is True  # every Plotly.newPlot resolved
    plots = b.eval(RENDERED)
    errors = b.console_errors()
    assert errors == [], errors
    assert plots, "no plot on the page"
    for p in plots:
        assert p["plotly"] and p["svg"] >= 1, p
        assert p["data"] == p["expected"] > 0, p
        assert p["traces"] == p["drawn"] == p["expected"], p
    b.screenshot(shot)
    assert shot.stat().st_size > 10_000 and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if os.environ.get("FTQP_REPORT_SCREENSHOTS"):
        shutil.copy(shot, Path(os.environ["FTQP_REPORT_SCREENSHOTS"]) / shot.name)
    return plots


@pytest.fixture(scope="module")
def chromium():
    with Chromium(EXE, width=1280, height=900) as b:
        yield b


# -- campaign -----------------------------------------------------------------------------------------
@browser
def test_campaign_report_in_chromium(tmp_path, chromium):
    pytest.importorskip("distributed")
    from ftqp.experiment.campaign.execute import run_campaign
    from ftqp.experiment.campaign.schema import parse_campaign
    from ftqp.experiment.campaign.store import read_runs
    from tests.helpers import campaign_fakes

    c = parse_campaign(
        {
            "name": "small",
            "configs": ["fig6"],
            "vary": {"controller.type": ["qp", "minimum_norm"]},
            "failures": {"joints": ["q1", "q2"], "times": [0.1, 0.3, 0.5, 0.7]},
            "plant": {"type": "mujoco"},
        }
    )
    store = tmp_path / "store"
    run_campaign(c, store, serial=True, runner=campaign_fakes.fake_runner, progress=False)
    page = store / "report.html"
    assert (store / "report.md").is_file() and page.is_file()  # written beside report.md
    text = page.read_text()
    assert "cdn" not in text.lower().split("<script>")[0] and "<script src=" not in text  # self-contained
    df = read_runs(store)
    ok = df[df["error"] == ""]
    n_ctrl, n_joint = df["controller.type"].nunique(), df["joint"].nunique()
    assert (n_ctrl, n_joint, len(df)) == (2, 2, 16)

    plots = open_and_check(chromium, page, tmp_path / "report_campaign.png")
    # the fakes fill every store column ("fell" is a yes/no: no box)
    numeric = [m for m in ("peak_ee_displacement", "settled_ee_displacement", "settle_time", "first_acceleration",
                           "predicted_acceleration", "settled_angle", "predicted_swing", "max_task_error_after",
                           "fell_at", "min_com_margin_after", "max_slip_after", "max_lift_after",
                           "peak_torque_fraction_after", "min_scale_after", "scaled_time", "scaled_fraction")
               if ok[m].notna().any()]  # fmt: skip
    expected = (
        [2 * n_ctrl] * n_joint  # displacement against time: peak and settled per controller, per joint
        + [2 * n_joint + 2]  # paired: per joint peak and settled, and the two diagonals
        + [len(numeric) * n_ctrl]  # a box per metric and controller
        + [df["verdict"].nunique()]  # a stacked bar per verdict
    )
    assert [p["expected"] for p in plots] == expected
    assert set(plots[0]["names"]) == {"qp", "minimum_norm"}

    # the table of every run: all rows, filter by joint, then by a number; sort by time
    b = chromium
    assert int(b.eval("document.querySelector('table.data[data-name=\"runs\"]').dataset.rows")) == len(df)
    jc = column(b, "runs", "joint")
    type_filter(b, "runs", jc, "q1")
    rows = b.eval(visible_rows("runs"))
    assert len(rows) == int((df["joint"] == "q1").sum()) and {r[jc] for r in rows} == {"q1"}
    tc = column(b, "runs", "time")
    type_filter(b, "runs", tc, ">0.4")
    assert len(b.eval(visible_rows("runs"))) == int(((df["joint"] == "q1") & (df["time"] > 0.4)).sum())
    type_filter(b, "runs", jc, "")
    type_filter(b, "runs", tc, "")
    b.eval(f"document.querySelectorAll('table.data[data-name=\"runs\"] tr.heads th')[{tc}].click()")
    times = [float(r[tc]) for r in b.eval(visible_rows("runs"))]
    assert times == sorted(times) and len(times) == len(df)
    b.eval(f"document.querySelectorAll('table.data[data-name=\"runs\"] tr.heads th')[{tc}].click()")
    assert [float(r[tc]) for r in b.eval(visible_rows("runs"))] == sorted(times, reverse=True)
    # the error rows are listed with their message
    errs = b.eval(visible_rows("errors"))
    assert len(errs) == int((df["error"] != "").sum()) == 4 and all("fake failure" in r[-1] for r in errs)


# -- sweep ----------------------------------------------------------------------------------------------
def sweep_rows() -> list[dict]:
    """Rows as failure_sweep returns them: 2 controllers × 2 joints × 5 times."""
    rng = np.random.default_rng(17)
    rows = []
    for c in ("qp", "minimum_norm"):
        for j in ("q1", "q2"):
            for t in (0.5, 1.5, 2.5, 3.5, 4.5):
                peak = float(rng.uniform(0.05, 0.6))
                rows.append(
                    {
                        "controller": c, "joint": j, "time": t, "mode": "free_swinging", "response": "hold",
                        "peak_ee_displacement": peak, "settled_ee_displacement": peak * 0.8,
                        "settle_time": None if t == 4.5 else float(rng.uniform(1, 5)),
                        "first_acceleration": float(rng.normal()), "predicted_acceleration": float(rng.normal()),
                        "settled_angle": float(rng.normal()), "predicted_swing": float(rng.normal()),
                        "task_completed": bool(t < 3), "max_task_error_after": peak,
                        "verdict": "failed" if peak > 0.4 else "ok",
                    }
                )  # fmt: skip
    return rows


@browser
def test_sweep_report_from_sweep_csv_in_chromium(tmp_path, chromium):
    from ftqp.experiment.sweep import write_sweep
    from ftqp.viz.report import write_sweep_report

    rows = sweep_rows()
    write_sweep(rows, tmp_path, "fig6: free_swinging, hold")
    with (tmp_path / "sweep.csv").open() as fh:
        back = list(csv.DictReader(fh))  # strings, as a later reader of the folder sees them
    page = write_sweep_report(back, tmp_path / "report.html", title="fig6: free_swinging, hold")
    plots = open_and_check(chromium, page, tmp_path / "report_sweep.png")
    assert [p["expected"] for p in plots] == [4, 4, 6, 8 * 2, 2]
    b = chromium
    summary = b.eval(visible_rows("summary"))
    assert len(summary) == 4  # per joint and controller
    pc = column(b, "summary", "peak worst (m)")
    worst = {(r[0], r[1]): float(r[pc]) for r in summary}
    for (j, c), w in worst.items():
        assert w == pytest.approx(max(r["peak_ee_displacement"] for r in rows if (r["joint"], r["controller"]) == (j, c)), rel=1e-3)  # fmt: skip
    assert b.eval("document.querySelector('#verdict').className") == "banner failed"
    assert "No error rows." in b.eval("document.body.textContent")


def test_sweep_report_accepts_the_rows_and_a_frame_alike(tmp_path):
    from ftqp.viz.report import write_sweep_report

    rows = [{**r, "verdict_reasons": ["left the path", "by 0.2 m"] if r["verdict"] == "failed" else []}
            for r in sweep_rows()]  # fmt: skip
    a = write_sweep_report(rows, tmp_path / "a.html").read_text()
    b = write_sweep_report(pd.DataFrame(rows), tmp_path / "b.html").read_text()
    assert a == b and a.count('class="plot"') == 5
    assert a.count("<td>left the path; by 0.2 m</td>") == sum(r["verdict"] == "failed" for r in rows) > 0


def test_failure_metrics_are_the_stores():
    from ftqp.experiment.campaign.store import METRICS
    from ftqp.viz.report.failures import METRICS as REPORTED

    assert tuple(REPORTED) == tuple(METRICS)


# -- run ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def physics_run(tmp_path_factory):
    """A real 1 s fig6 run on the MuJoCo plant, q2 failing at 0.5 s (then swings to the settle timeout)."""
    import ftqp

    out = tmp_path_factory.mktemp("run") / "fig6"
    ftqp.run("fig6", out, horizon=1.0, progress=False, plots=False, plant="mujoco", fail=["q2@0.5"])
    return out


@browser
def test_run_report_in_chromium(tmp_path, chromium, physics_run):
    import json

    from ftqp.viz.report import write_run_report

    page = write_run_report(physics_run, tmp_path / "report.html")
    summary = json.loads((physics_run / "summary.json").read_text())
    cols = list(pd.read_csv(physics_run / "trajectory.csv", nrows=1).columns)
    n = len(summary["joint_names"])
    plots = open_and_check(chromium, page, tmp_path / "report_run.png")
    by_name = {tuple(p["names"]): p for p in plots}
    assert ("f", "f_normalized") in by_name  # the criterion
    assert any("task_error" in names for names in by_name)  # the task error (and the task's own columns)
    assert tuple(f"qd_{j}" for j in summary["joint_names"]) in by_name  # joint rates
    assert tuple(f"tau_{j}" for j in summary["joint_names"]) in by_name  # torques (physics run)
    assert sum(p["expected"] for p in plots) == len(cols) - 1 and n == 3  # every column but t, once
    b = chromium
    banner = b.eval("document.querySelector('#verdict').textContent")
    assert f"Verdict: {summary['verdict']}" in banner
    assert all(r in banner for r in summary["verdict_reasons"])
    assert b.eval("document.querySelector('#verdict').className") == f"banner {summary['verdict']}"
    # the failure: in its table, and a dashed line at its time on the plots
    fails = b.eval(visible_rows("failures"))
    assert len(fails) == 1 and fails[0][:2] == ["q2", "0.5"]
    assert b.eval("document.body.textContent").count("q2 fails") >= len(plots)


def test_run_report_groups_columns_by_prefix(tmp_path):
    """Whole-body and later plants' columns: each in its panel by name; unknown ones not hidden."""
    from ftqp.viz.report.run import panels, write_run_report

    cols = ["t", "q_base", "qd_base", "f", "s", "stuck", "step_us", "hand_position_error", "hand_rotation_error",
            "posture_joint_error", "com_margin_0", "force_left_foot_z", "lambda_0", "tau_j1", "mystery"]  # fmt: skip
    got = {title: c for title, _, c in panels(cols)}
    assert got == {
        "Criterion": ["f"],
        "Task errors": ["hand_position_error", "hand_rotation_error", "posture_joint_error"],
        "Joint rates": ["qd_base"],
        "Joint positions": ["q_base"],
        "Torques": ["tau_j1"],
        "Contact forces": ["force_left_foot_z", "lambda_0"],
        "Task velocity scale": ["s", "stuck"],
        "Support margin": ["com_margin_0"],
        "Step time": ["step_us"],
        "Other columns": ["mystery"],
    }
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "summary.json").write_text('{"name": "x", "verdict": null, "verdict_reasons": [], "completed": false}')
    page = write_run_report(folder).read_text()
    assert "trajectory.csv is missing or has no rows" in page and "did not complete" in page
    pd.DataFrame({c: np.linspace(0, 1, 5) for c in cols}).to_csv(folder / "trajectory.csv", index=False)
    assert write_run_report(folder).read_text().count('class="plot"') == len(got)


def test_try_write_logs_instead_of_raising(tmp_path, caplog):
    from ftqp.viz.report import try_write, write_run_report

    assert try_write(write_run_report, tmp_path) is None  # no summary.json
    assert "report.html not written: FileNotFoundError" in caplog.text
    assert not (tmp_path / "report.html").exists()


def test_reports_read_files_not_the_run_code():
    """ftqp.viz.report imports nothing of ftqp.experiment: it reads the files' contract only."""
    import ast

    from tests.conftest import ROOT

    for path in (ROOT / "ftqp" / "viz" / "report").glob("*.py"):
        tree = ast.parse(path.read_text())
        names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not any(m.startswith("ftqp.experiment") for m in names), (path.name, names)


def test_campaign_report_of_an_empty_store_and_of_one_controller(tmp_path):
    from ftqp.viz.report import write_campaign_report

    empty = write_campaign_report(pd.DataFrame(), tmp_path / "empty.html").read_text()
    assert "No rows yet." in empty and 'class="plot"' not in empty
    rows = pd.DataFrame([{**r, "config": "/x/fig6.yaml", "key": str(i), "error": ""}
                         for i, r in enumerate(sweep_rows()) if r["controller"] == "qp"]).drop(columns="controller")  # fmt: skip
    page = write_campaign_report(rows, tmp_path / "one.html", varied=[]).read_text()
    assert "Paired comparison" not in page and page.count('class="plot"') == 2 + 1 + 1  # 2 joints, boxes, verdicts
    assert '<span class="v" title="fig6">fig6</span>' in page  # the config's stem
