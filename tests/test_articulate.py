"""Piecewise-rigid refinement of a rigid view fit (mmpartial.articulate): truths from the engine."""
import numpy as np
import pytest

from mmpartial.articulate import Articulation, articulate, farthest_points, moved_score
from mmpartial.data.partiality import make_partial
from mmpartial.operators import lumped_mass
from mmpartial.scores import iou
from mmpartial.views import ViewConfig, fit_region, match_view

FAST = ViewConfig(n_views=20, n_angles=8)




def test_farthest_points_are_spread_and_deterministic(blob):
    a, b = farthest_points(blob.V, 8), farthest_points(blob.V, 8)
    assert np.array_equal(a, b) and len(set(a.tolist())) == 8
    d = np.linalg.norm(blob.V[a][:, None] - blob.V[a][None], axis=2) + np.eye(8) * 9
    assert d.min() > 0.5   # eight seeds on a body about 3 x 2 x 2 wide


def test_an_exact_rigid_fit_stays_exact(blob):
    s = make_partial(blob, "scan", 1)
    m = match_view(s.partial.V, s.partial.F, blob.V, blob.F, FAST)
    a = articulate(s.partial.V, s.partial.F, blob.V, blob.F, m, config=FAST)
    assert isinstance(a, Articulation) and a.rotations.shape == (16, 3, 3)
    assert np.allclose(np.linalg.det(a.rotations), 1)
    X, _ = a.move(s.partial.V, s.partial.V)
    assert np.median(np.linalg.norm(X - blob.V[s.corr], axis=1)) < 0.02
    mass = lumped_mass(blob.V, blob.F)
    assert iou(fit_region(s.partial.V, s.partial.F, blob, a, FAST), s.gt_full, mass) > 0.97


def test_articulation_follows_bent_limbs():
    """A cut of a procedural body in one pose against the same body in another (exact map): the
    pieces find the bent limbs that one rigid motion cannot."""
    from mmpartial.data.sources import engine_pairs, synthetic_subjects
    from mmpartial.pipeline import normalize_pair

    subjects = synthetic_subjects(5, n_classes=1, n_poses=2, n_vertices=1500)
    s = engine_pairs(subjects, 1, 3, kinds=("cut",), null_share=0.0)[0]
    p, f, _ = normalize_pair(s.partial, s.full)
    m = match_view(p.V, p.F, f.V, f.F, FAST)
    a = articulate(p.V, p.F, f.V, f.F, m, config=FAST)
    mass = lumped_mass(s.full.V, s.full.F)
    rigid, art = (iou(fit_region(p.V, p.F, f, x, FAST), s.gt_full, mass) for x in (m, a))
    assert art > rigid + 0.02 and art > 0.8
    assert moved_score(p.V, p.F, f.V, f.F, a, m.region, FAST) < moved_score(p.V, p.F, f.V, f.F, m, m.region, FAST)


def test_levels_are_checked(blob):
    s = make_partial(blob, "scan", 1)
    m = match_view(s.partial.V, s.partial.F, blob.V, blob.F, FAST)
    with pytest.raises(ValueError, match="levels"):
        articulate(s.partial.V, s.partial.F, blob.V, blob.F, m, levels=(), config=FAST)


def test_pipeline_places_by_the_articulated_image_below_its_score():
    from mmpartial.data.sources import engine_pairs, synthetic_subjects
    from mmpartial.pipeline import PipelineConfig, localize_pair

    subjects = synthetic_subjects(5, n_classes=1, n_poses=2, n_vertices=1500)
    s = engine_pairs(subjects, 1, 3, kinds=("cut",), null_share=0.0)[0]
    mass = lumped_mass(s.full.V, s.full.F)
    on = ViewConfig(n_views=20, n_angles=8, articulated_score=1.0)
    r = localize_pair(s.partial, s.full, PipelineConfig(views="gated", view=on, init="given"),
                      init_mask=np.ones(s.full.n_vertices, bool))
    assert r.views_region == "articulated" and isinstance(r.refined, Articulation)
    assert r.view_fit_score == pytest.approx(r.refined.rigid_score) and r.refined.score < r.view_fit_score
    assert iou(r.mask, s.gt_full, mass) > 0.8
    off = ViewConfig(n_views=20, n_angles=8, articulated_score=0.0)
    r = localize_pair(s.partial, s.full, PipelineConfig(views="gated", view=off, init="given"),
                      init_mask=np.ones(s.full.n_vertices, bool))
    assert r.views_region != "articulated"


def test_the_refinement_tied_to_the_rigid_score_runs_only_in_its_band():
    """``articulated_rigid_score``: a tight rigid fit keeps its rigid image, a loose one within the band
    is refined, one beyond it goes to the network's steps."""
    from mmpartial.data.sources import engine_pairs, synthetic_subjects
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.views import ViewError

    subjects = synthetic_subjects(5, n_classes=1, n_poses=2, n_vertices=1500)
    s = engine_pairs(subjects, 1, 3, kinds=("cut",), null_share=0.0)[0]

    def placed(**kw):
        vc = ViewConfig(n_views=20, n_angles=8, articulated_score=1.0, rigid_score_densified=kw["rigid_score"], **kw)
        r = localize_pair(s.partial, s.full, PipelineConfig(views="gated", view=vc, init="given", refine="off"),
                          init_mask=np.ones(s.full.n_vertices, bool))
        return r.views_region, r.view_fit_score

    where, score = placed(rigid_score=0.0, articulated_rigid_score=10.0)
    assert where == "articulated"
    assert placed(rigid_score=score * 1.01, articulated_rigid_score=10.0)[0] == "rigid"
    assert placed(rigid_score=score * 0.5, articulated_rigid_score=score * 0.99)[0] not in ("articulated", "rigid")
    with pytest.raises(ViewError, match="articulated_rigid_score"):
        ViewConfig(rigid_score=0.1, articulated_rigid_score=0.05)
