"""The loose view fit's choice by fit score and the network's feature agreement (mmpartial.view_choice)."""
import numpy as np
import pytest

from mmpartial.view_choice import chance_agreement, choose, feature_agreement
from mmpartial.views import ViewConfig, ViewError, ViewMatch


def _match(R: np.ndarray, score: float = 0.1) -> ViewMatch:
    return ViewMatch(R, np.zeros(3), np.array([0.0, 0.0, 1.0]), score, np.zeros(1, bool), 1.0)


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_choose_is_the_lowest_rank_sum_with_ties_to_the_better_fit():
    # fit ranks 0, 1, 2; agreement ranks (descending) 2, 0, 1 -> sums 2, 1, 3
    assert choose([0.1, 0.2, 0.3], [0.1, 0.9, 0.5]) == 1
    # sums 1, 1: the lower fit score wins the tie
    assert choose([0.1, 0.2], [0.2, 0.9]) == 0
    # with agreement everywhere equal the fit decides alone
    assert choose([0.3, 0.1, 0.2], [0.5, 0.5, 0.5]) == 1


def test_feature_agreement_prefers_the_motion_along_which_features_agree(blob):
    # features that follow the shape's own coordinates: the identity maps each vertex onto itself
    # (cosine 1); a half turn about z sends it to a vertex of other features
    feat = blob.V / np.linalg.norm(blob.V, axis=1, keepdims=True)
    fits = [_match(_rz(np.pi)), _match(np.eye(3)), _match(_rz(np.pi / 2))]
    a = feature_agreement(fits, blob, blob, feat, feat, ViewConfig().normal_weight)
    assert a.shape == (3,)
    assert a[1] == pytest.approx(1.0, abs=1e-9)
    assert a[1] > a[2] > a[0]
    assert choose([0.2, 0.2, 0.2], a) == 1


def test_feature_agreement_refuses_features_of_other_meshes(blob):
    feat = np.ones((blob.n_vertices - 1, 4))
    with pytest.raises(ValueError, match="features of"):
        feature_agreement([_match(np.eye(3))], blob, blob, feat, np.ones((blob.n_vertices, 4)), 0.1)


def test_loose_choice_setting_is_checked():
    assert ViewConfig().loose_choice == "features"
    with pytest.raises(ViewError, match="loose_choice"):
        ViewConfig(loose_choice="best")


def test_pipeline_uses_features_only_with_a_plain_network():
    from mmpartial.pipeline import PipelineConfig, _view_features

    class Net:
        def features(self, tensors):
            raise AssertionError("not called before the view step asks")

    class Adapter(Net):
        adapts = True

    class NoFeatures(Net):
        has_features = False

    assert callable(_view_features(PipelineConfig(), Net(), None, None))
    assert _view_features(PipelineConfig(), None, None, None) is None
    assert _view_features(PipelineConfig(init="multistart", refine="dual"), Net(), None, None) is None
    assert _view_features(PipelineConfig(), Adapter(), None, None) is None
    assert _view_features(PipelineConfig(), NoFeatures(), None, None) is None


def test_rigid_agreement_setting_is_checked():
    assert ViewConfig().rigid_agreement == 0.488
    with pytest.raises(ViewError, match="rigid_agreement"):
        ViewConfig(rigid_agreement=1.5)


def test_view_step_takes_the_rigid_image_where_the_features_agree(blob):
    """A partial neither tightly fitted (``rigid_score`` 0) nor a single view gets the best fit's image
    where the feature agreement along the fit's map reaches ``rigid_agreement``, else the network decides."""
    from mmpartial.data.partiality import PartialitySettings, make_partial
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, _view_step, normalize_pair
    from mmpartial.scores import iou

    holes = make_partial(blob, "holes", 1, PartialitySettings(noise=0.02))
    p_n, f_n, _ = normalize_pair(holes.partial, blob)
    x = f_n.V - f_n.V.mean(axis=0)
    feat_f = x / np.linalg.norm(x, axis=1, keepdims=True)   # features that follow the true map

    def placed(tau, sign=1.0, views="gated"):
        vc = ViewConfig(n_views=20, n_angles=8, rigid_score=0.0, rigid_score_densified=0.0, rigid_agreement=tau)
        out = _view_step(p_n, f_n, PipelineConfig(views=views, view=vc), {},
                         lambda: (sign * feat_f[holes.corr], feat_f))
        return out[3], out[2], out[5]

    where, region, agreement = placed(0.9)
    assert agreement >= 0.9
    assert where == "rigid_features"
    assert iou(region, holes.gt_full, lumped_mass(blob.V, blob.F)) > 0.8
    assert placed(0.9, sign=-1.0)[0] is None       # features that disagree: the network path
    # features alike everywhere agree along any map, and as much by chance: the gate does not trust them
    same = np.ones_like(feat_f) / np.sqrt(feat_f.shape[1])
    vc = ViewConfig(n_views=20, n_angles=8, rigid_score=0.0, rigid_score_densified=0.0, rigid_agreement=0.9)
    out = _view_step(p_n, f_n, PipelineConfig(view=vc), {}, lambda: (same[holes.corr], same))
    assert out[5] == pytest.approx(1.0) and out[3] is None
    assert placed(None)[0] is None                 # the gate off
    assert placed(0.9, views="single")[0] is None  # only the gated view step asks


def test_chance_agreement_is_the_floor_of_any_map(blob):
    x = blob.V - blob.V.mean(axis=0)
    feat = x / np.linalg.norm(x, axis=1, keepdims=True)
    # centred directions average to about nothing: a random landing agrees by about 0
    assert abs(chance_agreement(blob, blob, feat, feat)) < 0.2
    same = np.ones_like(feat) / np.sqrt(3)
    assert chance_agreement(blob, blob, same, same) == pytest.approx(1.0)
