"""Shared fixtures: a hermetic grasp cache, the `avplug` program, the repository."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session", autouse=True)
def hermetic_cache(tmp_path_factory):
    """Grasp sets go to a cache of the test session's own."""
    cache = tmp_path_factory.mktemp("avplug-cache")
    os.environ["AVPLUG_CACHE"] = str(cache)
    return cache


@pytest.fixture(scope="session")
def avplug_bin():
    """The `avplug` program: $AVPLUG_BIN, else the release build in target/."""
    path = Path(os.environ.get("AVPLUG_BIN", REPO / "target" / "release" / "avplug"))
    if not path.exists():
        pytest.fail(f"{path} is missing: build the program first (cargo build --release) or set AVPLUG_BIN")
    return path


@pytest.fixture(scope="session")
def run_cli(avplug_bin):
    """Runs the program with arguments, returning its stdout; fails on a non-zero exit."""

    def run(*args, cwd=None):
        proc = subprocess.run(
            [str(avplug_bin), *map(str, args)],
            cwd=cwd or REPO,
            capture_output=True,
            text=True,
            env={**os.environ, "RUST_BACKTRACE": "0"},
        )
        assert proc.returncode == 0, f"avplug {' '.join(map(str, args))} failed:\n{proc.stderr}"
        return proc.stdout

    return run


@pytest.fixture(scope="session")
def scenes():
    return REPO / "scenes"


@pytest.fixture
def workdir(tmp_path):
    """A temporary folder with the repository's scenes."""
    shutil.copytree(REPO / "scenes", tmp_path / "scenes")
    return tmp_path
