"""ONNX export of the overlap network and checkpoint writing for tests (the command,
``mmpartial export-onnx``, is :mod:`mmpartial.commands.export_onnx`).

:func:`export_onnx`: the :class:`OverlapNet` forward with every operator as a plain tensor input
(the :data:`~mmpartial.models.overlap.SHAPE_INPUTS` of the partial, suffix ``_p``, then of the full
shape, suffix ``_f``: xyz, mass, eigenvalues, eigenvectors, the gradient operator as COO
rows/cols/values, farthest-point sample indices and the 3-nearest-sample interpolation), every axis
dynamic (vertex counts, eigenbasis size, sample count, gradient nnz), the sparse products as gather
+ ScatterND(reduction="add") (one index per row of channels; see :class:`_ScatterND`), opset
:data:`ONNX_OPSET` (16 is the least that has scatter reductions). Outputs: the logits
(``logit_p``, ``logit_f``) and the extractor features (``feat_p``, ``feat_f``, for ZoomOut). The
working resolution and the checkpoint's provenance travel in the ONNX file's metadata (key
``mmpartial``), so an ONNX file alone is enough to run :class:`mmpartial.inference.OnnxInitializer`.
Inputs the graph does not use (xyz with HKS-only features) are dropped by the exporter; the
initializer feeds only the inputs the graph declares. Loading and running models: :mod:`mmpartial.inference`.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from .export_settings import MIN_OPSET, ONNX_OPSET
from .inference import (FEATURE_OUTPUTS, LOGIT_OUTPUTS, ModelError, OnnxInitializer, PreparedPair,
                        TorchInitializer, input_names, load_checkpoint, prepare_pair, sha256, sigmoid)

OUTPUT_NAMES = LOGIT_OUTPUTS + FEATURE_OUTPUTS


class ExportError(ModelError):
    """A checkpoint or configuration that cannot be exported (says what and why)."""


def write_checkpoint(path, net, settings, extra: dict | None = None) -> Path:
    """Save ``net`` (an OverlapNet built with keyword arguments ``net.init_kwargs``) in the format of
    ``train.py``'s exported checkpoints; for untrained smoke-test models and tests."""
    kwargs = getattr(net, "init_kwargs", None)
    if kwargs is None:
        raise ExportError("write_checkpoint needs net.init_kwargs (the OverlapNet keyword arguments)")
    ck = {"state_dict": {f"net.{k}": v for k, v in net.state_dict().items()},
          "hyper_parameters": {"model": dict(kwargs)},
          "mmpartial": {"data": dataclasses.asdict(settings), **(extra or {})}}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(ck, path)
    return path


def default_model_kwargs() -> dict:
    """The OverlapNet keyword arguments of the training recipe (:class:`~mmpartial.models.train_settings.ModelSettings`,
    the one place of these defaults)."""
    from .models.train_settings import ModelSettings

    return dataclasses.asdict(ModelSettings())


def untrained_net(seed: int = 0, **model_kwargs):
    """A freshly initialised OverlapNet (:func:`default_model_kwargs`, ``model_kwargs`` win)."""
    from .models.overlap import OverlapNet

    kwargs = {**default_model_kwargs(), **model_kwargs}
    torch.manual_seed(seed)
    net = OverlapNet(**kwargs).eval()
    net.init_kwargs = kwargs
    return net


# ----------------------------------------------------------------------------- export

SCATTERS = ("nd", "elements")


def _index_add_symbolic(g, self, dim, index, source, alpha=None):
    """``zeros.index_add(0, rows, src)`` as ONNX ScatterND(reduction="add") with (nnz, 1) indices."""
    idx = g.op("Unsqueeze", index, g.op("Constant", value_t=torch.tensor([1], dtype=torch.int64)))
    return g.op("ScatterND", self, idx, source, reduction_s="add")


def _sparse_apply_index_add(rows, cols, vals, x, n: int):
    """Same value as :func:`mmpartial.models.diffusionnet.sparse_apply`, written with index_add."""
    src = vals[:, None] * x.index_select(0, cols)
    return torch.zeros(n, x.shape[1], dtype=x.dtype, device=x.device).index_add(0, rows, src)


class _ScatterND:
    """During export only: trace the gradient's scatter-add as one ScatterND(reduction="add") per
    product (a row of C channels per index) instead of torch's default ScatterElements over the
    expanded (nnz, C) index, which onnxruntime runs element by element (4-8x slower than torch eager
    on this machine, see bench/results/onnx.json)."""

    def __init__(self, opset: int):
        self.opset = opset

    def __enter__(self):
        from torch.onnx import register_custom_op_symbolic

        from .models import diffusionnet

        self._orig = diffusionnet.sparse_apply
        diffusionnet.sparse_apply = _sparse_apply_index_add
        register_custom_op_symbolic("aten::index_add", _index_add_symbolic, self.opset)
        return self

    def __exit__(self, *exc):
        from torch.onnx import unregister_custom_op_symbolic

        from .models import diffusionnet

        diffusionnet.sparse_apply = self._orig
        unregister_custom_op_symbolic("aten::index_add", self.opset)
        return False

