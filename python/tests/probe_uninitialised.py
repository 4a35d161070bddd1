"""Every bound class, made by __new__ without __init__, and everything that reads such an object.

Run by test_uninitialised.py in a subprocess (a crash here is that test's failure, not
pytest's) and by hand (`python3 probe_uninitialised.py`). Prints one JSON line as each case
starts ({"start": case}) and one as it ends ({"case", "class", "kind", "outcome", "message"}):
outcome is "returned" or the exception's type name. The last line is {"classes": [...]}.
Arguments name cases to skip (to go on past a case that crashes, measuring a build without the
guard).

The classes are every pybind11 class reachable from tbe._tbe and its submodules. For each, an
object made by cls.__new__(cls) has every public property read (and set, where it has a
setter), every public method called, and every dunder method of the class called (bar
__init__ and __setstate__, which initialise); a call gets as many arguments as its signature
needs, each the uninitialised object itself (the first argument that does not fit makes it
"incompatible function arguments", and the next arity is tried). Then uninitialised objects are
passed as the arguments of the module's functions and constructors.
"""

import gc
import inspect
import json
import sys

import numpy as np

import tbe

INCOMPATIBLE = "incompatible function arguments"
SKIP_DUNDERS = {"__init__", "__new__", "__setstate__", "__doc__", "__module__", "__dict__",
                "__weakref__", "__members__", "__entries"}


def bound_classes():
    """Every pybind11 class under tbe._tbe (its submodules and nested classes too), in order."""
    found, seen = [], set()

    def walk(ns):
        for name in sorted(vars(ns)):
            value = vars(ns)[name]
            if id(value) in seen:
                continue
            if inspect.ismodule(value) and value.__name__.startswith("tbe._tbe"):
                seen.add(id(value))
                walk(value)
            elif isinstance(value, type) and type(value).__name__ == "pybind11_type":
                seen.add(id(value))
                found.append(value)
                walk(value)

    walk(tbe._tbe)
    return found


def public_name(cls):
    return cls.__module__.replace("tbe._tbe", "tbe", 1) + "." + cls.__qualname__


def emit(**record):
    print(json.dumps(record), flush=True)


SKIP = set(sys.argv[1:])


def run(case, cls_name, kind, f):
    if case in SKIP:
        emit(case=case, **{"class": cls_name}, kind=kind, outcome="skipped", message="")
        return
    emit(start=case)
    try:
        value = f()
    except BaseException as e:  # noqa: B902 - every ending is recorded
        emit(case=case, **{"class": cls_name}, kind=kind, outcome=type(e).__name__,
             message=str(e).splitlines()[0] if str(e) else "")
        return
    emit(case=case, **{"class": cls_name}, kind=kind, outcome="returned",
         message=type(value).__name__)


def call_with_arity(f, filler):
    """f(filler, ...) with the fewest arguments its signature takes; the last TypeError of
    argument matching if no arity matches."""
    last = None
    for k in range(8):
        try:
            return f(*([filler] * k))
        except TypeError as e:
            if INCOMPATIBLE not in str(e) and "takes" not in str(e):
                raise
            last = e
    raise last


def probe_class(cls):
    name = public_name(cls)
    obj = cls.__new__(cls)
    for attr in sorted(dir(cls)):
        static = inspect.getattr_static(cls, attr)
        dunder = attr.startswith("__") and attr.endswith("__")
        if dunder and (attr in SKIP_DUNDERS or attr not in vars(cls)):
            continue
        if attr.startswith("_") and not dunder:
            continue
        if isinstance(static, (staticmethod, classmethod)) or isinstance(static, cls):
            continue  # a static method or an enum's member: reads no object
        if type(static).__name__ == "pybind11_static_property":
            continue
        case = f"{name}.{attr}"
        if isinstance(static, property):
            run(case, name, "property get", lambda: getattr(obj, attr))
            if static.fset is not None:
                run(case + " =", name, "property set", lambda: setattr(obj, attr, obj))
        elif callable(static):
            kind = "dunder" if dunder else "method"
            run(case + "()", name, kind, lambda: call_with_arity(getattr(obj, attr), obj))
    return obj


def probe_arguments(made):
    """Uninitialised objects as the arguments of functions, constructors and unbound calls."""
    u = {cls.__name__: obj for cls, obj in made.items()}
    scene = tbe.PandaScene.load()
    half = [0.05, 0.05, 0.05]
    cases = {
        "repr(Pose)": lambda: repr(u["Pose"]),
        "len(Belief)": lambda: len(u["Belief"]),
        "RngPurpose == RngPurpose": lambda: u["RngPurpose"] == u["RngPurpose"],
        "hash(RngPurpose)": lambda: hash(u["RngPurpose"]),
        "Belief.copy(uninitialised)": lambda: tbe.Belief.copy(u["Belief"]),
        "Planner.threads.fget(uninitialised)": lambda: tbe.Planner.threads.fget(u["Planner"]),
        "Planner(uninitialised scene)": lambda: tbe.Planner(u["PandaScene"], threads=1),
        "ParticleFilter(uninitialised scene)":
            lambda: tbe.ParticleFilter(u["PandaScene"], threads=1),
        "Config(uninitialised Config)": lambda: tbe.Config(u["Config"]),
        "grasp_probability(uninitialised Belief)": lambda: tbe.grasp_probability(u["Belief"], half),
        "grasp_succeeds_on(uninitialised Pose)":
            lambda: tbe.grasp_succeeds_on(u["Pose"], tbe.Pose(), half),
        "sample_prior(uninitialised PriorConfig)":
            lambda: tbe.sample_prior(u["PriorConfig"], 3, tbe.Rng(1)),
        "sample_prior(uninitialised Rng)": lambda: tbe.sample_prior(tbe.PriorConfig(), 3, u["Rng"]),
        "random_true_pose(uninitialised scene)":
            lambda: tbe.random_true_pose(u["PandaScene"], tbe.Rng(1)),
        "run_simulated_episode(uninitialised scene)":
            lambda: tbe.run_simulated_episode(u["PandaScene"], threads=1),
        "Motion(uninitialised JointState)":
            lambda: tbe.Motion(u["JointState"], np.zeros((5, 7)), dt=0.004,
                               z=np.zeros(1, dtype=bool)),
        "kernels.box_distance(uninitialised Belief)":
            lambda: tbe.kernels.box_distance(np.zeros(1, dtype=np.int64), np.ones((1, 3)),
                                             np.zeros((1, 3)), np.eye(3).reshape(1, 3, 3), half,
                                             u["Belief"]),
        "experiments.sample_family(uninitialised Rng)":
            lambda: tbe.experiments.sample_family("gaussian", 1.0, u["Rng"], 3),
        "PandaScene.nominal_box_pose(uninitialised)":
            lambda: tbe.PandaScene.nominal_box_pose(u["PandaScene"]),
        "Belief.__init__ after __new__": lambda: init_after_new(),
    }
    for case, f in cases.items():
        run(case, "(arguments)", "argument", f)
    del scene


def init_after_new():
    """__init__ run late still makes a working object."""
    b = tbe.Belief.__new__(tbe.Belief)
    b.__init__(4)
    assert len(b) == 4 and b.x.shape == (4,)
    return b


def main():
    classes = bound_classes()
    made = {}
    for cls in classes:
        made[cls] = probe_class(cls)
    probe_arguments(made)
    made.clear()  # freeing uninitialised objects must not crash either
    gc.collect()
    emit(classes=[public_name(c) for c in classes])
    return 0


if __name__ == "__main__":
    sys.exit(main())
