"""What the Python package's tests share: the checkout, the built programs (from CTest's
environment, else build/), and a scratch folder per test (pytest's tmp_path)."""

import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("ISAC_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
BUILD_DIR = pathlib.Path(os.environ.get("ISAC_BUILD_DIR", SOURCE_DIR / "build"))
PAPER = str(SOURCE_DIR / "config" / "paper.json")
PAPER_PT = str(SOURCE_DIR / "models" / "paper.pt")


def program(name, default):
    """A built program: $ISAC_<NAME>_EXE (CTest sets it) or its place in the build tree."""
    return os.environ.get(f"ISAC_{name}_EXE", str(BUILD_DIR / default))


ISAC = program("CLI", "tools/isac/isac")
ISAC_TWIN = program("TWIN", "services/twin/isac-twin")
ISAC_AGENT = program("AGENT", "agents/uav/isac-agent")


def run_isac(*args, check=True):
    """Runs `isac args...`; returns the CompletedProcess (text)."""
    return subprocess.run([ISAC, *args], capture_output=True, text=True, check=check, timeout=300)


@pytest.fixture
def paper():
    return PAPER
