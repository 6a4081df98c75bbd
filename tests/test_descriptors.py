"""Dual spectra, self functional maps and retrieval scores (issue 6, acceptance 1).

Truths from outside the code: the sphere's SI metric at alpha = 1 has constant area 4 pi whatever
the radius (so its SI spectrum does not depend on the radius, while LBO eigenvalues scale as
1 / r^2); eigenvalues do not depend on pose or vertex order; retrieval scores computed by hand and
with scikit-learn's average precision.
"""
import json

import numpy as np
import pytest

from mmpartial import descriptors as d
from mmpartial import retrieval_scores as rs
from mmpartial import retrieval_study as st
from mmpartial import primitives as P
from mmpartial.cache import OperatorCache
from mmpartial.io import write_off
from mmpartial.mesh import Mesh


def _rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def _ellipsoid(subdivisions=3, axes=(1.0, 1.3, 1.7)):
    V, F = P.icosphere(subdivisions)
    return V * np.asarray(axes), F


# ------------------------------------------------------------------ acceptance 1: invariances


def test_si_spectrum_alpha1_is_scale_invariant_lbo_is_not():
    V, F = P.icosphere(3)
    lbo1, si1 = d.spectra((V, F), k=10, alpha=1.0)
    lbo3, si3 = d.spectra((2.5 * V, F), k=10, alpha=1.0)
    # SI: nearly the same spectrum
    np.testing.assert_allclose(si3[1:], si1[1:], rtol=1e-4)
    # LBO: eigenvalues scale as 1 / r^2 (here 6.25), so the raw spectra differ
    np.testing.assert_allclose(lbo1[1:] / lbo3[1:], 6.25, rtol=1e-6)
    # and sphere eigenvalues are near l (l + 1) = 2 for the first nonzero triple
    np.testing.assert_allclose(lbo1[1:4], 2.0, rtol=0.02)


def test_si_spectrum_alpha_below_one_is_not_scale_invariant():
    V, F = P.icosphere(3)
    _, si1 = d.spectra((V, F), k=6, alpha=0.33)
    _, si3 = d.spectra((2.5 * V, F), k=6, alpha=0.33)
    ratio = si1[1:] / si3[1:]
    np.testing.assert_allclose(ratio, 2.5 ** (2 - 2 * 0.33), rtol=1e-4)


def test_dual_spectrum_invariant_to_rigid_motion_and_permutation():
    V, F = _ellipsoid(3)
    x = d.dual_spectrum((V, F), k=12, alpha=0.33)
    assert x.shape == (24,)
    np.testing.assert_allclose(np.linalg.norm(x[:12]), 1.0)
    np.testing.assert_allclose(np.linalg.norm(x[12:]), 1.0)
    rng = np.random.default_rng(3)
    perm = rng.permutation(V.shape[0])
    inv = np.argsort(perm)
    V2 = V[perm] @ _rotation(1).T + np.array([3.0, -2.0, 0.5])
    F2 = inv[F]
    y = d.dual_spectrum((V2, F2), k=12, alpha=0.33)
    np.testing.assert_allclose(y, x, atol=1e-7)
    # and the descriptor does see shape: a different ellipsoid is far away in comparison
    z = d.dual_spectrum(_ellipsoid(3, axes=(1.0, 1.0, 2.2)), k=12, alpha=0.33)
    assert np.linalg.norm(z - x) > 1e3 * np.linalg.norm(y - x)


def test_self_functional_map_alpha0_is_identity_up_to_sign():
    V, F = _ellipsoid(3)  # distinct axes: a simple spectrum, no rotations inside eigenspaces
    C = d.self_functional_map((V, F), k=10, alpha=0.0)
    assert C.shape == (10, 10)
    np.testing.assert_allclose(C, np.eye(10), atol=1e-6)
    C33 = d.self_functional_map((V, F), k=10, alpha=0.33)
    assert np.abs(C33 - np.eye(10)).max() > 0.05  # the SI basis differs from the LBO one
    assert (C33 >= 0).all()


