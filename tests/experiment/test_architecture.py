"""ftqp/experiment has floors and no import circle (issue 13 §2): every module's imports (read
from its AST, imports inside functions included) go to its own floor or below, and the import
graph of the package has no cycle. A new module must be given a floor here."""

from __future__ import annotations

import ast

import numpy as np
import pytest

from ftqp.experiment.records import Records
from tests.conftest import ROOT

PKG = ROOT / "ftqp" / "experiment"

#: the floors, from the ground up: a module name (dotted, under ftqp.experiment) or a package prefix
FLOORS = [
    ("records", "verdict"),  # leaves: the record type and the verdict (pure functions of data)
    ("config",),  # parse
    ("build",),  # build
    ("loop",),  # loop
    ("torques", "contacts", "summary"),  # records -> summary and verdict
    ("outputs",),  # files
    ("run",),  # one run, down the floors
    ("sweep",),  # many runs of the same loop
    ("campaign",),
]


def floor_of(module: str) -> int:
    """The floor of ``ftqp.experiment.<module>`` (a KeyError names a module without a floor)."""
    rel = module.removeprefix("ftqp.experiment").lstrip(".")
    if not rel:
        return -1  # the package itself (an empty __init__)
    head = rel.split(".")[0]
    for i, names in enumerate(FLOORS):
        if head in names:
            return i
    raise KeyError(f"ftqp.experiment.{rel} has no floor in tests/experiment/test_architecture.py")


def modules() -> dict[str, list[str]]:
    """ftqp.experiment module -> the ftqp.experiment modules it imports."""
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        is_pkg = path.name == "__init__.py"
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:  # relative: resolve against this module's package
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.startswith("ftqp.experiment"):
                    deps.add(target)
                    deps |= {f"{target}.{a.name}" for a in node.names if (PKG / "/".join(
                        (f"{target}.{a.name}".removeprefix("ftqp.experiment.") + ".py").split("/")
                    )).exists()}  # fmt: skip
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("ftqp.experiment")}
        deps = {d for d in deps if d != name and _exists(d)}
        out[name] = sorted(deps)
    return out


def _exists(module: str) -> bool:
    rel = module.removeprefix("ftqp.experiment").lstrip(".").replace(".", "/")
    return not rel or (PKG / f"{rel}.py").exists() or (PKG / rel / "__init__.py").exists()


def _package_of(module: str, graph: dict) -> bool:
    return any(m.startswith(module + ".") for m in graph)


def cycles(graph: dict[str, list[str]]) -> list[list[str]]:
    """The import cycles of `graph` (a package's __init__ importing its own modules is not one)."""
    found, state, stack = [], {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in graph.get(m, []):
            if d.startswith(m + "."):  # a package face handing on its own modules' names
                continue
            if state.get(d) == 1:
                found.append([*stack[stack.index(d) :], d])
            elif state.get(d) is None:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in graph:
        if state.get(m) is None:
            visit(m)
    return found


def test_every_module_has_a_floor():
    for m in modules():
        floor_of(m)


def test_no_upward_import():
    up = [
        f"{m} (floor {floor_of(m)}) imports {d} (floor {floor_of(d)})"
        for m, deps in modules().items()
        for d in deps
        if floor_of(d) > floor_of(m)
    ]
    assert not up, "\n".join(up)


def test_no_import_circle():
    assert cycles(modules()) == []


def test_the_checks_can_fail():
    """The cycle finder sees a circle and the floor check an upward import (a made-up graph)."""
    graph = {
        "ftqp.experiment.loop.run": ["ftqp.experiment.build.setup"],
        "ftqp.experiment.build.setup": ["ftqp.experiment.loop.run"],
    }
    assert cycles(graph)
    assert floor_of("ftqp.experiment.build.setup") < floor_of("ftqp.experiment.loop.run")
    with pytest.raises(KeyError, match="has no floor"):
        floor_of("ftqp.experiment.wholebody_run")


def test_records_grow_and_keep_their_rows():
    rec = Records(2, 3, 3, 3, ["hand", "posture"], 1)
    assert rec.q.shape == (2, 3) and rec.err.shape == (2, 2, 2) and rec.rows == 0
    for k in range(5):
        rec.reserve(k + 1)
        rec.q[k] = k
        rec.err[k, 1] = (k, 0.0)
        rec.rows = k + 1
    assert rec.capacity >= 5
    np.testing.assert_array_equal(rec.view("q")[:, 0], np.arange(5))
    np.testing.assert_array_equal(rec.errors("posture")[:, 0], np.arange(5))
