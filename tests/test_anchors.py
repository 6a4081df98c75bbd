"""Geodesically consistent anchors (mmpartial.anchors): against an exact sub-mesh map, with most
feature matches wrong."""
import numpy as np
import pytest

from mmpartial.anchors import AnchorConfig, anchor_map, consistent_matches
from mmpartial.fmaps import ZoomOutConfig, feature_map
from mmpartial.mesh import Mesh

from conftest import submesh


@pytest.fixture(scope="module")
def blob_part(blob):
    """(full blob, its part x > -0.3 as a mesh of its own, the partial's true full vertices)."""
    keep = blob.V[:, 0] > -0.3
    Vp, Fp, region = submesh(blob.V, blob.F, keep)
    return blob, Mesh.from_arrays(Vp, Fp, name="part", quiet=True), np.flatnonzero(region)


def corrupted_features(truth, n_full, right: float, seed: int = 0):
    """Random features per full vertex; each partial vertex gets its true vertex's feature with
    probability ``right``, else a random full vertex's (a confidently wrong match)."""
    rng = np.random.default_rng(seed)
    feat_f = rng.normal(size=(n_full, 16))
    source = np.where(rng.random(truth.size) < right, truth, rng.integers(0, n_full, truth.size))
    return feat_f[source] + 0.01 * rng.normal(size=(truth.size, 16)), feat_f


def test_anchors_recover_the_map_where_most_feature_matches_are_wrong(blob_part):
    full, part, truth = blob_part
    feat_p, feat_f = corrupted_features(truth, full.n_vertices, right=0.3)
    edge = np.linalg.norm(full.V[full.F[:, 0]] - full.V[full.F[:, 1]], axis=1).mean()
    naive = np.linalg.norm(full.V[feature_map(feat_p, feat_f)] - full.V[truth], axis=1)
    res = anchor_map(part, full, feat_p, feat_f)
    err = np.linalg.norm(full.V[res.corr] - full.V[truth], axis=1)
    assert np.median(naive) > 10 * edge  # the features alone are wrong on most vertices
    assert np.median(err) < 2 * edge and np.mean(err < 3 * edge) > 0.8
    # the anchors are true matches up to the consistency tolerance (tol_abs, about two edges here, plus
    # tol_rel of the distance), and there are enough of them
    anchor_err = np.linalg.norm(full.V[res.anchors_f] - full.V[truth[res.anchors_p]], axis=1)
    assert res.anchors_p.size >= 6 and np.mean(anchor_err < 6 * edge) > 0.9 and np.mean(anchor_err < edge) > 0.5
    assert res.corr.shape == (part.n_vertices,) and res.residual.shape == (part.n_vertices,)


def test_anchor_map_is_deterministic_and_checks_its_inputs(blob_part):
    full, part, truth = blob_part
    feat_p, feat_f = corrupted_features(truth, full.n_vertices, right=0.5, seed=1)
    a, b = anchor_map(part, full, feat_p, feat_f), anchor_map(part, full, feat_p, feat_f)
    assert np.array_equal(a.corr, b.corr) and np.array_equal(a.anchors_f, b.anchors_f)
    with pytest.raises(ValueError, match="do not match the meshes"):
        anchor_map(part, full, feat_p[:-1], feat_f)
    with pytest.raises(ValueError, match="samples >= 3"):
        AnchorConfig(samples=2)
    with pytest.raises(ValueError, match="ZoomOut init"):
        ZoomOutConfig(init="geodesic")


def test_consistent_matches_keep_one_side_of_a_contradiction():
    # four matches on a line: three preserve distances, the fourth is consistent with none of them
    pos_p = np.array([0.0, 1.0, 2.0, 3.0])
    pos_f = np.array([0.0, 1.0, 2.0, 7.5])
    dP, dF = np.abs(pos_p[:, None] - pos_p), np.abs(pos_f[:, None] - pos_f)
    kept = consistent_matches(dP, dF, np.eye(4, dtype=bool), AnchorConfig())
    assert sorted(kept.tolist()) == [0, 1, 2]
