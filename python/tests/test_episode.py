"""An episode from Python against `tbe_sim --seed S --json` and its --log; callbacks and Ctrl-C."""

import json
import os
import subprocess
import sys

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
    # The CLI log: one line per iteration, then the grasp line; a record is its iteration's line,
    # every field and every value, with what `tbe_sim render` replays (scene, replay, the prior).
    assert len(lines) == len(records) + 1
    assert set(lines[-1]) == {"grasp", "scene"}
    assert lines[-1]["grasp"]["lifted"] == res.success
    for rec, line in zip(records, lines):
        assert isinstance(rec, tbe.IterationRecord)
        assert rec.to_dict() == line
        assert set(vars(rec)) - {"_line"} == set(line)
        assert ("initial_belief" in line) == (line["iteration"] == 1)
        assert rec.belief.shape == (20, 5) and rec.chosen_trajectory["q"].shape[1] == 7
        assert rec.z.dtype == np.uint8 and rec.z.shape == (len(line["z"]),)
        assert rec.candidates[0]["gain_curve"].dtype == np.float64
        assert rec.replay["rows"].shape[1] == 17 and len(rec.replay["rows"]) > 10
        assert rec.scene["fingerprint"] == line["scene"]["fingerprint"]
    assert records[0].initial_belief.shape == (20, 5)
    prior = res.initial_belief
    np.testing.assert_array_equal(records[0].initial_belief[:, :3], prior.position())
    np.testing.assert_array_equal(records[0].initial_belief[:, 3], prior.yaw())


def test_callback_errors_propagate(world):
    def boom(rec):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        tbe.run_simulated_episode(world, SMALL, seed=1, on_iteration=boom)
    with pytest.raises(tbe.InputError, match="unknown key 'particle'"):
        tbe.run_simulated_episode(world, particle=3)


CTRL_C = r"""
import os, signal, sys, threading, time, tbe
# An episode that cannot end early: readings that carry almost no information and no resampling
# keep P(grasp) below 1, so it would run all 1000 iterations (minutes).
cfg = dict(particles=10, candidates=2, max_iterations=1000, grasp_threshold=1.0, alpha_tp=0.101,
           alpha_fp=0.1, resample=False)
fired, handled = [], []
def on_sigint(signum, frame):
    handled.append(time.perf_counter())
    raise KeyboardInterrupt
signal.signal(signal.SIGINT, on_sigint)
def ctrl_c():
    fired.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
# Ctrl-C a second in, while the engine runs with the GIL released. No callback: only the module's
# own signal check between iterations runs the handler before the episode returns.
threading.Timer(1.0, ctrl_c).start()
try:
    tbe.run_simulated_episode(None, cfg, seed=1)
except KeyboardInterrupt:
    print("interrupted after", handled[0] - fired[0])
    sys.exit(0)
print("not interrupted")
sys.exit(1)
"""


def test_ctrl_c_stops_an_episode_at_the_next_iteration():
    out = subprocess.run([sys.executable, "-c", CTRL_C], capture_output=True, text=True,
                         timeout=600, env=os.environ)
    assert out.returncode == 0, out.stdout + out.stderr
    assert float(out.stdout.split()[-1]) < 10  # one iteration, not the rest of the episode


def test_scenario_from_a_dict(world):
    # The YAML config's scenario section as a nested dict: its modes and truth draw are used.
    cfg = tbe.Config(scenario={"name": "one_mode", "truth": "mode_centre",
                               "modes": [{"centre": [0.45, 0.12, 0.3]}]})
    p = tbe.random_true_pose(world, tbe.Rng(1), cfg)
    assert (p.pos[0], p.pos[1]) == (0.45, 0.12)
    assert p.yaw == pytest.approx(0.3)
    with pytest.raises(tbe.InputError, match="scenario.truth"):
        tbe.Config(scenario={"truth": "anywhere"})
