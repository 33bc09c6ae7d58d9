"""No option is ignored (issue 18): every option of ``ftqp run``, ``failure-sweep``, ``campaign``,
``render`` and ``bench``, given where it cannot apply, takes effect, is refused (exit 2, the
message naming the option) or is warned with the reason recorded. The options are read from the
CLI's own parser, so an option added without its case in :data:`COVERED` fails
:func:`test_every_option_has_a_case`.

Most cases are in-process ``ftqp.cli.main.main([...])`` calls on tiny runs (a planar arm started
on its path, 0.05 s, no plots); two are real processes."""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ftqp.cli.main import build_parser, main
from ftqp.errors import ConfigError
from ftqp.schema import read_yaml
from tests.conftest import ROOT

CONFIGS = ROOT / "configs"
COMMANDS = ("run", "failure-sweep", "campaign", "render", "bench")
HERE = "tests/cli/test_options_apply.py"

#: (command, option) -> the test that gives it where it cannot apply ("path::test")
COVERED = {
    ("run", "--out"): "tests/experiment/test_outputs.py::test_out_naming_a_file_is_an_input_error",
    ("run", "--horizon"): f"{HERE}::test_run_horizon_takes_effect_and_is_named_with_a_failure_past_it",
    ("run", "--no-progress"): f"{HERE}::test_run_no_progress_takes_effect",
    ("run", "--plant"): f"{HERE}::test_run_plant_where_it_cannot_apply",
    ("run", "--fail"): f"{HERE}::test_run_fail_where_it_cannot_apply",
    ("run", "--response"): f"{HERE}::test_run_response_where_it_cannot_apply",
    ("run", "--mode"): f"{HERE}::test_run_mode_free_swinging_on_the_kinematic_plant",
    ("run", "--damping"): f"{HERE}::test_damping_on_a_locked_failure_is_refused_everywhere",
    ("run", "--detect-delay"): f"{HERE}::test_run_detect_delay_after_the_end_is_refused_or_warned",
    ("failure-sweep", "--joint"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--times"): "tests/experiment/test_failure_runs.py::test_failure_sweep_cli",
    ("failure-sweep", "--controllers"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--response"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--mode"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--damping"): f"{HERE}::test_damping_on_a_locked_failure_is_refused_everywhere",
    ("failure-sweep", "--detect-delay"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--settle-timeout"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--periodic-stop"): f"{HERE}::test_sweep_periodic_stop_where_it_cannot_apply",
    ("failure-sweep", "--horizon"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--out"): f"{HERE}::test_sweep_options_where_they_cannot_apply",
    ("failure-sweep", "--no-progress"): "tests/experiment/test_failure_runs.py::test_failure_sweep_cli",
    ("campaign", "--store"): "tests/experiment/test_campaign.py::test_store_lock_and_foreign_folders",
    ("campaign", "--workers"): "tests/experiment/test_campaign_inputs.py::test_cli_options_that_cannot_apply_are_refused",
    ("campaign", "--scheduler"): "tests/experiment/test_campaign_inputs.py::test_cli_a_scheduler_that_never_answers_is_given_up",
    ("campaign", "--serial"): "tests/experiment/test_campaign_inputs.py::test_cli_options_that_cannot_apply_are_refused",
    ("campaign", "--chunk"): f"{HERE}::test_campaign_options_where_they_cannot_apply",
    ("campaign", "--connect-timeout"): "tests/experiment/test_campaign_inputs.py::test_cli_options_that_cannot_apply_are_refused",
    ("campaign", "--worker-timeout"): f"{HERE}::test_campaign_options_where_they_cannot_apply",
    ("campaign", "--lock-timeout"): "tests/experiment/test_campaign_inputs.py::test_a_store_in_use_is_refused_at_once_and_lock_timeout_waits",
    ("campaign", "--skip-damaged"): "tests/experiment/test_campaign_inputs.py::test_cli_damaged_part_exit_2_then_skip_damaged_resumes",
    ("campaign", "--no-progress"): f"{HERE}::test_campaign_options_where_they_cannot_apply",
    ("render", "--out"): "tests/viz/test_render.py::test_bad_inputs",
    ("render", "--camera"): "tests/viz/test_render.py::test_named_camera",
    ("render", "--beside"): f"{HERE}::test_render_options_where_they_cannot_apply",
    ("render", "--fps"): f"{HERE}::test_render_options_where_they_cannot_apply",
    ("render", "--width"): "tests/viz/test_render.py::test_bad_inputs",
    ("render", "--height"): f"{HERE}::test_render_options_where_they_cannot_apply",
    ("render", "--no-progress"): f"{HERE}::test_render_options_where_they_cannot_apply",
    ("bench", "--repeat"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--number"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--solvers"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--horizon"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--rate-cap"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--scaling"): "tests/bench/test_wholebody_bench.py::test_cli_scaling_takes_no_configs_and_one_solver",
    ("bench", "--tsid-python"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--parts"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--modes"): f"{HERE}::test_bench_options_each_benchmark_does_not_use_are_refused",
    ("bench", "--out"): "tests/cli/test_cli_review_fixes.py::test_bench_out_that_is_a_file_is_refused_before_running",
}  # fmt: skip


def _options() -> set[tuple[str, str]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = set()
    for cmd in COMMANDS:
        for a in sub.choices[cmd]._actions:
            if a.option_strings and a.dest != "help":
                out.add((cmd, max(a.option_strings, key=len)))
    return out


def test_every_option_has_a_case():
    options = _options()
    assert not options - set(COVERED), f"options without a case in COVERED: {sorted(options - set(COVERED))}"
    assert not set(COVERED) - options, f"cases of options that no longer exist: {sorted(set(COVERED) - options)}"
    for where in set(COVERED.values()):
        path, name = where.split("::")
        assert f"def {name}(" in (ROOT / path).read_text(), f"{where} does not exist"


# -- a tiny arm run: the planar arm on its path, plots off ----------------------------------------

Q0 = [-0.18418990627237172, -0.7841472310990956, -0.1354198901839879]  # fig5's searched start


def arm(tmp_path: Path, name: str = "arm.yaml", **extra) -> Path:
    raw = copy.deepcopy(read_yaml(CONFIGS / "fig5.yaml", "run config"))
    raw.update(robot=str(CONFIGS / "robots" / "planar3.yaml"), task=str(ROOT / "tasks" / "horizontal_line.yaml"))
    raw.update(initial={"q": Q0}, plots={"enabled": False}, **extra)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return p


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, " ".join(out.out.split()), " ".join(out.err.split())


def summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


# -- ftqp run ---------------------------------------------------------------------------------------


def test_run_horizon_takes_effect_and_is_named_with_a_failure_past_it(tmp_path, capsys):
    p = arm(tmp_path)
    rc, _, _ = cli(capsys, "run", p, "--horizon", "0.05", "--out", tmp_path / "o", "--no-progress")
    assert rc == 0 and summary(tmp_path / "o")["steps"] == 6
    p = arm(tmp_path, "f.yaml", failures=[{"joint": "q2", "at": 1.0, "mode": "locked"}])
    rc, _, err = cli(capsys, "run", p, "--horizon", "0.05", "--out", tmp_path / "o2", "--no-progress")
    assert rc == 2, err
    assert "field 'failures.0.at': a failure at 1 s is past the run's horizon of 0.05 s" in err
    assert "(with --horizon 0.05)" in err and not (tmp_path / "o2").exists()


def test_run_no_progress_takes_effect(tmp_path, capsys):
    p = arm(tmp_path)
    rc, _, err = cli(capsys, "run", p, "--horizon", "0.05", "--out", tmp_path / "o")
    assert rc == 0 and "%" in err, err  # a line about every 10 % of the steps
    rc, _, err = cli(capsys, "run", p, "--horizon", "0.05", "--out", tmp_path / "o", "--no-progress")
    assert rc == 0 and err == ""


def test_run_plant_where_it_cannot_apply(tmp_path, capsys):
    """--plant kinematic on an acceleration-level config (it commands torques) and --plant mujoco
    on a floating-base velocity config: refused, naming the option."""
    rc, _, err = cli(capsys, "run", "humanoid_stand", "--plant", "kinematic", "--out", tmp_path / "o")
    assert (
        rc == 2 and "field 'plant.type': --plant kinematic: controller.level: acceleration commands torques" in err
    ), err
    rc, _, err = cli(capsys, "run", "humanoid_reach", "--plant", "mujoco", "--out", tmp_path / "o")
    assert rc == 2 and "field 'controller.level': physics for a floating-base robot" in err, err
    assert err.endswith("(with --plant mujoco)") and not (tmp_path / "o").exists()


def test_run_fail_where_it_cannot_apply(tmp_path, capsys):
    p = arm(tmp_path)
    o = ["--horizon", "0.05", "--out", tmp_path / "o", "--no-progress"]
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@5", "--mode", "locked", *o)
    assert (
        rc == 2
        and "field 'failures.0.at': --fail q2@5: a failure at 5 s is past the run's horizon of 0.05 s; allowed: 0 <= at <= 0.05"
        in err
    )
    rc, _, err = cli(capsys, "run", p, "--fail", "q9@0.01", "--mode", "locked", *o)
    assert (
        rc == 2
        and "field 'failures.0.joint': --fail q9@0.01: unknown joint 'q9'; allowed: the joints of the robot: q1, q2, q3"
        in err
    )
    # the hint: a time inside the horizon runs
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@0.05", "--mode", "locked", *o)
    assert rc in (0, 1), err
    assert summary(tmp_path / "o")["failures"][0]["at"] == 0.05
    # a floating-base velocity config has no physics for a failure: the advice is the floating
    # base's (before: "allowed: mode locked, or plant: mujoco", each refused in turn)
    for mode in ("free_swinging", "locked"):
        rc, _, err = cli(capsys, "run", "humanoid_reach", "--fail", "right_elbow_joint@0.01", "--mode", mode, *o)
        assert rc == 2 and "field 'controller.level': physics for a floating-base robot" in err, err
        assert "allowed on this robot: controller.level: acceleration and leave out the velocity level's" in err
        assert "--fail right_elbow_joint@0.01" in err and "mode locked, or plant" not in err
    # ... and it is accepted: the acceleration level takes the failure
    from ftqp.experiment.build import build
    from ftqp.experiment.config import apply_overrides, load_config

    raw = read_yaml(CONFIGS / "humanoid_reach.yaml", "run config")
    raw["robot"]["path"] = str(CONFIGS / raw["robot"]["path"])
    raw["controller"] = {k: v for k, v in raw["controller"].items() if k not in ("cost", "feedback_gain")}
    raw["controller"]["level"] = "acceleration"
    (tmp_path / "acc.yaml").write_text(yaml.safe_dump(raw))
    cfg = load_config(tmp_path / "acc.yaml")
    apply_overrides(cfg, None, ["right_elbow_joint@0.01"])
    assert build(cfg, 0.02).events[0].mode == "free_swinging"


def test_run_mode_free_swinging_on_the_kinematic_plant(tmp_path, capsys):
    p = arm(tmp_path, settle_timeout=0.05)
    o = ["--horizon", "0.05", "--out", tmp_path / "o", "--no-progress"]
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@0.02", "--mode", "free_swinging", *o)
    assert rc == 2 and err.endswith(
        "field 'failures.0.mode': --mode free_swinging: a free_swinging failure of joint 'q2' needs physics: the kinematic plant has "
        "no mass; allowed: mode locked, or plant: {type: mujoco} (ftqp run --plant mujoco)"
    ), err
    # each suggestion is accepted
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@0.02", "--mode", "locked", *o)
    assert rc in (0, 1) and summary(tmp_path / "o")["failures"][0]["mode"] == "locked", err
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@0.02", "--mode", "free_swinging", "--plant", "mujoco", *o)
    assert rc in (0, 1), err
    s = summary(tmp_path / "o")
    assert s["plant"]["type"] == "mujoco" and s["failures"][0]["mode"] == "free_swinging"


def test_run_response_where_it_cannot_apply(tmp_path, capsys):
    """--response without a failure: refused, naming the option; at the acceleration level every
    response builds (hold: the controller brakes every other joint itself, issue 15)."""
    from ftqp.experiment.build import build
    from ftqp.experiment.config import apply_overrides, load_config

    rc, _, err = cli(capsys, "run", arm(tmp_path), "--response", "continue", "--out", tmp_path / "o")
    assert rc == 2 and "--response sets a failure's behaviour, but the run has no failure" in err, err
    for response in ("hold", "continue", "brake_then_continue"):
        cfg = load_config("humanoid_stand")
        apply_overrides(cfg, None, ["right_elbow_joint@0.01"], response=response)
        assert build(cfg, 0.02).events[0].response == response


def test_damping_on_a_locked_failure_is_refused_everywhere(tmp_path, capsys):
    """A locked joint does not move: its damping would be ignored (the plant only sets damping
    on a free-swinging joint). Refused in run options, configs, failure-sweep and campaigns."""
    from ftqp.experiment.campaign.schema import load_campaign
    from ftqp.experiment.config import load_config

    p = arm(tmp_path)
    o = ["--horizon", "0.05", "--out", tmp_path / "o", "--no-progress"]
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@0.02", "--mode", "locked", "--damping", "20", *o)
    assert rc == 2 and "error: --damping 20.0: got 20 with mode locked; damping is the viscous friction" in err, err
    assert "allowed with mode locked: damping 0 (or leave it out), or mode free_swinging" in err
    # the hint: damping 0 with locked, and damping with free_swinging (in physics), are accepted
    rc, _, err = cli(capsys, "run", p, "--fail", "q2@0.02", "--mode", "locked", "--damping", "0", *o)
    assert rc in (0, 1), err
    q = arm(tmp_path, "m.yaml", settle_timeout=0.05, plant={"type": "mujoco"})
    rc, _, err = cli(capsys, "run", q, "--fail", "q2@0.02", "--damping", "20", *o)
    assert rc in (0, 1) and summary(tmp_path / "o")["failures"][0]["damping"] == 20.0, err
    # the config's own failures
    with pytest.raises(ConfigError) as ei:
        load_config(arm(tmp_path, "c.yaml", failures=[{"joint": "q2", "at": 0.02, "mode": "locked", "damping": 3}]))
    assert ei.value.field == "failures.0.damping" and "got 3 with mode locked" in str(ei.value)
    # failure-sweep
    o = ["--times", "1", "--controllers", "qp", "--horizon", "0.05", "--out", tmp_path / "s", "--no-progress"]
    rc, _, err = cli(capsys, "failure-sweep", p, "--joint", "q2", "--mode", "locked", "--damping", "5", *o)
    assert rc == 2 and err.startswith("error: --damping 5: got 5 with mode locked"), err
    # a campaign
    c = tmp_path / "c.yaml"
    c.write_text(
        yaml.safe_dump(
            {"configs": ["fig6"], "failures": {"joints": ["q2"], "times": [0.5], "mode": "locked", "damping": 2.0}}
        )
    )
    with pytest.raises(ConfigError) as ei:
        load_campaign(c)
    assert ei.value.field == "failures.damping" and "got 2 with mode locked" in str(ei.value)


def test_run_detect_delay_after_the_end_is_refused_or_warned(tmp_path, capsys):
    """A detection after the run's end would make the response never happen: refused when it is
    past the latest end (the horizon, or settle_timeout after the failure); warned, with the
    reason in summary.json, when the run ended early because the joint had settled."""
    p = arm(tmp_path)
    o = ["--fail", "q2@0.02", "--mode", "locked", "--horizon", "0.05", "--out", tmp_path / "o", "--no-progress"]
    rc, _, err = cli(capsys, "run", p, *o, "--detect-delay", "40")
    assert rc == 2 and (
        "field 'failures.0.detect_delay': --detect-delay 40: detect_delay 40 s puts the detection of the failure at 0.02 s at 40.02 s, after "
        "the run has ended (at 30.02 s at the latest: the horizon 0.05 s, or settle_timeout 30 s after the failure)"
        in err
    ), err
    assert "allowed: detect_delay <= 30 s, or a settle_timeout longer than the detect_delay" in err
    # within the run: it takes effect (the hold comes 0.02 s late), no warning
    rc, _, err = cli(capsys, "run", p, *o, "--detect-delay", "0.02")
    s = summary(tmp_path / "o")
    assert rc in (0, 1) and s["failures"][0]["detect_delay"] == 0.02 and "warnings" not in s, err
    # the hint's "a settle_timeout longer" is accepted; the locked joint settles at once, so the
    # run ends at 0.52 s before the detection: warned, the reason recorded
    q = arm(tmp_path, "long.yaml", settle_timeout=50.0)
    rc, _, err = cli(capsys, "run", q, *o, "--detect-delay", "40")
    s = summary(tmp_path / "o")
    assert rc in (0, 1), err
    assert s["warnings"] == [
        "failures: joint 'q2' failed at 0.02 s and would be detected at 40.02 s (detect_delay 40 s), after the run "
        "ended at 0.53 s: its response (hold) never happened; allowed: a detect_delay that ends inside the run (the "
        "run ends when the failed joint has settled, or settle_timeout s after the failure)"
    ]


def test_run_plant_refused_in_a_real_process(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "ftqp.cli.main", "run", "humanoid_stand", "--plant", "kinematic", "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "500"},
    )  # fmt: skip
    err = " ".join(r.stderr.split())
    assert r.returncode == 2 and "field 'plant.type': --plant kinematic: controller.level: acceleration" in err, err
    assert not (tmp_path / "o").exists()


# -- ftqp failure-sweep -----------------------------------------------------------------------------


def test_sweep_options_where_they_cannot_apply(tmp_path, capsys):
    p = arm(tmp_path)
    o = ["--times", "1", "--controllers", "qp", "--horizon", "0.05", "--out", tmp_path / "s", "--no-progress"]
    rc, _, err = cli(capsys, "failure-sweep", p, "--joint", "q9", *o)
    assert rc == 2 and "error: --joint q9: unknown joint 'q9'; allowed: the joints of the robot: q1, q2, q3" in err
    rc, _, err = cli(
        capsys, "failure-sweep", p, "--joint", "q2", *o, "--detect-delay", "100", "--settle-timeout", "0.1"
    )
    assert rc == 2 and err.startswith("error: --detect-delay 100: detect_delay 100 s puts the detection"), err
    # the torque plant takes a hold (its default here): the controller brakes every other joint
    oh = [tmp_path / "hold" if a == tmp_path / "s" else a for a in o]
    rc, _, err = cli(  # a short failure window: the hold is what is checked, not its settling
        capsys, "failure-sweep", "humanoid_stand", "--joint", "right_elbow_joint", *oh, "--settle-timeout", "0.2"
    )
    assert rc == 0 and "Traceback" not in err and (tmp_path / "hold" / "sweep.csv").is_file(), err
    o2 = [a for a in o if a != "qp"]
    o2.remove("--controllers")
    rc, _, err = cli(capsys, "failure-sweep", p, "--joint", "q2", "--controllers", "lqr", *o2)
    assert rc == 2 and "unknown controller 'lqr'; allowed: qp, gradient_projection, minimum_norm" in err, err
    rc, _, err = cli(capsys, "failure-sweep", p, "--joint", "q2", *o, "--settle-timeout", "nan")
    assert rc == 2 and "--settle-timeout must be a number of seconds > 0, got nan" in err, err
    rc, _, err = cli(
        capsys, "failure-sweep", p, "--joint", "q2", "--times", "1", "--horizon", "-1", "--out", tmp_path / "s"
    )
    assert rc == 2 and "--horizon must be a number of seconds > 0, got -1" in err, err
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = cli(capsys, "failure-sweep", p, "--joint", "q2", "--times", "1", "--out", f, "--no-progress")
    assert rc == 2 and "exists and is a file" in err, err
    assert not (tmp_path / "s").exists()


# -- ftqp campaign ----------------------------------------------------------------------------------


def test_campaign_options_where_they_cannot_apply(tmp_path, capsys):
    c = tmp_path / "c.yaml"
    c.write_text(yaml.safe_dump({"configs": ["fig6"], "vary": {"horizon": [0.05], "settle_timeout": [0.05]},
                                 "failures": {"joints": ["q2"], "times": [0.05]}}))  # fmt: skip
    rc, _, err = cli(capsys, "campaign", c, "--serial", "--worker-timeout", "3", "--store", tmp_path / "s")
    assert rc == 2 and "--serial runs in this process, without Dask: --worker-timeout cannot apply" in err, err
    with pytest.raises(SystemExit) as ei:
        main(["campaign", str(c), "--serial", "--chunk", "0"])
    assert ei.value.code == 2 and "--chunk: must be a positive integer" in capsys.readouterr().err
    # --chunk and --no-progress take effect in a serial campaign (one run here)
    rc, out, err = cli(capsys, "campaign", c, "--serial", "--chunk", "1", "--store", tmp_path / "s", "--no-progress")
    assert rc == 0 and "1 runs; 0 already in the store" in out and err == "", (out, err)


# -- ftqp render ------------------------------------------------------------------------------------


def test_render_options_where_they_cannot_apply(tmp_path, capsys):
    run_dir = tmp_path / "r"
    assert main(["run", str(arm(tmp_path)), "--horizon", "0.05", "--out", str(run_dir), "--no-progress"]) == 0
    capsys.readouterr()
    small = ["--width", "32", "--height", "24"]
    # a GIF cannot show 60 fps: warned, rendered at 50 (said)
    rc, out, err = cli(capsys, "render", run_dir, "--fps", "60", *small, "--out", tmp_path / "a.gif")
    assert rc == 0 and "warning: --fps 60: a GIF shows at most 50 frames per second" in err, err
    assert "allowed for a GIF: --fps up to 50, or an .mp4" in err and "3 frames, 32×24, 50 fps" in out, out
    rc, out, err = cli(capsys, "render", run_dir, "--fps", "50", *small, "--out", tmp_path / "b.gif", "--no-progress")
    assert rc == 0 and err == "" and "50 fps" in out, (out, err)  # the hint: no warning
    rc, _, err = cli(capsys, "render", run_dir, "--fps", "500", *small, "--out", tmp_path / "c.gif")
    assert rc == 2 and "--fps must be in (0, 120], got 500" in err
    rc, _, err = cli(capsys, "render", run_dir, "--width", "32", "--height", "5000", "--out", tmp_path / "c.gif")
    assert rc == 2 and "--width and --height must be whole numbers of pixels from 16 to 4096, got 32×5000" in err
    rc, _, err = cli(capsys, "render", run_dir, "--beside", tmp_path / "nowhere", "--out", tmp_path / "c.gif")
    assert rc == 2 and f"run folder {tmp_path / 'nowhere'} does not exist" in err
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.csv").write_text("joint\n")
    rc, _, err = cli(capsys, "render", run_dir, "--beside", sweep, "--out", tmp_path / "c.gif")
    assert rc == 2 and "is not a run folder: no summary.json and no trajectory.csv" in err
    assert not (tmp_path / "c.gif").exists()


# -- ftqp bench -------------------------------------------------------------------------------------

#: what each benchmark uses (written here, apart from the CLI's table, so that either can be checked)
USES = {
    "measures": {"--repeat", "--number"},
    "step": {"--repeat", "--number", "--solvers", "--rate-cap"},
    "wholebody": {"--repeat", "--number", "--solvers", "--scaling"},
    "compare": {"--solvers", "--horizon"},
    "physics": {"--repeat", "--number"},
    "campaign": {"--repeat", "--number", "--modes"},
    "wbc": {"--repeat", "--number", "--tsid-python", "--parts"},
}
VALUES = {"--repeat": ["2"], "--number": ["3"], "--solvers": ["daqp"], "--horizon": ["0.1"],
          "--rate-cap": ["0.5"], "--scaling": [], "--tsid-python": [sys.executable], "--parts": [], "--modes": ["serial"]}  # fmt: skip


@pytest.mark.parametrize("which", list(USES))
def test_bench_options_each_benchmark_does_not_use_are_refused(capsys, which):
    from ftqp.cli.bench import _bench_unused

    parser = build_parser()
    for flag, value in VALUES.items():
        argv = ["bench", which, flag, *value]
        if flag in USES[which]:
            _bench_unused(parser.parse_args(argv))  # accepted (it reaches the benchmark)
            continue
        rc, _, err = cli(capsys, *argv)
        assert rc == 2 and f"error: bench {which} does not use {flag}; its options:" in err, err
    # a bad number for an option it uses: refused naming the option, before anything runs
    if "--rate-cap" in USES[which]:
        rc, _, err = cli(capsys, "bench", which, "--rate-cap", "nan")
        assert rc == 2 and "--rate-cap must be a finite number > 0 (rad/s), got nan" in err, err
    if "--horizon" in USES[which]:
        rc, _, err = cli(capsys, "bench", which, "configs/fig5.yaml", "--horizon", "-1")
        assert rc == 2 and "--horizon must be a finite number > 0 (s), got -1" in err, err
    if "--tsid-python" in USES[which]:  # a python without TSID, and no python at all: refused, the venv's recipe
        for py in (sys.executable, str(ROOT / "no-such-python")):
            rc, _, err = cli(capsys, "bench", which, "humanoid", "--tsid-python", py, "--number", "3")
            assert rc == 2 and f"--tsid-python {py}:" in err and "give the python of TSID" in err, err
            assert "tsid==1.10.0" in err, err
        rc, _, err = cli(capsys, "bench", which, "nao")
        assert rc == 2 and "unknown robot nao; allowed: talos, humanoid" in err, err
    if "--modes" in USES[which]:  # a mode it does not know, and none: refused before anything runs
        for bad in ("serial,fast", " , "):
            rc, _, err = cli(capsys, "bench", which, "--modes", bad)
            assert rc == 2 and "allowed: serial, N, N:untuned, N:chunk=K" in err, err


def test_sweep_periodic_stop_where_it_cannot_apply(tmp_path, capsys):
    """--periodic-stop needs a periodic motion: a held, undamped free swing on the servo plant.
    With damping, another response or at the acceleration level it is refused, naming the option;
    what the refusal allows runs (end_reason periodic in sweep.csv)."""
    p = arm(tmp_path)
    o = ["--times", "1", "--controllers", "qp", "--horizon", "0.05", "--no-progress"]
    for extra in (["--damping", "2"], ["--response", "continue"]):
        rc, _, err = cli(
            capsys, "failure-sweep", p, "--joint", "q2", *o, "--out", tmp_path / "x", "--periodic-stop", *extra
        )
        assert rc == 2 and "error: --periodic-stop ends an undamped free swing held still" in err, err
    rc, _, err = cli(
        capsys,
        "failure-sweep",
        "humanoid_stand",
        "--joint",
        "right_elbow_joint",
        *o,
        "--out",
        tmp_path / "x",
        "--periodic-stop",
    )
    assert rc == 2 and "controller.level acceleration" in err, err
    assert not (tmp_path / "x").exists()
    rc, _, err = cli(capsys, "failure-sweep", p, "--joint", "q2", *o, "--out", tmp_path / "ok", "--periodic-stop")
    assert rc == 0, err
    assert "end_reason" in (tmp_path / "ok" / "sweep.csv").read_text().splitlines()[0]
