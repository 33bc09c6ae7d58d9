"""Run specs: one failure run of a campaign, pure and serialisable, and its key.

A :class:`RunSpec` is a base run config (where it is and a digest of what it says), the campaign's
overrides of it (the varied keys, the plant) and one failure (joint, time, mode, damping,
detection delay, response). It holds only strings, numbers, booleans and tuples, so it pickles
(Dask ships it to workers) and round-trips through JSON (:meth:`RunSpec.to_dict`,
:meth:`RunSpec.from_dict`).

**Key.** ``RunSpec.key`` is the SHA-256 of the canonical JSON (:func:`canonical_json`: sorted keys,
no spaces, floats in Python's shortest round-trip form) of the spec's :meth:`RunSpec.payload` and
the ftqp version, so it is the same in every process and on every machine (Python's ``hash()``
is salted per process and is not used). The payload names the config as the campaign gives it
(``fig6``) with the digest of its contents, not its absolute path: a store computed in one
checkout resumes in another, and editing the config, its robot or its task file changes the keys.

**Groups.** Runs that share the base config and every override (the same robot, controller and
plant) share one simulated run: :func:`groups` puts them into :class:`RunGroup` s of at most
``chunk`` runs each (a group is one task; its failures branch from snapshots of one nominal run).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: runs per group (one task) by default: small enough that a killed campaign loses little and
#: progress moves, large enough that the shared nominal run is a small part of the work
DEFAULT_CHUNK = 8


def canonical_json(obj: Any) -> str:
    """JSON text that is the same for equal values in every process: sorted keys, no spaces,
    ``allow_nan=False`` (a NaN has no canonical form), tuples as lists."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def digest(text: str) -> str:
    """Hex SHA-256 of `text` (UTF-8)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def file_digest(*paths: str | Path | None) -> str:
    """Hex SHA-256 over the bytes of the given files (None and missing files are skipped, each
    file's name and length are mixed in so two files never read as one)."""
    h = hashlib.sha256()
    for p in paths:
        if p is None:
            continue
        p = Path(p)
        try:
            data = p.read_bytes()
        except OSError:
            continue
        h.update(f"{p.name}:{len(data)}:".encode())
        h.update(data)
    return h.hexdigest()


def _encode(v: Any) -> str:
    return canonical_json(v)


def _decode(text: str) -> Any:
    return json.loads(text)


@dataclass(frozen=True)
class RunSpec:
    """One failure run of a campaign (see the module docstring). Values that are not plain
    strings or numbers (the overrides' values, the plant, extra failure keys) are held as
    canonical JSON text, so the spec is immutable, hashable and unambiguous; build one with
    :meth:`make` from plain values."""

    #: the config as the campaign names it (a shipped name such as ``fig6``, or a path)
    config: str
    #: where it was found (absolute; workers on other machines fall back to ``config``)
    config_path: str
    #: SHA-256 of the config, robot and task files (part of the key)
    config_digest: str
    #: (dotted key, canonical JSON of the value) of the varied keys, in the campaign's order
    overrides: tuple[tuple[str, str], ...] = ()
    #: canonical JSON of the plant (``plant:`` of the run config)
    plant: str = "{}"
    joint: str = ""
    time: float = 0.0
    response: str = "hold"
    mode: str = "free_swinging"
    damping: float = 0.0
    detect_delay: float = 0.0
    #: canonical JSON of extra keys of each failure (e.g. ``settle_timeout``)
    extra: str = "{}"

    @classmethod
    def make(
        cls,
        config: str,
        config_path: str | Path,
        config_digest: str,
        overrides: dict[str, Any] | None = None,
        plant: dict[str, Any] | None = None,
        *,
        joint: str,
        time: float,
        response: str = "hold",
        mode: str = "free_swinging",
        damping: float = 0.0,
        detect_delay: float = 0.0,
        extra: dict[str, Any] | None = None,
    ) -> RunSpec:
        return cls(
            config=str(config),
            config_path=str(config_path),
            config_digest=config_digest,
            overrides=tuple((str(k), _encode(v)) for k, v in (overrides or {}).items()),
            plant=_encode(plant or {}),
            joint=str(joint),
            time=float(time),
            response=str(response),
            mode=str(mode),
            damping=float(damping),
            detect_delay=float(detect_delay),
            extra=_encode(extra or {}),
        )

    # -- what it means --------------------------------------------------------------------------
    @property
    def override_dict(self) -> dict[str, Any]:
        """The varied keys and their values, in the campaign's order."""
        return {k: _decode(v) for k, v in self.overrides}

    @property
    def plant_dict(self) -> dict[str, Any]:
        return _decode(self.plant)

    def failure(self) -> dict[str, Any]:
        """The run's one failure, as an item of the run config's ``failures:`` list (issue 8)."""
        out = {
            "joint": self.joint,
            "at": self.time,
            "mode": self.mode,
            "damping": self.damping,
            "detect_delay": self.detect_delay,
            "response": self.response,
        }
        out.update(_decode(self.extra))
        return out

    def base(self) -> dict[str, Any]:
        """Everything but the failure: what runs of one :class:`RunGroup` share."""
        return {
            "config": self.config,
            "config_digest": self.config_digest,
            "overrides": [[k, _decode(v)] for k, v in self.overrides],
            "plant": self.plant_dict,
        }

    def payload(self) -> dict[str, Any]:
        """What the key hashes (everything but ``config_path``)."""
        return {**self.base(), "failure": self.failure()}

    @property
    def key(self) -> str:
        """SHA-256 of the canonical JSON of the payload and the ftqp version (module docstring)."""
        import ftqp

        return digest(canonical_json({"spec": self.payload(), "ftqp": ftqp.__version__}))

    @property
    def base_key(self) -> str:
        """The same hash of :meth:`base` only: equal for runs that can share one simulated run."""
        import ftqp

        return digest(canonical_json({"base": self.base(), "ftqp": ftqp.__version__}))

    # -- serialisation ------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict of plain values; :meth:`from_dict` makes an equal spec of it."""
        return {
            "config": self.config,
            "config_path": self.config_path,
            "config_digest": self.config_digest,
            "overrides": self.override_dict,
            "plant": self.plant_dict,
            "joint": self.joint,
            "time": self.time,
            "response": self.response,
            "mode": self.mode,
            "damping": self.damping,
            "detect_delay": self.detect_delay,
            "extra": _decode(self.extra),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunSpec:
        d = dict(d)
        return cls.make(
            d.pop("config"), d.pop("config_path"), d.pop("config_digest"), d.pop("overrides"), d.pop("plant"), **d
        )


@dataclass(frozen=True)
class RunGroup:
    """Runs that share a base config, its overrides and the plant: one task, one simulated run
    (the failures branch from its snapshots), at most ``chunk`` runs."""

    specs: tuple[RunSpec, ...]

    @property
    def first(self) -> RunSpec:
        return self.specs[0]

    @property
    def key(self) -> str:
        """A hash of the runs' keys (the Dask task key)."""
        return digest(canonical_json([s.key for s in self.specs]))

    def single(self, i: int) -> RunGroup:
        """A group of run `i` alone (to isolate a run that raises)."""
        return RunGroup((self.specs[i],))

    def __len__(self) -> int:
        return len(self.specs)


def groups(specs: list[RunSpec], chunk: int = DEFAULT_CHUNK) -> list[RunGroup]:
    """`specs` as :class:`RunGroup` s: runs with one :attr:`RunSpec.base_key`, in their order,
    cut into groups of at most `chunk` runs (groups of one base are interleaved round-robin, so
    the first tasks cover every config and controller)."""
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    by_base: dict[str, list[RunSpec]] = {}
    for s in specs:
        by_base.setdefault(s.base_key, []).append(s)
    per_base = [[RunGroup(tuple(runs[i : i + chunk])) for i in range(0, len(runs), chunk)] for runs in by_base.values()]
    out: list[RunGroup] = []
    for k in range(max((len(g) for g in per_base), default=0)):
        out += [g[k] for g in per_base if k < len(g)]
    return out


__all__ = ["DEFAULT_CHUNK", "RunGroup", "RunSpec", "canonical_json", "digest", "file_digest", "groups"]
