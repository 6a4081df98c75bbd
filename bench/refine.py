"""Benchmark of the refinement (dual-Hamiltonian spectral alignment) on SHREC'16 CUTS.

Writes ``bench/results/refine.json``:

* ``single_start``: per-shape wall time of one refinement (single start from the ground truth
  eroded by 3 rings, default settings), split into setup (decimation, operators, partial targets),
  eigen-solves and the rest (autograd, optimiser, mask transfer and cleanup); median over the shapes.
* ``resolution``: the same refinement at several working resolutions and at full resolution (the
  baseline, same run): IoU and time.
* ``optimizers``: L-BFGS (default) vs trust-region (trust-krylov, Hessian-vector products by finite
  differences of the analytic gradient) vs Adam, same shapes and starts: IoU, cost and time.
* ``multistart``: wall time of the axiomatic multi-start on a few shapes.

    python bench/refine.py [--shapes N] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.refinement import corrupt, default_root, select_names  # noqa: E402
from mmpartial import scores  # noqa: E402
from mmpartial.align import RefineConfig, Refiner, x_from_mask  # noqa: E402
from mmpartial.multistart import multistart  # noqa: E402
from mmpartial.data.shrec16 import load_sample  # noqa: E402


def one_run(s, mass, cfg, init):
    t0 = time.perf_counter()
    r = Refiner(s.partial, s.full, cfg)
    setup = time.perf_counter() - t0
    x0 = x_from_mask(r.work.mask_to_work(init), cfg.x_in, cfg.x_out)
    res = r.run(x0)
    total = time.perf_counter() - t0
    return {"name": s.name, "iou": scores.iou(res.mask, s.gt_full, mass), "init_iou": scores.iou(init, s.gt_full, mass),
            "cost": res.cost, "total_s": total, "setup_s": setup, "eigen_s": res.eigen_seconds,
            "rest_s": total - setup - res.eigen_seconds, "n_iter": res.n_iter, "n_eval": res.n_eval,
            "n_work": r.work.mesh.n_vertices}


def summarise(rows):
    keys = ("total_s", "setup_s", "eigen_s", "rest_s", "iou", "init_iou", "n_eval")
    return {"n_shapes": len(rows), **{f"median_{k}": float(np.median([r[k] for r in rows])) for k in keys},
            "mean_iou": float(np.mean([r["iou"] for r in rows]))}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--root", type=Path, default=default_root())
    p.add_argument("--fold", type=int, default=0)
    p.add_argument("--per-class", type=int, default=2, help="single-start shapes per class (fold subset)")
    p.add_argument("--n-compare", type=int, default=3, help="shapes for the resolution / optimiser comparisons")
    p.add_argument("--n-multistart", type=int, default=2)
    p.add_argument("--quick", action="store_true", help="code-path check only: 1 shape, 5 iterations")
    p.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "refine.json")
    args = p.parse_args(argv)

    cfg = RefineConfig()
    names = select_names(args.root, args.fold, None, args.per_class)
    resolutions = (1000, 1500, 2500, None)
    if args.quick:
        cfg = dataclasses.replace(cfg, max_iter=5, ms_max_iter=3, screen_iter=1, n_centres=2)
        names, resolutions, args.n_compare, args.n_multistart = names[:1], (1000, 1500), 1, 1
    result = {"command": "python bench/refine.py " + " ".join(argv or sys.argv[1:]),
              "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                          "omp_num_threads": os.environ.get("OMP_NUM_THREADS")},
              "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(cfg).items()},
              "init": "ground truth eroded by 3 rings"}
    samples = {}

    def sample(n):
        if n not in samples:
            s = load_sample(args.root, n)
            mass = scores.full_mass(s)
            samples[n] = (s, mass, corrupt(s.gt_full, s.full.F, mass, "erode3"))
        return samples[n]

    import torch

    torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))]).step()  # one-time import/initialisation cost
    rows = []
    for n in names:
        s, mass, init = sample(n)
        rows.append(one_run(s, mass, cfg, init))
        print(f"single {n}: {rows[-1]['total_s']:.1f} s (eigen {rows[-1]['eigen_s']:.1f} s) IoU {rows[-1]['iou']:.3f}",
              flush=True)
    result["single_start"] = {"shapes": rows, **summarise(rows)}

    # one shape per class in turn, for the comparisons
    compare = (names[:: max(1, args.per_class)] if len(names) > 1 else names)[: args.n_compare]
    res_rows = {}
    for n_work in resolutions:
        c = dataclasses.replace(cfg, n_work=n_work, max_seconds=600.0)
        key = "full" if n_work is None else str(n_work)
        res_rows[key] = [one_run(sample(n)[0], sample(n)[1], c, sample(n)[2]) for n in compare]
        print(f"resolution {key}: " + str(summarise(res_rows[key])), flush=True)
    base_key = "full" if "full" in res_rows else list(res_rows)[-1]
    base = summarise(res_rows[base_key])
    result["resolution"] = {"shapes": compare, "baseline": f"n_work = {base_key}",
                            **{k: {**summarise(v), "time_ratio_to_full": summarise(v)["median_total_s"] / base["median_total_s"]}
                               for k, v in res_rows.items()}}

    opt_rows = {}
    for method in ("lbfgs", "trust-krylov", "adam"):
        c = dataclasses.replace(cfg, optimizer=method)
        if method == "trust-krylov":
            c = dataclasses.replace(c, max_iter=min(40, cfg.max_iter))  # each iteration costs several gradient evaluations
        opt_rows[method] = [one_run(sample(n)[0], sample(n)[1], c, sample(n)[2]) for n in compare]
        print(f"optimizer {method}: " + str(summarise(opt_rows[method])), flush=True)
    result["optimizers"] = {"shapes": compare, "baseline": "lbfgs",
                            **{k: {**summarise(v), "max_iter": 40 if k == "trust-krylov" else cfg.max_iter}
                               for k, v in opt_rows.items()}}

    ms = []
    for n in compare[: args.n_multistart]:
        s, mass, _ = sample(n)
        t0 = time.perf_counter()
        res = multistart(s.partial, s.full, cfg)
        ms.append({"name": n, "total_s": time.perf_counter() - t0, "eigen_s": res.eigen_seconds,
                   "iou": scores.iou(res.mask, s.gt_full, mass), "n_eval": res.n_eval})
        print(f"multistart {n}: {ms[-1]['total_s']:.1f} s", flush=True)
    result["multistart"] = {"shapes": ms, "median_total_s": float(np.median([m["total_s"] for m in ms])),
                            "n_starts": 4 * cfg.n_centres + 1 if len(cfg.widths) == 2 else None,
                            "n_jobs": cfg.n_jobs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
