"""The one pipeline (mmpartial.pipeline): settings validation, each init and refinement, the fallback,
and the property that `mmpartial localize` and the evaluation get the same mask from it."""
import json
import logging

import numpy as np
import pytest

from mmpartial.align import RefineConfig
from mmpartial.data.synthetic import make_benchmark
from mmpartial.evaluation import evaluate_sample, load_settings
from mmpartial.export import untrained_net, write_checkpoint
from mmpartial.inference import TorchInitializer
from mmpartial.localize import localize
from mmpartial.models.dataset import DataSettings
from mmpartial.pipeline import PipelineConfig, PipelineError, area_ratio, localize_pair
from mmpartial.views import ViewConfig

SMALL = dict(width=16, n_blocks=2, head_blocks=1, n_attention=1, heads=2, n_hks=8)
FAST = RefineConfig(max_iter=6, n_work=400, k=8)
# an untrained network's features are nearly alike everywhere (mean cosine of random vertex pairs about
# 0.84 here), so the view step's rigid image by feature agreement would place every pair: tests of the
# network path's own steps switch it off
NO_AGREEMENT = ViewConfig(rigid_agreement=None)


@pytest.fixture(scope="module")
def sample():
    return make_benchmark(seed=2, n_classes=1, poses_per_class=1, partials_per_pose=1, n_vertices=600)[0]


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    d = tmp_path_factory.mktemp("pipe")
    return write_checkpoint(d / "m.ckpt", untrained_net(seed=0, **SMALL),
                            DataSettings(n_full=400, n_partial=250, k=24, n_samples=48))


def test_settings_are_validated():
    with pytest.raises(PipelineError, match="refine must be one of"):
        PipelineConfig(refine="icp")
    with pytest.raises(PipelineError, match="multistart"):
        PipelineConfig(init="multistart", refine="zoomout")
    with pytest.raises(PipelineError, match="threshold"):
        PipelineConfig(threshold=1.5)
    with pytest.raises(PipelineError, match="unknown pipeline settings"):
        PipelineConfig.from_dict({"refine": "off", "treshold": 0.4})
    assert PipelineConfig.from_dict({"refine": "lbo"}).refine_config().mode == "lbo"


def test_given_mask_without_refinement_is_returned_unchanged(sample):
    m = sample.gt_full.copy()
    r = localize_pair(sample.partial, sample.full, PipelineConfig(init="given", refine="off"), init_mask=m)
    assert np.array_equal(r.mask, m) and np.array_equal(r.init_mask, m) and r.refined is None
    assert r.area_ratio == pytest.approx(area_ratio(sample.partial, sample.full))
    with pytest.raises(PipelineError, match="shape"):
        localize_pair(sample.partial, sample.full, PipelineConfig(init="given", refine="off"), init_mask=m[:-1])


def test_partial_larger_than_whole_is_refused(sample):
    with pytest.raises(PipelineError, match="cannot be larger"):
        localize_pair(sample.full, sample.partial, PipelineConfig(init="given", refine="off"),
                      init_mask=np.ones(sample.partial.n_vertices, bool))


def test_empty_network_mask_falls_back_to_the_area_cut(sample, ckpt):
    init = TorchInitializer(ckpt)
    cfg = PipelineConfig(mask_rule="threshold", threshold=1.0, refine="dual", refinement=FAST, view=NO_AGREEMENT)
    r = localize_pair(sample.partial, sample.full, cfg, initializer=init)
    assert not r.init_mask.any() and r.start.any() and r.notes and "empty" in r.notes[0]
    from mmpartial.operators import lumped_mass

    mass = lumped_mass(sample.full.V, sample.full.F)
    assert mass[r.start].sum() / mass.sum() == pytest.approx(min(r.area_ratio, 1.0), abs=0.02)
    assert r.refined is not None and r.mask.shape == (sample.full.n_vertices,) and r.quality is not None
    # without a refinement the empty mask stays what the network said
    r = localize_pair(sample.partial, sample.full, PipelineConfig(mask_rule="threshold", threshold=1.0, refine="off",
                                                                  view=NO_AGREEMENT), initializer=init)
    assert not r.mask.any() and not r.notes


def test_network_needs_an_initializer(sample):
    with pytest.raises(PipelineError, match="initializer"):
        localize_pair(sample.partial, sample.full, PipelineConfig(refine="off"))


