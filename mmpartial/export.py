"""The overlap network as an initializer: torch (from a checkpoint) or ONNX (onnxruntime).

Both initializers have one interface, :meth:`Initializer.predict` ``(partial, full) -> InitResult``
with the probability of every *original* full-shape vertex being covered by the partial shape.
Inside, a pair is prepared exactly as for training (:mod:`mmpartial.models.dataset`): both meshes are
decimated to the network's working resolution, the network operators come from the operator cache,
both shapes are scaled by ``1 / sqrt(area of the coarse full shape)``, and the coarse probabilities
are interpolated back to the original vertices with the decimation's barycentric maps.

ONNX export (:func:`export_onnx`, ``mmpartial export-onnx``): the :class:`OverlapNet` forward with
every operator as a plain tensor input (the :data:`~mmpartial.models.overlap.SHAPE_INPUTS` of the
partial, suffix ``_p``, then of the full shape, suffix ``_f``: xyz, mass, eigenvalues, eigenvectors,
the gradient operator as COO rows/cols/values, farthest-point sample indices and the 3-nearest-sample
interpolation), every axis dynamic (vertex counts, eigenbasis size, sample count, gradient nnz), the
sparse products as gather + ScatterND(reduction="add") (one index per row of channels; see
:class:`_ScatterND`), opset :data:`ONNX_OPSET` (16 is the least that has scatter reductions). The working resolution and the checkpoint's
provenance travel in the ONNX file's metadata (key ``mmpartial``), so an ONNX file alone is enough
to run :class:`OnnxInitializer`. Inputs the graph does not use (xyz with HKS-only features) are
dropped by the exporter; the initializer feeds only the inputs the graph declares.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .mesh import Mesh

ONNX_OPSET = 17
MIN_OPSET = 16  # ScatterElements with reduction="add"
OUTPUT_NAMES = ("logit_p", "logit_f")
REPO = Path(__file__).resolve().parents[1]


class ExportError(ValueError):
    """A checkpoint or configuration that cannot be exported or loaded (says what and why)."""


def input_names() -> list[str]:
    from .models.overlap import SHAPE_INPUTS

    return [f"{n}_p" for n in SHAPE_INPUTS] + [f"{n}_f" for n in SHAPE_INPUTS]


def sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# ----------------------------------------------------------------------------- checkpoints

def _settings_from(data: dict | None):
    from .models.dataset import DataSettings

    if not data:
        from .models.training import load_config

        data = load_config(REPO / "configs" / "train" / "default.yaml")["data"]
    return DataSettings(n_full=int(data["n_full"]), n_partial=int(data["n_partial"]), k=int(data["k"]),
                        n_samples=int(data["n_samples"]), prescale=bool(data.get("prescale", False)))


def load_checkpoint(path):
    """(OverlapNet in eval mode, DataSettings, info dict) from a Lightning or exported checkpoint.

    The working resolution comes from the checkpoint's ``mmpartial.data`` entry (written by
    ``train.py``), else from ``configs/train/default.yaml``.
    """
    from .models.overlap import OverlapNet

    path = Path(path)
    if not path.is_file():
        raise ExportError(f"{path}: no such checkpoint file")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise ExportError(f"{path}: not a readable torch checkpoint ({exc})") from exc
    if not isinstance(ck, dict) or "state_dict" not in ck or "hyper_parameters" not in ck:
        raise ExportError(f"{path}: not an overlap-network checkpoint (needs 'state_dict' and 'hyper_parameters')")
    model_kwargs = dict(ck["hyper_parameters"].get("model") or {})
    try:
        net = OverlapNet(**model_kwargs)
    except (TypeError, ValueError) as exc:
        raise ExportError(f"{path}: unsupported model configuration {model_kwargs}: {exc}") from exc
    state = {k[4:]: v for k, v in ck["state_dict"].items() if k.startswith("net.")}
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        raise ExportError(f"{path}: weights do not fit the model configuration: {exc}") from exc
    extra = ck.get("mmpartial") or {}
    info = {"checkpoint": str(path), "checkpoint_sha256": sha256(path), "model": model_kwargs,
            "fold": extra.get("fold"), "commit": extra.get("commit"), "training_set": extra.get("training_set"),
            "recipe": extra.get("recipe")}
    return net.eval(), _settings_from(extra.get("data")), info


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


def untrained_net(seed: int = 0, **model_kwargs):
    """A freshly initialised OverlapNet (default config's model section, ``model_kwargs`` win)."""
    from .models.overlap import OverlapNet
    from .models.training import load_config

    kwargs = dict(load_config(REPO / "configs" / "train" / "default.yaml")["model"])
    kwargs.update(model_kwargs)
    torch.manual_seed(seed)
    net = OverlapNet(**kwargs).eval()
    net.init_kwargs = kwargs
    return net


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


def prepare_pair(partial: Mesh, full: Mesh, settings, cache=None) -> PreparedPair:
    """Decimate, compute (cached) operators and normalise a pair as :class:`PairDataset` does."""
    from .models.dataset import cached_decimation, scaled, shape_tensors, working_scale
    from .models.geometry import mesh_operators

    t0 = time.perf_counter()
    c = working_scale(full, settings)
    dec_f = cached_decimation(scaled(full, c), settings.n_full, cache)
    dec_p = cached_decimation(scaled(partial, c), settings.n_partial, cache)
    ops_f = mesh_operators(dec_f.coarse, settings.k, settings.n_samples, cache)
    ops_p = mesh_operators(dec_p.coarse, settings.k, settings.n_samples, cache)
    scale = 1.0 / np.sqrt(ops_f["mass"].sum())
    tensors = {**shape_tensors(dec_p.coarse, ops_p, scale, "_p"), **shape_tensors(dec_f.coarse, ops_f, scale, "_f")}
    mf, mp = dec_f.to_coarse, dec_p.to_coarse
    return PreparedPair(tensors, mf.target_F[mf.faces], mf.weights, mp.target_F[mp.faces], mp.weights,
                        time.perf_counter() - t0, scaled(dec_f.coarse, 1.0 / c), scaled(dec_p.coarse, 1.0 / c))


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64)))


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
    """Common interface; subclasses implement :meth:`logits`."""

    settings = None
    cache = None
    threshold = 0.5

    def logits(self, tensors: dict):
        """(logit_p (n_p_coarse,), logit_f (n_f_coarse,)) numpy float64 for prepared tensors."""
        raise NotImplementedError

    def predict_prepared(self, pair: PreparedPair) -> InitResult:
        t0 = time.perf_counter()
        lp, lf = self.logits(pair.tensors)
        dt = time.perf_counter() - t0
        pf = (_sigmoid(lf)[pair.fine_idx_f] * pair.fine_w_f).sum(axis=1)
        pp = (_sigmoid(lp)[pair.fine_idx_p] * pair.fine_w_p).sum(axis=1)
        return InitResult(pf, pp, pf >= self.threshold, pair.seconds, dt)

    def predict(self, partial: Mesh, full: Mesh) -> InitResult:
        """Probabilities on the original vertices of ``full`` (and ``partial``)."""
        if self.settings is None:
            raise ExportError("this initializer has no working-resolution settings; give settings=")
        return self.predict_prepared(prepare_pair(partial, full, self.settings, self.cache))


