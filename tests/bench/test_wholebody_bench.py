"""``ftqp bench wholebody``: mink's problem is ftqp's ``minimum_norm`` problem (the same velocity at ftqp's own
closed-loop states, also with each limit active), the result's structure, the scaling problems, and the
CLI's errors. Small counts; no timing assertions."""

from __future__ import annotations

import json
import math
import re

import mujoco
import numpy as np
import pytest
import qpsolvers

from ftqp.bench.wholebody import (
    WholeBodyPair,
    bench_scaling,
    bench_wholebody,
    format_markdown,
    load_wholebody,
    wholebody_configs,
)
from ftqp.bench.wholebody_models import floating_split, generated_config
from ftqp.cli.main import main
from ftqp.errors import ConfigError, InputError
from ftqp.experiment.config import parse_config
from ftqp.schema import read_yaml
from tests.conftest import ROBOTS, ROOT

TOL = 1e-6  #: rad/s, m/s


def _u(ctrl, v: np.ndarray) -> np.ndarray:
    """ftqp's u (base linear velocity in the base frame) of a qvel at the controller's last kinematics."""
    u = np.array(v, dtype=float)
    wb = ctrl.wb
    if wb.free_dof >= 0:
        a = wb.free_dof
        u[a : a + 3] = wb.base_rotation().T @ v[a : a + 3]
    return u


def _active(pair: WholeBodyPair) -> dict[str, int]:
    """How many states have a bound / an inequality row of ftqp's minimum_norm QP active at its solution."""
    base = pair.baseline.controller
    out = {"bound": 0, "row": 0}
    for state in pair.states:
        u = _u(base, base.step(*state))
        qp = base.qp
        out["bound"] += bool(np.any((u <= qp.lb + 1e-9) | (u >= qp.ub - 1e-9)))
        out["row"] += bool(qp.p and np.any(qp.G @ u >= qp.h - 1e-9))
    return out


def _same(pair: WholeBodyPair) -> float:
    r = pair.check()
    assert r["mink_error"] is None and r["minimum_norm_infeasible_steps"] == 0, r
    # not vacuous: the steps move the robot
    assert max(float(np.max(np.abs(pair.mink_step(s)))) for s in pair.states) > 1e-3
    return r["max_velocity_difference"]


def test_shipped_wholebody_configs_are_found():
    names = {p.stem for p in wholebody_configs()}
    assert {"humanoid_reach", "dual_arm_carry"} <= names and "fig5" not in names


@pytest.mark.parametrize("name", ["humanoid_reach", "dual_arm_carry"])
def test_mink_step_is_ftqp_minimum_norm_step(name):
    pair = WholeBodyPair(load_wholebody(name), "daqp", states=30)
    assert _same(pair) <= TOL


def _dual_arm_with_narrow_joint(tmp_path):
    """dual_arm_carry on a copy of the model whose left shoulder roll may move ±1e-4 rad about the start."""
    xml = (ROBOTS / "dual_arm.xml").read_text()
    xml, n = re.subn(
        r'(name="left_shoulder_roll_joint" class="shoulder_roll") range="[^"]*"', r'\1 range="0.0999 0.1001"', xml
    )
    assert n == 1
    (tmp_path / "dual_arm.xml").write_text(xml)
    raw = read_yaml(ROOT / "configs" / "dual_arm_carry.yaml", "run config")
    raw["robot"] = str(tmp_path / "dual_arm.xml")
    return parse_config(raw)


@pytest.mark.parametrize("case", ["base_velocity_limit", "com_support", "joint_limit", "rate_cap"])
def test_mink_step_is_ftqp_step_with_limits_active(case, tmp_path):
    """Each limit binds at some states, and the two problems still give the same velocity."""
    if case == "joint_limit":
        cfg = _dual_arm_with_narrow_joint(tmp_path)
    elif case == "rate_cap":
        # a soft posture 0.2 rad away pulls at K·0.2 = 2 rad/s against a 0.5 rad/s cap (soft: stays feasible)
        raw = read_yaml(ROOT / "configs" / "dual_arm_carry.yaml", "run config")
        model = mujoco.MjModel.from_xml_path(str(ROBOTS / "dual_arm.xml"))
        target = [float(x) + 0.2 for x in model.key_qpos[0]]
        raw["robot"] = str(ROBOTS / "dual_arm.xml")
        raw["tasks"].append({"type": "posture", "name": "posture", "weight": 1.0, "target": target})
        raw["controller"]["rate_cap"] = 0.5
        cfg = parse_config(raw)
    else:
        cfg = load_wholebody("humanoid_reach")
        if case == "base_velocity_limit":
            cfg.controller.base_velocity_limit.linear = 0.02
        else:
            cfg.limits[0].margin = 0.075
    pair = WholeBodyPair(cfg, "daqp", states=40)
    active = _active(pair)
    assert active["row" if case == "com_support" else "bound"] > 0, active
    assert _same(pair) <= TOL


