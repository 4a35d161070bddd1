"""tbe: tactile belief-space exploration, the C++ engine from Python.

The classes and functions are the engine's (pybind11, module tbe._tbe); this file adds the
episode's per-iteration record and run_simulated_episode's keyword interface. docs/design.md
("From Python") states the zero-copy and GIL rules.
"""

import numpy as _np

from ._tbe import *  # noqa: F401,F403
from ._tbe import __version__, kernels  # noqa: F401
from ._tbe import _run_simulated_episode, _threads_arg, Config, PandaScene

# Fields of a record (a line of `tbe_sim --log`) given as numpy arrays, with their row width.
_ARRAYS = {"z": None, "belief": 5, "initial_belief": 5, "executed_tcp_path": 3,
           "true_box": None, "true_box_now": None, "box_half_size": None}


class IterationRecord:
    """One iteration of an episode: the fields of a `tbe_sim --log` line, as attributes.

    z, belief and (iteration 1) initial_belief (n x [x y z yaw weight]), executed_tcp_path
    (K x 3), chosen_trajectory["q"] (steps x 7), replay["rows"] (the truth world during the
    iteration, samples x 17, columns replay["columns"]) and each candidate's gain_curve,
    expected_hw, h_omega and tcp_path are numpy arrays; the rest are Python numbers, strings and
    lists. to_dict() gives the line itself.
    """

    def __init__(self, line):
        self._line = line
        for key, value in line.items():
            if key in _ARRAYS and value is not None:
                value = _np.asarray(value, dtype=_np.uint8 if key == "z" else _np.float64)
                if _ARRAYS[key] is not None:
                    value = value.reshape(-1, _ARRAYS[key])
            elif key == "chosen_trajectory":
                value = {"dt": value["dt"],
                         "q": _np.asarray(value["q"], dtype=_np.float64).reshape(-1, 7)}
            elif key == "candidates":
                value = [_candidate(c) for c in value]
            elif key == "replay":
                value = dict(value, rows=_np.asarray(value["rows"], dtype=_np.float64).reshape(-1, 17))
            setattr(self, key, value)

    def to_dict(self):
        return self._line

    def __repr__(self):
        return (f"IterationRecord(iteration={self.iteration}, contact={self.contact}, "
                f"grasp_probability={self.grasp_probability:.3f})")


def _candidate(c):
    out = dict(c)
    for key in ("gain_curve", "expected_hw", "h_omega", "target"):
        if key in out:
            out[key] = _np.asarray(out[key], dtype=_np.float64)
    out["tcp_path"] = _np.asarray(out["tcp_path"], dtype=_np.float64).reshape(-1, 3)
    return out


def run_simulated_episode(scene=None, config=None, seed=1, on_iteration=None, *, threads=0,
                          episode=-1, **keys):
    """One blind-grasp episode against the simulated Panda, as `tbe_sim --seed seed` runs it.

    scene: a PandaScene (default: the shipped scene, its object as config's `object` section
    names it); config: a tbe.Config or a dict of YAML keys, keyword arguments on top (its
    `object` section must name the scene's object, if it names one); episode >= 0: episode E of `tbe_sim experiment grasp --seed seed`.
    on_iteration(record) is called after each iteration with an IterationRecord, holding the GIL
    (the engine runs without it). Ctrl-C stops the episode at the next iteration. threads: 0 =
    all cores, at most 1024. Returns an EpisodeResult.
    """
    threads = _threads_arg(threads)  # first, as Planner and ParticleFilter check it
    config = Config(config, **keys)
    if scene is None:
        scene = PandaScene.load(config=config)
    record = None if on_iteration is None else (lambda line: on_iteration(IterationRecord(line)))
    return _run_simulated_episode(scene, config, int(seed), int(episode), threads, record)
