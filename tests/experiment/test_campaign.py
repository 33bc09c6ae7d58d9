"""Failure campaigns (issue 9): campaign files, run specs and keys, the store, serial and Dask
execution on a real 2-worker LocalCluster, resume after SIGKILL, error rows, the report.

The mechanics tests inject a fast run function (tests/helpers/campaign_fakes.py, ``runner=``); the
physics tests at the end run the real failure sweep on short horizons.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("distributed")

from distributed import LocalCluster

from ftqp.errors import ConfigError, InputError, OutputBusy
from ftqp.experiment.campaign.execute import (
    CACHE_STATS,
    CampaignFailed,
    cached_setup,
    clear_cache,
    execute_group,
    run_campaign,
)
from ftqp.experiment.campaign.schema import load_campaign, parse_campaign
from ftqp.experiment.campaign.spec import RunSpec, groups
from ftqp.experiment.campaign.store import METRICS, Store, read_runs
from tests.helpers import campaign_fakes

ROOT = Path(__file__).resolve().parents[2]
TESTS = Path(__file__).resolve().parent

SMALL = {
    "name": "small",
    "configs": ["fig6"],
    "vary": {"controller.type": ["qp", "minimum_norm"]},
    "failures": {"joints": ["q1", "q2"], "times": [0.1, 0.3, 0.5]},
    "plant": {"type": "mujoco"},
}
#: the columns that must agree between two executions (not wall_s, worker)
SAME = ["key", "controller.type", "config", "joint", "time", "response", "mode", *METRICS, "verdict", "error"]


@pytest.fixture(scope="module", autouse=True)
def _fakes_by_value():
    import cloudpickle

    cloudpickle.register_pickle_by_value(campaign_fakes)  # workers need not import tests/
    yield
    cloudpickle.unregister_pickle_by_value(campaign_fakes)


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


def write(tmp_path: Path, raw: dict, name: str = "c.yaml") -> Path:
    import yaml

    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return p


def sorted_rows(store: Path) -> pd.DataFrame:
    return read_runs(store).sort_values("key").reset_index(drop=True)


# -- campaign files ----------------------------------------------------------------------------------


def test_runs_are_the_product_in_order(tmp_path):
    raw = {**SMALL, "failures": {"joints": ["q1", "q2", "q3"], "times": {"from": 0.5, "to": 9.5, "count": 37}}}
    c = load_campaign(write(tmp_path, raw))
    runs = c.runs()
    assert len(runs) == len(c) == 2 * 3 * 37
    assert c.times[0] == 0.5 and c.times[-1] == 9.5 and len(c.times) == 37  # linspace, both ends, 0.25 s apart
    assert [r.override_dict["controller.type"] for r in runs[:1]] == ["qp"]
    assert (
        runs[0].joint == "q1"
        and runs[37].joint == "q2"
        and runs[111].override_dict == {"controller.type": "minimum_norm"}
    )
    assert len({r.key for r in runs}) == len(runs)
    assert all(r.failure()["response"] == "hold" and r.failure()["mode"] == "free_swinging" for r in runs)


def test_shipped_fig56_campaign_loads():
    c = load_campaign("fig56")
    assert len(c) == 2 * 2 * 3 * 40
    assert [e.given for e in c.configs] == ["fig5", "fig6"]
    assert c.spec.vary == {"controller.type": ["qp", "minimum_norm"]}


BAD = [
    ({"configz": ["fig6"]}, "configz", "allowed keys here: name, description, configs, vary, failures, plant"),
    ({"failures": {"joints": ["q2"], "times": [1.0], "responses": ["hold", "pray"]}}, "failures.responses.1", "'hold'"),
    ({"failures": {"joints": ["q2"], "times": [1.0], "mode": "wobbly"}}, "failures.mode", "free_swinging"),
    ({"failures": {"joints": ["q9"], "times": [1.0]}}, "failures.joints.0", "allowed: q1, q2, q3"),
    ({"failures": {"joints": ["q2"], "times": {"from": 5, "to": 1, "count": 3}}}, "failures.times", "must be >= from"),
    ({"failures": {"joints": ["q2"], "times": [1.0, -1.0]}}, "failures.times", ">= 0"),
    ({"failures": {"joints": ["q2", "q2"], "times": [1.0]}}, "failures.joints", "given twice"),
    ({"vary": {"controller.type": ["qp", "fastest"]}}, "vary.controller.type", "'minimum_norm'"),
    ({"vary": {"controller.typo": ["qp"]}}, "vary.controller.typo", "allowed keys here: type, cost"),
    ({"vary": {"controller.gain": [1.0, -2.0]}}, "vary.controller.gain", "greater than or equal to 0"),
    ({"vary": {"failures.0.at": [1.0]}}, "vary", "failures and plant sections"),
    ({"configs": ["fig6", "nosuchconfig"]}, "configs.1", "shipped: dual_arm_carry, fig10_T3.25"),
    ({"plant": {"type": "newtonian"}}, "plant.type", "'mujoco'"),
]


@pytest.mark.parametrize(("change", "field", "allowed"), BAD, ids=[b[1] + "-" + str(i) for i, b in enumerate(BAD)])
def test_bad_campaign_files_name_file_field_and_allowed(tmp_path, change, field, allowed):
    p = write(tmp_path, {**SMALL, **change})
    with pytest.raises(ConfigError) as e:
        load_campaign(p)
    assert e.value.file == str(p)
    assert e.value.field == field, str(e.value)
    assert allowed in str(e.value)


def test_duplicate_keys_refused(tmp_path):
    p = tmp_path / "dup.yaml"
    p.write_text("name: a\nconfigs: [fig6]\nname: b\nfailures: {joints: [q2], times: [1.0]}\n")
    with pytest.raises(ConfigError, match="duplicate key 'name'"):
        load_campaign(p)


def test_cli_bad_campaign_exit_2(tmp_path, capsys):
    from ftqp.cli.main import main

    p = write(tmp_path, {**SMALL, "vary": {"controller.type": ["qp", "fastest"]}})
    assert main(["campaign", str(p), "--store", str(tmp_path / "s"), "--serial"]) == 2
    err = capsys.readouterr().err
    assert "vary.controller.type" in err and str(p) in err
    assert not (tmp_path / "s").exists()  # nothing ran, nothing written


# -- specs and keys ---------------------------------------------------------------------------------


def test_spec_serialises_and_key_is_stable_across_processes():
    c = parse_campaign(SMALL)
    specs = c.runs()
    s = specs[4]
    assert RunSpec.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert pickle.loads(pickle.dumps(s)) == s and pickle.loads(pickle.dumps(s)).key == s.key
    code = (
        "from ftqp.experiment.campaign.schema import parse_campaign; import json, sys; "
        f"print(json.dumps([r.key for r in parse_campaign({SMALL!r}).runs()]))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True, cwd=ROOT)
    assert json.loads(out.stdout) == [r.key for r in specs]
    # the key changes with any part of the spec
    other = RunSpec.make(s.config, s.config_path, s.config_digest, s.override_dict, s.plant_dict,
                         joint=s.joint, time=s.time + 1e-9, response=s.response, mode=s.mode)  # fmt: skip
    assert other.key != s.key


def test_groups_share_a_base_and_respect_chunk():
    specs = parse_campaign(SMALL).runs()
    gs = groups(specs, chunk=4)
    assert sorted(s.key for g in gs for s in g.specs) == sorted(s.key for s in specs)
    assert all(len(g) <= 4 and len({s.base_key for s in g.specs}) == 1 for g in gs)
    assert len({g.first.base_key for g in gs}) == 2  # qp and minimum_norm


# -- execution ----------------------------------------------------------------------------------------


def test_serial_equals_dask_with_error_rows_and_rerun_skips(tmp_path, cluster):
    c = parse_campaign(SMALL)
    s1, s2 = tmp_path / "serial", tmp_path / "dask"
    r1 = run_campaign(c, s1, serial=True, runner=campaign_fakes.fake_runner, progress=False)
    r2 = run_campaign(c, s2, scheduler=cluster.scheduler_address, runner=campaign_fakes.fake_runner, progress=False)
    a, b = sorted_rows(s1), sorted_rows(s2)
    assert len(a) == len(b) == len(c) == 12 and a["key"].is_unique
    pd.testing.assert_frame_equal(a[SAME], b[SAME])
    assert set(a["worker"]) == {"serial"} and all(w.startswith("tcp://") for w in b["worker"])
    # the runs at t = 0.3 raise: error rows (with the message), the rest of their groups are results
    err = a[a["time"] == 0.3]
    assert len(err) == 4 and set(err["verdict"]) == {"error"} and err["error"].str.contains("fake failure").all()
    assert (a[a["time"] != 0.3]["error"] == "").all() and a[a["time"] != 0.3]["peak_ee_displacement"].notna().all()
    assert r1.errors == r2.errors == 4 and r1.computed == 12 and r1.missing == 0
    report = (s1 / "report.md").read_text()
    assert "error rows: 4" in report and "fake failure" in report and "paired by config" in report
    assert (s1 / "plots" / "fig6_q1.png").stat().st_size > 1000
    # rerun into the same store: everything skipped, nothing recomputed, the rows unchanged
    r3 = run_campaign(c, s1, serial=True, runner=campaign_fakes.fake_runner, progress=False)
    assert (r3.skipped, r3.computed) == (12, 0)
    pd.testing.assert_frame_equal(sorted_rows(s1), a)


KILL = textwrap.dedent(
    """
    import sys, cloudpickle
    from tests.helpers import campaign_fakes
    from ftqp.experiment.campaign.schema import parse_campaign
    from ftqp.experiment.campaign.execute import run_campaign
    run_campaign(parse_campaign({raw!r}), sys.argv[1], serial=True, runner=campaign_fakes.blocking_runner,
                 chunk=1, flush_rows=2, flush_seconds=1e9, progress=False)
    """
)


def test_killed_campaign_resumes_every_key_once(tmp_path, cluster):
    """The kill lands mid-run by construction: the child's runner blocks on its 5th run after
    saying so on stdout (tests/helpers/campaign_fakes.blocking_runner), when 4 rows are stored (two
    parts of 2, nothing buffered); it is killed there, and the resume computes the other 16."""
    raw = {**SMALL, "failures": {"joints": ["q1", "q2"], "times": [0.1, 0.2, 0.4, 0.5, 0.6]}}
    c = parse_campaign(raw)
    store = tmp_path / "s"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)]), campaign_fakes.BLOCK_AFTER: "4"}
    proc = subprocess.Popen(
        [sys.executable, "-c", KILL.format(raw=raw), str(store)], env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True
    )
    out = []
    for line in proc.stdout:  # until the runner blocks (or the child exits without blocking)
        out.append(line)
        if line.strip() == campaign_fakes.BLOCKED:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    proc.stdout.close()
    assert out and out[-1].strip() == campaign_fakes.BLOCKED, out
    before = sorted_rows(store)
    assert len(before) == 4 and len(list((store / "runs.parquet").glob("part-*.parquet"))) == 2
    res = run_campaign(c, store, scheduler=cluster.scheduler_address, runner=campaign_fakes.fake_runner, progress=False)
    after = sorted_rows(store)
    assert res.skipped == len(before) and res.computed == len(c) - len(before) == 16
    assert len(after) == len(c) and after["key"].is_unique
    assert set(after["key"]) == {s.key for s in c.runs()}
    kept = after[after["key"].isin(before["key"])].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept, before)  # stored rows kept, not recomputed (same worker, wall_s)


def test_unbuildable_config_gives_error_rows(tmp_path):
    cfg = (
        (ROOT / "configs" / "fig6.yaml")
        .read_text()
        .replace("robot: robots/planar3.yaml", f"robot: {ROOT}/configs/robots/planar3.yaml")
    )
    task = tmp_path / "far.yaml"
    task.write_text((ROOT / "tasks" / "horizontal_line.yaml").read_text().replace("-1.9", "-9.5"))
    (tmp_path / "far_fig6.yaml").write_text(cfg.replace("task: ../tasks/horizontal_line.yaml", f"task: {task}"))
    raw = {**SMALL, "configs": ["far_fig6.yaml", "fig6"], "failures": {"joints": ["q2"], "times": [0.1, 0.5]}}
    c = load_campaign(write(tmp_path, raw))  # valid: the unreachable start is found when it is built
    clear_cache()
    res = run_campaign(c, tmp_path / "s", serial=True, runner=campaign_fakes.setup_runner, progress=False)
    rows = read_runs(tmp_path / "s")
    bad = rows[rows["config"] == "far_fig6.yaml"]
    assert len(rows) == 8 and len(bad) == 4 and res.errors == 4
    assert bad["error"].str.contains("not reachable").all() and (bad["verdict"] == "error").all()
    assert (rows[rows["config"] == "fig6"]["error"] == "").all()
    # each base built once per process: 2 configs x 2 controllers, the rest from the cache
    assert CACHE_STATS["builds"] == 4


def test_worker_cache_gives_fresh_copies():
    c = parse_campaign({**SMALL, "vary": {"controller.type": ["qp"]}})
    clear_cache()
    spec = c.runs()[0]
    a, b = cached_setup(spec), cached_setup(spec)
    assert (CACHE_STATS["builds"], CACHE_STATS["hits"]) == (1, 1)
    assert a is not b and a.controller is not b.controller and (a.q0 == b.q0).all()


def test_a_group_that_raises_isolates_its_runs():
    specs = parse_campaign(SMALL).runs()
    g = groups([s for s in specs if s.joint == "q1"][:3], chunk=3)[0]  # t = 0.1, 0.3, 0.5
    rows = execute_group(g, campaign_fakes.fake_runner)
    assert [r["error"] != "" for r in rows] == [False, True, False]
    assert rows[1]["error"] == "ValueError: fake failure at t = 0.3" and rows[1]["verdict"] == "error"


# -- the store ------------------------------------------------------------------------------------


def test_store_lock_and_foreign_folders(tmp_path):
    vary = SMALL["vary"]
    with Store(tmp_path / "s", vary, {"name": "a"}), pytest.raises(OutputBusy, match="in use"):
        Store(tmp_path / "s", vary, {"name": "a"}).open()
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("x")
    with pytest.raises(InputError, match="not a campaign store"):
        Store(foreign, vary).open()
    with Store(tmp_path / "s", vary, {"name": "a"}) as st:
        st.add([{"key": "k1", "controller.type": "qp", "config": "fig6"}])
    with pytest.raises(InputError, match=r"other|columns"):
        Store(tmp_path / "s", {"horizon": [1.0]}, {"name": "b"}).open()


def test_store_writes_parts_atomically_as_results_arrive(tmp_path):
    now = [100.0]  # the store's clock, advanced by hand
    with Store(tmp_path / "s", {}, flush_rows=3, flush_seconds=0.25, clock=lambda: now[0]) as st:
        st.add([{"key": f"k{i}"} for i in range(3)])  # 3 rows: a part at once
        assert len(list((tmp_path / "s" / "runs.parquet").glob("part-*.parquet"))) == 1
        st.add([{"key": "k3"}])
        assert st.keys() == {"k0", "k1", "k2"}
        now[0] += 0.125  # (steps exact in binary: 100.25 - 100 is 0.25)
        st.tick()  # the oldest has waited less than flush_seconds: still buffered
        assert st.keys() == {"k0", "k1", "k2"}
        now[0] += 0.125
        st.tick()  # the oldest waited flush_seconds: written
        assert st.keys() == {"k0", "k1", "k2", "k3"}
        (tmp_path / "s" / "runs.parquet" / ".part-x.parquet.tmp").write_bytes(b"half a file")
        assert len(pd.read_parquet(tmp_path / "s" / "runs.parquet")) == 4  # dot files are not read
    with Store(tmp_path / "s", {}):
        assert not list((tmp_path / "s" / "runs.parquet").glob(".*.tmp"))  # leftovers removed


def test_no_cluster_is_campaign_failed(tmp_path):
    c = parse_campaign({**SMALL, "failures": {"joints": ["q2"], "times": [0.1]}})
    with pytest.raises(CampaignFailed, match="cannot connect"):
        run_campaign(
            c, tmp_path / "s", scheduler="tcp://127.0.0.1:9", runner=campaign_fakes.fake_runner, progress=False,
            connect_timeout=1.0,
        )  # fmt: skip


def test_bench_campaign_on_a_local_cluster_of_two_workers():
    """Also the default path of run_campaign: a LocalCluster of `workers` processes."""
    from ftqp.bench.campaign import bench_campaign, format_markdown
    from ftqp.files import strictjson

    c = parse_campaign({**SMALL, "failures": {"joints": ["q2"], "times": [0.1, 0.2, 0.4, 0.5]}})
    r = bench_campaign(c, modes=["serial", 2], runner=campaign_fakes.fake_runner, chunk=2)
    assert [x["mode"] for x in r["results"]] == ["serial", "LocalCluster(2)"]
    assert all(x["runs"] == 8 and x["errors"] == 0 and x["runs_per_minute"] > 0 for x in r["results"])
    assert r["results"][1]["same_as_serial"] is True and r["machine"]["cpu"] and r["machine"]["host"]["cores"]
    assert strictjson.loads(strictjson.dumps(r))["benchmark"] == "campaign"
    assert "| LocalCluster(2) | 2 | 8 | 0 |" in format_markdown(r)


# -- the real failure sweep (short horizons) ------------------------------------------------------

PHYSICS = {
    "name": "physics",
    "configs": ["fig6"],
    "vary": {"controller.type": ["qp", "minimum_norm"], "horizon": [1.0], "settle_timeout": [1.0]},
    "failures": {"joints": ["q2"], "times": [0.3, 0.6], "damping": 5.0},
    "plant": {"type": "mujoco"},
}


def test_real_sweep_serial_equals_dask_and_the_sweep_itself(tmp_path, cluster):
    from ftqp.experiment.campaign.schema import run_config_raw
    from ftqp.experiment.config import parse_config
    from ftqp.experiment.sweep import failure_sweep

    c = parse_campaign(PHYSICS)
    clear_cache()
    run_campaign(c, tmp_path / "serial", serial=True, progress=False)
    assert CACHE_STATS["builds"] == 2  # one build per controller, in this process
    run_campaign(c, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    a, b = sorted_rows(tmp_path / "serial"), sorted_rows(tmp_path / "dask")
    cols = [*SAME, "horizon", "settle_timeout"]
    assert len(a) == 4 and (a["error"] == "").all()
    pd.testing.assert_frame_equal(a[cols], b[cols])  # bit for bit
    # the rows are the failure sweep's own results for the same config
    path = ROOT / "configs" / "fig6.yaml"
    for ctrl in ("qp", "minimum_norm"):
        cfg = parse_config(
            run_config_raw(path, {"controller.type": ctrl, "horizon": 1.0, "settle_timeout": 1.0}, PHYSICS["plant"]),
            path,
            path.parent,
        )
        want = failure_sweep(cfg, "q2", [0.3, 0.6], controllers=[ctrl], damping=5.0)
        got = a[a["controller.type"] == ctrl].sort_values("time")
        for w, (_, g) in zip(want, got.iterrows()):
            assert [g[m] for m in ("peak_ee_displacement", "settled_angle", "first_acceleration")] == [
                w["peak_ee_displacement"], w["settled_angle"], w["first_acceleration"]
            ]  # fmt: skip
            assert g["verdict"] == w["verdict"]


def test_bench_campaign_times_the_same_runs_physics_alone(tmp_path):
    """``ftqp bench campaign``'s physics pass runs the campaign's tasks as it does (each from t = 0)
    and replays their physics: every run of the campaign, at least its nominal steps, and each
    mode's ratio to that time."""
    from ftqp.bench.campaign import bench_campaign, physics_only

    c = parse_campaign(PHYSICS)
    clear_cache()
    phys = physics_only(c, chunk=8)
    assert phys["runs"] == len(c) == 4 and phys["physics_s"] > 0
    assert phys["steps"] >= 2 * round(0.6 / 0.001)  # each controller's task runs its nominal path to 0.6 s
    one = physics_only(c, chunk=1)  # a task per run: every run's nominal from t = 0 again
    assert one["runs"] == 4 and one["steps"] - phys["steps"] == 2 * round(0.3 / 0.001)
    r = bench_campaign(c, modes=["serial"], physics=True)
    (res,) = r["results"]
    assert res["ratio_to_physics"] == res["wall_s"] / res["physics_s"] and len(r["physics"]) == 1


