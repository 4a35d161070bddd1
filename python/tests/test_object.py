"""The object's description (tbe.ObjectShape, PandaScene.object): geoms, footprint and widths,
each against numpy computed here, and the grasp on an object against the box's."""

import shutil
from pathlib import Path

import numpy as np
import pytest

import tbe


def turn(yaw):
    return np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])


def np_width(points, direction):
    d = np.asarray(direction) / np.linalg.norm(direction)
    p = points @ d
    return p.max() - p.min()


def test_the_scene_object_is_its_box(world):
    obj = world.object
    assert isinstance(obj, tbe.ObjectShape)
    assert obj.single_centred_box
    [g] = obj.geoms
    assert g.type == "box"
    assert g.size == pytest.approx(world.box_half_size)
    pose = world.nominal_box_pose()
    d = obj.describe(pose)
    assert d["geoms"][0]["type"] == "box"
    assert d["narrowest_width"]["width"] == pytest.approx(2 * world.box_half_size[1])
    assert not d["narrowest_width"]["round"]
    lo, hi = d["vertical_extent"]
    assert hi - lo == pytest.approx(2 * world.box_half_size[2])
    # The footprint: the box's four corners, as numpy turns them.
    hx, hy, _ = world.box_half_size
    yaw = 0.3
    p = tbe.Pose.planar(0.5, 0.1, 0.03, yaw)
    corners = np.array([[sx * hx, sy * hy] for sx in (-1, 1) for sy in (-1, 1)]) @ turn(yaw).T
    corners += [0.5, 0.1]
    fp = obj.footprint(p)
    assert fp.shape == (4, 2)
    for c in corners:
        assert np.min(np.linalg.norm(fp - c, axis=1)) < 1e-12
    # Counter-clockwise: a positive area.
    x, y = fp[:, 0], fp[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area == pytest.approx(4 * hx * hy)


def test_a_union_footprint_and_narrowest_width_match_numpy():
    # A bottle: a wide cylinder and a narrow one above it, off-centre; and a mesh wedge.
    wedge = np.array([[0, 0, 0], [0.06, 0, 0], [0, 0.03, 0], [0, 0, 0.04], [0.06, 0, 0.04],
                      [0, 0.03, 0.04]], dtype=float)
    obj = tbe.ObjectShape([
        tbe.ObjectGeom("cylinder", size=(0.03, 0.04, 0)),
        tbe.ObjectGeom("cylinder", size=(0.012, 0.03, 0), pos=(0.01, 0, 0.07)),
        tbe.ObjectGeom("mesh", vertices=wedge, pos=(0, 0.02, 0)),
    ])
    pose = tbe.Pose.planar(0.4, -0.1, 0.04, 0.8)
    fp = obj.footprint(pose)
    # Every point numpy samples on the geoms' outlines lies in the footprint, to its bound.
    pts = []
    a = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    for r, c in [(0.03, (0, 0)), (0.012, (0.01, 0))]:
        pts.append(np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], axis=1))
    pts.append(wedge[:, :2] + [0, 0.02])
    pts = np.concatenate(pts) @ turn(0.8).T + [0.4, -0.1]
    bound = 0.03 * (1 - np.cos(np.pi / 64)) + 1e-12
    for k in range(len(fp)):
        e = fp[(k + 1) % len(fp)] - fp[k]
        n = np.array([e[1], -e[0]]) / np.linalg.norm(e)  # outward
        assert np.max((pts - fp[k]) @ n) <= bound
    # The narrowest width: numpy's minimum over 3600 directions of the samples' width.
    dirs = np.linspace(0, np.pi, 3600, endpoint=False)
    widths = [np_width(pts, (np.cos(t), np.sin(t))) for t in dirs]
    n = obj.narrowest_width(pose)
    assert n["width"] == pytest.approx(min(widths), abs=1e-5)
    assert np.linalg.norm(n["direction"]) == pytest.approx(1.0)
    assert obj.horizontal_width(pose, n["direction"]) == pytest.approx(n["width"])
    assert np_width(pts, n["direction"]) == pytest.approx(n["width"], abs=1e-5)
    lo, hi = obj.vertical_extent(pose)
    assert (lo, hi) == pytest.approx((0.0, 0.14))
    assert [g.type for g in obj.geoms] == ["cylinder", "cylinder", "mesh"]
    assert obj.geoms[2].vertices.shape == (6, 3)


def test_round_objects_and_bad_geoms():
    ball = tbe.ObjectShape([tbe.ObjectGeom("sphere", size=(0.03, 0, 0))])
    n = ball.narrowest_width(tbe.Pose.planar(0.5, 0, 0.03, 0.4))
    assert n["round"]
    assert n["width"] == pytest.approx(0.06)
    assert n["direction"] == pytest.approx([-np.sin(0.4), np.cos(0.4)])
    with pytest.raises(tbe.InputError, match="type 'cone' is not one of"):
        tbe.ObjectGeom("cone")
    with pytest.raises(tbe.InputError):
        tbe.ObjectShape([tbe.ObjectGeom("sphere", size=(-1, 0, 0))])
    with pytest.raises(tbe.InputError):
        tbe.ObjectShape([])
    with pytest.raises(tbe.InputError, match="direction"):
        ball.horizontal_width(tbe.Pose(), (0, 0))