class TorchInitializer(Initializer):
    """The overlap network in torch (eager), from a checkpoint path or an (OverlapNet, DataSettings)."""

    def __init__(self, checkpoint=None, net=None, settings=None, cache=None, threshold: float = 0.5,
                 device: str = "cpu"):
        if checkpoint is not None:
            net, settings, self.info = load_checkpoint(checkpoint)
        elif net is None:
            raise ExportError("TorchInitializer needs a checkpoint or a net (and settings to predict)")
        else:
            self.info = {"checkpoint": None}
        self.net, self.settings, self.cache = net.eval().to(device), settings, cache
        self.threshold, self.device = float(threshold), device
        self.names = input_names()

    @torch.no_grad()
    def logits(self, tensors: dict):
        lp, lf = self.net(*[tensors[n].to(self.device) for n in self.names])
        return lp.cpu().double().numpy(), lf.cpu().double().numpy()


def default_providers() -> list[str]:
    """CUDA first where onnxruntime offers it, then CPU."""
    import onnxruntime as ort

    have = ort.get_available_providers()
    return [p for p in ("CUDAExecutionProvider", "CPUExecutionProvider") if p in have]


def read_metadata(path) -> dict:
    import onnx

    model = onnx.load(str(path), load_external_data=False)
    meta = {p.key: p.value for p in model.metadata_props}
    if "mmpartial" not in meta:
        raise ExportError(f"{path}: no 'mmpartial' metadata: not exported by mmpartial export-onnx")
    return json.loads(meta["mmpartial"])


