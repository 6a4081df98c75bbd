"""Could a rewrite of the graph make onnxruntime 2x torch eager? The spectral gradient, measured in one run.

    python bench/onnx_reassociation.py [--pairs 4] [--repeats 7]   # -> bench/results/onnx_reassociation.json

Issue 12 asks onnxruntime to be at least 2x torch eager; ``bench/onnx.py`` measures 1.38x. Most of the
network's time is dense products shared by both engines (the eigenbasis products of the spectral
diffusion, the linear layers), which both run through optimised GEMM kernels, so the ratio is bounded
unless one engine is handicapped. The one rewrite of the same function found to remove work: in a
DiffusionNet block the gradient is applied to the diffused features ``xd = Phi @ spec`` (n, C),
which lie in the eigenbasis, so ``G xd = (G Phi) @ spec`` exactly; ``[Phi; G_x Phi; G_y Phi]``
(3n, k) is made once per shape (two sparse products of k columns instead of two of C columns in
every block) and each block does one dense product. Float32 rounding differs (the logits move by up to
about 1e-2).

Timed in one run on SHREC'16 pairs at the working resolution, one thread, medians after a warm-up:
torch eager and onnxruntime with the shipped graph, and both with the rewrite (applied to
``DiffusionNet.forward`` for the run, then exported again). Ratios: as shipped, the rewrite in both,
and the rewrite in onnxruntime only (what a serving-only rewrite would claim against an unchanged
torch path). Nothing in the package changes.
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(REPO))


def spectral_gradient_forward(self, x, mass, evals, evecs, rows, cols, gx, gy):
    """``DiffusionNet.forward`` with ``G xd`` computed as ``(G Phi) @ spec`` (module docstring)."""
    from mmpartial.models import diffusionnet as dn

    n = x.shape[0]
    basis = torch.cat([evecs, dn.sparse_apply(rows, cols, gx, evecs, n), dn.sparse_apply(rows, cols, gy, evecs, n)])
    x = self.lin_in(x)
    for b in self.blocks:
        t = torch.clamp(b.diffusion.time, min=1e-8)
        spec = evecs.transpose(0, 1) @ (mass[:, None] * x)
        decay = torch.exp(-evals[:, None] * t[None, :])
        spec = torch.where(decay > dn.DECAY_FLOOR, spec * decay, torch.zeros_like(spec))
        y = (basis @ spec).reshape(3, -1, spec.shape[1])
        x = x + b.mlp(torch.cat([x, y[0], b.gradient(y[1], y[2])], 1))
    return self.lin_out(x)


def rewritten():
    """A context in which every DiffusionNet runs :func:`spectral_gradient_forward`."""
    from unittest import mock

    from mmpartial.models import diffusionnet as dn

    return mock.patch.object(dn.DiffusionNet, "forward", spectral_gradient_forward)


@functools.lru_cache(maxsize=1)
def _bench_onnx():
    """``bench/onnx.py`` as a module, loaded once from its file (the folder is off ``sys.path`` so
    that ``import onnx`` finds the package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_onnx", Path(__file__).with_name("onnx.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def median_time(fn, repeats: int) -> float:
    """``bench/onnx.py``'s timer: one warm-up, then the median of ``repeats`` calls."""
    return _bench_onnx().median_time(fn, repeats)


def main(argv=None) -> int:
    from mmpartial.data.shrec16 import list_cuts, load_shrec16
    from mmpartial.export import export_onnx
    from mmpartial.inference import OnnxInitializer, TorchInitializer, prepare_pair

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", default=str(REPO / "mmpartial" / "models" / "shipped" / "default.ckpt"))
    p.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--pairs", type=int, default=4)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "onnx_reassociation.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    tmp = Path(tempfile.mkdtemp(prefix="bench-reassoc-"))
    export_onnx(args.checkpoint, tmp / "shipped.onnx", check=True)
    with rewritten():
        export_onnx(args.checkpoint, tmp / "rewritten.onnx", check=True)
    ti = TorchInitializer(args.checkpoint)
    ort = {k: OnnxInitializer(tmp / f"{k}.onnx", providers=["CPUExecutionProvider"], threads=1)
           for k in ("shipped", "rewritten")}
    names = list_cuts(args.root)
    picked = names[:: max(1, len(names) // args.pairs)][: args.pairs]
    rows = []
    for s in load_shrec16(args.root, picked):
        pair = prepare_pair(s.partial, s.full, ti.settings, cache=None)
        row = {"name": s.name, "n_partial": int(pair.tensors["mass_p"].shape[0]),
               "n_full": int(pair.tensors["mass_f"].shape[0])}
        ref = ti.logits(pair.tensors)
        row["torch_s"] = median_time(lambda: ti.logits(pair.tensors), args.repeats)
        row["ort_s"] = median_time(lambda: ort["shipped"].logits(pair.tensors), args.repeats)
        with rewritten():
            row["torch_rewritten_s"] = median_time(lambda: ti.logits(pair.tensors), args.repeats)
            new = ti.logits(pair.tensors)
        row["ort_rewritten_s"] = median_time(lambda: ort["rewritten"].logits(pair.tensors), args.repeats)
        row["max_abs_logit_diff_rewritten"] = max(float(np.abs(a - b).max()) for a, b in zip(ref, new))
        row["ratio_shipped"] = row["torch_s"] / row["ort_s"]
        row["ratio_rewritten_both"] = row["torch_rewritten_s"] / row["ort_rewritten_s"]
        row["ratio_rewritten_ort_only"] = row["torch_s"] / row["ort_rewritten_s"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    keys = [k for k in rows[0] if k.endswith("_s") or k.startswith("ratio") or k.startswith("max_abs")]
    result = {"command": "python bench/onnx_reassociation.py " + " ".join(argv if argv is not None else sys.argv[1:]),
              "checkpoint": os.path.relpath(args.checkpoint, REPO), "threads": 1, "repeats": args.repeats,
              "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "torch": torch.__version__,
                          "onnxruntime": __import__("onnxruntime").__version__, "loadavg": os.getloadavg()},
              "median": {k: float(np.median([r[k] for r in rows])) for k in keys}, "pairs": rows}
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["median"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
