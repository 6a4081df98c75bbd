"""Single-view scans: detection, camera views, the rigid fit that finds the view (mmpartial.views)."""
import numpy as np
import pytest

from mmpartial.data.partiality import PartialitySettings, make_partial
from mmpartial.operators import lumped_mass
from mmpartial.scores import iou
from mmpartial.views import (ViewConfig, ViewError, _icp, _oriented, _rotation_onto, _spin, fibonacci_sphere, match_view,
                             single_view, view_region)




def test_fibonacci_sphere_is_unit_and_spread():
    d = fibonacci_sphere(100)
    assert np.allclose(np.linalg.norm(d, axis=1), 1)
    assert np.abs(d.mean(axis=0)).max() < 0.02


@pytest.mark.parametrize("b", [[0, 0, 1.0], [0, 0, -1.0], [0.6, 0.8, 0]])
def test_rotation_onto_is_proper_and_maps(b):
    a = np.array([0, 0, 1.0])
    R = _rotation_onto(a, np.array(b))
    assert np.allclose(R @ a, b)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1)


def test_single_view_tells_a_scan_from_a_closed_shape(blob):
    whole, _ = single_view(blob.V, blob.F)
    s = make_partial(blob, "scan", 3)
    scan, d = single_view(s.partial.V, s.partial.F)
    assert whole < 0.6 and scan > 0.9
    assert np.isclose(np.linalg.norm(d), 1)


def test_view_region_is_the_near_side(blob):
    m = view_region(blob.V, blob.F, np.array([0, 0, 1.0]))   # looking along +z sees the -z side
    assert m.any() and blob.V[m, 2].mean() < -0.3


@pytest.mark.parametrize("seed", [1, 2])
def test_match_view_finds_a_moved_scan(blob, seed):
    s = make_partial(blob, "scan", seed, PartialitySettings(noise=0.05))
    fit = match_view(s.partial.V, s.partial.F, blob.V, blob.F, ViewConfig(n_views=20, n_angles=8))
    mass = lumped_mass(blob.V, blob.F)
    assert iou(fit.region, s.gt_full, mass) > 0.8
    assert np.allclose(fit.rotation @ fit.rotation.T, np.eye(3), atol=1e-8)
    assert np.isclose(np.linalg.det(fit.rotation), 1)
    moved = s.partial.V @ fit.rotation.T + fit.translation
    assert np.median(np.linalg.norm(moved - blob.V[s.corr], axis=1)) < 0.1


def test_view_settings_are_checked():
    with pytest.raises(ViewError, match="unknown view settings"):
        ViewConfig.from_dict({"n_view": 3})
    with pytest.raises(ViewError, match="trim"):
        ViewConfig(trim=0)
    with pytest.raises(ViewError, match="n_angles"):
        ViewConfig(n_angles=0)


def test_pipeline_places_a_single_view_and_leaves_the_rest(blob):
    from mmpartial.pipeline import PipelineConfig, PipelineError, localize_pair

    config = PipelineConfig(init="given", refine="off", union=False, views="single",
                            view=ViewConfig(n_views=20, n_angles=8))
    scan = make_partial(blob, "scan", 1, PartialitySettings(noise=0.05))
    r = localize_pair(scan.partial, blob, config, init_mask=np.ones(blob.n_vertices, bool))
    assert r.single_view and r.view_share > 0.9 and "single-view" in r.notes[0]
    assert iou(r.mask, scan.gt_full, lumped_mass(blob.V, blob.F)) > 0.8
    holes = make_partial(blob, "holes", 1)
    given = np.zeros(blob.n_vertices, bool)
    given[:10] = True
    r = localize_pair(holes.partial, blob, config, init_mask=given)
    assert not r.single_view and r.view_share < 0.7 and np.array_equal(r.mask, given)
    with pytest.raises(PipelineError, match="views"):
        PipelineConfig(views="always")


def test_pipeline_rigid_places_every_partial(blob):
    from mmpartial.pipeline import PipelineConfig, localize_pair

    config = PipelineConfig(init="given", refine="off", union=False, views="rigid",
                            view=ViewConfig(n_views=20, n_angles=8))
    holes = make_partial(blob, "holes", 1, PartialitySettings(noise=0.05))
    r = localize_pair(holes.partial, blob, config, init_mask=np.zeros(blob.n_vertices, bool))
    assert not r.single_view and "rigidly fitted partial" in r.notes[0]
    assert iou(r.mask, holes.gt_full, lumped_mass(blob.V, blob.F)) > 0.8


def test_the_gate_has_its_own_threshold_on_densified_full_shapes(blob):
    """A full shape below ``min_full_vertices`` is fitted densified and gated by ``rigid_score_densified``."""
    from mmpartial.pipeline import PipelineConfig, localize_pair

    vc = ViewConfig()
    assert vc.gate(vc.min_full_vertices - 1) == vc.rigid_score_densified
    assert vc.gate(vc.min_full_vertices) == vc.rigid_score
    with pytest.raises(ViewError, match="rigid_score_densified"):
        ViewConfig(rigid_score_densified=-1)
    holes = make_partial(blob, "holes", 1)

    def placed(min_full):
        view = ViewConfig(n_views=20, n_angles=8, rigid_score=0.0, rigid_score_densified=1.0, min_full_vertices=min_full)
        config = PipelineConfig(init="given", refine="off", union=False, views="gated", view=view)
        return localize_pair(holes.partial, blob, config, init_mask=np.zeros(blob.n_vertices, bool)).views_region

    assert blob.n_vertices < 3000
    assert placed(3000) == "rigid" and placed(0) is None


def test_icp_of_a_batch_is_each_hypothesis_alone(blob):
    """The ICP runs all hypotheses at once; each must come out as if fitted alone, and an exactly
    placed copy must stay where it is."""
    from scipy.spatial import cKDTree

    from mmpartial.operators import vertex_normals

    N = vertex_normals(blob.V, blob.F)
    tree = cKDTree(_oriented(blob.V, N, 0.3))
    P, NP = blob.V[::7], N[::7]
    R = np.stack([np.eye(3), _spin(np.array([0.2, -0.1, 0.3])), _spin(np.array([0.0, 0.5, 0.0]))])
    t = np.array([[0, 0, 0], [0.05, 0.0, -0.02], [0.1, 0.1, 0.0]])
    Rb, tb = _icp(P, NP, tree, N, R, t, 5, 0.8, 0.3)
    for b in range(3):
        Ra, ta = _icp(P, NP, tree, N, R[b:b + 1], t[b:b + 1], 5, 0.8, 0.3)
        assert np.allclose(Ra[0], Rb[b], atol=1e-12) and np.allclose(ta[0], tb[b], atol=1e-12)
    assert np.allclose(Rb[0], np.eye(3), atol=1e-9) and np.allclose(tb[0], 0, atol=1e-9)
    assert np.allclose(Rb[1] @ Rb[1].T, np.eye(3), atol=1e-9)
    assert np.linalg.norm(P @ Rb[1].T + tb[1] - P, axis=1).max() < 0.05   # a small motion is undone
