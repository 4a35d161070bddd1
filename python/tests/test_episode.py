"""An episode from Python against `tbe_sim --seed S --json` and its --log; callbacks and Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

import tbe
from conftest import tbe_sim

SMALL = dict(particles=20, candidates=4, max_iterations=2)
FLAGS = ["--particles", "20", "--candidates", "4", "--max-iterations", "2"]


def test_episode_equals_tbe_sim(world, tmp_path):
    seed = 4
    records = []
    res = tbe.run_simulated_episode(world, SMALL, seed=seed, on_iteration=records.append)
    ref = tbe_sim("--seed", str(seed), *FLAGS, "--log", str(tmp_path / "ep.jsonl"))
    assert res.success == ref["success"]
    assert res.iterations == ref["iterations"] == len(records)
    assert res.grasp_probability == ref["grasp_probability"]
    lines = [json.loads(s) for s in (tmp_path / "ep.jsonl").read_text().splitlines()]
    assert len(lines) == len(records)
    for rec, line in zip(records, lines):
        assert isinstance(rec, tbe.IterationRecord)
        assert rec.to_dict() == line  # every field of the log, every value
        assert set(vars(rec)) - {"_line"} == set(line)
        assert rec.belief.shape == (20, 5) and rec.chosen_trajectory["q"].shape[1] == 7
        assert rec.z.dtype == np.uint8 and rec.z.shape == (len(line["z"]),)
        assert rec.candidates[0]["gain_curve"].dtype == np.float64


def test_callback_errors_propagate(world):
    def boom(rec):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        tbe.run_simulated_episode(world, SMALL, seed=1, on_iteration=boom)
    with pytest.raises(tbe.InputError, match="unknown key 'particle'"):
        tbe.run_simulated_episode(world, particle=3)


CTRL_C = r"""
import os, signal, threading, sys, tbe
seen = []
def interrupt_soon(rec):
    if rec.iteration == 1:
        # Ctrl-C while the engine runs the next iteration (GIL released).
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
    seen.append(rec.iteration)
try:
    tbe.run_simulated_episode(None, dict(particles=10, candidates=2, max_iterations=50,
                                         grasp_threshold=1.0), seed=1, on_iteration=interrupt_soon)
except KeyboardInterrupt:
    print("interrupted after", len(seen))
    sys.exit(0)
print("not interrupted", len(seen))
sys.exit(1)
"""


def test_ctrl_c_stops_an_episode_at_the_next_iteration():
    out = subprocess.run([sys.executable, "-c", CTRL_C], capture_output=True, text=True,
                         timeout=300, env=os.environ)
    assert out.returncode == 0, out.stdout + out.stderr
    words = out.stdout.split()
    assert words[:2] == ["interrupted", "after"] and 1 <= int(words[2]) <= 3