def test_self_functional_map_is_sign_invariant():
    V, F = _ellipsoid(2)
    shape = d.SpectralShape(Mesh.from_arrays(V, F))
    _, phi = shape.eigenpairs(8, "lbo", 0.5)
    _, psi = shape.eigenpairs(8, "si", 0.5)
    signs_a, signs_b = np.array([1, -1] * 4), np.array([-1, -1, 1, 1] * 2)
    mass = shape.bundle(0.0).mass
    flipped = np.abs((phi * signs_a).T @ (mass[:, None] * (psi * signs_b)))
    np.testing.assert_allclose(shape.self_functional_map(8, 0.5), flipped, atol=1e-7)


def test_normalised_spectrum_drops_neumann_zero():
    x = d.normalised_spectrum(np.array([1e-15, 3.0, 4.0]), "neumann")
    np.testing.assert_allclose(x, [0.6, 0.8])
    np.testing.assert_allclose(d.normalised_spectrum(np.array([3.0, 4.0]), "dirichlet"), [0.6, 0.8])
    with pytest.raises(ValueError, match="bc"):
        d.normalised_spectrum(np.array([1.0, 2.0]), "robin")


def test_cached_eigenvalues_match_and_hit(tmp_path):
    cache = OperatorCache(tmp_path / "c")
    V, F = P.torus(24, 12)
    a = d.dual_spectrum((V, F), k=8, alpha=0.5, cache=cache)
    misses = cache.misses
    b = d.dual_spectrum((V, F), k=8, alpha=0.5, cache=cache)
    np.testing.assert_array_equal(a, b)
    assert cache.misses == misses and cache.hits >= 2


def test_coarse_mesh_keeps_small_meshes_and_decimates_large(tmp_path):
    mesh = Mesh.from_arrays(*P.icosphere(4))  # 2562 vertices
    assert d.coarse_mesh(mesh, 5000) is mesh
    coarse = d.coarse_mesh(mesh, 1000, cache=tmp_path / "c")
    assert 900 <= coarse.n_vertices <= 1100
    again = d.coarse_mesh(mesh, 1000, cache=tmp_path / "c")
    np.testing.assert_array_equal(coarse.V, again.V)


def test_bad_inputs_raise_clear_errors():
    V, F = P.icosphere(1)
    with pytest.raises(ValueError, match="k must be"):
        d.dual_spectrum((V, F), k=0)
    with pytest.raises(ValueError, match="bc must be"):
        d.dual_spectrum((V, F), k=3, bc="free")
    with pytest.raises(ValueError, match="alpha"):
        d.dual_spectrum((V, F), k=3, alpha=1.5)
    with pytest.raises(TypeError):
        d.dual_spectrum("not a mesh", k=3)


# ------------------------------------------------------------------ retrieval scores by hand

D4 = np.array([[0.0, 1.0, 2.0, 3.0],
               [1.0, 0.0, 0.5, 4.0],
               [2.0, 0.5, 0.0, 5.0],
               [3.0, 4.0, 5.0, 0.0]])
L4 = np.array(["a", "a", "b", "b"])


def test_nearest_neighbour_accuracy_by_hand():
    # nearest others: 0 -> 1 (a, hit), 1 -> 2 (b, miss), 2 -> 1 (a, miss), 3 -> 0 (a, miss)
    assert rs.nearest_neighbour_accuracy(D4, L4) == pytest.approx(0.25)
    assert rs.nearest_neighbour_accuracy(D4, np.array(["a", "b", "b", "c"])) == pytest.approx(0.5)


def test_mean_average_precision_by_hand():
    # APs: q0 rel at rank 1 -> 1; q1 rel (0) at rank 2 -> 1/2; q2 rel (3) at rank 3 -> 1/3; q3 -> 1/3
    assert rs.mean_average_precision(D4, L4) == pytest.approx((1 + 0.5 + 1 / 3 + 1 / 3) / 4)
    D = np.array([[0, 2, 3, 1], [2, 0, 1, 1], [3, 1, 0, 1], [1, 1, 1, 0]], float)
    # query 0 ranks 3 (b), 1 (a), 2 (a): relevant at ranks 2 and 3 -> (1/2 + 2/3) / 2
    assert rs.average_precision(D, np.array(["a", "a", "a", "b"]), 0) == pytest.approx(7 / 12)
    # a class of one has no relevant shapes: skipped
    assert rs.average_precision(D, np.array(["a", "a", "a", "b"]), 3) is None


