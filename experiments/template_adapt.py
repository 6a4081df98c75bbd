"""Template adaptation: the network fine-tuned on engine partials of the pair's own full shape (issue 12)

    python experiments/template_adapt.py run --set fresh|clean|procedural|real [--shard i/n]   # resumable
    python experiments/template_adapt.py summary    # -> reports/eval/nested/template_adapt.json

Why: the network scores 0.83 on SHREC'16 CUTS, where every full shape was in training, and about the
all-ones mask on full shapes it never saw (docs/generalisation.md, "Memorisation"). The full shape is
an input at test time, so :mod:`mmpartial.adapt` teaches the network that mesh first: cuts, holes,
scans and mixtures of the full shape itself (the partiality engine, exact ground truth), a few hundred
steps of the training loss on a copy of the network. The user's partial takes no part in it.

Settings chosen on validation (``experiments/template_adapt_grid.py``, 16 procedural validation pairs
``procedural[0::3]``, records in ``template_adapt_grid_per_pair.jsonl``; the rule, written before the
third setting's results: the highest mean IoU of the network path (expected-IoU mask ∪ ZoomOut,
view step off) among the settings run on all 16 pairs, ties to the cheaper): 24 self-pairs / 100
steps / lr 1e-4 and 24 / 250 / 3e-4 ran on all 16; 64 / 400 / 3e-4 was stopped after 2 pairs (about
3.5 min a full shape on the loaded machine, too slow for this study's budget; its 2 records are
kept and chose nothing). :class:`mmpartial.adapt.AdaptConfig`'s defaults are the chosen setting.

This run: the default pipeline (view step ``gated``; a pair the view step places does not use the
network, so both variants give the same region there) with the shipped model as it is (``base``)
and adapted to the pair's full shape (``adapted``), on
* ``fresh``: 36 engine pairs of 6 procedural subjects never used before (``synthetic_subjects(5)``,
  seed 2500, 6 a subject): the deciding set;
* ``clean``: the 32 nested validation cuts (SHREC'16 null shapes, nested fold-0 checkpoint, which
  trained on those full shapes): a guard, the memorised case;
* ``procedural``: the 48 procedural validation pairs (16 of them chose the settings);
* ``real``: the 32 real-subject pairs of the noisy validation set that are not procedural pairs
  (reported only: the shipped model trained on other draws of those subjects and poses).
Per pair also the network alone (expected-IoU mask), the all-ones mask and the random region.

Rule, written before the run: adaptation becomes the default of ``mmpartial localize`` (network
init) if on ``fresh`` the default pipeline gains >= 0.02 mean IoU and on ``clean`` it loses at most
0.005; otherwise it ships as an option (``--adapt``) if it gains on ``fresh`` at all.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import distinct_samples, fresh_engine_pairs, samples  # noqa: E402
from experiments.records import done, run_summary_main, shard, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "template_adapt_per_pair.jsonl"
SUMMARY = OUT / "template_adapt.json"
GRID_LINES = OUT / "template_adapt_grid_per_pair.jsonl"
SETS = ("fresh", "clean", "procedural", "real")
CACHE = REPO / "runs" / "cache-adapt"  # adapted weights, shared by the shards (verified entries)


def items(which: str) -> list:
    """(name, kind, checkpoint, partial, full, gt) of set ``which`` (module docstring)."""
    if which == "fresh":
        from mmpartial.inference import SHIPPED_DIR

        return [(s.name, s.meta["kind"], SHIPPED_DIR / "default.ckpt", s.partial, s.full, s.gt_full)
                for s in fresh_engine_pairs(True, 2500, 5, 6, 0)]
    if which == "real":
        return [it for it in distinct_samples("noisy") if not it[0].startswith("syn")]
    return list(samples(which))


def by_template(its: list, spec: str) -> list:
    """The items of this shard: full shape t (in order of first appearance) goes to shard t mod n,
    so that each adaptation runs in one process; items grouped by full shape."""
    from mmpartial.cache import mesh_hash

    i, n = shard(spec)
    keys = [mesh_hash(it[4].V, it[4].F) for it in its]
    order = {}
    for k in keys:
        order.setdefault(k, len(order))
    mine = [(order[k], j) for j, k in enumerate(keys) if order[k] % n == i]
    return [its[j] for _, j in sorted(mine)]


def run(which: str, spec: str) -> None:
    from mmpartial.adapt import TemplateAdapter
    from mmpartial.cache import OperatorCache
    from mmpartial.inference import make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    from experiments.pair_sets import as_sample

    finished = done(LINES, "set", "name")
    cache = OperatorCache(CACHE)
    bases, adapters = {}, {}
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in by_template(items(which), spec):
            if (which, name) in finished:
                continue
            t0 = time.perf_counter()
            if ckpt not in bases:
                bases[ckpt], adapters[ckpt] = make_initializer(ckpt), TemplateAdapter(ckpt, cache=cache)
            mass = lumped_mass(full.V, full.F)
            b = trivial_baselines(as_sample(name, kind, partial, full, gt), mass=mass, n_draws=5)
            row = {"set": which, "name": name, "kind": kind, "full": full.name, "all_ones": b["all_ones_iou"],
                   "random_region": b["random_region_iou"]}
            first = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=bases[ckpt])
            row["placed"] = first.views_region
            if first.views_region is None:
                row["base"], row["base_net"] = iou(first.mask, gt, mass), iou(first.init_mask, gt, mass)
                ta = time.perf_counter()
                adapted = adapters[ckpt].initializer(full)
                row["adapt_seconds"] = time.perf_counter() - ta
                # the view step does not use the network: the adapted pipeline runs from the network on
                r = localize_pair(partial, full, PipelineConfig(second_opinion="off", views="off"), initializer=adapted)
                row["adapted"], row["adapted_net"] = iou(r.mask, gt, mass), iou(r.init_mask, gt, mass)
            else:
                row["base"] = row["adapted"] = iou(first.mask, gt, mass)
            row["seconds"] = time.perf_counter() - t0
            print(json.dumps(row), file=f, flush=True)
            print(which, name, kind, {k: round(row[k], 3) for k in ("base", "adapted", "all_ones") if k in row},
                  flush=True)


def _mean(rows, key):
    vals = [r[key] for r in rows if key in r]
    return float(np.mean(vals)) if vals else None


def grid_summary() -> dict:
    """Mean IoUs of the settings grid on its 16 pairs, and the choice by the rule (module docstring)."""
    rows = [json.loads(line) for line in GRID_LINES.open()] if GRID_LINES.is_file() else []
    out = {}
    for setting in sorted({r["setting"] for r in rows}):
        rs = [r for r in rows if r["setting"] == setting]
        out[setting] = {"n": len(rs), **{k: _mean(rs, k) for k in
                                         ("all_ones", "base_net", "adapt_net", "base_pipe", "adapt_pipe")},
                        "median_train_s": float(np.median([r["train_s"] for r in rs]))}
    full = {s: v for s, v in out.items() if v["n"] == 16}
    chosen = max(full, key=lambda s: (round(full[s]["adapt_pipe"], 12), -full[s]["median_train_s"])) if full else None
    return {"settings": out, "chosen": chosen}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    keys = ("base", "adapted", "base_net", "adapted_net", "all_ones", "random_region")

    def block(rs):
        unplaced = [r for r in rs if r["placed"] is None]
        return {"n": len(rs), **{k: _mean(rs, k) for k in keys}, "n_not_placed": len(unplaced),
                "not_placed": {k: _mean(unplaced, k) for k in keys},
                "per_kind": {k: {x: _mean([r for r in rs if r["kind"] == k], x) for x in keys}
                             for k in ("cut", "holes", "scan", "mixed") if any(r["kind"] == k for r in rs)}}

    out = {"command": "python experiments/template_adapt.py run --set fresh|clean|procedural|real; ... summary",
           "grid": grid_summary(), "per_set": {s: block([r for r in rows if r["set"] == s]) for s in SETS
                                              if any(r["set"] == s for r in rows)},
           "median_adapt_seconds": float(np.median([r["adapt_seconds"] for r in rows if "adapt_seconds" in r]))}
    fresh, clean = out["per_set"].get("fresh"), out["per_set"].get("clean")
    rule = {"fresh: default pipeline +0.02": bool(fresh and fresh["adapted"] >= fresh["base"] + 0.02),
            "clean: at most -0.005": bool(clean and clean["adapted"] >= clean["base"] - 0.005)}
    out["option"] = bool(fresh and fresh["adapted"] > fresh["base"])
    return write_summary(out, rule, rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
