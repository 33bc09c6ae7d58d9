"""Campaign inputs that must be refused before anything runs, and the waits that must end (issue 18).

* every field of the campaign schema has a bad-value case (the models are walked, so a new field
  cannot be added without one) and each gives ftqp's field-level message, never pydantic's report;
* failure times past the horizon or off the physics timestep grid, and ``tasks:`` configs, are
  refused naming the campaign file and field, in the file's seconds;
* a damaged store part is an input error naming the file, and ``--skip-damaged`` moves it aside;
* a store in use waits at most ``--lock-timeout``; a scheduler that accepts and never answers is
  given up after ``--connect-timeout``.

Every "allowed: ..." hint is followed by a case that does what it says and is accepted. The CLI
cases are real processes (``python -m ftqp.cli.main campaign ...``).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from ftqp.errors import ConfigError, InputError, OutputBusy
from ftqp.experiment.campaign.execute import CONNECT_TIMEOUT, WORKER_TIMEOUT, run_campaign
from ftqp.experiment.campaign.schema import CampaignSpec, FailuresSpec, TimesRange, load_campaign
from ftqp.experiment.campaign.store import LOCK_TIMEOUT, DamagedStore, Store, read_runs
from tests.helpers import campaign_fakes

ROOT = Path(__file__).resolve().parents[2]

SMALL = {
    "name": "small",
    "configs": ["fig6"],
    "vary": {"controller.type": ["qp", "minimum_norm"]},
    "failures": {"joints": ["q1", "q2"], "times": [0.1, 0.3, 0.5]},
    "plant": {"type": "mujoco"},
}
#: a real campaign of two short runs, the second at the end of its 1 s horizon
REAL = {
    "name": "real",
    "configs": ["fig6"],
    "vary": {"horizon": [1.0], "settle_timeout": [1.0]},
    "failures": {"joints": ["q2"], "times": [0.5, 1.0]},
    "plant": {"type": "mujoco"},
}


def write(tmp_path: Path, raw: dict, name: str = "c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return p


def refused(tmp_path: Path, raw: dict) -> ConfigError:
    p = write(tmp_path, raw)
    with pytest.raises(ConfigError) as e:
        load_campaign(p)
    assert e.value.file == str(p)
    return e.value


def cli(*args: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "500", "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "ftqp.cli.main", "campaign", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def one_line(text: str) -> str:
    return " ".join(text.split())


# -- every field of the campaign schema --------------------------------------------------------------

#: (model, field) -> (the campaign with a bad value there, the field the error must name)
FIELD_CASES = {
    (CampaignSpec, "name"): ({**SMALL, "name": 5}, "name"),
    (CampaignSpec, "description"): ({**SMALL, "description": ["a"]}, "description"),
    (CampaignSpec, "configs"): ({**SMALL, "configs": []}, "configs"),
    (CampaignSpec, "vary"): ({**SMALL, "vary": {"controller.type": []}}, "vary"),
    (CampaignSpec, "failures"): ({**SMALL, "failures": "soon"}, "failures"),
    (CampaignSpec, "plant"): ({**SMALL, "plant": {"type": "mujoco", "timestep": float("nan")}}, "plant.timestep"),
    (FailuresSpec, "joints"): ({**SMALL, "failures": {"joints": [], "times": [1.0]}}, "failures.joints"),
    (FailuresSpec, "times"): ({**SMALL, "failures": {"joints": ["q2"], "times": "soon"}}, "failures.times"),
    (FailuresSpec, "responses"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": [1.0], "responses": ["pray"]}},
        "failures.responses.0",
    ),
    (FailuresSpec, "mode"): ({**SMALL, "failures": {"joints": ["q2"], "times": [1.0], "mode": 3}}, "failures.mode"),
    (FailuresSpec, "damping"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": [1.0], "damping": float("nan")}},
        "failures.damping",
    ),
    (FailuresSpec, "detect_delay"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": [1.0], "detect_delay": float("inf")}},
        "failures.detect_delay",
    ),
    (FailuresSpec, "periodic_stop"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": [1.0], "periodic_stop": "sometimes"}},
        "failures.periodic_stop",
    ),
    (TimesRange, "start"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": {"from": float("nan"), "to": 1.0, "count": 2}}},
        "failures.times.from",
    ),
    (TimesRange, "to"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": {"from": 0.0, "to": float("inf"), "count": 2}}},
        "failures.times.to",
    ),
    (TimesRange, "count"): (
        {**SMALL, "failures": {"joints": ["q2"], "times": {"from": 0.0, "to": 1.0, "count": 0}}},
        "failures.times.count",
    ),
}


def test_every_field_of_the_campaign_schema_has_a_bad_value_case():
    from ftqp.schema import _models

    models = _models(CampaignSpec).values()  # walked: a new nested model's fields count too
    fields = {(m, f) for m in models for f in m.model_fields}
    assert fields == set(FIELD_CASES), "a field of the campaign schema has no bad-value case in FIELD_CASES"


@pytest.mark.parametrize(("key", "case"), list(FIELD_CASES.items()), ids=[f"{m.__name__}.{f}" for m, f in FIELD_CASES])
def test_a_bad_value_names_file_and_field_without_pydantic_text(tmp_path, key, case):
    raw, field = case
    e = refused(tmp_path, raw)
    assert e.field == field, str(e)
    assert "validation error" not in str(e) and "pydantic" not in str(e), str(e)


def test_non_finite_damping_says_what_is_allowed(tmp_path):
    e = refused(tmp_path, {**SMALL, "failures": {"joints": ["q2"], "times": [1.0], "damping": float("nan")}})
    assert "got nan; allowed: a finite number >= 0" in str(e)


# -- failure times: inside the run, on the timestep grid ------------------------------------------


def test_a_time_past_the_path_is_refused_in_the_files_seconds(tmp_path):
    e = refused(tmp_path, {**SMALL, "failures": {"joints": ["q2"], "times": [5.0, 12.0]}})
    assert e.field == "failures.times.1"
    assert (
        "12 s is past the end of the run of config fig6 (its path's duration, 10 s); allowed: times from 0 to 10 s"
        in str(e)
    )
    # the hint: times from 0 to 10 s, the end included
    assert (
        len(load_campaign(write(tmp_path, {**SMALL, "failures": {"joints": ["q2"], "times": [0.0, 5.0, 10.0]}}))) == 6
    )


def test_a_varied_horizon_counts_and_a_time_at_it_runs(tmp_path):
    e = refused(tmp_path, {**REAL, "failures": {"joints": ["q2"], "times": [0.5, 1.5]}})
    assert e.field == "failures.times.1"
    assert "1.5 s is past the end of the run of config fig6 (horizon = 1 s, from vary.horizon)" in str(e)
    assert "allowed: times from 0 to 1 s" in str(e)
    # the hint, run for real: a failure at the horizon itself is a normal row
    res = run_campaign(load_campaign(write(tmp_path, REAL)), tmp_path / "s", serial=True, progress=False, report=False)
    rows = read_runs(tmp_path / "s")
    assert res.errors == 0 and sorted(rows["time"]) == [0.5, 1.0] and (rows["error"] == "").all()


def test_a_time_off_the_timestep_grid_is_refused_and_the_hint_is_accepted(tmp_path):
    e = refused(tmp_path, {**SMALL, "failures": {"joints": ["q2"], "times": [0.3125]}})
    assert e.field == "failures.times.0"
    assert str(e).endswith(
        "0.3125 s is not on the physics timestep grid of config fig6 (plant.timestep = 0.001 s); "
        "allowed: multiples of 0.001 s, e.g. 0.312 or 0.313"
    )
    for t in (0.312, 0.313):
        assert len(load_campaign(write(tmp_path, {**SMALL, "failures": {"joints": ["q2"], "times": [t]}}))) == 2
    # another timestep: its own grid
    coarse = {**SMALL, "plant": {"type": "mujoco", "timestep": 0.005}, "failures": {"joints": ["q2"], "times": [0.312]}}
    e = refused(tmp_path, coarse)
    assert "plant.timestep = 0.005 s); allowed: multiples of 0.005 s, e.g. 0.31 or 0.315" in str(e)
    assert len(load_campaign(write(tmp_path, {**coarse, "failures": {"joints": ["q2"], "times": [0.31]}}))) == 2


def test_time_ranges_are_checked_end_by_end_and_by_spacing(tmp_path):
    def rng(a, b, n):
        return {**SMALL, "failures": {"joints": ["q2"], "times": {"from": a, "to": b, "count": n}}}

    e = refused(tmp_path, rng(0.25, 19.75, 16))
    assert e.field == "failures.times.to" and "to = 19.75 s is past the end" in str(e) and "allowed: to <= 10" in str(e)
    assert len(load_campaign(write(tmp_path, rng(0.25, 10.0, 16)))) == 32
    e = refused(tmp_path, rng(0.3125, 9.6875, 16))
    assert e.field == "failures.times.from" and "allowed: a multiple of 0.001 s, e.g. 0.312 or 0.313" in str(e)
    e = refused(tmp_path, rng(0.25, 9.75, 16))
    assert e.field == "failures.times.count"
    assert "{from: 0.25, to: 9.75, count: 16} spaces the times 0.633333333 s apart" in str(e)
    assert str(e).endswith("allowed: a count with (to - from) / (count - 1) a multiple of 0.001 s, e.g. count: 20")
    assert load_campaign(write(tmp_path, rng(0.25, 9.75, 20))).times[:2] == [0.25, 0.75]


def test_the_shipped_campaign_times_are_on_the_grid():
    c = load_campaign("fig56")
    assert c.times[0] == 0.125 and c.times[-1] == 9.875


# -- tasks: configs and floating bases ---------------------------------------------------------------


def test_a_floating_base_config_is_refused_before_anything_runs(tmp_path):
    raw = {"name": "wb", "configs": ["fig6", "humanoid_reach"], "failures": {"joints": ["q2"], "times": [1.0]}}
    e = refused(tmp_path, raw)
    assert e.field == "configs.1"
    assert "config humanoid_reach drives a floating-base robot" in str(e) and "controller.level" in str(e)
    assert str(e).endswith(
        "allowed: configs of fixed-base robots (e.g. the shipped fig5, fig6 and dual_arm_carry) or "
        "acceleration-level configs (e.g. humanoid_reach_physics)"
    )
    # the hints
    ok = load_campaign(write(tmp_path, {**raw, "configs": ["fig5", "fig6"]}))
    assert [c.given for c in ok.configs] == ["fig5", "fig6"]
    arms = {"configs": ["dual_arm_carry"], "failures": {"joints": ["left_elbow_joint"], "times": [1.0]}}
    assert [c.given for c in load_campaign(write(tmp_path, arms, "da.yaml")).configs] == ["dual_arm_carry"]
    legs = {
        "configs": ["humanoid_reach_physics"],
        "failures": {"joints": ["right_elbow_joint"], "times": [1.0], "responses": ["continue"]},
        "plant": {"type": "mujoco", "actuation": "torque"},
    }
    assert [c.given for c in load_campaign(write(tmp_path, legs, "h.yaml")).configs] == ["humanoid_reach_physics"]


def test_cli_campaign_over_a_tasks_config_runs_and_a_time_past_the_path_exits_2(tmp_path):
    """Issue 13 §4: a campaign over dual_arm_carry's joints runs (its rows real metrics, no error);
    a failure time past the path is refused before anything runs."""
    wb = write(
        tmp_path,
        {
            "configs": ["dual_arm_carry"],
            "vary": {"horizon": [0.6], "settle_timeout": [0.3]},
            "failures": {"joints": ["left_elbow_joint", "right_elbow_joint"], "times": [0.3]},
        },
    )
    r = cli(str(wb), "--serial", "--store", str(tmp_path / "s1"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    rows = read_runs(tmp_path / "s1")
    assert len(rows) == 2 and rows["error"].fillna("").eq("").all()
    assert (rows["peak_ee_displacement"] > 1e-3).all()
    past = write(tmp_path, {**REAL, "vary": {}, "failures": {"joints": ["q2"], "times": [12.0]}}, "past.yaml")
    r = cli(str(past), "--serial", "--store", str(tmp_path / "s2"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert f"{past}: field 'failures.times.0': 12 s is past the end of the run of config fig6" in one_line(r.stderr)
    assert not (tmp_path / "s2").exists()


# -- the store: damaged parts, the lock ------------------------------------------------------------


def _fill(tmp_path: Path, store: Path) -> None:
    c = load_campaign(write(tmp_path, SMALL))
    run_campaign(
        c, store, serial=True, runner=campaign_fakes.fake_runner, progress=False, report=False, flush_rows=4, chunk=1
    )


def test_a_damaged_part_is_named_and_skip_damaged_moves_it_aside(tmp_path):
    store = tmp_path / "s"
    _fill(tmp_path, store)
    parts = sorted((store / "runs.parquet").glob("part-*.parquet"))
    assert len(parts) == 3
    lost = len(pq.read_table(parts[1]))
    data = parts[1].read_bytes()
    parts[1].write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(DamagedStore) as e:
        Store(store, SMALL["vary"]).open()
    assert str(parts[1]) in str(e.value) and "allowed: --skip-damaged" in str(e.value)
    assert isinstance(e.value, InputError)
    # the hint
    c = load_campaign(write(tmp_path, SMALL))
    res = run_campaign(
        c, store, serial=True, runner=campaign_fakes.fake_runner, progress=False, report=False, skip_damaged=True
    )
    assert res.damaged == [str(store / "damaged" / parts[1].name)] and (store / "damaged" / parts[1].name).exists()
    assert res.skipped == len(c) - 4 and res.computed == 4 and lost == 4
    rows = read_runs(store)
    assert len(rows) == len(c) and rows["key"].is_unique


def test_a_store_in_use_is_refused_at_once_and_lock_timeout_waits(tmp_path):
    assert LOCK_TIMEOUT == 0.0
    vary = SMALL["vary"]
    holder = Store(tmp_path / "s", vary, {"name": "a"})
    holder.open()
    try:
        with pytest.raises(OutputBusy) as e:
            Store(tmp_path / "s", vary, {"name": "a"}).open()
        msg = str(e.value)
        assert f"store {tmp_path / 's'} is in use by another ftqp process: pid {os.getpid()}" in msg
        assert msg.endswith(
            "not waited for; allowed: --lock-timeout SECONDS (lock_timeout=) to wait for it, or another --store"
        )
        # the hint: another store
        with Store(tmp_path / "other", vary, {"name": "a"}):
            pass
        # the hint: wait for it (released by a timer while the second one waits)
        done = threading.Event()

        def release():
            done.wait(30)
            holder.close()

        t = threading.Thread(target=release)
        t.start()
        waiting = Store(tmp_path / "s", vary, {"name": "a"}, lock_timeout=60)
        import logging

        class Said(logging.Handler):
            def emit(self, record):
                if "waiting up to 60 s" in record.getMessage():
                    done.set()

        h = Said()
        logging.getLogger("ftqp.experiment.campaign.store").addHandler(h)
        try:
            waiting.open()  # returns once the holder let go
        finally:
            logging.getLogger("ftqp.experiment.campaign.store").removeHandler(h)
        waiting.close()
        t.join()
        assert done.is_set()
    finally:
        holder.close()


def test_cli_damaged_part_exit_2_then_skip_damaged_resumes(tmp_path):
    p = write(tmp_path, REAL)
    store = tmp_path / "s"
    r = cli(str(p), "--serial", "--no-progress", "--store", str(store), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    (part,) = (store / "runs.parquet").glob("part-*.parquet")
    part.write_bytes(part.read_bytes()[:100])
    r = cli(str(p), "--serial", "--no-progress", "--store", str(store), cwd=tmp_path)
    err = one_line(r.stderr)
    assert r.returncode == 2, r.stderr
    assert f"error: store {store}: part file {part} cannot be read" in err and "allowed: --skip-damaged" in err
    assert "internal error" not in err and "Traceback" not in err
    r = cli(str(p), "--serial", "--no-progress", "--skip-damaged", "--store", str(store), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = one_line(r.stdout)
    assert f"moved a damaged part file aside: {store / 'damaged' / part.name}" in out and "2 computed" in out
    assert len(read_runs(store)) == 2


# -- waits with a limit ---------------------------------------------------------------------------


class Mute:
    """A local socket that accepts every connection and never answers (a hung scheduler)."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.held: list[socket.socket] = []
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.held.append(c)

    def close(self):
        self.sock.close()
        for c in self.held:
            c.close()


