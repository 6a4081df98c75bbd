"""torch vs onnxruntime agreement of the shipped fold models on every SHREC'16 CUTS pair, against a
float64 torch reference (how much of the difference is float32 rounding, not the export).

    python bench/onnx_parity.py [--data-root ../shared/data/shrec16] [--limit N]

Each pair goes through its own fold's model (``checkpoints/fold{f}.ckpt`` and ``.onnx``, one
onnxruntime thread) at the model's working resolution. Per pair: max |probability difference|
torch32 vs onnxruntime, torch32 vs float64 and onnxruntime vs float64 (over the vertices of both
shapes), and the number of full vertices whose 0.5-thresholded mask differs. Writes
``bench/results/onnx_parity.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(REPO))


def probs(logits):
    return [1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64))) for x in logits]


def max_diff(a, b) -> float:
    return float(max(np.abs(x - y).max() for x, y in zip(a, b)))


def main(argv=None) -> int:
    from tqdm import tqdm

    from mmpartial.cache import OperatorCache
    from mmpartial.data.folds import fold_of
    from mmpartial.data.shrec16 import list_cuts, load_sample
    from mmpartial.inference import OnnxInitializer, TorchInitializer, prepare_pair

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data-root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--limit", type=int, default=None, help="first N pairs only")
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "onnx_parity.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    cache = OperatorCache(os.environ.get("MMPARTIAL_CACHE") or Path.home() / ".cache" / "mmpartial")
    models = {f: (TorchInitializer(REPO / f"checkpoints/fold{f}.ckpt"), OnnxInitializer(REPO / f"checkpoints/fold{f}.onnx"))
              for f in (0, 1, 2)}
    names = list_cuts(args.data_root)[: args.limit]
    rows = []
    t0 = time.perf_counter()
    for name in tqdm(names, desc="pairs"):
        f = fold_of(name)
        ti, oi = models[f]
        s = load_sample(args.data_root, name)
        pair = prepare_pair(s.partial, s.full, ti.settings, cache)
        p32, port = probs(ti.logits(pair.tensors)), probs(oi.logits(pair.tensors))
        net64 = ti.net.double()
        with torch.no_grad():
            l64 = net64(*[t.double() if t.dtype == torch.float32 else t for t in (pair.tensors[n] for n in ti.names)])
        ti.net.float()
        p64 = probs([x.numpy() for x in l64])
        rows.append({"name": name, "fold": f, "torch32_vs_onnx": max_diff(p32, port),
                     "torch32_vs_float64": max_diff(p32, p64), "onnx_vs_float64": max_diff(port, p64),
                     "mask_differs": int(((p32[1] >= 0.5) != (port[1] >= 0.5)).sum())})
    keys = ("torch32_vs_onnx", "torch32_vs_float64", "onnx_vs_float64")
    out = {"command": "python bench/onnx_parity.py" + (f" --limit {args.limit}" if args.limit else ""),
           "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "torch": torch.__version__,
                       "onnxruntime": __import__("onnxruntime").__version__},
           "n_pairs": len(rows), "seconds": time.perf_counter() - t0,
           "max": {k: max(r[k] for r in rows) for k in keys},
           "median": {k: float(np.median([r[k] for r in rows])) for k in keys},
           "pairs_over_1e-4": {k: sum(r[k] > 1e-4 for r in rows) for k in keys},
           "mask_vertices_differing_total": sum(r["mask_differs"] for r in rows),
           "pairs": rows}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps({k: out[k] for k in ("n_pairs", "max", "median", "pairs_over_1e-4",
                                          "mask_vertices_differing_total")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
