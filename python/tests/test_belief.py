"""The belief as numpy views (zero copy), its validation, the priors and the generator."""

import math

import numpy as np
import pytest

import tbe


def prior_belief(world, n=50, seed=1):
    rng = tbe.Rng(seed)
    return tbe.sample_prior(tbe.bimodal_prior(world.nominal_box_pose()), n,
                            rng.split(tbe.RngPurpose.prior))


def test_columns_are_views_of_the_engines_arrays(world):
    b = prior_belief(world)
    x1, x2 = b.x, b.x
    assert isinstance(x1, np.ndarray) and x1.dtype == np.float64 and x1.shape == (50,)
    assert np.shares_memory(x1, x2)  # two reads: one buffer, no copy
    assert x1.flags.writeable and x1.flags.c_contiguous
    assert x1.ctypes.data % 64 == 0  # the engine's 64-byte aligned column
    cols = [b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz, b.log_w]
    for i, a in enumerate(cols):
        for c in cols[i + 1:]:
            assert not np.shares_memory(a, c)
    assert b.pose(3).pos[0] == x1[3]


def test_a_write_through_a_view_is_seen_by_the_engine(world):
    b = prior_belief(world)
    # Weights: all on particle 7 -> the engine's ESS is 1 and its mean is that particle.
    b.log_w[:] = -np.inf
    b.log_w[7] = 0.0
    assert b.effective_sample_size == pytest.approx(1.0)
    b.x[7] = 0.123
    mean = b.weighted_mean()
    assert mean.pos[0] == 0.123
    # The kernel reads the columns in place too: move every box far away, distances grow.
    sphere = dict(types=np.array([0]), sizes=np.array([[0.01, 0, 0]]),
                  positions=np.array([[b.x[0], b.y[0], b.z[0]]]),
                  rotations=np.eye(3).reshape(1, 3, 3).copy())
    near = tbe.kernels.box_distance(**sphere, half_size=world.box_half_size, boxes=b)
    b.z[:] += 1.0
    far = tbe.kernels.box_distance(**sphere, half_size=world.box_half_size, boxes=b)
    assert np.all(far > 0.9) and np.all(far > near)


def test_view_keeps_the_belief_alive(world):
    x = prior_belief(world).x
    y = x.copy()
    import gc
    gc.collect()
    assert np.array_equal(x, y)
    assert x.base is not None


def test_from_arrays_and_validation():
    pos = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    b = tbe.Belief.from_arrays(pos, yaw=np.array([0.1, -0.2]))
    assert len(b) == 2 and np.array_equal(b.x, [0.1, 0.4])
    assert np.allclose(b.yaw(), [0.1, -0.2])
    assert np.allclose(b.weights(), [0.5, 0.5])
    q = np.array([[2.0, 0, 0, 0], [0, 0, 0, 1.0]])
    b = tbe.Belief.from_arrays(pos, quaternion=q, log_weights=np.array([0.0, -np.inf]))
    assert b.qw[0] == 1.0 and np.allclose(b.weights(), [1, 0])
    with pytest.raises(tbe.InputError, match="dtype float64, not int64"):
        tbe.Belief.from_arrays(pos.astype(np.int64), yaw=np.zeros(2))
    with pytest.raises(tbe.InputError, match="dtype float64, not float32"):
        tbe.Belief.from_arrays(pos.astype(np.float32), yaw=np.zeros(2))
    with pytest.raises(tbe.InputError, match=r"shape \(n, 3\), not \(2, 2\)"):
        tbe.Belief.from_arrays(pos[:, :2].copy(), yaw=np.zeros(2))
    with pytest.raises(tbe.InputError, match=r"yaw must have shape \(2,\)"):
        tbe.Belief.from_arrays(pos, yaw=np.zeros(3))
    with pytest.raises(tbe.InputError, match="C-contiguous"):
        tbe.Belief.from_arrays(np.zeros((2, 6))[:, ::2], yaw=np.zeros(2))
    with pytest.raises(tbe.InputError, match="a NaN at flat index 4"):
        tbe.Belief.from_arrays(np.array([[0, 0, 0], [0, np.nan, 0]], dtype=float), yaw=np.zeros(2))
    with pytest.raises(tbe.InputError, match="infinity"):
        tbe.Belief.from_arrays(pos, yaw=np.array([0, np.inf]))
    with pytest.raises(tbe.InputError, match="NaN"):
        tbe.Belief.from_arrays(pos, yaw=np.zeros(2), log_weights=np.array([0, np.nan]))
    with pytest.raises(tbe.InputError, match="numpy array"):
        tbe.Belief.from_arrays([[0, 0, 0]], yaw=np.zeros(1))
    with pytest.raises(tbe.InputError, match="exactly one"):
        tbe.Belief.from_arrays(pos)
    with pytest.raises(tbe.InputError, match="zero"):
        tbe.Belief.from_arrays(pos, quaternion=np.zeros((2, 4)))
    assert isinstance(tbe.InputError("x"), ValueError)


