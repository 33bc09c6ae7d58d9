"""Issue 16 §2 around the campaign: progress (a bar on a terminal, a line every ~10 % otherwise),
the dashboard address, the bench's modes, and resume after SIGKILL with many part files.

Fast runs come from the fake runner (tests/helpers/campaign_fakes.py); nothing is timed.
"""

from __future__ import annotations

import importlib.util
import io
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ftqp.bench.campaign import default_campaign, default_modes, parse_mode
from ftqp.errors import InputError
from ftqp.experiment.campaign.execute import WORKER_CONFIG, WORKER_ENV, run_campaign
from ftqp.experiment.campaign.schema import parse_campaign
from ftqp.experiment.campaign.store import read_runs
from tests.helpers import campaign_fakes

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
TESTS = Path(__file__).resolve().parent

SMALL = {
    "name": "small",
    "configs": ["fig6"],
    "vary": {"controller.type": ["qp", "minimum_norm"]},
    "failures": {"joints": ["q1", "q2"], "times": [0.1, 0.2, 0.4, 0.5, 0.6]},
    "plant": {"type": "mujoco"},
}

LINE = re.compile(
    r"^small: (\d+)/20 runs, (\d+) errors, (\d+) failed verdicts, [\d.]+ runs/min, ETA ([\d.]+ min|\?)$", re.M
)


@pytest.fixture(scope="module", autouse=True)
def _fakes_by_value():
    import cloudpickle

    cloudpickle.register_pickle_by_value(campaign_fakes)
    yield
    cloudpickle.unregister_pickle_by_value(campaign_fakes)


def test_not_a_terminal_a_line_about_every_tenth(tmp_path):
    out = io.StringIO()
    c = parse_campaign(SMALL)
    run_campaign(c, tmp_path / "s", serial=True, runner=campaign_fakes.fake_runner, chunk=1, stream=out, report=False)
    text = out.getvalue()
    done = [int(m.group(1)) for m in LINE.finditer(text)]
    assert done[-1] == 20 and len(done) == 10 and done == sorted(done), text  # 2/20, 4/20, ... 20/20
    assert "small: 20 runs in 20 tasks on serial" in text
    last = list(LINE.finditer(text))[-1]
    assert last.group(4) == "0 min"


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_a_bar_with_rate_eta_and_error_rows(tmp_path):
    out = Terminal()
    c = parse_campaign({**SMALL, "failures": {**SMALL["failures"], "times": [0.1, 0.3, 0.5]}})
    run_campaign(c, tmp_path / "s", serial=True, runner=campaign_fakes.fake_runner, chunk=1, stream=out, report=False)
    text = out.getvalue()
    assert "12/12" in text and "4 error rows" in text and "runs/min" in text and "ETA" in text, text
    assert not LINE.search(text)  # the bar, not the plain lines


@pytest.mark.skipif(importlib.util.find_spec("bokeh") is None, reason="the dashboard extra (bokeh) is not installed")
def test_the_dashboard_address_is_printed_with_bokeh(tmp_path):
    out = io.StringIO()
    c = parse_campaign({**SMALL, "failures": {"joints": ["q2"], "times": [0.1]}})
    res = run_campaign(c, tmp_path / "s", workers=1, runner=campaign_fakes.fake_runner, stream=out, report=False)
    assert res.dashboard and res.dashboard.startswith("http://")
    assert f"; dashboard {res.dashboard}" in out.getvalue()


def test_workers_get_one_thread_per_library_and_no_profiler():
    assert WORKER_ENV == {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1, "NUMBA_NUM_THREADS": 1}
    assert WORKER_CONFIG == {"distributed.worker.profile.enabled": False}


