"""Fixtures and settings shared by several test files."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # every figure is drawn off-screen

import pytest

REPOSITORY = Path(__file__).resolve().parents[1]

#: timeout (s) of tests marked ``slow`` that do not set their own (the default is in pyproject)
SLOW_TIMEOUT = 3600.0

#: a small valid run file: non-local elasticity (reference problem B1's parameters), L = 50
SMALL_RUN = """
[parameters]
phi_mean = 0.4
chi = 3.0
G = 0.01
K = 0.01
ell = 2.0
[grid]
L = 50.0
[time]
t_end = 1000.0
[initial]
seed = 4
"""


def comparable(ds):
    """A collated dataset without its wall-clock quantities (run time, creation date)."""
    ds = ds.drop_vars("wall_time")
    ds.attrs = {k: v for k, v in ds.attrs.items() if k != "created"}
    return ds


def file_ids(directory):
    """(inode, mtime) of every run file of a sweep: unchanged iff the run was not written again."""
    return {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in Path(directory).glob("runs/*/r*.nc")}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("slow") and not item.get_closest_marker("timeout"):
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT))


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    """The repository's ``examples`` directory."""
    return REPOSITORY / "examples"


@pytest.fixture
def run_file(tmp_path: Path) -> Path:
    """``tmp_path/run.toml`` holding :data:`SMALL_RUN`."""
    path = tmp_path / "run.toml"
    path.write_text(SMALL_RUN)
    return path


@pytest.fixture
def gelphase_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., tuple[int, str, str]]:
    """Run the ``gelphase`` command line in this process: ``(exit code, stdout, stderr)``."""
    from gelphase.cli import main

    def run(*args: object) -> tuple[int, str, str]:
        capsys.readouterr()  # drop anything printed before
        code = main([str(a) for a in args])
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run