def test_the_grasp_on_the_scene_object_is_the_box_grasp(world):
    obj, half = world.object, world.box_half_size
    b = tbe.sample_prior(tbe.bimodal_prior(world.nominal_box_pose()), 60, tbe.Rng(2))
    pose, p = tbe.grasp_estimate(b, obj)
    pose_box, p_box = tbe.grasp_estimate(b, half)
    assert p == p_box
    assert pose.pos == pose_box.pos
    assert tbe.grasp_probability(b, obj) == tbe.grasp_probability(b, half)
    for i in range(b.size):
        assert tbe.grasp_succeeds_on(pose, b.pose(i), obj) == \
            tbe.grasp_succeeds_on(pose, b.pose(i), half)
    position, yaw = tbe.grasp_target(pose, obj)
    assert position == pytest.approx([pose.pos[0], pose.pos[1], pose.pos[2]])
    tbe.check_graspable(obj, world.nominal_box_pose())
    wide = tbe.ObjectShape([tbe.ObjectGeom("cylinder", size=(0.04, 0.03, 0))])
    with pytest.raises(tbe.InputError, match="cannot close on it in any direction"):
        tbe.check_graspable(wide, world.nominal_box_pose())


def _two_objects(tmp_path):
    """A scene of the Panda, a table and two bodies on free joints (a copy of panda.xml beside)."""
    scenes = Path(tbe.default_scene_dir())
    shutil.copy(scenes / "panda.xml", tmp_path / "panda.xml")
    path = tmp_path / "two.xml"
    path.write_text("""<mujoco><include file="panda.xml"/><worldbody>
      <geom name="table" type="plane" size="0.6 0.6 0.05"/>
      <body name="block" pos="0.3 -0.3 0.03"><freejoint/>
        <geom type="box" size="0.02 0.02 0.03" mass="0.1"/></body>
      <body name="can" pos="0.5 0.05 0.04"><freejoint/>
        <geom name="can_shell" type="cylinder" size="0.025 0.04" mass="0.1"/></body>
    </worldbody></mujoco>""")
    return path


def test_the_scene_object_is_chosen_by_the_config(tmp_path):
    can = tbe.PandaScene.load(Path(tbe.default_scene_dir()) / "panda_cylinder.xml")
    assert (can.object_body, can.object_support) == ("can", "tabletop")
    assert [g.type for g in can.object.geoms] == ["cylinder"]
    path = _two_objects(tmp_path)
    with pytest.raises(tbe.SceneError, match="2 bodies on free joints"):
        tbe.PandaScene.load(path)  # two bodies on free joints, none named
    for config in (tbe.Config(object={"body": "can"}), {"object": {"body": "can"}},
                   {"object": {"body": "can", "support": "table"}}):
        s = tbe.PandaScene.load(path, config=config)
        assert (s.object_body, s.object_support) == ("can", "table")
        [g] = s.object.geoms
        assert g.type == "cylinder" and g.size[:2] == pytest.approx([0.025, 0.04])
    block = tbe.PandaScene.load(str(path), tbe.Config(object={"body": "block"}))
    assert block.object_body == "block" and block.object.single_centred_box
    # The object as tbe_sim --config names it.
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("object: {body: can}\n")
    assert tbe.PandaScene.load(path, config=tbe.Config.from_yaml(cfg)).object_body == "can"


def test_a_bad_object_selection_is_an_error(tmp_path):
    path = _two_objects(tmp_path)
    with pytest.raises(tbe.SceneError, match="nope"):
        tbe.PandaScene.load(path, config={"object": {"body": "nope"}})
    with pytest.raises(tbe.SceneError, match="not_a_plane"):
        tbe.PandaScene.load(path, config={"object": {"body": "can", "support": "not_a_plane"}})
    with pytest.raises(tbe.InputError, match="object.bod"):
        tbe.PandaScene.load(path, config={"object": {"bod": "can"}})
    with pytest.raises(tbe.InputError):
        tbe.PandaScene.load(path, config=3)
    # A scene loaded for one object and a config naming another: refused, not ignored.
    can = tbe.PandaScene.load(path, config={"object": {"body": "can"}})
    with pytest.raises(tbe.InputError, match="is not the scene's"):
        tbe.run_simulated_episode(can, {"object": {"body": "block"}}, particles=4, candidates=1,
                                  max_iterations=0)


def test_the_robot_is_chosen_by_the_config():
    # The Panda's own names spelled out load the scene the default loads.
    panda = [f"joint{i}" for i in range(1, 8)]
    s = tbe.PandaScene.load(config={"robot": {"arm_joints": panda}})
    assert s.home_state().q == tbe.PandaScene.load().home_state().q
    # A name the scene lacks is a SceneError naming it; a list of the wrong length an InputError.
    with pytest.raises(tbe.SceneError, match="jointX"):
        tbe.PandaScene.load(config={"robot": {"arm_joints": panda[:6] + ["jointX"]}})
    with pytest.raises(tbe.SceneError, match="nohand"):
        tbe.PandaScene.load(config=tbe.Config(robot={"contact_bodies": ["link7", "nohand"]}))
    with pytest.raises(tbe.InputError, match="robot"):
        tbe.PandaScene.load(config={"robot": {"velocity_limits": [1.0, 2.0]}})
