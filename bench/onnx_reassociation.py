"""The spectral gradient (session 16) against the per-block sparse gradient before it, in one run.

    python bench/onnx_reassociation.py [--pairs 4] [--repeats 7]   # -> bench/results/onnx_reassociation.json

In a DiffusionNet block the gradient is applied to the diffused features ``xd = Phi @ spec``, which lie
in the eigenbasis, so ``G xd = (G Phi) @ spec`` exactly (:mod:`mmpartial.models.diffusionnet`). Since
session 16 the model makes ``[Phi; G_x Phi; G_y Phi]`` once per shape and each block does one dense
product; before, each block made ``xd`` and applied the sparse gradient to its C columns (two gathers
and scatter-adds). Session 14 measured this rewrite on a loaded machine (load average 3-3.8, both
cores busy with other jobs) and found 1.42x; this script records the load average and times both
forms with both engines, one thread, on SHREC'16 pairs at the working resolution (medians after a
warm-up), and the float32 logits' largest error against the same network in float64 (torch, the
per-block form; the two forms agree to about 1e-11 there) for each form. The per-block form is
applied to ``DiffusionNet.forward`` for the run and exported again; nothing in the package changes.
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


def per_block_forward(self, x, mass, evals, evecs, rows, cols, gx, gy):
    """``DiffusionNet.forward`` before session 16: each block's sparse gradient of its ``xd``."""
    from mmpartial.models import diffusionnet as dn

    n = x.shape[0]
    x = self.lin_in(x)
    for b in self.blocks:
        xd = b.diffusion(x, mass, evals, evecs)
        g = b.gradient(dn.sparse_apply(rows, cols, gx, xd, n), dn.sparse_apply(rows, cols, gy, xd, n))
        x = x + b.mlp(torch.cat([x, xd, g], 1))
    return self.lin_out(x)


def per_block():
    """A context in which every DiffusionNet runs :func:`per_block_forward`."""
    from unittest import mock

    from mmpartial.models import diffusionnet as dn

    return mock.patch.object(dn.DiffusionNet, "forward", per_block_forward)


def float64_logits(ti, tensors) -> list:
    """The float64 logits of the torch initializer's network ``ti`` (per-block form) on ``tensors``."""
    import copy

    net = copy.deepcopy(ti.net).double()
    args = [a.double() if a.is_floating_point() else a for a in ti._args(tensors)]
    with torch.no_grad(), per_block():
        return [t.numpy() for t in net(*args)]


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
    load_before = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="bench-reassoc-"))
    export_onnx(args.checkpoint, tmp / "shipped.onnx", check=True)
    with per_block():
        export_onnx(args.checkpoint, tmp / "per_block.onnx", check=True)
    ti = TorchInitializer(args.checkpoint)
    ort = {k: OnnxInitializer(tmp / f"{k}.onnx", providers=["CPUExecutionProvider"], threads=1)
           for k in ("shipped", "per_block")}
    names = list_cuts(args.root)
    picked = names[:: max(1, len(names) // args.pairs)][: args.pairs]
    rows = []
    err = lambda a, b: max(float(np.abs(x - y).max()) for x, y in zip(a, b))  # noqa: E731
    for s in load_shrec16(args.root, picked):
        pair = prepare_pair(s.partial, s.full, ti.settings, cache=None)
        row = {"name": s.name, "n_partial": int(pair.tensors["mass_p"].shape[0]),
               "n_full": int(pair.tensors["mass_f"].shape[0])}
        ref, new = float64_logits(ti, pair.tensors), ti.logits(pair.tensors)
        row["torch_s"] = median_time(lambda: ti.logits(pair.tensors), args.repeats)
        row["ort_s"] = median_time(lambda: ort["shipped"].logits(pair.tensors), args.repeats)
        with per_block():
            row["torch_per_block_s"] = median_time(lambda: ti.logits(pair.tensors), args.repeats)
            old = ti.logits(pair.tensors)
        row["ort_per_block_s"] = median_time(lambda: ort["per_block"].logits(pair.tensors), args.repeats)
        row["max_abs_logit_diff_forms"] = err(old, new)
        row["max_abs_logit_error_f32_shipped"] = err(new, ref)
        row["max_abs_logit_error_f32_per_block"] = err(old, ref)
        row["max_abs_logit_diff_ort_shipped"] = err(ort["shipped"].logits(pair.tensors), new)
        row["ratio_shipped"] = row["torch_s"] / row["ort_s"]
        row["ratio_per_block"] = row["torch_per_block_s"] / row["ort_per_block_s"]
        row["ratio_shipped_ort_over_per_block_torch"] = row["torch_per_block_s"] / row["ort_s"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    keys = [k for k in rows[0] if k.endswith("_s") or k.startswith("ratio") or k.startswith("max_abs")]
    result = {"command": "python bench/onnx_reassociation.py " + " ".join(argv if argv is not None else sys.argv[1:]),
              "checkpoint": os.path.relpath(args.checkpoint, REPO), "threads": 1, "repeats": args.repeats,
              "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "torch": torch.__version__,
                          "onnxruntime": __import__("onnxruntime").__version__, "loadavg_before": load_before,
                          "loadavg": os.getloadavg()},
              "median": {k: float(np.median([r[k] for r in rows])) for k in keys}, "pairs": rows}
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["median"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