def test_local_cluster_workers_run_with_the_tuned_environment():
    from distributed import Client

    from ftqp.experiment.campaign.cluster import local_cluster as _local_cluster

    def probe():
        import os

        import dask

        return {k: os.environ.get(k) for k in WORKER_ENV}, dask.config.get("distributed.worker.profile.enabled")

    with _local_cluster(1) as cl, Client(cl) as client:
        ((env, prof),) = client.run(probe).values()
    assert env == {k: "1" for k in WORKER_ENV} and prof is False
    with _local_cluster(1, tuned=False) as cl, Client(cl) as client:
        ((env, prof),) = client.run(probe).values()
    assert env["NUMBA_NUM_THREADS"] is None and prof is True


def test_bench_modes_and_default_campaign():
    assert default_modes()[:3] == ["serial", 1, 2] and default_modes()[-2:] == ["2:untuned", "2:chunk=4"]
    assert parse_mode("2:untuned") == {"label": "LocalCluster(2):untuned", "workers": 2, "tuned": False, "chunk": 8}
    assert parse_mode("2:chunk=4")["chunk"] == 4 and parse_mode("serial")["workers"] == 0
    for bad in ("two", "2:fast", "0", "2:chunk=0"):
        with pytest.raises(InputError, match=r"allowed: serial, N, N:untuned, N:chunk=K|must be >= 1"):
            parse_mode(bad)
    c = parse_campaign(default_campaign())
    assert len(c) == 400 and c.times[0] == 0.025 and c.times[-1] == 9.975  # on the 1 ms grid, inside the path
    assert len(parse_campaign(default_campaign(32))) == 32


def test_bench_compares_untuned_and_chunk_in_one_run():
    from ftqp.bench.campaign import bench_campaign, format_markdown

    c = parse_campaign({**SMALL, "failures": {"joints": ["q2"], "times": [0.1, 0.2, 0.4, 0.5]}})
    r = bench_campaign(c, modes=["serial", "1:untuned", "1:chunk=1"], runner=campaign_fakes.fake_runner, chunk=2)
    assert [x["mode"] for x in r["results"]] == ["serial", "LocalCluster(1):untuned", "LocalCluster(1):chunk=1"]
    assert [x["chunk"] for x in r["results"]] == [2, 2, 1] and [x["tuned"] for x in r["results"]] == [True, False, True]
    assert all(x["same_as_serial"] for x in r["results"]) and all(len(x["load"]) == 2 for x in r["results"])
    assert "| LocalCluster(1):chunk=1 | 1 | 8 | 0 |" in format_markdown(r)


KILL = textwrap.dedent(
    """
    import sys
    from tests.helpers import campaign_fakes
    from ftqp.experiment.campaign.schema import parse_campaign
    from ftqp.experiment.campaign.execute import run_campaign
    run_campaign(parse_campaign({raw!r}), sys.argv[1], serial=True, runner=campaign_fakes.fake_runner,
                 chunk=4, flush_rows=10, progress=False, report=False)
    """
)


def test_a_large_campaign_killed_mid_way_resumes_every_key_once(tmp_path):
    """2,000 runs, a part file every 10 rows: killed (SIGKILL) once 40 parts are written."""
    times = [round(0.005 * (k + 1), 3) for k in range(500)]
    raw = {**SMALL, "failures": {"joints": ["q1", "q2"], "times": times}}
    c = parse_campaign(raw)
    assert len(c) == 2000
    store = tmp_path / "s"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)]), "FTQP_FAKE_SLEEP": "0.002"}
    proc = subprocess.Popen([sys.executable, "-c", KILL.format(raw=raw), str(store)], env=env, cwd=ROOT)
    parts = store / "runs.parquet"
    try:
        while not (parts.is_dir() and len(list(parts.glob("part-*.parquet"))) >= 40):
            assert proc.poll() is None, "the campaign ended before it was killed"
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    before = read_runs(store)
    assert 0 < len(before) < len(c)
    res = run_campaign(c, store, serial=True, runner=campaign_fakes.fake_runner, progress=False, report=False)
    after = read_runs(store)
    assert res.skipped == len(before) and res.computed == len(c) - len(before) and res.missing == 0
    assert len(after) == len(c) and after["key"].is_unique and set(after["key"]) == {s.key for s in c.runs()}