def test_localize_and_evaluation_get_the_same_mask(sample, ckpt, tmp_path):
    """Both callers go through localize_pair: same pair, same settings -> same mask and IoU."""
    overrides = {"max_iter": 6, "n_work": 400, "k": 8}
    summ = localize(sample.partial, sample.full, tmp_path / "loc", model=ckpt, refine="dual", mask_rule="threshold",
                    union=False, views="off", refine_overrides=overrides, gt=sample.gt_full, cache=None, quiet=True)
    argv = ["--init", "learned", "--refine", "dual", "--cache", "none", "--baselines.n_draws", "0"]
    for k, v in overrides.items():
        argv += [f"--refine_settings.{k}", str(v)]
    cfg = load_settings(None, argv)
    rec = evaluate_sample(sample, cfg, model=ckpt)
    assert rec["iou"] == pytest.approx(summ["iou"], abs=1e-12)
    assert rec["init_iou"] == pytest.approx(summ["init_scores"]["iou"], abs=1e-12)
    assert json.loads((tmp_path / "loc" / "summary.json").read_text())["iou"] == pytest.approx(summ["iou"])


def test_expected_iou_rule_makes_the_mask(sample, ckpt):
    from mmpartial.graph import expected_iou_cut
    from mmpartial.operators import lumped_mass

    init = TorchInitializer(ckpt)
    r = localize_pair(sample.partial, sample.full, PipelineConfig(refine="off", mask_rule="expected_iou",
                                                                  view=NO_AGREEMENT), initializer=init)
    assert np.array_equal(r.mask, expected_iou_cut(r.prob, lumped_mass(sample.full.V, sample.full.F)))
    with pytest.raises(PipelineError, match="mask_rule"):
        PipelineConfig(mask_rule="otsu")


def test_default_pipeline(sample, ckpt, caplog):
    """The default: expected-IoU network mask, ZoomOut, union, the search's second opinion; multistart
    defaults to dual."""
    cfg = PipelineConfig()
    assert (cfg.refine, cfg.mask_rule, cfg.union, cfg.second_opinion) == ("zoomout", "expected_iou", True, "proposals")
    assert PipelineConfig.default_refine("multistart") == "dual"
    assert cfg.view is None or cfg.view.rigid_agreement == 0.488
    # the untrained network's features agree by chance beyond the gate's cosine: the view step does not
    # trust them, says so, and leaves the pair to the network path
    with caplog.at_level(logging.WARNING, logger="mmpartial.pipeline"):
        r = localize_pair(sample.partial, sample.full, cfg, initializer=TorchInitializer(ckpt))
    assert r.views_region is None and r.view_agreement is not None and "agree by chance" in caplog.text
    assert not r.second_opinion["taken"]  # this pair: the search's region fits loosely (score above the bound)
    assert (r.mask >= r.init_mask).all() and (r.mask >= r.refined.mask).all()