def test_prior_and_rng(world):
    a, b = prior_belief(world, seed=5), prior_belief(world, seed=5)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.qz, b.qz)
    assert not np.array_equal(a.x, prior_belief(world, seed=6).x)
    centre = world.nominal_box_pose()
    prior = tbe.bimodal_prior(centre, offset=(0.0, 0.1), sigma_pos=0.05, sigma_yaw=0.4)
    modes = prior.modes
    assert modes[0].pos[1] == pytest.approx(centre.pos[1] + 0.1)
    assert modes[1].pos[1] == pytest.approx(centre.pos[1] - 0.1)
    assert math.isfinite(tbe.prior_log_density(prior, centre))
    big = tbe.sample_prior(prior, 4000, tbe.Rng(3))
    assert abs(np.mean(big.x) - centre.pos[0]) < 0.005
    assert abs(np.mean(np.abs(big.y - centre.pos[1])) - 0.1) < 0.01
    r = tbe.Rng(9)
    assert r.split(1).key != r.split(2).key and r.split(1).key == tbe.Rng(9).split(1).key
    assert r.split(tbe.RngPurpose.prior).key != r.split(1).key
    u = r.uniform()
    assert 0 <= u < 1 and r.uniform() != u


def test_a_pose_is_finite_and_unit_whichever_way_it_comes_in():
    nan, inf = float("nan"), float("inf")
    for args, match in [(([nan, 0, 0],), "Pose: position x is nan"),
                        (([0, 0, 0], [nan, 0, 0, 0]), "Pose: the quaternion must be finite"),
                        (([0, 0, 0], [0, 0, 0, 0]), "Pose: the quaternion is zero")]:
        with pytest.raises(tbe.InputError, match=match):
            tbe.Pose(*args)
    with pytest.raises(tbe.InputError, match="Pose.planar: position x is nan"):
        tbe.Pose.planar(nan, 0, 0.03, 0)
    with pytest.raises(tbe.InputError, match="Pose.planar: yaw is inf"):
        tbe.Pose.planar(0.5, 0, 0.03, inf)
    p = tbe.Pose([0.5, 0, 0.03], [0, 0, 0, 2.0])  # normalised, whatever the scale
    assert p.quat == [0, 0, 0, 1.0]
    assert tbe.Pose([0, 0, 0], [1e300, 0, 0, 1e300]).quat == pytest.approx([2**-0.5, 0, 0, 2**-0.5])
    with pytest.raises(tbe.InputError, match="Pose.pos: position z is inf"):
        p.pos = [0, 0, inf]
    with pytest.raises(tbe.InputError, match="Pose.quat: the quaternion must be finite"):
        p.quat = [1, nan, 0, 0]
    assert p.pos == [0.5, 0, 0.03] and p.quat == [0, 0, 0, 1.0]  # a refused write changes nothing
    # A 1e300 quaternion row was stored as zero (its sum of squares overflowed).
    b = tbe.Belief.from_arrays(np.zeros((2, 3)), quaternion=np.array([[1e300, 0, 0, 0],
                                                                       [0, 1e-300, 0, 0]]))
    assert [b.qw[0], b.qx[1]] == [1.0, 1.0]


