"""How many eigenvalues should the dual refinement match? (issue 13, item 4)

    python experiments/refine_k.py run [--k 20 40] [--shard i/n]     # resumable
    python experiments/refine_k.py summary                          # -> reports/eval/nested/refine_k.json

``experiments/region_descent.py`` descended the exact Dirichlet spectral cost of binary regions
*from the true region* on nested validation pairs: with k = 20 eigenvalues per metric at 1500
working vertices the cost's nearby minimum lies at IoU 0.77 from the truth, with k = 40 at 0.84.
The spectral cost cannot hold a mask better than that, which matches the dual refinement lowering
the network's 0.83 masks on CUTS. ``k = 20`` is the paper's value and was never varied here.

This runs the pipeline's dual refinement (``localize_pair``, network init with the threshold mask
rule, no union: the CUTS evaluation's ``learned-dual`` setting) with ``RefineConfig.k`` in ``--k``,
every other setting at its default, on the nested validation pairs (``configs/train/nested.yaml``:
engine plane cuts of the SHREC'16 null shapes; no CUTS partial) with the nested fold-0 checkpoint.
Network alone, ZoomOut on its features and the all-ones / random-region baselines are scored on the
same pairs (``--per-class 2``: the first 2 of the 4 pairs per class, 16 pairs, as the nested
choices study for the CPU budget). The k to adopt is chosen here; CUTS only reports it. Per pair:
``reports/eval/nested/refine_k_per_pair.jsonl``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "refine_k_per_pair.jsonl"
SUMMARY = OUT / "refine_k.json"
CHECKPOINT = REPO / "checkpoints" / "nested_fold0.ckpt"


def pairs():
    from mmpartial.models.datamodule import nested_validation
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
    return nested_validation(cfg.data, progress=False)


def run(ks, shard: str, per_class: int | None = None) -> None:
    from mmpartial.align import RefineConfig
    from mmpartial.inference import TorchInitializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    i, n = (int(x) for x in shard.split("/"))
    done = {(r["name"], r["setting"]) for r in map(json.loads, LINES.open())} if LINES.is_file() else set()
    init = TorchInitializer(CHECKPOINT)
    base = dict(mask_rule="threshold", union=False)
    settings = {"network": PipelineConfig(second_opinion="off", refine="off", **base), "zoomout": PipelineConfig(second_opinion="off", refine="zoomout", **base)}
    for k in ks:
        settings[f"dual_k{k}"] = PipelineConfig(second_opinion="off", refine="dual", refinement=RefineConfig(k=k), **base)
    with LINES.open("a") as f:
        seen = {}
        for j, s in enumerate(pairs()):
            seen[s.cls] = seen.get(s.cls, 0) + 1
            if j % n != i or (per_class is not None and seen[s.cls] > per_class):
                continue
            mass = lumped_mass(s.full.V, s.full.F)
            b = None
            for name, cfg in settings.items():
                if (s.name, name) in done:
                    continue
                b = b or trivial_baselines(s, mass=mass, n_draws=5)
                t0 = time.perf_counter()
                r = localize_pair(s.partial, s.full, cfg, initializer=init)
                row = {"name": s.name, "setting": name, "iou": iou(r.mask, s.gt_full, mass),
                       "init_iou": iou(r.init_mask, s.gt_full, mass) if r.init_mask is not None else None,
                       "seconds": time.perf_counter() - t0, "all_ones_iou": b["all_ones_iou"],
                       "random_region_iou": b["random_region_iou"]}
                print(json.dumps(row), file=f, flush=True)
                print(s.name, name, round(row["iou"], 3), round(row["seconds"], 1), flush=True)


MIN_GAIN = 0.01  # a larger k is adopted only if it beats k = 20 by this much (fixed before any CUTS run)


def _index_in_class(name: str) -> int:
    """The pair's index within its class: ``<class>_cut<i>_s<seed>`` -> i."""
    return int(name.split("_cut")[1].split("_")[0])


def summary(per_class: int = 2) -> dict:
    rows = [json.loads(line) for line in LINES.open() if _index_in_class(json.loads(line)["name"]) < per_class]
    by = {}
    for r in rows:
        by.setdefault(r["setting"], {})[r["name"]] = r
    common = sorted(set.intersection(*(set(v) for v in by.values())))
    out = {"command": "python experiments/refine_k.py run && python experiments/refine_k.py summary",
           "made_on": "nested validation pairs (engine plane cuts of the SHREC'16 null shapes, configs/train/nested.yaml); "
                      "no CUTS partial", "checkpoint": str(CHECKPOINT.relative_to(REPO)), "n": len(common),
           "settings": {}}
    for name, rs in by.items():
        v = [rs[x] for x in common]
        out["settings"][name] = {"iou": float(np.mean([r["iou"] for r in v])),
                                 "median_seconds": float(np.median([r["seconds"] for r in v]))}
        if name.startswith("dual"):
            net = by["network"]
            out["settings"][name]["better_than_network_by_0.01"] = int(sum(rs[x]["iou"] > net[x]["iou"] + 0.01 for x in common))
            out["settings"][name]["worse_than_network_by_0.01"] = int(sum(rs[x]["iou"] < net[x]["iou"] - 0.01 for x in common))
    first = by["network"]
    out["all_ones_iou"] = float(np.mean([first[x]["all_ones_iou"] for x in common]))
    out["random_region_iou"] = float(np.mean([first[x]["random_region_iou"] for x in common]))
    duals = {int(k.removeprefix("dual_k")): v["iou"] for k, v in out["settings"].items() if k.startswith("dual")}
    better = [k for k in duals if k != 20 and duals[k] >= duals.get(20, np.inf) + MIN_GAIN]
    out["rule"] = f"adopt a k other than 20 only if its mean IoU is at least {MIN_GAIN} above k = 20's"
    out["chosen_k"] = max(better, key=duals.get) if better else 20
    out["pairs"] = common
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["run", "summary"])
    p.add_argument("--k", type=int, nargs="+", default=[20, 40])
    p.add_argument("--shard", default="0/1")
    p.add_argument("--per-class", type=int, default=None, help="the first N pairs of each class only")
    a = p.parse_args(argv)
    if a.command == "run":
        run(a.k, a.shard, a.per_class)
    else:
        print(json.dumps(summary(a.per_class or 2), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
