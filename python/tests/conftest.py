"""Shared fixtures: the build's tbe_sim and the shipped scene (ctest sets the environment)."""

import os
import subprocess
import json

import pytest

import tbe


@pytest.fixture(scope="session")
def world():
    return tbe.PandaScene.load()


@pytest.fixture(scope="session")
def scene(world):
    """The planning model, as tbe_sim plan and the episode make it (4 ms steps)."""
    return world.with_timestep(0.004)


def tbe_sim(*args):
    """Runs the build's tbe_sim with --json and returns its JSON answer."""
    exe = os.environ.get("TBE_SIM")
    if not exe:
        pytest.fail("TBE_SIM is not set (run through ctest)")
    out = subprocess.run([exe, *args, "--json"], check=False, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])
