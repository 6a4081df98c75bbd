"""The network on meshes coarser than its working resolution (issue 13's density item, on validation)

    python experiments/network_density.py run --set procedural|noisy [--shard i/n]   # resumable
    python experiments/network_density.py summary   # -> reports/eval/nested/network_density.json

The network is trained at a working resolution (2000 full / 1000 partial vertices): larger meshes are
decimated to it, smaller ones used as they are. At 10 % of the CUTS full shapes' vertices (1000) the
network path loses about 0.04 against full resolution (README density table; a test reading, which
chose nothing here). The remedy tried, fixed before this run: ``DataSettings.resample``, a mesh below
its working resolution midpoint-subdivided and quadric-decimated to it (the same surface at the
resolution the network was trained at).

On the 104 procedural and noisy validation pairs (the sets the view step's settings were chosen on),
with both shapes at 10 % of their vertices (:func:`mmpartial.data.decimated.decimated_sample`) and,
where a mesh is below the working resolution already, at full resolution too (elsewhere ``resample``
changes nothing), the default pipeline (shipped model) runs with ``resample`` off and on (the view
step once: it does not use the network).

Rule, written before the run: ``resample`` becomes the default if at 10 % it raises the mean IoU by
>= 0.01 and at full resolution lowers it by at most 0.005.
"""
from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import as_sample, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "network_density_per_pair.jsonl"
SUMMARY = OUT / "network_density.json"
SETS = ("procedural", "noisy")
FRACTION = 0.1
VARIANTS = ("off", "on")


def run(which: str, spec: str) -> None:
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.inference import SHIPPED_DIR, make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    nets = {}
    for v in VARIANTS:
        nets[v] = make_initializer(SHIPPED_DIR / "default.ckpt")
        nets[v].settings = dataclasses.replace(nets[v].settings, resample=v == "on")
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, kind, _, partial, full, gt in pending(list(samples(which)), spec, finished, lambda it: (which, it[0])):
            t0 = time.perf_counter()
            n = partial.n_vertices
            s = as_sample(name, kind, partial, full, gt)
            d = decimated_sample(s, FRACTION)
            row = {"set": which, "name": name, "kind": kind, "n_vertices": [n, full.n_vertices],
                   "n_decimated": [d.partial.n_vertices, d.full.n_vertices]}
            below = n < nets["on"].settings.n_partial or full.n_vertices < nets["on"].settings.n_full
            for res, pair in (("100", s), ("10", d)) if below else (("10", d),):
                mass = lumped_mass(pair.full.V, pair.full.F)
                row[f"all_ones_{res}"] = iou(np.ones_like(pair.gt_full), pair.gt_full, mass)
                first = localize_pair(pair.partial, pair.full, PipelineConfig(second_opinion="off"), initializer=nets["off"])
                row[f"placed_{res}"] = first.views_region
                for v in VARIANTS:   # the view step does not use the network: a placed pair is the same for both
                    r = first if v == "off" or first.views_region else \
                        localize_pair(pair.partial, pair.full, PipelineConfig(second_opinion="off", views="off"), initializer=nets[v])
                    row[f"{v}_{res}"] = iou(r.mask, pair.gt_full, mass)
            row["seconds"] = time.perf_counter() - t0
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {k: round(row[k], 3) for k in ("off_100", "on_100", "off_10", "on_10") if k in row},
                  flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]

    def mean(rs, k):
        vals = [r[k] for r in rs if k in r]
        return float(np.mean(vals)) if vals else None

    keys = ("off_10", "on_10", "all_ones_10", "off_100", "on_100", "all_ones_100")
    out = {"command": "python experiments/network_density.py run --set procedural|noisy; ... summary",
           "fraction": FRACTION, "n": len(rows), "all": {k: mean(rows, k) for k in keys},
           "per_set": {s: {k: mean([r for r in rows if r["set"] == s], k) for k in keys} for s in SETS},
           "per_kind": {k: {x: mean([r for r in rows if r["kind"] == k], x) for x in keys}
                        for k in ("cut", "holes", "scan", "mixed")},
           "placed_by_view_step_at_10": sum(r["placed_10"] is not None for r in rows),
           "below_working_resolution_at_100": sum("on_100" in r for r in rows)}
    a = out["all"]
    return write_summary(out, {"+0.01 at 10 %": a["on_10"] >= a["off_10"] + 0.01,
                               ">= -0.005 at 100 % (pairs below the working resolution; none: the same)":
                                   a["on_100"] is None or a["on_100"] >= a["off_100"] - 0.005}, rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
