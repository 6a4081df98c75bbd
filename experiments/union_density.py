"""The union with the network's mask on full shapes below its working resolution (issue 13's density item)

    python experiments/union_density.py run --set clean|procedural|noisy [--shard i/n]   # resumable
    python experiments/union_density.py summary    # -> reports/eval/nested/union_density.json

The default pipeline's region is ZoomOut's (on the network's features) together with the network's
expected-IoU mask. Prompted by a test reading (README density table, CUTS: from 100 % to 10 % of the
vertices ZoomOut alone loses 0.011, the network's mask 0.042 and their union 0.037; it chose nothing
here): on a full shape below the network's working resolution (2000 vertices, the training
resolution) the network's own mask may be the weaker half, and the union may carry its errors.

Candidate, fixed before the run (no value tuned): ``PipelineConfig.union_min_full_vertices`` = 2000,
the union taken only on full shapes of at least 2000 vertices, below it ZoomOut's region alone.

Pairs (validation only): ``clean``, the 32 clean nested validation cuts (engine cuts of the SHREC'16
null shapes, nested fold-0 checkpoint: the CUTS-like set); ``procedural`` and ``noisy``, the 80
distinct procedural and noisy validation pairs (the noisy set's 24 repeats of procedural pairs
dropped, ``experiments/distinct_pairs.py``), shipped model. Each at 10 % of its vertices (both
shapes, :func:`mmpartial.data.decimated.decimated_sample`, as the density study) and at 100 %;
per pair the default pipeline's union, ZoomOut's region alone, the network's mask alone, whether the
view step placed it, the trivial baselines.

Rule, written before the run: adopt if, at 10 %, the candidate raises the mean IoU over the 112 pairs
by >= 0.01 and lowers neither the clean cuts nor the 80 other pairs by more than 0.005; at 100 % no
validation full shape is below 2000 vertices (so nothing changes there).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import as_sample, distinct_samples, initializer  # noqa: E402
from experiments.records import done, pending, run_summary_main, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "union_density_per_pair.jsonl"
SUMMARY = OUT / "union_density.json"
SETS = ("clean", "procedural", "noisy")
FRACTION = 0.1
MIN_FULL = 2000  # the network's full-shape working resolution (DataSettings.n_full of the shipped model)


def scores(result, gt, mass) -> dict:
    """IoUs of one pipeline result: union (the default), ZoomOut alone, the network's mask alone."""
    from mmpartial.scores import iou

    out = {"placed": result.views_region, "union": iou(result.mask, gt, mass)}
    if result.views_region is not None:
        return {**out, "zoomout": out["union"], "network": out["union"]}
    zo = result.refined.mask if result.refined is not None and result.refined.mask.any() else result.start
    return {**out, "zoomout": iou(zo, gt, mass), "network": iou(result.start, gt, mass)}


def run(which: str, spec: str) -> None:
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(distinct_samples(which), spec, finished,
                                                           lambda it: (which, it[0])):
            t0 = time.perf_counter()
            s = as_sample(name, kind, partial, full, gt)
            row = {"set": which, "name": name, "kind": kind}
            for res, pair in (("100", s), ("10", decimated_sample(s, FRACTION))):
                mass = lumped_mass(pair.full.V, pair.full.F)
                r = localize_pair(pair.partial, pair.full, PipelineConfig(second_opinion="off"), initializer=initializer(ckpt))
                row[res] = {"n_vertices": [pair.partial.n_vertices, pair.full.n_vertices],
                            "all_ones": iou(np.ones_like(pair.gt_full), pair.gt_full, mass), **scores(r, pair.gt_full, mass)}
            row["seconds"] = time.perf_counter() - t0
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {res: {k: round(row[res][k], 3) for k in ("union", "zoomout", "network")}
                                      for res in ("100", "10")}, flush=True)


def candidate(r: dict) -> float:
    """The candidate's IoU at the record's resolution ``r``: ZoomOut alone on a small full shape."""
    return r["zoomout"] if r["n_vertices"][1] < MIN_FULL else r["union"]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]

    def block(rs, res):
        if not rs:
            return {"n": 0}
        rr = [r[res] for r in rs]
        return {"n": len(rr), "candidate": float(np.mean([candidate(r) for r in rr])),
                **{k: float(np.mean([r[k] for r in rr])) for k in ("union", "zoomout", "network", "all_ones")},
                "placed": sum(r["placed"] is not None for r in rr),
                "full_below_min": sum(r["n_vertices"][1] < MIN_FULL for r in rr)}

    others = [r for r in rows if r["set"] != "clean"]
    clean = [r for r in rows if r["set"] == "clean"]
    out = {"command": "python experiments/union_density.py run --set clean|procedural|noisy; ... summary",
           "fraction": FRACTION, "min_full_vertices": MIN_FULL,
           **{f"at_{res}": {"all": block(rows, res), "clean": block(clean, res), "procedural+noisy": block(others, res),
                            "per_kind": {k: block([r for r in rows if r["kind"] == k], res)
                                         for k in ("cut", "holes", "scan", "mixed")}}
              for res in ("10", "100")}}
    a, c, o = out["at_10"]["all"], out["at_10"]["clean"], out["at_10"]["procedural+noisy"]
    rule = {"+0.01 at 10 % over all pairs": a["candidate"] >= a["union"] + 0.01,
            "clean >= -0.005 at 10 %": c["candidate"] >= c["union"] - 0.005,
            "procedural+noisy >= -0.005 at 10 %": o["candidate"] >= o["union"] - 0.005,
            "no full shape below the minimum at 100 %": out["at_100"]["all"]["full_below_min"] == 0}
    return write_summary(out, rule, rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