class OnnxInitializer(Initializer):
    """The exported overlap network in onnxruntime; same interface as :class:`TorchInitializer`.

    Args:
        path: ONNX file written by :func:`export_onnx` (working resolution read from its metadata).
        providers: onnxruntime providers (default :func:`default_providers`).
        threads: intra-op threads (None: onnxruntime's default); always 1 for the default ScatterND
            export, whose multi-threaded CPU kernel is not safe with repeated indices.
    """

    def __init__(self, path, cache=None, threshold: float = 0.5, providers=None, threads: int | None = None):
        import onnxruntime as ort

        from .models.dataset import DataSettings

        path = Path(path)
        if not path.is_file():
            raise ExportError(f"{path}: no such ONNX file")
        self.info = read_metadata(path)
        self.info["onnx"] = str(path)
        self.settings = DataSettings(**self.info["data"])
        opts = ort.SessionOptions()
        if self.info.get("scatter") == "nd":
            # onnxruntime's multi-threaded CPU ScatterND(reduction="add") races on repeated indices
            # (measured: up to 0.03 probability error, different on every run, with 2 threads);
            # one intra-op thread is exact and still faster than torch eager (bench/results/onnx.json)
            if threads and int(threads) > 1:
                import warnings

                warnings.warn(f"{path}: ScatterND export runs with 1 onnxruntime thread (not {threads})")
            threads = 1
        if threads:
            opts.intra_op_num_threads = int(threads)
            opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=providers or default_providers())
        except Exception as exc:
            raise ExportError(f"{path}: onnxruntime cannot load it ({exc})") from exc
        self.used = [i.name for i in self.session.get_inputs()]
        self.cache, self.threshold = cache, float(threshold)

    def logits(self, tensors: dict):
        feed = {n: tensors[n].numpy() for n in self.used}
        out = dict(zip(OUTPUT_NAMES, self.session.run(list(OUTPUT_NAMES), feed)))
        return out["logit_p"].astype(np.float64), out["logit_f"].astype(np.float64)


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
            torch.onnx.export(net.eval(), args, str(tmp), input_names=names, output_names=list(OUTPUT_NAMES),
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
            dp = max(dp, float(np.abs(_sigmoid(a) - _sigmoid(b)).max()))
    return {"max_abs_logit_diff": dl, "max_abs_prob_diff": dp, "n_pairs": len(pairs),
            "vertex_counts": [[int(p.tensors["mass_p"].shape[0]), int(p.tensors["mass_f"].shape[0])] for p in pairs]}


# ----------------------------------------------------------------------------- shipped models

SHIPPED_DIR = Path(__file__).resolve().parent / "models" / "shipped"


def shipped_model(kind: str = "onnx", name: str | None = None) -> Path | None:
    """The model to use by default: ``$MMPARTIAL_MODEL``, else the package's own
    ``mmpartial/models/shipped/<name>.<onnx|ckpt>`` (name ``default``: see ``SHIPPED.md`` there for
    what it is and how it was trained); None if neither exists. Installed with the package (package
    data), so a non-editable ``pip install .`` has it too."""
    env = os.environ.get("MMPARTIAL_MODEL")
    if env:
        return Path(env)
    p = SHIPPED_DIR / f"{name or 'default'}{dict(onnx='.onnx', torch='.ckpt')[kind]}"
    return p if p.is_file() else None


def make_initializer(model, cache=None, threshold: float = 0.5, threads: int | None = None) -> Initializer:
    """:class:`OnnxInitializer` for ``*.onnx``, else :class:`TorchInitializer` for a checkpoint."""
    model = Path(model)
    if model.suffix.lower() == ".onnx":
        return OnnxInitializer(model, cache=cache, threshold=threshold, threads=threads)
    return TorchInitializer(model, cache=cache, threshold=threshold)


# ----------------------------------------------------------------------------- CLI

def _export_cmd(args) -> int:
    import sys

    try:
        res = export_onnx(args.checkpoint, args.out, opset=args.opset, check=not args.no_check)
    except ExportError as exc:
        print(f"mmpartial export-onnx: error: {exc}", file=sys.stderr)
        return 2
    brief = {k: res[k] for k in ("onnx", "sha256", "bytes", "opset", "export_s")}
    if "parity" in res:
        brief["parity"] = res["parity"]
    print(json.dumps(brief, indent=1))
    return 0


def register(sub) -> None:
    p = sub.add_parser("export-onnx", help="export an overlap-network checkpoint to ONNX")
    p.add_argument("--checkpoint", required=True, help="checkpoint (checkpoints/fold<k>.ckpt)")
    p.add_argument("--out", required=True, help="ONNX file to write")
    p.add_argument("--opset", type=int, default=ONNX_OPSET, help=f"ONNX opset (default {ONNX_OPSET}, >= {MIN_OPSET})")
    p.add_argument("--no-check", action="store_true", help="skip the torch vs onnxruntime parity check")
    p.set_defaults(func=_export_cmd)
