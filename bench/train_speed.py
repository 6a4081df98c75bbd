"""Training and inference speed of the overlap network for a training config, on this machine.

    python bench/train_speed.py [--config configs/train/default.yaml] [--pairs 4] [--steps 10]

Measures, on SHREC'16 pairs (fold-0 training shapes; toy pairs when the data is absent):
seconds per training step (forward, backward, optimiser step; one pair per step) and per epoch
(steps x training pairs + validation every ``check_val_every_n_epoch``), and inference time per pair
(forward + transfer to the original full shape). The baseline in the same run is the same network
at the data's full resolution (no decimation) with the config's eigenbasis, so the ratio shows what
the working resolution buys. Operator precompute is reported apart (cached after the first run).
Writes ``bench/results/train_speed.json``.

    python bench/train_speed.py --weights mmpartial/models/shipped/default.ckpt --subnormal-only \
        --out bench/results/train_subnormal.json

starts the network from trained weights (whose long diffusion times make ``exp(-lambda t)``
underflow) and times the training step at the working resolution with ``SpectralDiffusion`` as it
is (the subnormal floor) against the formula before session 8 (``bench/onnx.py``'s
``plain_exp``), interleaved round by round in the same run.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.models.dataset import DataSettings, PairDataset  # noqa: E402
from mmpartial.models.lightning import OverlapModule  # noqa: E402
from mmpartial.models.training import load_settings, machine, operator_cache, repo_path  # noqa: E402


def time_training(module, ds, steps: int, warmup: int = 2) -> list[float]:
    opt = torch.optim.AdamW(module.parameters(), lr=1e-4)
    module.train()
    out = []
    for s in range(warmup + steps):
        pair = ds[s % len(ds)]
        t0 = time.perf_counter()
        loss, _ = module.pair_loss(module._augment(pair))
        opt.zero_grad()
        loss.backward()
        opt.step()
        if s >= warmup:
            out.append(time.perf_counter() - t0)
    return out


@torch.no_grad()
def time_inference(module, ds, reps: int = 2) -> list[float]:
    module.eval()
    out = []
    for r in range(reps):
        for i in range(len(ds)):
            t0 = time.perf_counter()
            module.predict_full(ds[i])
            if r > 0:
                out.append(time.perf_counter() - t0)
    return out


def _weights(path):
    """The network state dict of checkpoint ``path`` (None: train from scratch)."""
    if not path:
        return None
    from mmpartial.inference import load_checkpoint

    return load_checkpoint(path)[0].state_dict()


def _module(cfg, state=None):
    module = OverlapModule(cfg.model, cfg.loss, cfg.optim, cfg.augment)
    if state is not None:
        module.net.load_state_dict(state)
    return module


def subnormal(args, cfg, samples, source, settings, cache, argv) -> int:
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_onnx", REPO / "bench" / "onnx.py")
    bench_onnx = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_onnx)
    ds = PairDataset(samples, settings, cache)
    state = _weights(args.weights)
    rounds = {"floor": [], "plain_exp": []}
    for _ in range(3):
        torch.manual_seed(0)
        rounds["floor"] += time_training(_module(cfg, state), ds, args.steps)
        torch.manual_seed(0)
        with bench_onnx.plain_exp():
            rounds["plain_exp"] += time_training(_module(cfg, state), ds, args.steps)
    out = {"command": "python " + " ".join([os.path.relpath(__file__, REPO)] + (argv or sys.argv[1:])),
           "config": os.path.relpath(args.config, REPO), "weights": args.weights, "source": source,
           "machine": machine(), "settings": settings.__dict__,
           "note": "training step (forward, backward, AdamW; one pair) from trained weights, SpectralDiffusion with "
                   "the subnormal floor vs without it (before session 8); 3 interleaved rounds",
           "train_step": {k: stats(v) for k, v in rounds.items()},
           "speedup": float(np.median(rounds["plain_exp"]) / np.median(rounds["floor"]))}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps({k: out[k] for k in ("train_step", "speedup")}, indent=1))
    return 0


def stats(x) -> dict:
    return {"median_s": float(np.median(x)), "mean_s": float(np.mean(x)), "n": len(x)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=str(REPO / "configs/train/default.yaml"))
    p.add_argument("--pairs", type=int, default=4)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--out", default=str(REPO / "bench/results/train_speed.json"))
    p.add_argument("--weights", default=None, help="start from this checkpoint's network weights")
    p.add_argument("--subnormal-only", action="store_true",
                   help="only the working resolution, with and without the subnormal floor")
    args = p.parse_args(argv)
    cfg = load_settings(args.config)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(0)
    data_cfg = cfg.data
    root = repo_path(data_cfg.root)
    if root.is_dir():
        from mmpartial.data.shrec16 import list_cuts, load_shrec16
        from mmpartial.data.folds import fold_of

        names = [n for n in list_cuts(root) if fold_of(n) != 0][:: max(1, 80 // args.pairs)][: args.pairs]
        samples, source = load_shrec16(root, names), "shrec16 fold-0 training pairs"
    else:
        from mmpartial.models.toy import toy_samples

        samples, source = toy_samples(args.pairs), "toy pairs (SHREC'16 not found)"
    cache = operator_cache(data_cfg)
    settings = DataSettings(int(data_cfg.n_full), int(data_cfg.n_partial), int(data_cfg.k), int(data_cfg.n_samples))
    full_res = DataSettings(10**9, 10**9, settings.k, settings.n_samples)
    if args.subnormal_only:
        return subnormal(args, cfg, samples, source, settings, cache, argv)
    results = {}
    state = _weights(args.weights)
    for label, st in (("working_resolution", settings), ("full_resolution_baseline", full_res)):
        t0 = time.perf_counter()
        ds = PairDataset(samples, st, cache)
        pre = time.perf_counter() - t0
        module = _module(cfg, state)
        step = time_training(module, ds, args.steps)
        inf = time_inference(module, ds)
        results[label] = {
            "settings": st.__dict__, "n_full_vertices": [int(d["xyz_f"].shape[0]) for d in ds.items],
            "n_partial_vertices": [int(d["xyz_p"].shape[0]) for d in ds.items],
            "precompute_s_incl_cache": pre, "train_step": stats(step), "inference_per_pair": stats(inf),
        }
    tr = cfg.trainer.kwargs()
    n_train, n_test = 80, 40
    for r in results.values():
        val = r["inference_per_pair"]["median_s"] * n_test / int(tr.get("check_val_every_n_epoch", 1))
        r["epoch_s_estimate"] = r["train_step"]["median_s"] * n_train + val
        r["fold_s_estimate"] = r["epoch_s_estimate"] * int(tr["max_epochs"])
    w, b = results["working_resolution"], results["full_resolution_baseline"]
    out = {
        "command": "python " + " ".join([os.path.relpath(__file__, REPO)] + (argv or sys.argv[1:])),
        "config": os.path.relpath(args.config, REPO), "source": source, "machine": machine(),
        "note": "one pair per step; epoch = 80 training pairs + validation on 40 test pairs every "
                "check_val_every_n_epoch epochs; the machine is shared (see loadavg)",
        "results": results,
        "speedup_train_step": b["train_step"]["median_s"] / w["train_step"]["median_s"],
        "speedup_inference": b["inference_per_pair"]["median_s"] / w["inference_per_pair"]["median_s"],
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps({k: out[k] for k in ("speedup_train_step", "speedup_inference")}
                     | {k: {"step_s": v["train_step"]["median_s"], "epoch_s": v["epoch_s_estimate"],
                            "infer_s": v["inference_per_pair"]["median_s"]} for k, v in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