def test_cli_campaign_with_the_real_sweep_and_an_unbuildable_config(tmp_path, capsys):
    from ftqp.cli.main import main

    far_task = tmp_path / "far.yaml"
    far_task.write_text((ROOT / "tasks" / "horizontal_line.yaml").read_text().replace("-1.9", "-9.5"))
    cfg = (ROOT / "configs" / "fig6.yaml").read_text()
    cfg = cfg.replace("robot: robots/planar3.yaml", f"robot: {ROOT}/configs/robots/planar3.yaml")
    (tmp_path / "far_fig6.yaml").write_text(cfg.replace("task: ../tasks/horizontal_line.yaml", f"task: {far_task}"))
    raw = {**PHYSICS, "configs": ["far_fig6.yaml", "fig6"], "vary": {**PHYSICS["vary"], "controller.type": ["qp"]}}
    p = write(tmp_path, raw)
    assert main(["campaign", str(p), "--store", str(tmp_path / "s"), "--serial", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "4 runs" in out and "2 error rows" in out
    rows = read_runs(tmp_path / "s")
    bad = rows[rows["config"] == "far_fig6.yaml"]
    assert len(rows) == 4 and len(bad) == 2 and bad["error"].str.contains("not reachable").all()
    good = rows[rows["config"] == "fig6"]
    assert (good["error"] == "").all() and (good["peak_ee_displacement"] > 0).all()
    # run again: everything is there already
    assert main(["campaign", str(p), "--store", str(tmp_path / "s"), "--serial", "--no-progress"]) == 0
    assert "4 already in the store (skipped), 0 computed" in capsys.readouterr().out