def test_union_keeps_the_initial_mask(sample):
    m = np.zeros(sample.full.n_vertices, bool)
    m[: sample.full.n_vertices // 3] = True
    cfg = PipelineConfig(init="given", refine="dual", refinement=FAST, union=True)
    r = localize_pair(sample.partial, sample.full, cfg, init_mask=m)
    assert (r.mask >= m).all() and np.array_equal(r.mask, r.refined.mask | m)


def test_probability_start_and_prior(sample):
    """start="probability" with a 0/1 probability is about the mask start (the probability is
    interpolated to the working mesh, so the boundary blurs); the prior needs a probability and
    pulls the potential towards it."""
    import dataclasses

    from mmpartial.align import refine

    m = sample.gt_full.copy()
    a = refine(sample.partial, sample.full, m, FAST)
    b = refine(sample.partial, sample.full, m, dataclasses.replace(FAST, start="probability"), prob=m.astype(float))
    assert np.mean(a.mask == b.mask) > 0.98 and a.cost == pytest.approx(b.cost, rel=0.2)
    with pytest.raises(ValueError, match="probability"):
        refine(sample.partial, sample.full, m, dataclasses.replace(FAST, prior_weight=1.0))
    c = refine(sample.partial, sample.full, m, dataclasses.replace(FAST, prior_weight=100.0), prob=m.astype(float))
    assert np.mean(c.mask == m) >= np.mean(a.mask == m) - 1e-9  # a strong prior keeps the given region
    with pytest.raises(ValueError, match="start"):
        RefineConfig(start="blob")


def test_second_opinion_settings_are_validated():
    assert (PipelineConfig().second_opinion, PipelineConfig().second_opinion_fit) == ("proposals", 0.10)
    with pytest.raises(PipelineError, match="second_opinion must be one of"):
        PipelineConfig(second_opinion="network")
    with pytest.raises(PipelineError, match="second_opinion_fit"):
        PipelineConfig(second_opinion_fit=0.0)


def test_second_opinion_takes_the_search_region_the_partial_fits(sample, ckpt):
    """A cut of the full shape in its own pose: the axiomatic search's region fits it tightly, an
    untrained network's region does not, so step 7 takes the search's region (better IoU); ``off``
    and a bound no fit meets keep the network's region; the record says which."""
    from mmpartial.data.partiality import PartialitySettings, make_partial
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    cut = make_partial(sample.full, "cut", 1, PartialitySettings(n_vertices=(300, 400), cut_keep=(0.4, 0.6),
                                                                 n_planes=(1, 1)))
    init, base = TorchInitializer(ckpt), dict(views="off", refinement=FAST)
    off = localize_pair(cut.partial, cut.full, PipelineConfig(second_opinion="off", **base), initializer=init)
    on = localize_pair(cut.partial, cut.full, PipelineConfig(**base), initializer=init)
    rec, mass = on.second_opinion, lumped_mass(cut.full.V, cut.full.F)
    assert off.second_opinion is None and "second_opinion" not in off.seconds and "second_opinion" in on.seconds
    assert rec["taken"] and rec["fit_proposals"] < min(rec["fit_network"], 0.10) and "axiomatic" in on.notes[-1]
    assert np.array_equal(on.init_mask, off.init_mask)
    assert iou(on.mask, cut.gt_full, mass) > iou(off.mask, cut.gt_full, mass) + 0.1
    never = localize_pair(cut.partial, cut.full, PipelineConfig(second_opinion_fit=1e-9, **base), initializer=init)
    assert not never.second_opinion["taken"] and np.array_equal(never.mask, off.mask)
    assert never.second_opinion["fit_proposals"] == pytest.approx(rec["fit_proposals"])
    # "image": the same choice, the region the fitted partial covers; on a cut in the shape's own pose
    # that is the cut's true region (the view step's image rule) and beats the search's blob
    image = localize_pair(cut.partial, cut.full, PipelineConfig(second_opinion="image", **base), initializer=init)
    assert image.second_opinion == rec and "image of the partial" in image.notes[-1]
    assert iou(image.mask, cut.gt_full, mass) > max(0.9, iou(on.mask, cut.gt_full, mass))


def test_an_empty_image_keeps_the_search_region(sample, monkeypatch):
    """Step 7's image option never returns an empty region: an empty image keeps the search's."""
    import mmpartial.views as views
    from mmpartial.pipeline import normalize_pair, opinion_region
    from mmpartial.region_fit import RigidFit

    p_n, f_n, _ = normalize_pair(sample.partial, sample.full)
    search = np.zeros(f_n.n_vertices, bool)
    search[:10] = True
    fit = RigidFit(np.eye(3), np.zeros(3), 0.05)
    monkeypatch.setattr(views, "fit_region", lambda *a, **k: np.zeros(f_n.n_vertices, bool))
    assert np.array_equal(opinion_region(p_n, f_n, search, fit, PipelineConfig(second_opinion="image")), search)
    assert opinion_region(p_n, f_n, search, fit, PipelineConfig()) is search


def test_second_opinion_that_cannot_run_keeps_the_network_region(sample, ckpt, monkeypatch):
    """A pair the search cannot run on (here: its eigen-solve refused) keeps the network's region,
    with a note and the reason in the record, instead of failing."""
    from mmpartial import multistart as ms
    from mmpartial.spectra import SpectralError

    def refuse(*a, **k):
        raise SpectralError("asked for 20 eigenpairs but only 6 free vertices")

    init, base = TorchInitializer(ckpt), dict(views="off", refinement=FAST)
    off = localize_pair(sample.partial, sample.full, PipelineConfig(second_opinion="off", **base), initializer=init)
    monkeypatch.setattr(ms, "multistart", refuse)
    r = localize_pair(sample.partial, sample.full, PipelineConfig(**base), initializer=init)
    assert np.array_equal(r.mask, off.mask) and not r.second_opinion["taken"]
    assert "6 free vertices" in r.second_opinion["skipped"] and "no second opinion" in r.notes[-1]


def test_view_step_and_network_path_share_one_network_pass(sample, ckpt):
    """Where the view step asks the network's features and then leaves the pair to the network path,
    steps 3 and 5 reuse that pass: one prepare and one features call, and the same mask as a fresh pass."""
    calls = []

    class Counting(TorchInitializer):
        def prepare(self, partial, full):
            calls.append("prepare")
            return super().prepare(partial, full)

        def features(self, tensors):
            calls.append("features")
            return super().features(tensors)

    r = localize_pair(sample.partial, sample.full, PipelineConfig(second_opinion="off"), initializer=Counting(ckpt))
    assert r.view_agreement is not None and r.views_region is None
    assert calls == ["prepare", "features"]   # the view step's pass, reused by step 3 and ZoomOut
    fresh = localize_pair(sample.partial, sample.full, PipelineConfig(second_opinion="off", view=NO_AGREEMENT),
                          initializer=TorchInitializer(ckpt))
    assert np.array_equal(r.mask, fresh.mask)


def test_zoomout_dual_refines_zoomouts_region_behind_the_safeguard(sample, ckpt):
    """refine "zoomout-dual" is ZoomOut, then the dual refinement started from ZoomOut's region: the same
    region as the two steps run apart (ZoomOut, then init "given" with its mask), and with the safeguard
    the region is ZoomOut's unless the refined one's binary cost is lower."""
    from mmpartial.pipeline import AFTER_ZOOMOUT

    init = TorchInitializer(ckpt)
    plain = dict(mask_rule="threshold", union=False, views="off", second_opinion="off")
    fast = RefineConfig(max_iter=6, n_work=400, k=8, safeguard=True)
    assert PipelineConfig(refine="zoomout-dual").refine_config() == RefineConfig(**AFTER_ZOOMOUT, mode="dual")
    zo = localize_pair(sample.partial, sample.full, PipelineConfig(refine="zoomout", **plain), initializer=init)
    both = localize_pair(sample.partial, sample.full, PipelineConfig(refine="zoomout-dual", refinement=fast, **plain),
                         initializer=init)
    apart = localize_pair(sample.partial, sample.full, PipelineConfig(init="given", refine="dual", refinement=fast, **plain),
                          init_mask=zo.mask)
    assert np.array_equal(both.start, zo.init_mask) and np.array_equal(both.mask, apart.mask)
    rf = both.refined
    assert rf.config["mode"] == "dual" and both.spectral is rf
    assert np.array_equal(both.mask, zo.mask) == (not rf.mask_cost < rf.init_mask_cost)


def test_zoomout_dual_settings_in_localize_and_evaluation(sample, ckpt, tmp_path):
    """Both callers start zoomout-dual from AFTER_ZOOMOUT, overrides on top, and get the same mask."""
    from mmpartial.evaluation import refine_config

    overrides = {"max_iter": 4, "n_work": 400, "k": 8}
    summ = localize(sample.partial, sample.full, tmp_path / "loc", model=ckpt, refine="zoomout-dual",
                    mask_rule="threshold", union=False, views="off", second_opinion="off", refine_overrides=overrides,
                    gt=sample.gt_full, cache=None, quiet=True)
    argv = ["--init", "learned", "--refine", "zoomout-dual", "--cache", "none", "--baselines.n_draws", "0",
            "--zoomout.k_full_max", "24"]  # localize fits ZoomOut's basis to the small network's 24 eigenfunctions
    for k, v in overrides.items():
        argv += [f"--refine_settings.{k}", str(v)]
    cfg = load_settings(None, argv)
    rc = refine_config(cfg)
    assert (rc.mode, rc.safeguard, rc.k, rc.n_work, rc.max_iter) == ("dual", True, 8, 400, 4)
    rec = evaluate_sample(sample, cfg, model=ckpt)
    assert rec["iou"] == pytest.approx(summ["iou"], abs=1e-12)
    with pytest.raises(Exception, match="zoomout-dual refines the network"):
        load_settings(None, ["--init", "multistart", "--refine", "zoomout-dual"])


def test_second_opinion_search_keeps_its_settings_under_zoomout_dual(sample, monkeypatch):
    """Step 7's search runs with RefineConfig's defaults under zoomout-dual (AFTER_ZOOMOUT is the refinement
    after ZoomOut's), and with the given refinement settings under dual, as before."""
    import mmpartial.multistart as ms
    from mmpartial.pipeline import AFTER_ZOOMOUT, normalize_pair, search_and_fits

    seen = []

    def fake(partial, full, cfg, **kw):
        seen.append(cfg)
        raise ValueError("stop")

    monkeypatch.setattr(ms, "multistart", fake)
    p_n, f_n, _ = normalize_pair(sample.partial, sample.full)
    mask = np.ones(f_n.n_vertices, bool)
    for refine in ("zoomout-dual", "dual"):
        with pytest.raises(ValueError, match="stop"):
            search_and_fits(p_n, f_n, mask, PipelineConfig(refine=refine, refinement=RefineConfig(**AFTER_ZOOMOUT)))
    assert seen[0] == RefineConfig(mode="dual") and seen[1] == RefineConfig(**AFTER_ZOOMOUT, mode="dual")
