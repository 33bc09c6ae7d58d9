"""Build hook (the rest of the metadata is in pyproject.toml): the wheel carries copies of the
repository's top-level ``configs/`` and ``tasks/`` as ``ftqp/_shipped/configs`` and
``ftqp/_shipped/tasks``, where :mod:`ftqp.files.shipped` finds them after a plain ``pip install .``.
An editable install copies nothing: there ``ftqp.files.shipped`` uses the repository's own folders."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
SHIPPED = ("configs", "tasks")


class BuildPyWithShipped(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib) / "ftqp" / "_shipped"
        shutil.rmtree(target, ignore_errors=True)  # no stale files from an earlier build
        for name in SHIPPED:
            src = HERE / name
            if not src.is_dir():
                raise SystemExit(f"setup.py: {src} is missing; the wheel must ship configs/ and tasks/")
            shutil.copytree(src, target / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


setup(cmdclass={"build_py": BuildPyWithShipped})
