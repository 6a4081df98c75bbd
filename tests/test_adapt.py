"""Template adaptation (mmpartial.adapt): settings, self-pairs, determinism, the cache, refusals."""
import numpy as np
import pytest
import torch

from mmpartial.adapt import AdaptConfig, AdaptError, TemplateAdapter, adapt_net, self_pairs
from mmpartial.cache import OperatorCache
from mmpartial.export import untrained_net, write_checkpoint
from mmpartial.mesh import Mesh
from mmpartial.models.dataset import DataSettings
from mmpartial.primitives import icosphere

SMALL = DataSettings(n_full=300, n_partial=150, k=16, n_samples=32)
QUICK = dict(n_pairs=4, steps=3, lr=1e-3, partiality={"n_vertices": [120, 200], "noise": 0.1})


@pytest.fixture(scope="module")
def full():
    V, F = icosphere(3)
    V = V * np.array([1.0, 0.8, 0.6])  # an ellipsoid: no rotational symmetry to hide a wrong map
    return Mesh.from_arrays(V, F, name="ellipsoid", quiet=True)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    net = untrained_net(seed=0, width=16, n_blocks=1, head_blocks=1, n_attention=1, heads=2, match_score=True)
    return write_checkpoint(tmp_path_factory.mktemp("adapt") / "tiny.ckpt", net, SMALL)


def test_config_validation_and_unknown_keys():
    assert AdaptConfig.from_dict({"steps": 10}).steps == 10
    with pytest.raises(AdaptError, match="unknown adapt settings"):
        AdaptConfig.from_dict({"stepz": 10})
    for bad in ({"steps": 0}, {"n_pairs": 2.5}, {"lr": 0}, {"weight_decay": -1}, {"steps": True}):
        with pytest.raises(AdaptError):
            AdaptConfig.from_dict(bad)
    with pytest.raises(AdaptError, match="partiality"):
        AdaptConfig(partiality={"n_vertices": [10, 5]})


def test_self_pairs_cover_every_kind_with_exact_ground_truth(full):
    pairs = self_pairs(full, AdaptConfig(**{**QUICK, "n_pairs": 8}))
    assert [p.meta["kind"] for p in pairs] == ["cut", "holes", "scan", "mixed"] * 2
    for p in pairs:
        assert p.full is full and p.gt_full.dtype == bool and 0 < p.gt_full.sum() < full.n_vertices
        assert p.partial.n_vertices != full.n_vertices  # re-meshed on its own
        assert p.meta["reprojection_max"] < 0.5  # source units: the map lands on the kept surface
    again = self_pairs(full, AdaptConfig(**{**QUICK, "n_pairs": 8}))
    assert all(np.array_equal(a.partial.V, b.partial.V) for a, b in zip(pairs, again))


def test_adapt_net_changes_a_copy_deterministically(full, checkpoint):
    from mmpartial.inference import load_checkpoint

    net, settings, _ = load_checkpoint(checkpoint)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    cfg = AdaptConfig(**QUICK)
    a, b = adapt_net(net, settings, full, cfg), adapt_net(net, settings, full, cfg)
    assert all(torch.equal(before[k], v) for k, v in net.state_dict().items())  # the input is unchanged
    sa, sb = a.state_dict(), b.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)  # same seed, same weights
    assert any(not torch.equal(sa[k], before[k]) for k in sa)  # and they moved
    assert not a.training


def test_adapter_memo_cache_and_refusals(full, checkpoint, tmp_path):
    cache = OperatorCache(tmp_path / "cache")
    adapter = TemplateAdapter(checkpoint, AdaptConfig(**QUICK), cache=cache)
    init = adapter.initializer(full)
    assert cache.misses == 1 and init.info["adapted_to"] == "ellipsoid"
    assert adapter.initializer(full).net is init.net  # memo: one adaptation per full shape
    fresh = TemplateAdapter(checkpoint, AdaptConfig(**QUICK), cache=cache)
    net = fresh.adapted(full)
    assert cache.hits == 1  # the verified cache entry, not a second adaptation
    assert all(torch.equal(net.state_dict()[k], v) for k, v in init.net.state_dict().items())
    other = TemplateAdapter(checkpoint, AdaptConfig(**{**QUICK, "seed": 1}), cache=cache)
    other.adapted(full)
    assert cache.misses == 2  # other settings, other entry
    with pytest.raises(AdaptError, match="ONNX"):
        TemplateAdapter(tmp_path / "model.onnx")


