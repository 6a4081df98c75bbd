"""ONNX export of the overlap network and the onnxruntime initializer against torch eager."""
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("onnxruntime")

from mmpartial.cli import main as cli_main
from mmpartial.export import ExportError, default_model_kwargs, export_onnx, untrained_net, write_checkpoint
from mmpartial.inference import ModelError, OnnxInitializer, TorchInitializer, load_checkpoint, prepare_pair
from mmpartial.models.dataset import DataSettings
from mmpartial.models.toy import toy_samples

REPO = Path(__file__).resolve().parents[1]
SETTINGS = DataSettings(n_full=600, n_partial=400, k=32, n_samples=64)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A freshly initialised model of the default config, as checkpoint and ONNX."""
    d = tmp_path_factory.mktemp("export")
    net = untrained_net(seed=0, features="hks+xyz")  # xyz too, so every input is used
    spread_outputs(net)
    ckpt = write_checkpoint(d / "model.ckpt", net, SETTINGS)
    info = export_onnx(ckpt, d / "model.onnx")
    return ckpt, d / "model.onnx", info


def spread_outputs(net, spread: float = 3.0):
    """Rescale the untrained net's last layer so that its full-shape logits on the sphere pair have
    median 0 and standard deviation ``spread``: the probabilities then spread over (0, 1) and the
    0.5-thresholded masks are not trivially all or nothing."""
    import torch

    lin = net.head.lin_out
    s = toy_samples(1)[0]
    _, lf = TorchInitializer(net=net).logits(prepare_pair(s.partial, s.full, SETTINGS).tensors)
    g = spread / max(float(np.std(lf)), 1e-12)
    with torch.no_grad():
        lin.weight *= g
        lin.bias *= g
        lin.bias -= float(np.median(lf)) * g


def _gap_threshold(p):
    """A threshold in the widest gap between sorted probabilities around the median (so that a
    1e-4 disagreement cannot flip a vertex across it)."""
    s = np.sort(p)
    lo, hi = len(s) // 4, 3 * len(s) // 4
    i = lo + int(np.argmax(np.diff(s[lo:hi + 1])))
    return 0.5 * (s[i] + s[i + 1]), s[i + 1] - s[i]


def test_untrained_net_is_the_default_config_model():
    """The package's model defaults are the training defaults (ModelSettings, which
    configs/train/default.yaml does not change), without reading the checkout."""
    from mmpartial.models.train_settings import ModelSettings, load_settings
    from mmpartial.settings import to_dict

    model = to_dict(ModelSettings())
    assert to_dict(load_settings(REPO / "configs/train/default.yaml").model) == model
    assert default_model_kwargs() == model and list(default_model_kwargs()) == list(model)
    assert untrained_net(seed=0).init_kwargs == model


def test_onnx_matches_torch_on_two_mesh_sizes(exported):
    ckpt, onnx_path, info = exported
    ti, oi = TorchInitializer(ckpt), OnnxInitializer(onnx_path, providers=["CPUExecutionProvider"])
    assert oi.settings == ti.settings == SETTINGS
    sizes = set()
    for s in toy_samples(2):  # a sphere and a torus pair: different vertex counts on both shapes
        pair = prepare_pair(s.partial, s.full, SETTINGS)  # the same inputs for both (ARPACK's start is random)
        a, b = ti.predict_prepared(pair), oi.predict_prepared(pair)
        sizes.add((s.partial.n_vertices, s.full.n_vertices))
        assert a.prob_full.shape == (s.full.n_vertices,) and a.prob_partial.shape == (s.partial.n_vertices,)
        assert np.abs(a.prob_full - b.prob_full).max() <= 1e-4
        assert np.abs(a.prob_partial - b.prob_partial).max() <= 1e-4
        assert np.array_equal(a.mask, b.mask)
        assert 0.05 < a.mask.mean() < 0.95  # a real mask, not all or nothing
        t, gap = _gap_threshold(a.prob_full)
        if gap > 2e-4:
            assert 0 < (a.prob_full >= t).sum() < len(a.prob_full)
            assert np.array_equal(a.prob_full >= t, b.prob_full >= t)
    assert len(sizes) == 2
    assert info["parity"]["max_abs_prob_diff"] <= 1e-4


def test_onnx_features_match_torch_and_serve_zoomout(exported):
    """The ONNX graph's feature outputs equal torch's, so ZoomOut gives the same map from either."""
    from mmpartial.fmaps import ZoomOutConfig, ZoomOutRefiner

    ckpt, onnx_path, _ = exported
    ti, oi = TorchInitializer(ckpt), OnnxInitializer(onnx_path, providers=["CPUExecutionProvider"])
    assert oi.has_features
    s = toy_samples(2)[1]
    pair = prepare_pair(s.partial, s.full, SETTINGS)
    for a, b in zip(ti.features(pair.tensors), oi.features(pair.tensors)):
        assert a.shape == b.shape and np.abs(a - b).max() <= 1e-3 * max(1.0, np.abs(a).max())
    cfg = ZoomOutConfig(k_full=8, k_full_max=16, step=4)
    zt, zo = ZoomOutRefiner(config=cfg, initializer=ti), ZoomOutRefiner(config=cfg, initializer=oi)
    assert np.mean(zt.run(s.partial, s.full).mask == zo.run(s.partial, s.full).mask) > 0.99


def test_onnx_file_metadata_and_inputs(exported):
    import onnx

    _, onnx_path, info = exported
    model = onnx.load(str(onnx_path))
    assert model.opset_import[0].version == info["opset"] == 17
    assert not [n for n in model.graph.node if "Sparse" in n.op_type]
    scatters = [n for n in model.graph.node if n.op_type.startswith("Scatter")]
    assert scatters and all(n.op_type == "ScatterND" and n.attribute[0].s == b"add" for n in scatters)
    for inp in model.graph.input:  # every axis dynamic
        dims = inp.type.tensor_type.shape.dim
        assert all(d.dim_param for d in dims), inp.name
    meta = json.loads({p.key: p.value for p in model.metadata_props}["mmpartial"])
    assert meta["data"]["k"] == SETTINGS.k and meta["model"]["features"] == "hks+xyz"


def test_scatter_elements_variant_agrees(exported, tmp_path):
    ckpt, _, _ = exported
    info = export_onnx(ckpt, tmp_path / "el.onnx", scatter="elements")
    assert info["parity"]["max_abs_prob_diff"] <= 1e-4


def test_unsupported_configurations_fail_clearly(exported, tmp_path):
    ckpt, _, _ = exported
    with pytest.raises(ExportError, match="opset"):
        export_onnx(ckpt, tmp_path / "old.onnx", opset=13)
    assert not (tmp_path / "old.onnx").exists()
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ModelError, match="bad.ckpt"):
        load_checkpoint(bad)
    with pytest.raises(ModelError, match="no such"):
        load_checkpoint(tmp_path / "missing.ckpt")
    with pytest.raises(ModelError, match="no such"):
        OnnxInitializer(tmp_path / "missing.onnx")


def test_export_cli(exported, tmp_path, capsys):
    ckpt, _, _ = exported
    out = tmp_path / "cli.onnx"
    assert cli_main(["export-onnx", "--checkpoint", str(ckpt), "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert out.is_file() and len(res["sha256"]) == 64 and res["parity"]["max_abs_prob_diff"] <= 1e-4
    assert cli_main(["export-onnx", "--checkpoint", str(tmp_path / "nope.ckpt"), "--out", str(tmp_path / "x.onnx")]) == 2
    assert "no such checkpoint" in capsys.readouterr().err


@pytest.mark.parametrize("fold", ["0", "1", "2", "all", "default"])
def test_shipped_onnx_matches_its_checkpoint(fold):
    ckpt, onnx_path = REPO / "checkpoints" / f"fold{fold}.ckpt", REPO / "checkpoints" / f"fold{fold}.onnx"
    if fold == "all":
        ckpt, onnx_path = REPO / "checkpoints" / "all.ckpt", REPO / "checkpoints" / "all.onnx"
    if fold == "default":  # the package's own default model
        from mmpartial.inference import shipped_model

        ckpt, onnx_path = shipped_model("torch"), shipped_model("onnx")
        assert ckpt is not None and onnx_path is not None, "the package ships no default model"
    if not (ckpt.is_file() and onnx_path.is_file()):
        pytest.skip(f"{ckpt.name} / {onnx_path.name} not shipped")
    ti, oi = TorchInitializer(ckpt), OnnxInitializer(onnx_path, providers=["CPUExecutionProvider"])
    for s in toy_samples(2):
        pair = prepare_pair(s.partial, s.full, ti.settings)
        a, b = ti.predict_prepared(pair), oi.predict_prepared(pair)
        assert np.abs(a.prob_full - b.prob_full).max() <= 1e-4
        assert np.array_equal(a.mask, b.mask)


def test_onnx_initializer_is_deterministic_with_threads(exported):
    """The ScatterND export must not race: repeated runs (threads requested) give identical output."""
    _, onnx_path, _ = exported
    with pytest.warns(UserWarning, match="1 onnxruntime thread"):
        oi = OnnxInitializer(onnx_path, providers=["CPUExecutionProvider"], threads=2)
    s = toy_samples(2)[1]
    pair = prepare_pair(s.partial, s.full, SETTINGS)
    first = oi.logits(pair.tensors)
    for _ in range(3):
        again = oi.logits(pair.tensors)
        assert all(np.array_equal(a, b) for a, b in zip(first, again))


@pytest.mark.slow
def test_a_built_wheel_carries_the_default_model(tmp_path):
    """A non-editable install gets the model: it is package data of the wheel."""
    import subprocess
    import sys
    import zipfile

    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), str(REPO)], check=True, capture_output=True)
    wheel = next(tmp_path.glob("mmpartial-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for f in ("mmpartial/models/shipped/default.onnx", "mmpartial/models/shipped/default.ckpt",
              "mmpartial/models/shipped/SHIPPED.md"):
        assert f in names, f"{f} missing from {wheel.name}"