def test_bench_wholebody_structure():
    r = bench_wholebody(["dual_arm_carry"], ["daqp"], repeat=2, number=3, states=3)
    assert r["benchmark"] == "wholebody" and r["machine"]["versions"]["mink"] != "not installed"
    assert r["machine"]["solver_versions"]["daqp"] and r["machine"]["load_average"]
    assert r["settings"]["repeat"] == 2 and r["settings"]["number"] == 3 and r["settings"]["states"] == 3
    (row,) = r["results"]
    assert (row["config"], row["n"], row["solver"], row["hard_rows"]) == ("dual_arm_carry", 14, "daqp", 6)
    assert len(row["ftqp_runs_us"]) == len(row["mink_runs_us"]) == 2
    for key in ("ftqp_us", "mink_us", "ratio"):
        assert math.isfinite(row[key]) and row[key] > 0, key
    assert row["max_velocity_difference"] <= TOL and row["mink_error"] is None
    assert "| dual_arm_carry | 14 | 6 | daqp |" in format_markdown(r) and "no fault term" in format_markdown(r)
    json.dumps(r)


def test_bench_wholebody_skips_a_shipped_config_that_does_not_build(monkeypatch, tmp_path):
    """By default (no configs named) a shipped config whose robot is not installed is left out, with the reason."""
    import ftqp.bench.wholebody as bw

    raw = (ROOT / "configs" / "dual_arm_carry.yaml").read_text()
    bad = tmp_path / "needs_a_robot.yaml"
    bad.write_text(raw.replace("robot: robots/dual_arm.xml", "robot: robots/not_installed.xml"))
    monkeypatch.setattr(bw, "wholebody_configs", lambda: [bad, ROOT / "configs" / "dual_arm_carry.yaml"])
    r = bench_wholebody(None, ["daqp"], repeat=1, number=1, states=1)
    assert [x["config"] for x in r["results"]] == ["dual_arm_carry"]
    (sk,) = r["skipped"]
    assert "needs_a_robot" in sk["config"] and sk["reason"]
    assert "Skipped" in format_markdown(r)
    with pytest.raises(ConfigError):
        bench_wholebody([bad], ["daqp"], repeat=1, number=1, states=1)


def test_bench_scaling_rows():
    r = bench_scaling([7, 21], "daqp", repeat=1, number=2, states=2)
    rows = {(x["family"], x["config"]): x for x in r["results"]}
    assert {("arm", "arm7"), ("floating", "floating21"), ("real", "panda"), ("real", "humanoid_reach")} <= set(rows)
    assert [x["n"] for x in r["results"]] == sorted(x["n"] for x in r["results"])
    for x in r["results"]:
        assert x["max_velocity_difference"] <= TOL and x["ratio"] > 0, x
    md = format_markdown(r)
    assert "| 21 | floating21 | floating |" in md and "| 7 | panda | real |" in md


@pytest.mark.parametrize("nv", range(7, 45))
def test_generated_models_have_the_asked_nv(nv, tmp_path):
    family, raw = generated_config(nv, tmp_path)
    path = raw["robot"]["path"] if family == "floating" else raw["robot"]
    model = mujoco.MjModel.from_xml_path(path)
    assert model.nv == nv and family == ("arm" if nv <= 20 else "floating")
    if family == "floating":
        assert sum(floating_split(nv)) + 18 == nv and len(raw["measure"]["joints"]) == min(7, floating_split(nv)[0])


def test_bench_scaling_rejects_nv_outside_the_range():
    with pytest.raises(InputError, match="7 … 44"):
        bench_scaling([6, 45], repeat=1, number=1)


# -- the CLI ------------------------------------------------------------------------------------------


def _cli_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "Traceback" not in err
    return " ".join(err.split())


def test_cli_refuses_an_arm_config(capsys):
    err = _cli_error(capsys, ["bench", "wholebody", "configs/fig5.yaml"])
    assert "arm config" in err and "ftqp bench step" in err


def test_cli_refuses_a_missing_file(capsys, tmp_path):
    err = _cli_error(capsys, ["bench", "wholebody", str(tmp_path / "none.yaml")])
    assert "does not exist" in err and "humanoid_reach" in err


def test_cli_refuses_an_unknown_solver(capsys):
    err = _cli_error(capsys, ["bench", "wholebody", "humanoid_reach", "--solvers", "no_such_solver"])
    assert "not installed" in err and "daqp" in err


def test_cli_refuses_a_solver_mink_does_not_have(capsys, monkeypatch):
    monkeypatch.setattr(qpsolvers, "available_solvers", [s for s in qpsolvers.available_solvers if s != "daqp"])
    from ftqp.solvers import registry

    monkeypatch.setattr(registry, "available_solvers", lambda: ["daqp", *qpsolvers.available_solvers])
    err = _cli_error(capsys, ["bench", "wholebody", "humanoid_reach", "--solvers", "daqp"])
    assert "mink solves through qpsolvers" in err and "no solver daqp" in err and "allowed" in err


def test_cli_scaling_takes_no_configs_and_one_solver(capsys):
    err = _cli_error(capsys, ["bench", "wholebody", "humanoid_reach", "--scaling"])
    assert "takes no configs" in err
    err = _cli_error(capsys, ["bench", "wholebody", "--scaling", "--solvers", "daqp,quadprog"])
    assert "one solver" in err


def test_cli_wholebody_writes_json_and_markdown(capsys, tmp_path):
    out = tmp_path / "wb"
    argv = ["bench", "wholebody", "dual_arm_carry", "--repeat", "1", "--number", "2", "--out", str(out)]
    assert main(argv) == 0
    data = json.loads((out / "wholebody.json").read_text())
    assert data["results"][0]["config"] == "dual_arm_carry" and data["results"][0]["max_velocity_difference"] <= TOL
    assert "| dual_arm_carry |" in (out / "wholebody.md").read_text()
