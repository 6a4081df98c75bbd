"""Template adaptation where the network decides: the network path on every pair (view step off)

    python experiments/template_adapt_network.py run --set fresh|procedural [--shard i/n]   # resumable
    python experiments/template_adapt_network.py summary   # -> reports/eval/nested/template_adapt_network.json

``template_adapt.py`` measures the default pipeline, whose view step places 34 of its 36 deciding
(``fresh``) pairs before the network is asked, so it says little about the adaptation itself. Written
after that reading and before any reading of this script: the same pairs (``fresh``, and the 48
``procedural`` validation pairs, 16 of which chose the settings) through the network path alone
(expected-IoU mask ∪ ZoomOut, ``views: off``), with the shipped model as it is and adapted to the
pair's full shape (:class:`mmpartial.adapt.TemplateAdapter`, defaults; the adapted weights are
shared with ``template_adapt.py`` through its cache). A characterisation, not a choice: the rule of
``template_adapt.py`` decides what ships.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.records import done, run_summary_main  # noqa: E402
from experiments.template_adapt import CACHE, OUT, by_template, items  # noqa: E402

LINES = OUT / "template_adapt_network_per_pair.jsonl"
SUMMARY = OUT / "template_adapt_network.json"
SETS = ("fresh", "procedural")
KEYS = ("base", "adapted", "base_net", "adapted_net", "all_ones")


def run(which: str, spec: str) -> None:
    from mmpartial.adapt import TemplateAdapter
    from mmpartial.cache import OperatorCache
    from mmpartial.inference import make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "set", "name")
    cache = OperatorCache(CACHE)
    inits = {}
    off = PipelineConfig(second_opinion="off", views="off")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in by_template(items(which), spec):
            if (which, name) in finished:
                continue
            t0 = time.perf_counter()
            if ckpt not in inits:
                inits[ckpt] = (make_initializer(ckpt), TemplateAdapter(ckpt, cache=cache))
            mass = lumped_mass(full.V, full.F)
            row = {"set": which, "name": name, "kind": kind, "full": full.name,
                   "all_ones": iou(np.ones_like(gt), gt, mass)}
            for label, init in zip(("base", "adapted"), inits[ckpt]):
                r = localize_pair(partial, full, off, initializer=init)
                row[label], row[label + "_net"] = iou(r.mask, gt, mass), iou(r.init_mask, gt, mass)
            row["seconds"] = time.perf_counter() - t0
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {k: round(row[k], 3) for k in ("base", "adapted", "all_ones")}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]

    def block(rs):
        return {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in KEYS},
                "better": sum(r["adapted"] > r["base"] + 0.01 for r in rs),
                "worse": sum(r["adapted"] < r["base"] - 0.01 for r in rs),
                "per_kind": {k: {x: float(np.mean([r[x] for r in rs if r["kind"] == k])) for x in KEYS}
                             for k in ("cut", "holes", "scan", "mixed") if any(r["kind"] == k for r in rs)}}

    out = {"command": "python experiments/template_adapt_network.py run --set fresh|procedural; ... summary",
           "per_set": {s: block([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}}
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
