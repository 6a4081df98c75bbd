"""Synthetic benchmark: determinism, exact ground truth, area check, order gives nothing away."""
import numpy as np
import pytest

from mmpartial.data import Sample
from mmpartial.data.synthetic import TEMPLATES, make_benchmark, slice_plane, surface_nets
from mmpartial.mesh import n_components
from mmpartial.operators import face_areas, lumped_mass
from mmpartial.primitives import icosphere


@pytest.fixture(scope="module")
def bench():
    return make_benchmark(seed=0)


def test_same_seed_same_shapes_other_seed_other_shapes(bench):
    again = make_benchmark(seed=0)
    assert [s.name for s in bench] == [s.name for s in again]
    for a, b in zip(bench, again):
        np.testing.assert_array_equal(a.partial.V, b.partial.V)
        np.testing.assert_array_equal(a.partial.F, b.partial.F)
        np.testing.assert_array_equal(a.full.V, b.full.V)
        np.testing.assert_array_equal(a.gt_full, b.gt_full)
        np.testing.assert_array_equal(a.corr, b.corr)
    other = make_benchmark(seed=1, n_classes=1, poses_per_class=1, partials_per_pose=1)
    assert other[0].partial.n_vertices != bench[0].partial.n_vertices or \
        not np.allclose(other[0].partial.V, bench[0].partial.V)


def test_structure(bench):
    assert len(bench) == 3 * 2 * 2
    assert [s.name for s in bench[:4]] == [f"syn_quadruped_{i}" for i in range(4)]
    assert {s.cls for s in bench} == {"quadruped", "biped", "star"}
    for s in bench:
        assert isinstance(s, Sample)
        assert 1500 <= s.full.n_vertices <= 3000
        assert s.full.report.n_components == 1 and s.partial.report.n_components == 1
        assert s.gt_partial.all() and (s.corr >= 0).all()
        assert 0.15 < s.gt_full.mean() < 0.85
        assert s.fold in (0, 1, 2)
    by_cls = {}
    for s in bench:
        by_cls.setdefault(s.cls, s.full)
        assert s.full is by_cls[s.cls]  # one full shape per class, shared


def test_ground_truth_passes_the_area_check(bench):
    """Same check as for SHREC'16: region area on the full shape ~ partial area."""
    ratios = []
    for s in bench:
        mf = lumped_mass(s.full.V, s.full.F)
        ratios.append(mf[s.gt_full].sum() / face_areas(s.partial.V, s.partial.F).sum())
    ratios = np.array(ratios)
    assert 0.97 < np.median(ratios) < 1.03 and ratios.min() > 0.9 and ratios.max() < 1.1


def test_correspondence_lands_in_region(bench):
    from mmpartial.graph import adjacency
    for s in bench:
        A = adjacency(s.full.F, s.full.n_vertices)
        ring = s.gt_full | ((A @ s.gt_full.astype(np.int8)) > 0)
        assert ring[s.corr].mean() > 0.98, s.name
        # and covers it: most region vertices are some partial vertex's match or next to one
        hit = np.zeros(s.full.n_vertices, bool)
        hit[s.corr] = True
        hit |= (A @ hit.astype(np.int8)) > 0
        assert hit[s.gt_full].mean() > 0.8, s.name


def test_vertex_order_gives_nothing_away(bench):
    for s in bench:
        i = np.arange(s.partial.n_vertices)
        r = np.corrcoef(i, s.corr)[0, 1]
        assert abs(r) < 0.2, (s.name, r)
        # the partial is re-meshed, not a subset of the full vertices
        d = np.linalg.norm(s.partial.V - s.full.V[s.corr], axis=1)
        assert np.median(d) > 1e-6


def test_classes_and_bad_arguments():
    assert len(TEMPLATES) == 6
    with pytest.raises(ValueError, match="n_classes"):
        make_benchmark(n_classes=7)
    all6 = make_benchmark(seed=2, n_classes=6, poses_per_class=1, partials_per_pose=1, n_vertices=1500)
    assert len({s.cls for s in all6}) == 6
    assert all(1100 <= s.full.n_vertices <= 2000 for s in all6)


def test_surface_nets_sphere():
    g = np.linspace(-1.3, 1.3, 40)
    X = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1)
    vals = np.linalg.norm(X, axis=-1) - 1.0
    V, F = surface_nets(vals, (g[0],) * 3, g[1] - g[0])
    r = np.linalg.norm(V, axis=1)
    assert np.abs(r - 1).max() < 0.05
    assert face_areas(V, F).sum() == pytest.approx(4 * np.pi, rel=0.03)
    assert n_components(len(V), F) == 1
    # closed and outward oriented: the signed volume is positive and near 4/3 pi
    vol = np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6
    assert vol == pytest.approx(4 / 3 * np.pi, rel=0.05)


def test_slice_plane_exact_area():
    V, F = icosphere(4)
    Vs, Fs = slice_plane(V, F, np.array([0, 0, 1.0]), 0.3)
    assert (Vs[:, 2] >= 0.3 - 1e-12).all()
    # area of the cut: the polyhedral sphere's area above z = 0.3, computed by splitting the same
    # triangles: compare with the analytic cap 2 pi (1 - 0.3) within the mesh's accuracy
    assert face_areas(Vs, Fs).sum() == pytest.approx(2 * np.pi * 0.7, rel=0.01)


@pytest.mark.parametrize("seed", [1, 10])
def test_meshes_are_clean_for_other_seeds(seed):
    """Seeds 1 and 10 once produced non-manifold full shapes / partials (now retried)."""
    from mmpartial.data.synthetic import is_closed_sphere

    samples = make_benchmark(seed=seed, n_classes=6, poses_per_class=1, partials_per_pose=2)
    for s in samples:
        assert is_closed_sphere(s.full.V, s.full.F), s.name
        assert s.full.report.clean and s.partial.report.clean, (s.name, s.full.report.warnings,
                                                               s.partial.report.warnings)
