"""The kernels on numpy arrays, each against a numpy implementation written here."""

import numpy as np
import pytest

import tbe

K = tbe.kernels
rng = np.random.default_rng(4)


def np_weight_entropy(log_w):
    w = np.exp(log_w - log_w.max())
    w /= w.sum()
    nz = w[w > 0]
    return float(-(nz * np.log(nz)).sum())


def np_entropy_of(w):
    w = w / w.sum()
    nz = w[w > 0]
    return float(-(nz * np.log(nz)).sum())


def np_expected_entropy(log_w0, p, z):
    """Eqs. 9-10 literally: hypothesis j reads z_j, its posterior is w0 * P(z_j | x_i)."""
    w0 = np.exp(log_w0 - log_w0.max())
    w0 /= w0.sum()
    total = 0.0
    for j in range(len(w0)):
        lik = p if z[j] else 1 - p
        total += w0[j] * np_entropy_of(w0 * lik)
    return total


def np_contact_probability(d, tp=0.5, fp=0.1, gamma=1000.0):
    return fp + (tp - fp) * np.exp(-gamma * np.maximum(d, 0))


def np_particle_entropy(coords, log_w, rho=6):
    """Eq. 4's kernel (rho nearest incl. itself, ties by index, mean box side / (rho^(1/d)-1))."""
    d, n = coords.shape
    pts = coords.T
    sides = np.zeros(d)
    for i in range(n):
        dist = np.sqrt(((pts - pts[i]) ** 2).sum(axis=1))
        nb = np.lexsort((np.arange(n), dist))[:min(rho, n)]
        sides += pts[nb].max(axis=0) - pts[nb].min(axis=0)
    omega = np.maximum(sides / n / (min(rho, n) ** (1 / d) - 1), 1e-12)
    hw = np_weight_entropy(log_w)
    return hw, float(np.log(omega.mean())), float(np.log(omega).sum()), omega


def np_sphere_box_distance(centre, radius, half, boxes):
    out = []
    for i in range(len(boxes.x)):
        w, x, y, z = boxes.qw[i], boxes.qx[i], boxes.qy[i], boxes.qz[i]
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        local = rot.T @ (centre - np.array([boxes.x[i], boxes.y[i], boxes.z[i]]))
        q = np.abs(local) - half
        outside = np.linalg.norm(np.maximum(q, 0))
        inside = min(q.max(), 0)
        out.append(outside + inside - radius)
    return np.array(out)


@pytest.mark.parametrize("isa", ["best", "scalar"])
def test_weight_entropy_and_log_sum_exp(isa):
    log_w = rng.normal(size=200) * 3
    log_w[5] = -np.inf
    assert K.weight_entropy(log_w, isa=isa) == pytest.approx(np_weight_entropy(log_w), rel=1e-12)
    m = log_w[np.isfinite(log_w)].max()
    ref = m + np.log(np.exp(log_w - m).sum())
    assert K.log_sum_exp(log_w, isa=isa) == pytest.approx(ref, rel=1e-13)
    assert K.weight_entropy(np.zeros(64)) == pytest.approx(np.log(64))


@pytest.mark.parametrize("form", ["grouped", "pairwise"])
def test_expected_weight_entropy(form):
    n = 60
    log_w0 = rng.normal(size=n)
    p = rng.uniform(0.1, 0.5, size=n)
    z = rng.uniform(size=n) < 0.3
    ref = np_expected_entropy(log_w0, p, z)
    assert K.expected_weight_entropy(log_w0, p, z, form=form) == pytest.approx(ref, rel=1e-11)
    assert K.expected_weight_entropy(log_w0, p, z.astype(np.uint8), form=form) == \
        pytest.approx(ref, rel=1e-11)