def test_the_default_waits_and_their_options():
    assert (CONNECT_TIMEOUT, WORKER_TIMEOUT) == (30.0, 60.0)
    from ftqp.cli.main import build_parser

    text = one_line(build_parser()._subparsers._group_actions[0].choices["campaign"].format_help())
    for opt, default in (("--connect-timeout", "30"), ("--worker-timeout", "60"), ("--lock-timeout", "0")):
        assert f"(default {default}" in text.rsplit(f"{opt} SECONDS", 1)[1][:200], opt


def test_cli_a_scheduler_that_never_answers_is_given_up(tmp_path):
    mute = Mute()
    try:
        p = write(tmp_path, REAL)
        r = cli(
            str(p), "--scheduler", mute.address, "--connect-timeout", "2", "--store", str(tmp_path / "s"), cwd=tmp_path
        )
    finally:
        mute.close()
    err = one_line(r.stderr)
    assert r.returncode == 1, r.stderr
    assert f"campaign could not finish: {mute.address} accepted the connection but did not answer as a Dask " in err
    assert "scheduler within 2 s (--connect-timeout SECONDS)" in err
    assert mute.held, "the campaign did connect"
    assert len(read_runs(tmp_path / "s")) == 0


def test_cli_options_that_cannot_apply_are_refused(tmp_path):
    p = write(tmp_path, REAL)
    r = cli(str(p), "--serial", "--workers", "2", "--store", str(tmp_path / "s"), cwd=tmp_path)
    assert r.returncode == 2 and "--serial runs in this process, without Dask: --workers cannot apply" in r.stderr
    r = cli(str(p), "--connect-timeout", "2", "--store", str(tmp_path / "s"), cwd=tmp_path)
    assert r.returncode == 2 and "--connect-timeout applies to --scheduler ADDRESS" in one_line(r.stderr)
    r = cli(str(p), "--lock-timeout", "nan", "--store", str(tmp_path / "s"), cwd=tmp_path)
    assert r.returncode == 2 and "must be a finite number of seconds >= 0, got nan" in r.stderr
    assert not (tmp_path / "s").exists()


def test_a_cluster_without_workers_mid_campaign_stops_after_the_worker_timeout():
    """The watch of the result loop: no worker for --worker-timeout s while tasks are left."""
    import time

    from ftqp.experiment.campaign.cluster import Watch as _Watch
    from ftqp.experiment.campaign.execute import CampaignFailed

    class Cluster:
        workers = 1

        def scheduler_info(self, n_workers=0):
            return {"n_workers": self.workers}

    c = Cluster()
    w = _Watch(c, "tcp://10.0.0.1:8786", worker_timeout=5.0, timeout=1.0)
    w.last_check -= 3
    w(4)  # a worker: fine
    c.workers = 0
    w.last_check -= 3
    w(4)  # none, but not for 5 s yet
    w.last_check -= 3
    w.last_ok = time.monotonic() - 6
    with pytest.raises(CampaignFailed) as e:
        w(4)
    assert str(e.value) == (
        "the Dask cluster at tcp://10.0.0.1:8786 has had no worker for 5 s (--worker-timeout SECONDS) with 4 tasks "
        "left; the rows stored so far are kept: start workers and run the campaign again to resume"
    )
