"""Per-pair inference time of the overlap network: torch eager vs onnxruntime (CPU), in one run.

    python bench/onnx.py [--checkpoint checkpoints/fold0.ckpt] [--pairs 4] [--repeats 5] [--threads 1]

On SHREC'16 CUTS pairs (``../shared/data/shrec16``; full shapes have 10 000 vertices): each pair is
prepared once (decimation to the model's working resolution + cached-free operator computation,
reported apart as ``precompute_s``), then the network alone is timed ``repeats`` times with each
backend (median), after one warm-up call. Two resolutions: the model's working resolution (what
``localize`` and ``eval.py`` run) and ``native`` (no decimation: the original SHREC'16 meshes).
Without a shipped checkpoint the default config's untrained model is timed (same architecture, same
cost). For comparison, both backends are also timed with the heat-kernel factor of
``SpectralDiffusion`` computed as before session 8 (``spec * exp(-lambda t)``, no floor), which
makes float32 subnormal numbers when the learned times are long (``*_plain_exp_s``; logits
compared in ``max_abs_logit_diff_plain_exp``). Writes ``bench/results/onnx.json``.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
# this file is named onnx.py: keep its folder off sys.path so that `import onnx` finds the package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(REPO))


@contextlib.contextmanager
def plain_exp():
    """SpectralDiffusion as before session 8: no floor on ``exp(-lambda t)`` (subnormals possible)."""
    from mmpartial.models import diffusionnet

    def coefficients(self, x, mass, evals, evecs):
        t = torch.clamp(self.time, min=1e-8)
        spec = evecs.transpose(0, 1) @ (mass[:, None] * x)
        return spec * torch.exp(-evals[:, None] * t[None, :])

    saved = diffusionnet.SpectralDiffusion.coefficients
    diffusionnet.SpectralDiffusion.coefficients = coefficients
    try:
        yield
    finally:
        diffusionnet.SpectralDiffusion.coefficients = saved


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main(argv=None) -> int:
    from mmpartial.data.shrec16 import list_cuts, load_shrec16
    from mmpartial.export import export_onnx, untrained_net, write_checkpoint
    from mmpartial.inference import OnnxInitializer, TorchInitializer, load_checkpoint, prepare_pair
    from mmpartial.models.dataset import DataSettings

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", default=None, help="default: checkpoints/fold0.ckpt, else an untrained model")
    p.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--pairs", type=int, default=4)
    p.add_argument("--native-pairs", type=int, default=1)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "onnx.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    load_before = os.getloadavg()  # other jobs on the machine compress the ratio (session 16)

    ckpt = Path(args.checkpoint) if args.checkpoint else REPO / "checkpoints" / "fold0.ckpt"
    tmp = Path(tempfile.mkdtemp(prefix="bench-onnx-"))
    if ckpt.is_file():
        net, settings, _ = load_checkpoint(ckpt)
        model_note = str(ckpt.relative_to(REPO)) if ckpt.is_relative_to(REPO) else str(ckpt)
    else:
        from mmpartial.models.training import load_settings

        d = load_settings(REPO / "configs" / "train" / "default.yaml").data
        settings = DataSettings(n_full=d.n_full, n_partial=d.n_partial, k=d.k, n_samples=d.n_samples)
        net = untrained_net(seed=0)
        ckpt = write_checkpoint(tmp / "untrained.ckpt", net, settings)
        model_note = "untrained model of configs/train/default.yaml (no shipped checkpoint)"
    export = export_onnx(ckpt, tmp / "model.onnx", check=True)  # the shipped form: ScatterND
    export_onnx(ckpt, tmp / "model_elements.onnx", check=True, scatter="elements")
    with plain_exp():
        export_onnx(ckpt, tmp / "model_plain_exp.onnx", check=True)
    ti = TorchInitializer(ckpt)
    oi = OnnxInitializer(tmp / "model.onnx", providers=["CPUExecutionProvider"], threads=args.threads)
    oe = OnnxInitializer(tmp / "model_elements.onnx", providers=["CPUExecutionProvider"], threads=args.threads)
    op = OnnxInitializer(tmp / "model_plain_exp.onnx", providers=["CPUExecutionProvider"], threads=args.threads)

    names = list_cuts(args.root)
    step = max(1, len(names) // args.pairs)
    picked = names[::step][: args.pairs]
    samples = load_shrec16(args.root, picked)
    rows = []
    resolutions = [("working", settings, samples),
                   ("native", DataSettings(n_full=10**9, n_partial=10**9, k=settings.k, n_samples=settings.n_samples),
                    samples[: args.native_pairs])]
    for label, st, group in resolutions:
        for s in group:
            partial, full = s.partial, s.full  # as localize and eval.py give them to the network
            t0 = time.perf_counter()
            pair = prepare_pair(partial, full, st, cache=None)
            pre = time.perf_counter() - t0
            t_torch = median_time(lambda: ti.logits(pair.tensors), args.repeats)
            t_ort = median_time(lambda: oi.logits(pair.tensors), args.repeats)
            t_el = median_time(lambda: oe.logits(pair.tensors), args.repeats)
            t_op = median_time(lambda: op.logits(pair.tensors), args.repeats)
            with plain_exp():
                t_tp = median_time(lambda: ti.logits(pair.tensors), args.repeats)
                c = ti.logits(pair.tensors)
            a, b = ti.logits(pair.tensors), oi.logits(pair.tensors)
            diff = max(float(np.abs(x - y).max()) for x, y in zip(a, b))
            sig = lambda z: 1.0 / (1.0 + np.exp(-z))  # noqa: E731
            pdiff = max(float(np.abs(sig(x) - sig(y)).max()) for x, y in zip(a, b))
            rows.append({"resolution": label, "name": s.name, "n_partial": int(pair.tensors["mass_p"].shape[0]),
                         "n_full": int(pair.tensors["mass_f"].shape[0]), "precompute_s": pre,
                         "torch_eager_s": t_torch, "onnxruntime_s": t_ort, "ratio_torch_over_ort": t_torch / t_ort,
                         "onnxruntime_scatter_elements_s": t_el, "ratio_torch_over_ort_scatter_elements": t_torch / t_el,
                         "torch_eager_plain_exp_s": t_tp, "onnxruntime_plain_exp_s": t_op,
                         "ratio_torch_plain_exp_over_ort": t_tp / t_ort,
                         "max_abs_logit_diff": diff, "max_abs_prob_diff": pdiff,
                         "max_abs_logit_diff_plain_exp": max(float(np.abs(x - y).max()) for x, y in zip(a, c))})
            print(json.dumps(rows[-1]), flush=True)
    summary = {}
    for label, _, _ in resolutions:
        r = [x for x in rows if x["resolution"] == label]
        if r:
            summary[label] = {k: float(np.median([x[k] for x in r])) for k in
                              ("precompute_s", "torch_eager_s", "onnxruntime_s", "ratio_torch_over_ort",
                               "onnxruntime_scatter_elements_s", "ratio_torch_over_ort_scatter_elements",
                               "torch_eager_plain_exp_s", "onnxruntime_plain_exp_s", "ratio_torch_plain_exp_over_ort")}
            summary[label]["n_pairs"] = len(r)
    result = {
        "command": "python bench/onnx.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "model": model_note, "settings": settings.__dict__, "opset": export["opset"],
        "onnx_bytes": export["bytes"], "threads": args.threads, "repeats": args.repeats,
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
                    "torch": torch.__version__, "onnxruntime": __import__("onnxruntime").__version__,
                    "loadavg_before": load_before, "loadavg": os.getloadavg()},
        "median": summary, "pairs": rows,
        "note": "onnxruntime_s: the shipped export (scatter-add as ScatterND over rows); "
                "onnxruntime_scatter_elements_s: torch's default ScatterElements export, for comparison. "
                "*_plain_exp_s: SpectralDiffusion without the subnormal floor (before session 8), both backends. "
                "Times are for the network alone (median of repeats after a warm-up); precompute_s is decimation + "
                "operators (eigenbasis, gradients, samples) without the cache, measured once per pair",
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