def test_a_robot_state_is_checked_field_by_field(world):
    s = world.home_state()
    for field, value, match in [("finger_q", [float("nan"), 0.04], r"finger_q\[0\] is nan"),
                                ("dq", [1e6] + [0] * 6, r"dq\[0\] is 1e\+06"),
                                ("q", [0] * 6 + [float("inf")], r"q\[6\] is inf"),
                                ("finger_dq", [0, -3.0], r"finger_dq\[1\] is -3")]:
        before = getattr(s, field)
        with pytest.raises(tbe.InputError, match=f"JointState.{field}: {match}"):
            setattr(s, field, value)
        assert getattr(s, field) == before
    s.dq = [0.5] * 7
    assert s.dq == [0.5] * 7


def test_the_engine_refuses_a_nan_belief_pose_or_prior(world, scene):
    half = world.box_half_size
    b = prior_belief(world)
    assert 0 <= tbe.grasp_probability(b, half) <= 1
    for column, value, match in [("x", np.nan, "particle 3: position x is nan"),
                                 ("qw", np.nan, "particle 3: quaternion"),
                                 ("qz", 3.0, "particle 3: quaternion has norm"),
                                 ("log_w", np.inf, "particle 3: log-weight is inf")]:
        c = b.copy()
        getattr(c, column)[3] = value
        with pytest.raises(tbe.InputError, match="grasp_success_probability: belief: " + match):
            tbe.grasp_probability(c, half)
        with pytest.raises(tbe.InputError, match="grasp_estimate: belief"):
            tbe.grasp_estimate(c, half)
    with pytest.raises(tbe.InputError, match="half_size: half size 1 is nan"):
        tbe.grasp_probability(b, (0.05, float("nan"), 0.03))
    with pytest.raises(tbe.InputError, match="grasp_succeeds_on: half_size"):
        tbe.grasp_succeeds_on(b.pose(0), b.pose(1), (0.05, 0.025, -1.0))
    prior = tbe.bimodal_prior(world.nominal_box_pose())
    empty = tbe.bimodal_prior(world.nominal_box_pose())
    empty.modes = []
    filt = tbe.ParticleFilter(scene, {"measurement_period": 0.02}, threads=1)
    filt.set_prior(prior)
    with pytest.raises(tbe.InputError, match="set_prior: the prior needs at least one mode"):
        filt.set_prior(empty)


def test_the_filter_updates_only_the_belief_it_predicted(scene):
    planner = tbe.Planner(scene, candidates=4, yaw_scale=max(scene.box_half_size), threads=1)
    b1 = prior_belief(scene, n=20)
    res = planner.plan(b1, scene.home_state(), tbe.Rng(1).split(0))
    filt = tbe.ParticleFilter(scene, {"measurement_period": 0.02}, threads=1)
    k = res.trajectory.shape[0] // filt.period_steps
    motion = tbe.Motion(scene.home_state(), res.trajectory, res.trajectory_dq,
                        dt=res.trajectory_dt, z=np.zeros(k, dtype=bool))
    b2 = prior_belief(scene, n=20, seed=2)  # the same size, other poses
    filt.predict(b1, motion)
    with pytest.raises(tbe.InputError, match="not the one the last predict"):
        filt.update(b2, motion)  # used b1's distances before
    x0 = b1.x[0]
    b1.x[0] += 0.01  # b1 itself, moved since the prediction
    with pytest.raises(tbe.InputError, match="not the one the last predict"):
        filt.update(b1, motion)
    b1.x[0] = x0
    assert filt.update(b1, motion)["dropped"] == 0
