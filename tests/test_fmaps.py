"""ZoomOut baseline (mmpartial.fmaps): the map refinement against a known exact map, the pieces,
and ``eval.py --refine zoomout`` end to end on the tiny synthetic fold."""
import json

import numpy as np
import pytest

from mmpartial.fmaps import ZoomOutConfig, feature_map, partial_k, stretch_filter, zoomout
from mmpartial.operators import lumped_mass, stiffness
from mmpartial.primitives import icosphere
from mmpartial.spectra import generalized_eigs



@pytest.fixture(scope="module")
def ellipsoid_pair():
    """A full ellipsoid with three distinct axes and its exact sub-mesh x > -0.2 (a partial shape
    whose vertex map to the full is known)."""
    V, F = icosphere(4)
    V = V * np.array([1.0, 0.7, 0.5])
    keep = V[:, 0] > -0.2
    faces = F[keep[F].all(axis=1)]
    used = np.unique(faces)
    new = -np.ones(len(V), np.int64)
    new[used] = np.arange(used.size)
    Vp, Fp = V[used], new[faces]

    def basis(V_, F_, k):
        W, m = stiffness(V_, F_), lumped_mass(V_, F_)
        evals, evecs = generalized_eigs(W, m, k)
        return evals, evecs, m

    lf, ef, _ = basis(V, F, 48)
    lp, ep, mp = basis(Vp, Fp, 48)
    return V, F, Vp, Fp, used, (lf, ef, lp, ep, mp)


def test_zoomout_repairs_a_noisy_map(ellipsoid_pair):
    V, F, Vp, Fp, truth, (lf, ef, lp, ep, mp) = ellipsoid_pair
    rng = np.random.default_rng(0)
    noisy = truth.copy()
    # 30 % of the partial vertices sent to a random vertex within 0.25 of their true image
    pick = rng.random(truth.size) < 0.3
    for i in np.flatnonzero(pick):
        near = np.flatnonzero(np.linalg.norm(V - V[truth[i]], axis=1) < 0.25)
        noisy[i] = rng.choice(near)
    corr, C = zoomout(noisy, lf, ef, lp, ep, mp, k_full=10, k_full_max=40, step=5)
    err0 = np.linalg.norm(V[noisy] - V[truth], axis=1).mean()
    err1 = np.linalg.norm(V[corr] - V[truth], axis=1).mean()
    assert C.shape == (partial_k(40, lf, lp), 40)
    assert err1 < 0.5 * err0, (err0, err1)  # measured: 0.048 -> 0.011


def test_partial_basis_size_counts_eigenvalues(ellipsoid_pair):
    """Weyl's law: the partial has about area-ratio x k eigenvalues below the full's k-th, plus a
    positive Neumann boundary term, so the count lies above r k (r = 0.60 here) and below k."""
    lf, _, lp, _, _ = ellipsoid_pair[-1]
    for k in (10, 20, 40):
        assert 0.6 * k < partial_k(k, lf, lp) < k


def test_pieces():
    assert partial_k(2, np.array([1.0, 2.0]), np.array([0.5, 1.5, 2.0, 3.0])) == 3
    assert partial_k(1, np.array([1.0]), np.array([2.0])) == 1  # at least one
    fp = np.array([[0.0, 0.0], [1.0, 1.0]])
    ff = np.array([[0.1, 0.0], [0.9, 1.0], [0.0, 0.05]])
    assert feature_map(fp, ff).tolist() == [2, 1]
    assert feature_map(fp, ff, np.array([True, True, False])).tolist() == [0, 1]
    assert feature_map(fp, ff, np.zeros(3, bool)).tolist() == [2, 1]  # nothing allowed: all
    Vp = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    Fp = np.array([[0, 1, 2], [1, 3, 2]])
    X = Vp.copy()
    X[3] = [10.0, 10.0, 0.0]  # vertex 3's image jumps: its face is dropped
    assert stretch_filter(Fp, Vp, X, 3.0).tolist() == [[0, 1, 2]]
    with pytest.raises(ValueError):
        ZoomOutConfig(k_full=70, k_full_max=64)


def test_eval_zoomout_end_to_end(eval_run, fold_models, tmp_path, capsys):
    out = tmp_path / "zo"
    zo = ["--zoomout.k_full", "8", "--zoomout.k_full_max", "24", "--zoomout.step", "4"]
    assert eval_run(out, "--fold", "0", "--init", "learned", "--refine", "zoomout",
               "--checkpoint", str(fold_models / "fold{fold}.ckpt"), *zo) == 0
    recs = [json.loads(p.read_text()) for p in sorted((out / "per_shape").glob("*.json"))]
    assert len(recs) == 2
    for r in recs:
        assert r["refine"] == "zoomout" and 0.0 <= r["iou"] <= 1.0 and 0.0 <= r["init_iou"] <= 1.0
    # the ONNX graph has the features too: the same records
    assert eval_run(tmp_path / "zo2", "--fold", "0", "--init", "onnx", "--refine", "zoomout",
               "--onnx", str(fold_models / "fold{fold}.onnx"), *zo) == 0
    recs2 = [json.loads(p.read_text()) for p in sorted((tmp_path / "zo2" / "per_shape").glob("*.json"))]
    assert [r["name"] for r in recs2] == [r["name"] for r in recs]
    for a, b in zip(recs, recs2):
        assert abs(a["iou"] - b["iou"]) <= 0.01
    # a basis larger than the network's: a clear refusal, not a crash
    assert eval_run(tmp_path / "zo3", "--fold", "0", "--init", "learned", "--refine", "zoomout",
               "--checkpoint", str(fold_models / "fold{fold}.ckpt")) == 2
    assert "exceeds the network's eigenbasis" in capsys.readouterr().err
