#!/usr/bin/env python3
"""Checks that the engine's layers keep their order (docs/design.md, "Layout").

  python3 tools/check_layers.py [ROOT]      check the tree at ROOT (default: this repository)
  python3 tools/check_layers.py --self-test plant violations in a scratch tree: each must fail

Every engine file lives in a layer folder (engine/src/<layer>/, engine/include/tbe/engine/<layer>/)
and includes only headers of its own layer or of the layers before it in LAYERS; nothing in the
engine includes the experiments; no engine source is longer than MAX_LINES. Prints one line per
violation and exits 1 if there is any.
"""
import pathlib
import re
import sys
import tempfile

LAYERS = ["core", "mujoco", "kinematics", "rollouts", "filter", "planning", "robot", "task"]
MAX_LINES = 600
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


def layer_of_include(path):
    """The layer an engine include names ("tbe/engine/<layer>/x.hpp" or a private
    "<layer>/x.hpp"), "experiments" for the experiments, None for anything else."""
    parts = path.split("/")
    if parts[:2] == ["tbe", "engine"] and len(parts) >= 4:
        return parts[2]
    if parts[:2] == ["tbe", "experiments"]:
        return "experiments"
    if len(parts) == 2 and parts[0] in LAYERS:
        return parts[0]
    return None


def check(root):
    root = pathlib.Path(root)
    errors = []
    dirs = [root / "engine" / "src", root / "engine" / "include" / "tbe" / "engine"]
    for base in dirs:
        for f in sorted(base.rglob("*")):
            if f.suffix not in (".cpp", ".hpp"):
                continue
            rel = f.relative_to(root)
            own = f.relative_to(base).parts
            if len(own) != 2 or own[0] not in LAYERS:
                errors.append(f"{rel}: not in a layer folder ({', '.join(LAYERS)})")
                continue
            rank = LAYERS.index(own[0])
            text = f.read_text()
            for inc in INCLUDE.findall(text):
                layer = layer_of_include(inc)
                if layer is None:
                    continue
                if layer == "experiments":
                    errors.append(f"{rel}: the engine includes the experiments ({inc})")
                elif layer not in LAYERS:
                    errors.append(f"{rel}: includes {inc}, which is in no layer")
                elif LAYERS.index(layer) > rank:
                    errors.append(f"{rel}: layer {own[0]} includes {inc} of layer {layer}, above it")
            lines = text.count("\n")
            if f.suffix == ".cpp" and lines > MAX_LINES:
                errors.append(f"{rel}: {lines} lines, more than {MAX_LINES}")
    return errors


def self_test():
    cases = {
        "engine/src/core/a.cpp": '#include "tbe/engine/rollouts/rollout_pool.hpp"\n',
        "engine/include/tbe/engine/filter/b.hpp": '#include "tbe/experiments/x.hpp"\n',
        "engine/src/flat.cpp": "\n",
        "engine/src/robot/long.cpp": "\n" * (MAX_LINES + 1),
        "engine/src/mujoco/c.cpp": '#include "filter/support.hpp"\n',
    }
    fine = {
        "engine/src/task/ok.cpp": '#include "tbe/engine/core/belief.hpp"\n#include "core/x.hpp"\n'
        '#include <mujoco/mujoco.h>\n#include "tbe/kernels/likelihood.hpp"\n',
    }
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in fine.items():
            p = pathlib.Path(tmp, name)
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text)
        if check(tmp):
            print(f"self-test: a tree that keeps the layers fails: {check(tmp)}")
            ok = False
        for name, text in cases.items():
            p = pathlib.Path(tmp, name)
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text)
            found = [e for e in check(tmp) if e.startswith(name)]
            if not found:
                print(f"self-test: {name} is not reported")
                ok = False
            p.unlink()
    print("self-test: every planted violation is reported" if ok else "self-test failed")
    return 0 if ok else 1


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    root = argv[1] if len(argv) > 1 else pathlib.Path(__file__).resolve().parent.parent
    errors = check(root)
    for e in errors:
        print(e)
    if not errors:
        print(f"layers kept: {', '.join(LAYERS)}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
