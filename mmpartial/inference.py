"""The overlap network at inference: checkpoints, the shipped model, and one initializer interface.

:class:`Initializer` ``.predict(partial, full) -> InitResult`` gives the probability that each
*original* full-shape vertex is covered by the partial shape; ``.features(pair)`` gives the
extractor features and logits at working resolution (for ZoomOut, :mod:`mmpartial.fmaps`). Two
implementations: :class:`TorchInitializer` (a checkpoint, eager torch) and :class:`OnnxInitializer`
(an ONNX file written by :func:`mmpartial.export.export_onnx`, onnxruntime). A pair is prepared
exactly as for training, by the same call (:func:`mmpartial.models.dataset.working_pair`): both
meshes decimated to the network's working resolution, operators from the operator cache, both
shapes scaled by ``1 / sqrt(area of the coarse full shape)``; coarse probabilities go back to the
original vertices with the decimation's barycentric maps.

The default model (:func:`shipped_model`): ``$MMPARTIAL_MODEL``, else the package's own
``mmpartial/models/shipped/default.onnx`` (package data; see ``SHIPPED.md`` there).
"""
from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .mesh import Mesh
from .models.dataset import DataSettings, working_pair
from .models.overlap import SHAPE_INPUTS, OverlapNet

LOGIT_OUTPUTS = ("logit_p", "logit_f")
FEATURE_OUTPUTS = ("feat_p", "feat_f")
SHIPPED_DIR = Path(__file__).resolve().parent / "models" / "shipped"


class ModelError(ValueError):
    """A model file that cannot be loaded or used (names the file and the fault)."""


def input_names() -> list[str]:
    """Network inputs in call order: :data:`SHAPE_INPUTS` of the partial (``_p``), then of the full (``_f``)."""
    return [f"{n}_p" for n in SHAPE_INPUTS] + [f"{n}_f" for n in SHAPE_INPUTS]


def sha256(path) -> str:
    """Hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def sigmoid(x) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64)))


# ----------------------------------------------------------------------------- checkpoints

def settings_from(data: dict | None, path=None) -> DataSettings:
    """The working resolution recorded in a checkpoint's ``mmpartial.data`` entry."""
    if not data:
        raise ModelError(f"{path}: the checkpoint records no working resolution ('mmpartial.data'); "
                         "re-export it with train.py")
    return DataSettings(n_full=int(data["n_full"]), n_partial=int(data["n_partial"]), k=int(data["k"]),
                        n_samples=int(data["n_samples"]), prescale=bool(data.get("prescale", False)),
                        resample=bool(data.get("resample", DataSettings.resample)))