def test_mean_average_precision_matches_sklearn():
    from sklearn.metrics import average_precision_score

    rng = np.random.default_rng(0)
    X = rng.normal(size=(30, 4))
    labels = rng.integers(0, 4, size=30)
    D = rs.descriptor_distances(X)
    ours = rs.mean_average_precision(D, labels)
    theirs = []
    for i in range(30):
        others = np.arange(30) != i
        rel = labels[others] == labels[i]
        if rel.any():
            theirs.append(average_precision_score(rel, -D[i, others]))
    assert ours == pytest.approx(np.mean(theirs), abs=1e-12)


def test_separation_ratio_by_hand():
    # intra pairs: 1, 5 (mean 3); inter pairs: 2, 3, 0.5, 4 (mean 2.375)
    assert rs.separation_ratio(D4, L4) == pytest.approx(2.375 / 3)
    with pytest.raises(ValueError, match="intra"):
        rs.separation_ratio(D4, np.array(["a", "b", "c", "d"]))


def test_cluster_agreement_and_subset_scores():
    X = np.array([[0, 0], [0.1, 0], [5, 5], [5.1, 5], [10, 0], [10.1, 0.1]], float)
    labels = np.array(["cat", "cat", "dog", "dog", "wolf", "wolf"])
    D = rs.descriptor_distances(X)
    assert rs.cluster_agreement(D, labels)["exact"]
    assert not rs.cluster_agreement(D, np.array(["cat", "dog", "cat", "dog", "wolf", "wolf"]))["exact"]
    sub = rs.subset_scores(D, labels)
    assert sub["nn_accuracy"] == 1.0 and sub["exact"] and set(sub["pairs"]) == {"cat-dog", "cat-wolf", "dog-wolf"}


def test_descriptor_distances_and_classical_mds():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(12, 2))
    D = rs.descriptor_distances(X)
    np.testing.assert_allclose(D[3, 7], np.linalg.norm(X[3] - X[7]))
    Y = rs.classical_mds(D, 2)
    np.testing.assert_allclose(rs.descriptor_distances(Y), D, atol=1e-9)  # exact for planar points
    maps = rng.normal(size=(5, 3, 3))
    np.testing.assert_allclose(rs.descriptor_distances(maps)[0, 1], np.linalg.norm(maps[0] - maps[1]))


def test_parse_alphas():
    assert st.parse_alphas("0,0.1,...,1") == pytest.approx([i / 10 for i in range(11)])
    assert st.parse_alphas("0,0.25,\u2026,1") == pytest.approx([0, 0.25, 0.5, 0.75, 1])
    assert st.parse_alphas("0.33, 0, 1") == [0.0, 0.33, 1.0]
    for bad in ("0,...,1", "0,0.3,...,1", "0,1.5", ""):
        with pytest.raises(ValueError):
            st.parse_alphas(bad)


# ------------------------------------------------------------------ end to end on small shapes


def _small_collection(folder):
    """Three classes (sphere, ellipsoid, torus) in three poses: random rigid motion, global scale
    and a little vertex noise."""
    rng = np.random.default_rng(7)
    makers = {
        "sphere": lambda: P.icosphere(2),
        "ellipsoid": lambda: _ellipsoid(2, axes=(1.0, 1.0, 2.0)),
        "torus": lambda: P.torus(24, 12),
    }
    for cls, make in makers.items():
        for pose in range(3):
            V, F = make()
            V = (V + 0.01 * rng.normal(size=V.shape)) * rng.uniform(0.5, 3.0)
            write_off(folder / f"{cls}{pose}.off", V @ _rotation(pose).T + rng.normal(size=3), F)


