"""examples/python run (small sizes) and write their pictures."""

import os
import subprocess
import sys

import pytest

EXAMPLES = os.path.join(os.environ.get("TBE_SOURCE_DIR", ""), "examples", "python")


def run(script, *args):
    out = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), *args],
                         capture_output=True, text=True, timeout=300, env=os.environ)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def test_plan_gain_curves(tmp_path):
    pytest.importorskip("matplotlib")
    out = run("plan_gain_curves.py", str(tmp_path / "g.png"), "--particles", "20",
              "--candidates", "3")
    assert "chosen" in out and (tmp_path / "g.png").stat().st_size > 0


def test_episode_pictures(tmp_path):
    pytest.importorskip("matplotlib")
    run("episode_pictures.py", str(tmp_path), "--particles", "15", "--candidates", "3",
        "--max-iterations", "1")
    assert (tmp_path / "iteration_01.png").exists() and (tmp_path / "summary.png").exists()


def test_entropy_validation(tmp_path):
    pytest.importorskip("matplotlib")
    out = run("entropy_validation.py", str(tmp_path / "f4.png"), "--particles", "30",
              "--seeds", "2")
    assert "recomputed from Python" in out and (tmp_path / "f4.png").exists()
