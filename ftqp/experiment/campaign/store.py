"""The campaign store: ``STORE/runs.parquet``, a Parquet dataset folder, one row per run.

* **Rows.** ``key``, each varied key under its dotted name, ``config``, ``joint``, ``time``,
  ``response``, ``mode``, every failure metric of issue 8 (:data:`METRICS`), ``verdict`` (``ok``,
  ``degraded``, ``failed``; ``error`` for a run that raised), ``error`` (empty when none),
  ``wall_s`` and ``worker`` (the Dask worker's address, ``serial`` in-process). Every part file
  has the same schema (:func:`schema`), so ``pandas.read_parquet(STORE / "runs.parquet")`` reads
  the folder as one table.
* **Written as results arrive.** :meth:`Store.add` buffers rows and writes a part file when 10
  rows are waiting or 10 s have passed since the oldest (:meth:`Store.tick` is called by the
  result loop at least every second); :meth:`Store.close` writes the rest. Each part file is
  written beside its final name (a dot file, which Parquet readers skip) and renamed into place,
  so a reader or a killed process never sees half a file.
* **Resumable.** :meth:`Store.keys` are the keys already stored; a campaign run again skips them.
  A process killed at any moment (SIGKILL included) loses at most the rows it had not yet
  written; leftover dot files are removed by the next writer.
* **Damaged parts.** Opening reads every part file whole. One that cannot be read (truncated,
  overwritten, another schema: nothing ftqp writes, but a disk or a copy can do it) is
  :class:`DamagedStore` (an input error, exit status 2) naming the file; with
  ``skip_damaged=True`` (``ftqp campaign --skip-damaged``) it is moved aside into
  ``STORE/damaged/`` instead (:attr:`Store.damaged` lists them; the campaign reports them) and
  its runs, having no row, are run again.
* **One writer.** ``STORE/.lock`` is held with the lock of :mod:`ftqp.files.outdir`
  (``flock``; a lock left by a dead process is taken over). A second campaign into the same
  store waits for it at most ``lock_timeout`` seconds (default :data:`LOCK_TIMEOUT`, 0: refused
  at once; ``ftqp campaign --lock-timeout``), then gets :class:`~ftqp.errors.OutputBusy` naming
  the store, the lock file and the process holding it.
* ``STORE/campaign.json`` records the campaign (name, file, varied keys, columns, ftqp version);
  a store holding rows of a campaign with other columns is refused.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.dataset as pads
import pyarrow.parquet as pq

from ftqp.errors import InputError, OutputBusy
from ftqp.experiment.contacts import TORQUE_FAILURE_METRICS
from ftqp.experiment.loop.failures import FAILURE_METRICS
from ftqp.files import strictjson
from ftqp.files.outdir import _Lock

log = logging.getLogger("ftqp.experiment.campaign.store")

#: the failure metrics of issue 8, section 3, then what a torque run adds (issue 15 §2; empty in
#: the rows of fixed-base runs) — the columns of the store, in this order
METRICS = FAILURE_METRICS + tuple(m for m in TORQUE_FAILURE_METRICS if m not in ("demoted_tasks", "final_task_errors"))
BOOL_METRICS = ("task_completed", "fell")
RUNS = "runs.parquet"
INFO = "campaign.json"
FLUSH_ROWS = 10
FLUSH_SECONDS = 10.0
#: seconds a campaign waits for another one's lock on the store (0: refused at once)
LOCK_TIMEOUT = 0.0
#: where damaged part files are moved (``skip_damaged``)
DAMAGED = "damaged"


class DamagedStore(InputError):
    """A part file of the store cannot be read; the message names it and how to go on."""


def _type_of(values: list[Any]) -> pa.DataType:
    """The column type of a varied key: bool, int64, float64 or string (other values: JSON text)."""
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def schema(vary: dict[str, list[Any]]) -> pa.Schema:
    """The schema of every part file of a campaign with these varied keys and values."""
    fields = [pa.field("key", pa.string())]
    fields += [pa.field(k, _type_of(v)) for k, v in vary.items()]
    fields += [
        pa.field("config", pa.string()),
        pa.field("joint", pa.string()),
        pa.field("time", pa.float64()),
        pa.field("response", pa.string()),
        pa.field("mode", pa.string()),
    ]
    fields += [pa.field(m, pa.bool_() if m in BOOL_METRICS else pa.float64()) for m in METRICS]
    fields += [
        pa.field("verdict", pa.string()),
        pa.field("error", pa.string()),
        pa.field("wall_s", pa.float64()),
        pa.field("worker", pa.string()),
    ]
    return pa.schema(fields)


def cell(value: Any, typ: pa.DataType) -> Any:
    """`value` as a cell of a column of type `typ` (None stays None; strings of other values are
    their canonical JSON)."""
    from ftqp.experiment.campaign.spec import canonical_json

    if value is None:
        return None
    if pa.types.is_string(typ):
        return value if isinstance(value, str) else canonical_json(value)
    if pa.types.is_boolean(typ):
        return bool(value)
    if pa.types.is_integer(typ):
        return int(value)
    v = float(value)
    return v


class Store:
    """``STORE/`` of one campaign (see the module docstring). Use as a context manager: locks on
    enter, writes what is buffered and unlocks on exit (also on an exception)."""

    def __init__(
        self,
        folder: str | Path,
        vary: dict[str, list[Any]],
        info: dict | None = None,
        *,
        flush_rows: int = FLUSH_ROWS,
        flush_seconds: float = FLUSH_SECONDS,
        lock_timeout: float = LOCK_TIMEOUT,
        skip_damaged: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ):
        """`clock`: the seconds that :attr:`flush_seconds` is measured on (``time.monotonic``; a
        hook for tests, which pass a clock they advance by hand)."""
        if not (math.isfinite(lock_timeout) and lock_timeout >= 0):
            raise InputError(f"the store's lock timeout must be a finite number of seconds >= 0, got {lock_timeout}")
        self.folder = Path(folder)
        self._clock = clock
        self.lock_timeout, self.skip_damaged = float(lock_timeout), skip_damaged
        #: (part file moved aside, why it could not be read), by :meth:`open` with ``skip_damaged``
        self.damaged: list[tuple[Path, str]] = []
        self._stored: set[str] = set()
        self.schema = schema(vary)
        self.info = dict(info or {})
        self.flush_rows, self.flush_seconds = flush_rows, flush_seconds
        self._rows: list[dict] = []
        self._oldest: float | None = None
        self._seq = 0
        self._lock: _Lock | None = None
        self.written = 0  #: rows written by this process

    @property
    def runs_dir(self) -> Path:
        return self.folder / RUNS

    # -- opening ------------------------------------------------------------------------------------
    def __enter__(self) -> Store:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        shown = str(self.folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise InputError(f"store {shown} exists and is a file, not a folder; give a folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the store {shown}: {exc.strerror}") from None
        entries = [p.name for p in self.folder.iterdir() if p.name != ".lock"]
        if entries and INFO not in entries:
            raise InputError(
                f"store {shown} is not empty and is not a campaign store (it has no {INFO}); "
                "give a new or empty folder, or the store of an earlier run of this campaign"
            )
        self._lock = self._acquire(shown)
        try:
            self._check_info()
            self.runs_dir.mkdir(exist_ok=True)
            for p in self.runs_dir.iterdir():  # parts half-written by a killed process
                if p.name.startswith(".") and p.name.endswith(".tmp"):
                    p.unlink(missing_ok=True)
            self._scan()
            strictjson.write(self._tmp(self.folder / INFO), {**self.info, "columns": self.schema.names})
            os.replace(self._tmp(self.folder / INFO), self.folder / INFO)
        except BaseException:
            self._lock.release()
            self._lock = None
            raise

    def _acquire(self, shown: str) -> _Lock:
        """The store's lock, waiting at most :attr:`lock_timeout` s for another campaign's."""
        deadline = time.monotonic() + self.lock_timeout
        said = False
        while True:
            lock = _Lock(self.folder / ".lock", shown)
            try:
                lock.acquire()
                return lock
            except OutputBusy as exc:
                who = str(exc).split(" is in use by ", 1)[-1].split("; wait for", 1)[0]
                if time.monotonic() >= deadline:
                    waited = f"waited {self.lock_timeout:g} s for it" if self.lock_timeout else "not waited for"
                    raise OutputBusy(
                        f"store {shown} is in use by {who}, {waited}; allowed: --lock-timeout SECONDS "
                        "(lock_timeout=) to wait for it, or another --store"
                    ) from None
                if not said:
                    log.warning("store %s is in use by %s; waiting up to %g s for it", shown, who, self.lock_timeout)
                    said = True
            time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))

    def _scan(self) -> None:
        """Read every part file whole: their keys, or :class:`DamagedStore` (or, with
        :attr:`skip_damaged`, the part moved aside into ``STORE/damaged/``)."""
        for p in self._parts():
            try:
                table = pq.read_table(p)
                if table.schema.names != self.schema.names:
                    raise ValueError(f"its columns {table.schema.names} are not the store's")
                keys = table.column("key").to_pylist()
            except (pa.ArrowException, OSError, ValueError) as exc:
                why = f"{type(exc).__name__}: {exc}"
                if not self.skip_damaged:
                    raise DamagedStore(
                        f"store {self.folder}: part file {p} cannot be read ({why}); allowed: --skip-damaged "
                        f"(skip_damaged=True) moves it aside into {self.folder / DAMAGED}/ and runs its runs again"
                    ) from None
                aside = self.folder / DAMAGED
                aside.mkdir(exist_ok=True)
                os.replace(p, aside / p.name)
                self.damaged.append((aside / p.name, why))
                continue
            self._stored.update(keys)

    @staticmethod
    def _tmp(path: Path) -> Path:
        return path.parent / f".{path.name}.{os.getpid()}.tmp"

    def _check_info(self) -> None:
        f = self.folder / INFO
        if not f.exists():
            return
        try:
            old = strictjson.loads(f.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"store {self.folder}: {INFO} cannot be read ({exc}); give a new store") from None
        cols = old.get("columns")
        if cols is not None and cols != self.schema.names and self._has_parts():
            raise InputError(
                f"store {self.folder} holds runs of campaign '{old.get('name')}' with columns {cols}; "
                f"this campaign has columns {self.schema.names}; give another --store"
            )

    def _parts(self) -> list[Path]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.iterdir() if p.suffix == ".parquet" and not p.name.startswith("."))

    def _has_parts(self) -> bool:
        return bool(self._parts())

    # -- reading ----------------------------------------------------------------------------------
    def keys(self) -> set[str]:
        """The keys of the rows stored: those of the part files read by :meth:`open` and of the
        parts written since (an open store), else every part file's ``key`` column."""
        if self._lock is not None:
            return set(self._stored)
        parts = self._parts()
        if not parts:
            return set()
        table = pads.dataset([str(p) for p in parts], format="parquet").to_table(columns=["key"])
        return set(table.column("key").to_pylist())

    def read(self):
        """Every stored row as a pandas DataFrame (the store's schema, in the columns' order)."""
        return read_runs(self.folder)

    # -- writing ----------------------------------------------------------------------------------
    def add(self, rows: Iterable[dict]) -> None:
        """Buffer rows (dicts keyed by column); write a part when :meth:`due`."""
        rows = list(rows)
        if not rows:
            return
        if self._oldest is None:
            self._oldest = self._clock()
        self._rows += rows
        if self.due():
            self.flush()

    def due(self) -> bool:
        return bool(self._rows) and (
            len(self._rows) >= self.flush_rows
            or (self._oldest is not None and self._clock() - self._oldest >= self.flush_seconds)
        )

    def tick(self) -> None:
        """Write a part if rows have waited :attr:`flush_seconds` (call at least every second)."""
        if self.due():
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one part file (tmp + rename)."""
        if not self._rows:
            return
        cols = {f.name: [cell(r.get(f.name), f.type) for r in self._rows] for f in self.schema}  # missing values: null
        table = pa.table(cols, schema=self.schema)
        self._seq += 1
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{self._seq:05d}.parquet"
        final = self.runs_dir / name
        tmp = self.runs_dir / f".{name}.tmp"
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
        self._stored.update(r.get("key") for r in self._rows)
        self.written += len(self._rows)
        self._rows, self._oldest = [], None

    def close(self) -> None:
        try:
            self.flush()
        finally:
            if self._lock is not None:
                self._lock.release()
                self._lock = None


def read_runs(folder: str | Path):
    """``STORE/runs.parquet`` as a pandas DataFrame (empty, without columns, if nothing is stored)."""
    import pandas as pd

    d = Path(folder) / RUNS
    if not d.is_dir() or not any(p.suffix == ".parquet" and not p.name.startswith(".") for p in d.iterdir()):
        return pd.DataFrame()
    return pd.read_parquet(d)


__all__ = ["DAMAGED", "LOCK_TIMEOUT", "METRICS", "RUNS", "DamagedStore", "Store", "read_runs", "schema"]
