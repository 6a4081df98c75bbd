"""SHOT descriptor: a hand-worked histogram and invariance to rigid motions."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mmpartial.operators import vertex_normals
from mmpartial.primitives import icosphere
from mmpartial.shot import N_VOLUMES, _histogram, local_reference_frame, mesh_shot, shot


def test_hand_worked_histogram():
    # neighbour offsets already in the LRF, R = 1, 3 cosine bins (centres -2/3, 0, 2/3)
    local = np.array([
        [0.8, 0.1, 0.02],    # azimuth 7.1 deg: sector 0, above, outer shell (|d| > 0.5)
        [0.3, 0.2, 0.01],    # azimuth 33.7 deg: sector 0, above, inner shell
        [-0.6, -0.3, 0.02],  # azimuth 206.6 deg: sector 4, above, outer
        [0.7, -0.3, -0.01],  # azimuth 336.8 deg: sector 7, below, outer
    ])
    cosines = np.array([1.0, 0.0, -1.0, 1 / 3])

    def vol(az, below, outer):
        return (az * 2 + below) * 2 + outer

    expected = np.zeros(N_VOLUMES * 3)
    expected[vol(0, 0, 1) * 3 + 2] = 1.0  # cos 1 -> position 2.5: past the last centre, all in bin 2
    expected[vol(0, 0, 0) * 3 + 1] = 1.0  # cos 0 -> position 1.0: bin 1
    expected[vol(4, 0, 1) * 3 + 0] = 1.0  # cos -1 -> position -0.5: bin 0
    expected[vol(7, 1, 1) * 3 + 1] = 0.5  # cos 1/3 -> position 1.5: half to bin 1 ...
    expected[vol(7, 1, 1) * 3 + 2] = 0.5  # ... half to bin 2
    np.testing.assert_allclose(_histogram(local, cosines, 1.0, 3), expected, atol=1e-12)


def test_lrf_of_a_hand_made_patch():
    # a patch elongated along X, less along Y, curving up (+Z) away from p: the LRF is the identity
    xs, ys = np.meshgrid(np.linspace(-1, 1.2, 12), np.linspace(-0.4, 0.4, 5))
    P = np.stack([xs.ravel(), ys.ravel(), 0.05 * (xs.ravel() ** 2 + ys.ravel() ** 2)], axis=1)
    lrf = local_reference_frame(np.zeros(3), P, 2.0)
    np.testing.assert_allclose(lrf, np.eye(3), atol=2e-2)  # the x range is asymmetric: a slight tilt
    # rotated patch: the LRF rotates with it
    R = Rotation.from_euler("xyz", [0.3, 0.2, -0.4]).as_matrix()
    np.testing.assert_allclose(local_reference_frame(np.zeros(3), P @ R.T, 2.0), lrf @ R.T, atol=1e-10)


def bumpy_sphere():
    V, F = icosphere(3)
    rng = np.random.default_rng(0)
    d = np.sin(3 * V[:, 0]) * np.cos(2 * V[:, 1]) + 0.5 * V[:, 2] ** 3
    V = V * (1 + 0.15 * d + 0.02 * rng.normal(size=len(V)))[:, None]
    return V, F


def test_rigid_motion_invariance():
    V, F = bumpy_sphere()
    D = mesh_shot(V, F, radius_fraction=0.15)
    R = Rotation.from_euler("xyz", [0.7, -1.1, 2.3]).as_matrix()
    V2 = V @ R.T + np.array([3.0, -2.0, 5.0])
    D2 = mesh_shot(V2, F, radius_fraction=0.15)
    same = np.all(np.abs(D - D2) < 1e-8, axis=1)
    # an exact tie in the sign disambiguation can flip an axis; none expected on this shape
    assert same.mean() > 0.99
    assert np.allclose(np.linalg.norm(D, axis=1), 1.0)


def test_descriptor_distinguishes_points():
    V, F = bumpy_sphere()
    D = mesh_shot(V, F, radius_fraction=0.15)
    assert D.shape == (len(V), 32 * 11)
    # different places of a bumpy surface have different descriptors
    assert np.linalg.norm(D[0] - D[len(V) // 2]) > 0.05


def test_bad_input():
    with pytest.raises(ValueError, match="normals"):
        shot(np.zeros((4, 3)), np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError, match="radius"):
        shot(np.zeros((4, 3)), np.zeros((4, 3)), 0.0)


def test_isolated_point_has_zero_descriptor():
    V = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    N = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    assert not shot(V, N, 1.0).any()


def test_normals_helper_consistent():
    V, F = bumpy_sphere()
    N = vertex_normals(V, F)
    assert np.allclose(np.linalg.norm(N, axis=1), 1.0)
