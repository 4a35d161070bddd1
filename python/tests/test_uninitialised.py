"""An object whose __init__ never ran (cls.__new__(cls)) is a TypeError naming its class wherever
it is read, for every bound class: never a crash, never garbage (probe_uninitialised.py)."""

import json
import os
import re
import subprocess
import sys

PROBE = os.path.join(os.path.dirname(__file__), "probe_uninitialised.py")


def probe():
    out = subprocess.run([sys.executable, PROBE], capture_output=True, text=True, timeout=300)
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    started = [line["start"] for line in lines if "start" in line]
    assert out.returncode == 0, (
        f"the probe ended with status {out.returncode} in case {started[-1] if started else None!r}"
        f" (a negative status is the signal that killed it)\n{out.stderr[-2000:]}")
    return [line for line in lines if "case" in line], lines[-1]["classes"]


def test_every_read_of_an_uninitialised_object_is_a_type_error_naming_its_class():
    results, classes = probe()
    # The walk finds every class (the ones issue 37 names among them), each with its cases.
    for name in ("tbe.Planner", "tbe.ParticleFilter", "tbe.PandaScene", "tbe.Belief",
                 "tbe.Config", "tbe.PlanResult", "tbe.EpisodeResult", "tbe.RngPurpose"):
        assert name in classes
    per_class = {c: [r for r in results if r["class"] == c] for c in classes}
    assert all(per_class.values()), [c for c, rs in per_class.items() if not rs]
    wrong = []
    for r in results:
        owner = r["class"] if r["class"] != "(arguments)" else r"tbe\.\w+"
        if r["case"] == "Belief.__init__ after __new__":
            ok = r["outcome"] == "returned"
        else:
            ok = r["outcome"] == "TypeError" and re.match(
                owner + r": uninitialised object \(made by __new__ without __init__\)",
                r["message"])
        if not ok:
            wrong.append(f'{r["case"]}: {r["outcome"]}: {r["message"]}')
    assert not wrong, "\n".join(wrong)
    assert len(results) > 100