class _WithFeatures(torch.nn.Module):
    """The exported graph: logits first (what :meth:`OnnxInitializer.logits` asks for), then the
    extractor features (for ZoomOut): intermediate values of the logits' computation, so exposing
    them adds no work."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, *args):
        fp, ff, lp, lf = self.net.features_and_logits(*args)
        return lp, lf, fp, ff


def example_pair(settings, which: int = 0) -> PreparedPair:
    """A small analytic pair (``which`` 0: sphere, 1: torus, cut by a plane) prepared at a reduced
    resolution, for tracing and parity checks."""
    from .models.dataset import DataSettings
    from .models.toy import toy_samples

    s = toy_samples(2)[which]
    small = DataSettings(n_full=min(settings.n_full, 400), n_partial=min(settings.n_partial, 250),
                         k=min(settings.k, 24), n_samples=min(settings.n_samples, 48))
    return prepare_pair(s.partial, s.full, small)


def export_onnx(checkpoint, out, opset: int = ONNX_OPSET, check: bool = True, net=None, settings=None,
                info: dict | None = None, scatter: str = "nd") -> dict:
    """Export a checkpoint (or ``net`` + ``settings``) to ONNX at ``out``; returns a description.

    ``scatter``: "nd" (default) writes each sparse product's scatter-add as ScatterND(reduction
    "add") over rows, "elements" as torch's default ScatterElements (slower in onnxruntime).

    The file is written to ``out.part`` and renamed when complete. With ``check``, onnxruntime runs
    it on the tracing pair and on a second pair of another size against torch (max |logit diff|
    recorded; an error above 1e-3).
    """
    import onnx

    if scatter not in SCATTERS:
        raise ExportError(f"scatter must be one of {SCATTERS}, got {scatter!r}")
    if opset < MIN_OPSET:
        raise ExportError(f"opset {opset} is unsupported: the gradient operator's scatter-add needs "
                          f"ScatterElements with reduction='add' (opset >= {MIN_OPSET})")
    if checkpoint is not None:
        net, settings, info = load_checkpoint(checkpoint)
    elif net is None or settings is None:
        raise ExportError("export_onnx needs a checkpoint or both net and settings")
    info = dict(info or {})
    names = input_names()
    pair = example_pair(settings)
    args = tuple(pair.tensors[n] for n in names)
    dyn = {n: {i: f"{n}_d{i}" for i in range(a.dim())} for n, a in zip(names, args)}
    dyn.update({o: {0: f"{o}_n"} for o in OUTPUT_NAMES})
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    t0 = time.perf_counter()
    import contextlib

    try:
        with _ScatterND(int(opset)) if scatter == "nd" else contextlib.nullcontext():
            torch.onnx.export(_WithFeatures(net.eval()), args, str(tmp), input_names=names,
                              output_names=list(OUTPUT_NAMES),
                              dynamic_axes=dyn, opset_version=int(opset), dynamo=False)
    except Exception as exc:
        tmp.unlink(missing_ok=True)
        raise ExportError(f"export of {checkpoint or 'the model'} failed at opset {opset}: {exc}") from exc
    model = onnx.load(str(tmp))
    sparse = [n.op_type for n in model.graph.node if "Sparse" in n.op_type]
    if sparse:
        tmp.unlink(missing_ok=True)
        raise ExportError(f"the exported graph has sparse operators {sorted(set(sparse))}; unsupported")
    meta = {"data": dataclasses.asdict(settings), "opset": int(opset), "scatter": scatter, "inputs": names,
            "outputs": list(OUTPUT_NAMES), "torch": torch.__version__, "onnx_version": onnx.__version__,
            **{k: v for k, v in info.items()
               if k in ("checkpoint", "checkpoint_sha256", "model", "fold", "commit", "training_set", "recipe")}}
    if "model" not in meta:
        meta["model"] = getattr(net, "init_kwargs", None)
    entry = model.metadata_props.add()
    entry.key, entry.value = "mmpartial", json.dumps(meta)
    onnx.checker.check_model(model)
    onnx.save(model, str(tmp))
    os.replace(tmp, out)
    result = {"onnx": str(out), "sha256": sha256(out), "bytes": out.stat().st_size, "opset": int(opset),
              "export_s": time.perf_counter() - t0, **meta}
    if check:
        result["parity"] = parity(net, out, [pair, example_pair(settings, which=1)])
        if result["parity"]["max_abs_logit_diff"] > 1e-3:
            raise ExportError(f"{out}: onnxruntime disagrees with torch (max |logit diff| "
                              f"{result['parity']['max_abs_logit_diff']:.3g})")
    return result


def parity(net, onnx_path, pairs) -> dict:
    """Max |logit| and |probability| differences torch vs onnxruntime (CPU) over prepared pairs."""
    ti = TorchInitializer(net=net)
    oi = OnnxInitializer(onnx_path, providers=["CPUExecutionProvider"])
    dl, dp = 0.0, 0.0
    for pair in pairs:
        for a, b in zip(ti.logits(pair.tensors), oi.logits(pair.tensors)):
            dl = max(dl, float(np.abs(a - b).max()))
            dp = max(dp, float(np.abs(sigmoid(a) - sigmoid(b)).max()))
    return {"max_abs_logit_diff": dl, "max_abs_prob_diff": dp, "n_pairs": len(pairs),
            "vertex_counts": [[int(p.tensors["mass_p"].shape[0]), int(p.tensors["mass_f"].shape[0])] for p in pairs]}
