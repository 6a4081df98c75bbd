"""A look: the dual refinement as a spectral continuation, from the network's mask (issue 13; no rule)

    python experiments/dual_continuation_look.py run [--shard i/n]   # resumable
    python experiments/dual_continuation_look.py summary   # -> reports/eval/nested/dual_continuation_look.json

The dual refinement is a local method: from the true region it keeps 0.90-0.93, from the network's mask it
loses (sessions 8-9: "a basin around the truth narrower than the distance of any start this project
makes"). A standard way to widen a basin is continuation: the first few eigenvalues of a region see only
its coarse size and shape, a smoother cost; ``RefineConfig.k_schedule`` optimises the first ``k_s`` of them
per metric, then more, each stage from the one before, and ends with all ``k`` = 20. This look runs the
default refinement and three schedules, fixed before it ran (``(5, 10)``, ``(3, 6, 12)``, ``(2, 4, 8, 14)``)
from the network's threshold mask (issue 13's out-of-distribution line: ``--mask_rule threshold``, no union,
no view step), on pairs drawn for this look only and never to be used again: 12 engine partials of the
procedural subjects ``synthetic_subjects(48)`` (pair seed 8300, shipped model: subjects it never saw) and the
first 8 fresh engine cuts of the SHREC'16 null shapes at seed 8310 (nested fold-0 checkpoint). A look, not a
study: it decides only whether a study with a rule written first is worth its pairs, and which schedules it
asks about.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.pair_sets import kind_of  # noqa: E402
from experiments.records import run_pairs, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "dual_continuation_look_per_pair.jsonl"
SUMMARY = OUT / "dual_continuation_look.json"
SETS = ("procedural48", "clean8310")
SCHEDULES = {"dual": None, "cont_5_10": (5, 10), "cont_3_6_12": (3, 6, 12), "cont_2_4_8_14": (2, 4, 8, 14)}


def items(which: str):
    from experiments.default_or_proposals import clean_cuts
    from experiments.pair_sets import fresh_engine_pairs
    from experiments.refine_k import CHECKPOINT
    from mmpartial.inference import SHIPPED_DIR

    if which == "procedural48":
        for s in fresh_engine_pairs(True, 8300, 48, 2, 0):
            yield s, SHIPPED_DIR / "default.ckpt"
    elif which == "clean8310":
        for s in list(clean_cuts(8310))[:8]:
            yield s, CHECKPOINT
    else:
        raise ValueError(f"unknown set {which!r}; known: {SETS}")


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.align import RefineConfig
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    mass = lumped_mass(s.full.V, s.full.F)
    plain = dict(mask_rule="threshold", union=False, views="off", second_opinion="off")
    row = {"set": which, "name": s.name, "kind": kind_of(s.name), "model": str(Path(ckpt).relative_to(REPO)),
           "seconds": {}, "costs": {}}
    net = localize_pair(s.partial, s.full, PipelineConfig(refine="off", **plain), initializer=initializer(ckpt))
    row["network"] = iou(net.mask, s.gt_full, mass)
    for name, ks in SCHEDULES.items():
        cfg = PipelineConfig(init="given", refine="dual", refinement=RefineConfig(k_schedule=ks), **plain)
        t0 = time.perf_counter()
        r = localize_pair(s.partial, s.full, cfg, init_mask=net.mask, gt_mask=s.gt_full)
        row["seconds"][name] = time.perf_counter() - t0
        row[name] = iou(r.mask, s.gt_full, mass)
        row["costs"][name] = {"refined": r.refined.mask_cost, "network": r.refined.init_mask_cost,
                              "truth": r.refined.gt_mask_cost}
    b = trivial_baselines(s, mass=mass, n_draws=5)
    row["all_ones"], row["random_region"] = b["all_ones_iou"], b["random_region_iou"]
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec,
              lambda r: tuple(f"{k} {r[k]:.3f}" for k in ("network", *SCHEDULES)))


KEYS = ("network", *SCHEDULES, "all_ones", "random_region")


def block(rows: list) -> dict:
    out = {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in KEYS}}
    for v in SCHEDULES:
        if rows:
            out[f"{v}_median_seconds"] = float(np.median([r["seconds"][v] for r in rows]))
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/dual_continuation_look.py run --set procedural48|clean8310 && ... summary",
           "schedules": SCHEDULES, "note": "a look: no rule; it chose only whether to run a study and its variants",
           "per_set": {s: block([r for r in rows if r["set"] == s]) for s in SETS},
           "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})},
           "all": block(rows)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
