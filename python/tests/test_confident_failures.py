"""tools/confident_failures.py: a small sweep's confident episodes replay as their rows say."""

import csv
import json
import os
import subprocess
import sys

import pytest

TOOL = os.path.join(os.environ.get("TBE_SOURCE_DIR", ""), "tools", "confident_failures.py")


def run_tool(*args):
    return subprocess.run([sys.executable, TOOL, *args], capture_output=True, text=True,
                          timeout=300, env=os.environ)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """Four episodes of each method, 20 particles, 3 candidates, a threshold most reach."""
    d = tmp_path_factory.mktemp("sweep")
    cfg = d / "c.yaml"
    cfg.write_text("grasp_threshold: 0.2\n")
    out = subprocess.run([os.environ["TBE_SIM"], "experiment", "grasp", "--episodes", "4",
                          "--method", "both", "--particles", "20", "--candidates", "3",
                          "--max-iterations", "4", "--config", str(cfg), "--out", str(d / "s"),
                          "--quiet", "--no-plot", "--threads", "1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return d / "s"


@pytest.mark.parametrize("method", ["proposed", "uninformed"])
def test_replays_every_confident_episode(sweep, tmp_path, method):
    with open(sweep / "grasp.csv", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f)
                if r["method"] == method and r["trigger"] == "confident"]
    failed = [r for r in rows if r["success"] == "0"]
    lifted = [r for r in rows if r["success"] == "1"]
    assert rows  # the threshold makes some grasps confident
    out = run_tool(str(sweep), "--method", method, "--out", str(tmp_path / "r.jsonl"))
    assert out.returncode == 0, out.stderr
    assert f"| failed | {len(failed)} |" in out.stdout
    assert f"| lifted (first 30) | {len(lifted)} |" in out.stdout
    recs = [json.loads(line) for line in open(tmp_path / "r.jsonl", encoding="utf-8")]
    assert [r["episode"] for r in recs] == [int(r["episode"]) for r in failed + lifted]
    for rec, row in zip(recs, failed + lifted):
        assert rec["iterations"] == int(row["iterations"])
        assert 0 <= rec["near_true_yaw_grasp"] <= 1


def test_a_config_other_than_the_runs_does_not_replay(sweep, tmp_path):
    # The same rows under another recorded config: the replay differs and the tool says so.
    other = tmp_path / "s"
    other.mkdir()
    (other / "grasp.csv").write_text((sweep / "grasp.csv").read_text())
    summary = json.loads((sweep / "summary.json").read_text())
    summary["provenance"]["config"]["content"] = "grasp_threshold: 0.6\n"
    (other / "summary.json").write_text(json.dumps(summary))
    out = run_tool(str(other))
    assert out.returncode == 2
    assert "does not replay" in out.stderr


def test_not_a_sweep_directory(tmp_path):
    out = run_tool(str(tmp_path))
    assert out.returncode == 2
    assert out.stderr.startswith("confident_failures: ") and out.stderr.count("\n") == 1
