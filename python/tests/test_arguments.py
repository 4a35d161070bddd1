"""Arguments every Python surface checks alike: `threads` (the CLI's [0, 1024]) and paths (whole,
a NUL byte refused, never cut short)."""

import os

import numpy as np
import pytest

import tbe

THREADS = r"^threads must be an integer in \[0, 1024\] \(0: all cores\), not "

# Every surface that takes threads, as a call of one argument.
SURFACES = {
    "Planner": lambda scene, t, **k: tbe.Planner(scene, threads=t, **k),
    "ParticleFilter": lambda scene, t, **k: tbe.ParticleFilter(scene, threads=t, **k),
    "run_simulated_episode": lambda scene, t, **k: tbe.run_simulated_episode(scene, threads=t, **k),
}


@pytest.mark.parametrize("surface", SURFACES)
@pytest.mark.parametrize("threads", [1025, 4096, 2**31, 2**80, -1, -2**80, 2.5, "4", None])
def test_threads_outside_the_cli_range_is_an_input_error(scene, surface, threads):
    with pytest.raises(tbe.InputError, match=THREADS) as e:
        SURFACES[surface](scene, threads)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("surface", SURFACES)
@pytest.mark.parametrize("threads", [0, 1024, np.int64(1024), True])
def test_threads_inside_the_range_passes_the_check(scene, surface, threads):
    # The check comes first: with a bad key too, the key's error is what is raised, so the
    # bound itself is seen to pass without building 1,024 workers.
    with pytest.raises(tbe.InputError, match="unknown key 'particle'"):
        SURFACES[surface](scene, threads, particle=3)


def test_threads_are_used(scene):
    assert tbe.Planner(scene, threads=2).threads == 2
    assert tbe.Planner(scene, threads=np.int32(1)).threads == 1


class FsPath:
    """An os.PathLike that is not a str (what pathlib gives, but holding any text)."""

    def __init__(self, text):
        self.text = text

    def __fspath__(self):
        return self.text


def path_forms(text):
    return {"str": text, "bytes": os.fsencode(text), "PathLike": FsPath(text)}


SCENE = os.path.join(os.environ.get("TBE_SOURCE_DIR", ""), "scenes", "panda_box.xml")
CONFIG = os.path.join(os.environ.get("TBE_SOURCE_DIR", ""), "tools", "example_config.yaml")
# A NUL after a whole path (the file C would open), inside it, and first.
NUL_PATHS = {"after": "{}\0.junk", "inside": "{}\0/../panda_box.xml", "first": "\0{}"}


@pytest.mark.parametrize("form", ["str", "bytes", "PathLike"])
@pytest.mark.parametrize("where", NUL_PATHS)
def test_a_scene_path_with_a_nul_byte_is_a_scene_error(form, where):
    path = path_forms(NUL_PATHS[where].format(SCENE))[form]
    with pytest.raises(tbe.SceneError, match="^a scene path must not hold a NUL byte$"):
        tbe.PandaScene.load(path)


@pytest.mark.parametrize("form", ["str", "bytes", "PathLike"])
@pytest.mark.parametrize("where", NUL_PATHS)
def test_a_config_path_with_a_nul_byte_is_an_input_error(form, where):
    path = path_forms(NUL_PATHS[where].format(CONFIG))[form]
    with pytest.raises(tbe.InputError, match="^a config path must not hold a NUL byte$"):
        tbe.Config.from_yaml(path)


@pytest.mark.parametrize("form", ["str", "bytes", "PathLike"])
def test_every_path_form_loads(form):
    assert tbe.PandaScene.load(path_forms(SCENE)[form]).path == SCENE
    assert tbe.Config.from_yaml(path_forms(CONFIG)[form]).particles == tbe.Config().particles


def test_a_path_that_is_no_path_is_a_type_error():
    with pytest.raises(TypeError, match="os.PathLike"):
        tbe.PandaScene.load(3)
    with pytest.raises(TypeError, match="os.PathLike"):
        tbe.Config.from_yaml(3)
