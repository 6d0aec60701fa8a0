"""The examples of examples/python run (their own --smoke): the PPO trainer for two updates, the
side-by-side comparison for two short episodes."""

import os
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR


def run_example(name, *args):
    env = dict(os.environ)
    out = subprocess.run([sys.executable, str(SOURCE_DIR / "examples" / "python" / name), "--smoke", *args],
                         capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def test_ppo_example_trains_for_two_updates(tmp_path):
    pytest.importorskip("torch")
    text = run_example("train_ppo.py", "--out", str(tmp_path))
    assert "update    1" in text and "random walk coverage" in text and "final policy" in text
    rows = (tmp_path / "curve.csv").read_text().splitlines()
    assert rows[0] == "update,seconds,coverage,random_walk" and len(rows) == 3
    assert (tmp_path / "ppo.pt").stat().st_size > 0


def test_compare_example_prints_the_table():
    text = run_example("compare.py")
    assert "paper.pt (MARL)" in text and "lawnmower" in text and "coverage %" in text
