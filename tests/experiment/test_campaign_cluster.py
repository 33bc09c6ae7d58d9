"""The path to a cluster (issue 16 §3): ``dask scheduler`` and two ``dask worker`` processes started
here on localhost, ``ftqp campaign --scheduler`` as a real process, the store on a shared folder.

A worker is killed (SIGKILL) while it holds a task: its task is run again on the other worker and
every key is stored exactly once. The test knows who holds what from files the workers write
(``tests/helpers/campaign_gate.py``), never from sleeps.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ftqp.experiment.campaign.schema import load_campaign
from ftqp.experiment.campaign.store import read_runs

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).with_name("dask")

#: four short real runs (1 s of path, 1 s to settle), one task each
CAMPAIGN = {
    "name": "cluster",
    "configs": ["fig6"],
    "vary": {"horizon": [1.0], "settle_timeout": [1.0]},
    "failures": {"joints": ["q2"], "times": [0.25, 0.5, 0.75, 1.0]},
    "plant": {"type": "mujoco"},
}


def _wait_for(what: str, check, proc: subprocess.Popen | None = None, limit: float = 240.0):
    """Poll `check` (a file appearing) until it is true; fail at `limit` s or when `proc` died."""
    deadline = time.monotonic() + limit
    while True:
        got = check()
        if got:
            return got
        if proc is not None and proc.poll() is not None:
            text = proc.stderr.read() if proc.stderr is not None else ""
            raise AssertionError(f"{what}: the process ended first ({proc.returncode}): {text}")
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not after {limit} s")
        time.sleep(0.05)


def _campaign(args: list[str], cwd: Path, **kw) -> subprocess.Popen:
    env = {**os.environ, "COLUMNS": "500", "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "ftqp.cli.main", "campaign", *args],
        cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw,
    )  # fmt: skip


@pytest.mark.skipif(not DASK.exists(), reason="the dask command is not installed beside this Python")
def test_scheduler_and_two_workers_a_killed_worker_loses_no_run(tmp_path):
    shared = tmp_path / "shared"  # the folder every machine of a cluster would mount
    gate = tmp_path / "gate"
    shared.mkdir()
    gate.mkdir()
    sched_file = shared / "scheduler.json"
    campaign = shared / "cluster.yaml"
    campaign.write_text(yaml.safe_dump(CAMPAIGN, sort_keys=False))
    store = shared / "store"
    env = {**os.environ, "FTQP_GATE": str(gate), "PYTHONPATH": str(ROOT)}
    procs: list[subprocess.Popen] = []
    try:
        sched = subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sched_file)],
            env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=open(tmp_path / "scheduler.log", "w"),
        )  # fmt: skip
        procs.append(sched)
        address = _wait_for(
            "the scheduler file",
            lambda: sched_file.exists() and json.loads(sched_file.read_text() or "{}").get("address"),
            sched,
        )

        # no worker yet: the wait for workers has a limit, and the message says what to start
        r = _campaign([str(campaign), "--scheduler", address, "--worker-timeout", "1", "--store", str(store)], tmp_path)
        out, err = r.communicate(timeout=300)
        err = " ".join(err.split())
        assert r.returncode == 1, err
        assert (
            f"the Dask cluster at {address} has 0 of the 1 worker asked for after 1 s (--worker-timeout SECONDS)" in err
        )
        assert f"start them with dask worker {address}" in err

        # the hint: two workers (dask worker ADDRESS), each one process with one thread
        workers = []
        for name in ("w1", "w2"):
            w = subprocess.Popen(
                [str(DASK), "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name,
                 "--preload", str(ROOT / "tests" / "helpers" / "campaign_gate.py")],
                env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=open(tmp_path / f"{name}.log", "w"),
            )  # fmt: skip
            procs.append(w)
            workers.append(w)
        run = _campaign(
            [str(campaign), "--scheduler", address, "--workers", "2", "--chunk", "1", "--no-progress",
             "--store", str(store)],
            tmp_path,
        )  # fmt: skip
        procs.append(run)

        def started():
            files = list(gate.glob("started-*"))
            pids = {int(f.name.split("-")[1]) for f in files}
            return files if len(pids) == 2 else None

        first = _wait_for("a task on each worker", started, run)
        by_pid = {int(f.name.split("-")[1]): f.name.split("-", 2)[2] for f in first}
        assert set(by_pid) == {w.pid for w in workers}, "the started files come from the two workers"
        victim = workers[0]
        lost_task = by_pid[victim.pid]
        victim.send_signal(signal.SIGKILL)  # mid-task: it waits at the gate
        victim.wait()
        (gate / "open").touch()
        out, err = run.communicate(timeout=600)
        assert run.returncode == 0, err
        assert "4 computed" in " ".join(out.split())
        # the lost task ran again, on the other worker
        survivor = workers[1].pid
        assert (gate / f"started-{survivor}-{lost_task}").exists()
        rows = read_runs(store)
        keys = {s.key for s in load_campaign(campaign).runs()}
        assert len(rows) == 4 and rows["key"].is_unique and set(rows["key"]) == keys
        assert (rows["error"] == "").all() and (rows["verdict"] != "error").all()
        assert rows["worker"].nunique() == 1 and rows["worker"].iloc[0].startswith("tcp://127.0.0.1:")
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