def test_retrieval_command_end_to_end(tmp_path):
    from mmpartial.cli import main

    shapes = tmp_path / "shapes"
    shapes.mkdir()
    _small_collection(shapes)
    out = tmp_path / "out"
    rc = main(["retrieval", "--shapes", str(shapes), "--labels", "from-filename", "--k", "8",
               "--alphas", "0,0.5,...,1", "--out", str(out), "--cache", str(tmp_path / "cache"), "--quiet"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["classes"] == {"ellipsoid": 3, "sphere": 3, "torus": 3}
    assert [r["alpha"] for r in summary["per_alpha"]] == [0.0, 0.33, 0.5, 1.0]
    for name in ("lbo", "si", "both"):
        assert summary["per_descriptor"][name]["nn_accuracy"] == 1.0
        assert summary["per_descriptor"][name]["map"] == 1.0
    at0 = summary["per_alpha"][0]
    # at alpha = 0 the SI metric is the regular one: both descriptors reduce to the LBO one
    assert at0["si"]["separation_normalised"] == pytest.approx(1.0, rel=1e-6)
    assert at0["both"]["separation_normalised"] == pytest.approx(1.0, rel=1e-6)
    for png in ("mds.png", "separation_vs_alpha.png"):
        assert (out / png).stat().st_size > 5000
    # per-shape records: the table's nn_accuracy and map are their means
    recs = [json.loads(x) for x in (out / "per_shape.jsonl").read_text().splitlines()]
    for name in ("lbo", "si", "both", "sfm"):
        mine = [r for r in recs if r["descriptor"] == name]
        assert len(mine) == 9
        d = summary["per_descriptor"][name]
        assert np.mean([r["nn_correct"] for r in mine]) == pytest.approx(d["nn_accuracy"])
        assert np.mean([r["ap"] for r in mine]) == pytest.approx(d["map"])


def test_retrieval_labels_file(tmp_path):
    shapes = tmp_path / "shapes"
    shapes.mkdir()
    _small_collection(shapes)
    labels = tmp_path / "labels.csv"
    names = sorted(p.stem for p in shapes.iterdir())
    # deliberately wrong labels: round spheres and ellipsoids together
    labels.write_text("".join(f"{n},{'torus' if n.startswith('torus') else 'round'}\n" for n in names))
    summary = st.run_retrieval(shapes, tmp_path / "out", k=6, alphas=[0.0], labels=str(labels),
                              cache=tmp_path / "cache")
    assert summary["classes"] == {"round": 6, "torus": 3}
    with pytest.raises(ValueError, match="name,class"):
        labels.write_text("a,b,c\n")
        st.run_retrieval(shapes, tmp_path / "out", k=6, alphas=[0.0], labels=str(labels))


def test_synthetic_benchmark_classes_in_poses_are_retrieved():
    """The synthetic benchmark's classes (skeleton shapes of mmpartial.data.synthetic), each in
    three articulated poses (near-isometric deformations): every descriptor retrieves the class."""
    S = pytest.importorskip("mmpartial.data.synthetic")
    X, labels = [], []
    for template in ("quadruped", "biped", "star", "hexapod"):
        sk, full = S.make_class(template, template, 0, 1000)
        weights = S.skin_weights(full.V, sk)
        for p in range(3):
            V = S.pose(full.V, sk, weights, np.random.default_rng([0, p, 5]))
            shape = d.SpectralShape(Mesh.from_arrays(V, full.F, quiet=True))
            main = shape.dual(12, 0.33)
            X.append(d.combine(d.normalised_spectrum(main["lbo_evals"]), d.normalised_spectrum(main["si_evals"]))[0])
            labels.append(template)
    X, labels = np.asarray(X), np.asarray(labels)
    for Y in (X[:, :12], X[:, 12:], X):
        D = rs.descriptor_distances(Y)
        assert rs.nearest_neighbour_accuracy(D, labels) == 1.0
        assert rs.separation_ratio(D, labels) > 2.0


def test_retrieval_command_reports_bad_input(tmp_path, capsys):
    from mmpartial.cli import main

    assert main(["retrieval", "--shapes", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert "missing" in capsys.readouterr().err
    assert main(["retrieval", "--shapes", str(tmp_path), "--alphas", "0,2", "--out", str(tmp_path / "o")]) == 2
    assert "outside [0, 1]" in capsys.readouterr().err