def test_pipeline_adapts_after_the_view_step_and_matches_the_adapted_network(full, checkpoint):
    from mmpartial.data.partiality import PartialitySettings, make_partial
    from mmpartial.inference import TorchInitializer
    from mmpartial.pipeline import PipelineConfig, localize_pair

    s = make_partial(full, "cut", 5, PartialitySettings(n_vertices=(150, 200)))
    adapter = TemplateAdapter(checkpoint, AdaptConfig(**QUICK))
    r = localize_pair(s.partial, s.full, PipelineConfig(views="off"), initializer=adapter)
    assert "adapt" in r.seconds and r.mask.shape == (full.n_vertices,)
    direct = TorchInitializer(net=adapter.adapted(full), settings=adapter.settings)
    d = localize_pair(s.partial, s.full, PipelineConfig(views="off"), initializer=direct)
    assert np.array_equal(r.mask, d.mask) and np.allclose(r.prob, d.prob)
    m = localize_pair(s.partial, s.full, PipelineConfig(init="given", refine="off", views="off"),
                      initializer=TemplateAdapter(checkpoint, AdaptConfig(**QUICK)), init_mask=s.gt_full)
    assert "adapt" not in m.seconds  # no network in this pipeline: nothing adapted


def test_cli_adapt_refuses_an_onnx_model_in_one_line(full, tmp_path, capsys):
    from mmpartial.cli import main as cli_main
    from mmpartial.data.partiality import PartialitySettings, make_partial
    from mmpartial.io import write_off

    s = make_partial(full, "cut", 6, PartialitySettings(n_vertices=(150, 200)))
    write_off(tmp_path / "p.off", s.partial.V, s.partial.F)
    write_off(tmp_path / "f.off", full.V, full.F)
    code = cli_main(["localize", str(tmp_path / "p.off"), str(tmp_path / "f.off"), "--out", str(tmp_path / "o"),
                     "--adapt", "--model", str(tmp_path / "model.onnx"), "--views", "off", "--cache", "none"])
    err = capsys.readouterr().err
    assert code == 2 and "model.onnx" in err and "checkpoint" in err and "Traceback" not in err


def test_eval_settings_adapt_needs_a_checkpoint_and_changes_the_key():
    from mmpartial.evaluation import EvalError, load_settings, settings_key

    plain = load_settings(overrides=["--init", "learned", "--refine", "zoomout"])
    adapted = load_settings(overrides=["--init", "learned", "--refine", "zoomout", "--adapt", "true"])
    assert adapted.adapt and settings_key(plain) != settings_key(adapted)
    with pytest.raises(EvalError, match="adapt"):
        load_settings(overrides=["--init", "onnx", "--refine", "zoomout", "--adapt", "true"])


def test_localize_adapt_end_to_end_with_a_checkpoint(full, checkpoint, tmp_path, monkeypatch):
    import mmpartial.adapt as adapt_mod
    from mmpartial.data.partiality import PartialitySettings, make_partial
    from mmpartial.io import write_off
    from mmpartial.localize import localize

    monkeypatch.setattr(adapt_mod, "AdaptConfig", lambda: AdaptConfig(**QUICK))  # the CLI's defaults, shortened
    s = make_partial(full, "holes", 7, PartialitySettings(n_vertices=(150, 200)))
    write_off(tmp_path / "p.off", s.partial.V, s.partial.F)
    write_off(tmp_path / "f.off", full.V, full.F)
    np.save(tmp_path / "gt.npy", s.gt_full)
    out = localize(tmp_path / "p.off", tmp_path / "f.off", tmp_path / "out", model=checkpoint, adapt=True,
                   views="off", cache=tmp_path / "cache", gt=tmp_path / "gt.npy", quiet=True)
    assert 0.0 <= out["iou"] <= 1.0 and (tmp_path / "out" / "mask.npy").is_file()
    assert out["model"]["adapt"]["steps"] == QUICK["steps"]  # the summary says the network was adapted
    entries = [set(np.load(f).files) for f in (tmp_path / "cache").glob("*.npz")]
    assert any("extractor.lin_in.weight" in e for e in entries)  # the adapted weights were cached