def load_checkpoint(path):
    """(OverlapNet in eval mode, DataSettings, info dict) from a Lightning or exported checkpoint."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such checkpoint file")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise ModelError(f"{path}: not a readable torch checkpoint ({exc})") from exc
    if not isinstance(ck, dict) or "state_dict" not in ck or "hyper_parameters" not in ck:
        raise ModelError(f"{path}: not an overlap-network checkpoint (needs 'state_dict' and 'hyper_parameters')")
    model_kwargs = dict(ck["hyper_parameters"].get("model") or {})
    try:
        net = OverlapNet(**model_kwargs)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{path}: unsupported model configuration {model_kwargs}: {exc}") from exc
    state = {k[4:]: v for k, v in ck["state_dict"].items() if k.startswith("net.")}
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        raise ModelError(f"{path}: weights do not fit the model configuration: {exc}") from exc
    extra = ck.get("mmpartial") or {}
    info = {"checkpoint": str(path), "checkpoint_sha256": sha256(path), "model": model_kwargs,
            "fold": extra.get("fold"), "commit": extra.get("commit"), "training_set": extra.get("training_set"),
            "recipe": extra.get("recipe")}
    return net.eval(), settings_from(extra.get("data"), path), info


def shipped_model(kind: str = "onnx", name: str | None = None) -> Path | None:
    """The model to use by default: ``$MMPARTIAL_MODEL``, else the package's own
    ``mmpartial/models/shipped/<name>.<onnx|ckpt>`` (name ``default``); None if neither exists."""
    env = os.environ.get("MMPARTIAL_MODEL")
    if env:
        return Path(env)
    p = SHIPPED_DIR / f"{name or 'default'}{dict(onnx='.onnx', torch='.ckpt')[kind]}"
    return p if p.is_file() else None


# ----------------------------------------------------------------------------- pairs

@dataclass
class PreparedPair:
    """Network inputs of one pair and the maps back to the original vertices.

    tensors: {name: tensor} for :func:`input_names`; fine_idx_f / fine_w_f (n_full, 3) coarse
    vertices and weights of each original full vertex (same for the partial: ``_p``); seconds:
    wall time of decimation + operators; coarse_f / coarse_p: the decimated meshes the tensors were
    made from (original units).
    """

    tensors: dict
    fine_idx_f: np.ndarray
    fine_w_f: np.ndarray
    fine_idx_p: np.ndarray
    fine_w_p: np.ndarray
    seconds: float
    coarse_f: Mesh | None = None
    coarse_p: Mesh | None = None


def prepare_pair(partial: Mesh, full: Mesh, settings: DataSettings, cache=None) -> PreparedPair:
    """Decimate, compute (cached) operators and normalise a pair, as training does."""
    t0 = time.perf_counter()
    w = working_pair(partial, full, settings, cache)
    mf, mp = w.dec_f.to_coarse, w.dec_p.to_coarse
    return PreparedPair(w.tensors, mf.target_F[mf.faces], mf.weights, mp.target_F[mp.faces], mp.weights,
                        time.perf_counter() - t0, w.coarse_full(), w.coarse_partial())


@dataclass
class InitResult:
    """prob_full (n_full,) / prob_partial (n_partial,) probabilities on the original vertices;
    mask = prob_full >= threshold; operator_seconds (decimation + operators), network_seconds."""

    prob_full: np.ndarray
    prob_partial: np.ndarray
    mask: np.ndarray
    operator_seconds: float
    network_seconds: float


class Initializer:
    """Common interface; subclasses implement :meth:`logits` and :meth:`features`."""

    settings: DataSettings | None = None
    cache = None
    threshold = 0.5

    def logits(self, tensors: dict):
        """(logit_p (n_p_coarse,), logit_f (n_f_coarse,)) numpy float64 for prepared tensors."""
        raise NotImplementedError

    def features(self, tensors: dict):
        """(feat_p (n_p_coarse, W), feat_f (n_f_coarse, W), logit_p, logit_f), numpy float64."""
        raise NotImplementedError

    def prepare(self, partial: Mesh, full: Mesh) -> PreparedPair:
        if self.settings is None:
            raise ModelError("this initializer has no working-resolution settings; give settings=")
        return prepare_pair(partial, full, self.settings, self.cache)

    def _result(self, pair: PreparedPair, lp, lf, network_seconds: float) -> InitResult:
        pf = (sigmoid(lf)[pair.fine_idx_f] * pair.fine_w_f).sum(axis=1)
        pp = (sigmoid(lp)[pair.fine_idx_p] * pair.fine_w_p).sum(axis=1)
        return InitResult(pf, pp, pf >= self.threshold, pair.seconds, network_seconds)

    def predict_prepared(self, pair: PreparedPair) -> InitResult:
        t0 = time.perf_counter()
        lp, lf = self.logits(pair.tensors)
        return self._result(pair, lp, lf, time.perf_counter() - t0)

    def predict_with_features(self, pair: PreparedPair, feats=None):
        """(InitResult, features) from one network pass: :meth:`predict_prepared` and :meth:`features`
        together, for ZoomOut after the initial mask. ``feats``: this pair's :meth:`features` output when
        already computed (its network time is then 0)."""
        t0 = time.perf_counter()
        feats = self.features(pair.tensors) if feats is None else feats
        return self._result(pair, feats[2], feats[3], time.perf_counter() - t0), feats

    def predict(self, partial: Mesh, full: Mesh) -> InitResult:
        """Probabilities on the original vertices of ``full`` (and ``partial``)."""
        return self.predict_prepared(self.prepare(partial, full))


class TorchInitializer(Initializer):
    """The overlap network in torch (eager), from a checkpoint path or an (OverlapNet, DataSettings)."""

    def __init__(self, checkpoint=None, net=None, settings=None, cache=None, threshold: float = 0.5,
                 device: str = "cpu"):
        if checkpoint is not None:
            net, settings, self.info = load_checkpoint(checkpoint)
        elif net is None:
            raise ModelError("TorchInitializer needs a checkpoint or a net (and settings to predict)")
        else:
            self.info = {"checkpoint": None}
        self.net, self.settings, self.cache = net.eval().to(device), settings, cache
        self.threshold, self.device = float(threshold), device
        self.names = input_names()

    def _args(self, tensors):
        return [tensors[n].to(self.device) for n in self.names]

    @torch.no_grad()
    def logits(self, tensors: dict):
        lp, lf = self.net(*self._args(tensors))
        return lp.cpu().double().numpy(), lf.cpu().double().numpy()

    @torch.no_grad()
    def features(self, tensors: dict):
        return tuple(t.cpu().double().numpy() for t in self.net.features_and_logits(*self._args(tensors)))


def default_providers() -> list[str]:
    """CUDA first where onnxruntime offers it, then CPU."""
    import onnxruntime as ort

    have = ort.get_available_providers()
    return [p for p in ("CUDAExecutionProvider", "CPUExecutionProvider") if p in have]


def read_metadata(path) -> dict:
    """The ``mmpartial`` metadata entry of an exported ONNX file."""
    import onnx

    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception as exc:
        raise ModelError(f"{path}: not a readable ONNX file ({exc})") from exc
    meta = {p.key: p.value for p in model.metadata_props}
    if "mmpartial" not in meta:
        raise ModelError(f"{path}: no 'mmpartial' metadata: not exported by mmpartial export-onnx")
    return json.loads(meta["mmpartial"])


class OnnxInitializer(Initializer):
    """The exported overlap network in onnxruntime; same interface as :class:`TorchInitializer`.

    Args:
        path: ONNX file written by :func:`mmpartial.export.export_onnx` (working resolution read
            from its metadata). Files exported with features (the default since the one-pipeline
            step) also serve :meth:`features`; older ones only :meth:`logits`.
        providers: onnxruntime providers (default :func:`default_providers`).
        threads: intra-op threads (None: onnxruntime's default); always 1 for the default ScatterND
            export, whose multi-threaded CPU kernel is not safe with repeated indices.
    """

    def __init__(self, path, cache=None, threshold: float = 0.5, providers=None, threads: int | None = None):
        import onnxruntime as ort

        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: no such ONNX file")
        self.path = path
        self.info = read_metadata(path)
        self.info["onnx"] = str(path)
        self.settings = DataSettings(**self.info["data"])
        opts = ort.SessionOptions()
        if self.info.get("scatter") == "nd":
            # onnxruntime's multi-threaded CPU ScatterND(reduction="add") races on repeated indices
            # (measured: up to 0.03 probability error, different on every run, with 2 threads);
            # one intra-op thread is exact and still faster than torch eager (bench/results/onnx.json)
            if threads and int(threads) > 1:
                warnings.warn(f"{path}: ScatterND export runs with 1 onnxruntime thread (not {threads})")
            threads = 1
        if threads:
            opts.intra_op_num_threads = int(threads)
            opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=providers or default_providers())
        except Exception as exc:
            raise ModelError(f"{path}: onnxruntime cannot load it ({exc})") from exc
        self.used = [i.name for i in self.session.get_inputs()]
        self.outputs = [o.name for o in self.session.get_outputs()]
        self.cache, self.threshold = cache, float(threshold)

    @property
    def has_features(self) -> bool:
        return all(n in self.outputs for n in FEATURE_OUTPUTS)

    def _run(self, tensors, names):
        feed = {n: tensors[n].numpy() for n in self.used}
        return [o.astype(np.float64) for o in self.session.run(list(names), feed)]

    def logits(self, tensors: dict):
        return tuple(self._run(tensors, LOGIT_OUTPUTS))

    def features(self, tensors: dict):
        if not self.has_features:
            raise ModelError(f"{self.path}: exported without feature outputs (needed by ZoomOut); re-export it "
                             "with 'mmpartial export-onnx' or pass the checkpoint")
        lp, lf, fp, ff = self._run(tensors, LOGIT_OUTPUTS + FEATURE_OUTPUTS)
        return fp, ff, lp, lf


def make_initializer(model, cache=None, threshold: float = 0.5, threads: int | None = None) -> Initializer:
    """:class:`OnnxInitializer` for ``*.onnx``, else :class:`TorchInitializer` for a checkpoint."""
    model = Path(model)
    if model.suffix.lower() == ".onnx":
        return OnnxInitializer(model, cache=cache, threshold=threshold, threads=threads)
    return TorchInitializer(model, cache=cache, threshold=threshold)