def test_likelihood():
    d = np.concatenate([rng.uniform(-0.01, 0.02, size=100), [0.0, np.float64(1.0)]])
    for isa in ["best", "scalar"]:
        p = K.contact_probability(d, isa=isa)
        assert np.allclose(p, np_contact_probability(d), rtol=1e-14, atol=0)
        assert np.allclose(K.contact_log_likelihood(d, True, isa=isa), np.log(p), rtol=1e-12)
        assert np.allclose(K.contact_log_likelihood(d, False, isa=isa), np.log1p(-p), rtol=1e-12)
    pb = K.contact_probability(d, model="binary", alpha_tp=0.6, alpha_fp=0.05)
    assert np.array_equal(pb, np.where(d <= 0, 0.6, 0.05))
    with pytest.raises(tbe.InputError):
        K.contact_probability(d, alpha_tp=1.5)


def test_particle_entropy():
    coords = rng.normal(size=(3, 80))
    log_w = rng.normal(size=80)
    hw, h_omega, log_v, omega = np_particle_entropy(coords, log_w)
    for isa in ["best", "scalar"]:
        e = K.particle_entropy(coords, log_w, rho=6, isa=isa)
        assert e["h_w"] == pytest.approx(hw, rel=1e-12)
        assert np.allclose(e["omega"], omega, rtol=1e-12)
        assert e["h_omega"] == pytest.approx(h_omega, rel=1e-12)
        assert e["log_volume"] == pytest.approx(log_v, rel=1e-12)
        assert e["h_upper"] == pytest.approx(hw + log_v, rel=1e-12)
    # A regular 1-D grid of spacing h gives exactly h.
    assert K.particle_entropy(np.arange(20.0).reshape(1, 20) * 0.5, np.zeros(20))["omega"][0] == \
        pytest.approx(0.5)


def test_box_distance_against_numpy():
    n = 40
    yaw = rng.uniform(-3, 3, size=n)
    pos = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n),
                           np.full(n, 0.02)])
    boxes = tbe.Belief.from_arrays(pos, yaw=yaw)
    half = (0.05, 0.03, 0.02)
    centre = np.array([0.01, -0.02, 0.06])
    for isa in ["best", "scalar"]:
        d = K.box_distance(np.array([0]), np.array([[0.015, 0.0, 0.0]]), centre.reshape(1, 3),
                           np.eye(3).reshape(1, 3, 3).copy(), half, boxes, isa=isa)
        assert np.allclose(d, np_sphere_box_distance(centre, 0.015, np.array(half), boxes),
                           atol=1e-12)


def test_box_distance_refuses_a_non_finite_box():
    boxes = tbe.Belief.from_arrays(np.array([[0.5, 0, 0.03], [0.5, 0.1, 0.03]]), yaw=np.zeros(2))
    args = (np.array([0]), np.array([[0.01, 0, 0]]), np.array([[0.5, 0, 0.2]]),
            np.eye(3).reshape(1, 3, 3).copy(), (0.05, 0.025, 0.03))
    assert np.all(np.isfinite(K.box_distance(*args, boxes)))
    boxes.z[1] = np.nan  # answered -0.01 for a NaN box before
    with pytest.raises(tbe.InputError, match="box_distance: boxes: particle 1: position z is nan"):
        K.box_distance(*args, boxes)


def test_kernel_arguments_are_checked():
    with pytest.raises(tbe.InputError, match="float64"):
        K.weight_entropy(np.zeros(4, dtype=np.float32))
    with pytest.raises(tbe.InputError, match="shape"):
        K.weight_entropy(np.zeros((2, 2)))
    with pytest.raises(tbe.InputError, match="C-contiguous"):
        K.contact_probability(np.zeros(8)[::2])
    with pytest.raises(tbe.InputError, match="NaN"):
        K.contact_probability(np.array([0.0, np.nan]))
    with pytest.raises(tbe.InputError):
        K.weight_entropy(np.array([-np.inf, -np.inf]))
    with pytest.raises(tbe.InputError, match="hyp_contact"):
        K.expected_weight_entropy(np.zeros(3), np.full(3, 0.2), np.zeros(3, dtype=np.float64))
    with pytest.raises(tbe.InputError, match="unknown isa"):
        K.weight_entropy(np.zeros(3), isa="mmx")
