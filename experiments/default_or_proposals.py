"""The network's region or the axiomatic search's, chosen by a rigid fit (issues 12 and 13), on fresh pairs.

    python experiments/default_or_proposals.py run --set procedural6|real|clean3 [--shard i/n]   # resumable
    python experiments/default_or_proposals.py summary    # -> reports/eval/nested/default_or_proposals.json

Session 15 (``proposals_fit_ood.py``) found the axiomatic search with the rigid-fit choice ahead of the
default pipeline on cuts in every validation set (clean nested cuts 0.949 against 0.907, procedural
cuts 0.939 against 0.884) and behind it on noisy holes, mixtures and scans, so neither alone, the
cheaper by cost nor the union met session 10's rule. Session 15 also found that the rigid fit of the
partial onto a region tells right regions from wrong ones where the spectra cannot. So here the fit
chooses between the two pipelines' regions:

* ``default``: the default pipeline (the gated rigid view step; else the expected-IoU network mask ∪
  ZoomOut); ``proposals``: ``--init multistart`` (the view step; else the proposal search, fit-refined);
* ``better_fit``: of those two regions, the one of lower rigid fit score
  (:class:`mmpartial.region_fit.RegionFitter` on the pipeline's normalised pair, 300 points, seed 0;
  ties to ``default``). A pair the view step places has the same region in all three.

Pairs, all fresh (never drawn before; training side): ``procedural6``, engine partials of all kinds of 6
new procedural subjects (``synthetic_subjects(6)``, 6 a subject, seed 2700, shipped model); ``real``,
engine partials of all kinds of the 8 real TOSCA subjects, partial and full in different poses (4 a
subject, seed 2700, shipped model); ``clean3``, 32 new engine cuts of the SHREC'16 null shapes (the
nested validation's settings, seed 2200, nested fold-0 checkpoint). The rule, written before any run:
``better_fit`` replaces the default pipeline if its mean over the 100 pairs is at least ``GAIN`` above
the default's and it is at most ``LOSS`` below it on each of the three sets. Per pair:
``default_or_proposals_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import fresh_engine_pairs  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "default_or_proposals_per_pair.jsonl"
SUMMARY = OUT / "default_or_proposals.json"
SETS = ("procedural6", "real", "clean3")
SEED, CLEAN_SEED, PROCEDURAL_SEED = 2700, 2200, 6
VARIANTS = ("default", "proposals", "better_fit")
GAIN, LOSS = 0.02, 0.005


def clean_cuts(seed: int = CLEAN_SEED):
    """32 engine cuts of the SHREC'16 null shapes: the nested validation's settings, ``seed``."""
    import dataclasses

    from mmpartial.models.datamodule import nested_validation
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
    data = dataclasses.replace(cfg.data, nested=dataclasses.replace(cfg.data.nested, seed=seed))
    return nested_validation(data, progress=False)


def items(which: str, seed: int = SEED, procedural_seed: int = PROCEDURAL_SEED, clean_seed: int = CLEAN_SEED):
    """(Sample, checkpoint) of set ``which`` in a fixed order (module docstring; other seeds give
    fresh sets of the same kinds: ``clean*`` null-shape cuts, ``procedural*`` procedural subjects, else
    real TOSCA poses)."""
    from experiments.refine_k import CHECKPOINT

    from mmpartial.inference import SHIPPED_DIR

    if which.startswith("clean"):
        for s in clean_cuts(clean_seed):
            yield s, CHECKPOINT
        return
    pairs = fresh_engine_pairs(which.startswith("procedural"), seed, procedural_seed, 6, 4)
    for s in pairs:
        yield s, SHIPPED_DIR / "default.ckpt"


def items_at(which: str, seeds: dict):
    """:func:`items` of set ``which`` at the (seed, procedural seed) ``seeds[which]`` gives it (the null-shape
    cuts drawn at the same seed): how the later studies name fresh sets of these kinds."""
    seed, procedural_seed = seeds[which]
    return items(which, seed=seed, procedural_seed=procedural_seed, clean_seed=seed)


def run(which: str, spec: str, lines: Path = LINES, pairs=items) -> None:
    """Records of set ``which`` (this shard) appended to ``lines``; ``pairs(which)``: its (Sample, checkpoint)."""
    from experiments.proposals_fit_ood import default_and_search

    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.region_fit import RegionFitter
    from mmpartial.scores import iou, trivial_baselines

    finished = done(lines, "set", "name")
    with lines.open("a") as f:
        for s, ckpt in pending(pairs(which), spec, finished, lambda t: (which, t[0].name)):
            partial, full, gt = s.partial, s.full, s.gt_full
            mass = lumped_mass(full.V, full.F)
            d, p, seconds = default_and_search(partial, full, ckpt)
            t2 = time.perf_counter()
            fitter = RegionFitter(*normalize_pair(partial, full)[:2], seed=0)
            fit = {"default": fitter.score(d.mask), "proposals": fitter.score(p.mask)}
            chosen = p.mask if fit["proposals"] < fit["default"] else d.mask
            base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
            rec = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "placed": d.views_region,
                   "default": iou(d.mask, gt, mass), "proposals": iou(p.mask, gt, mass),
                   "better_fit": iou(chosen, gt, mass), "fit": fit,
                   "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
                   "seconds": {**seconds, "fit": time.perf_counter() - t2}}
            print(json.dumps(rec), file=f, flush=True)
            print(f"{which} {s.name} ({rec['kind']}, placed {d.views_region}): default {rec['default']:.3f}, "
                  f"proposals {rec['proposals']:.3f}, better fit {rec['better_fit']:.3f}", flush=True)


def block(rs: list) -> dict:
    keys = VARIANTS + ("all_ones", "random_region")
    return {"n": len(rs), "placed_by_view_step": sum(r["placed"] is not None for r in rs),
            "proposals_chosen": sum(r["placed"] is None and r["fit"]["proposals"] < r["fit"]["default"] for r in rs),
            **{k: float(np.mean([r[k] for r in rs])) for k in keys}}


def tables(rows: list, sets: tuple, block_fn, rule: str, gain: float, loss: float) -> dict:
    """Per set, over all and per kind, ``block_fn(records)``; with every set present the verdict of
    ``rule`` (its mean at least ``gain`` above the default's over all, at most ``loss`` below on each set)."""
    out = {"sets": {}}
    per_kind = lambda rs: {k: block_fn([r for r in rs if r["kind"] == k]) for k in sorted({r["kind"] for r in rs})}  # noqa: E731
    for s in sets:
        rs = [r for r in rows if r["set"] == s]
        if rs:
            out["sets"][s] = {**block_fn(rs), "per_kind": per_kind(rs)}
    if all(s in out["sets"] for s in sets):
        out["all"], st = {**block_fn(rows), "per_kind": per_kind(rows)}, out["sets"]
        out["verdict"] = {"over_all": out["all"][rule] >= out["all"]["default"] + gain,
                          "each_set": all(st[s][rule] >= st[s]["default"] - loss for s in sets)}
        out["adopted"] = all(out["verdict"].values())
        out["median_seconds"] = {k: float(np.median([r["seconds"][k] for r in rows])) for k in rows[0]["seconds"]}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    out = {"command": "python experiments/default_or_proposals.py run --set procedural6|real|clean3 && ... summary",
           "rule": {"gain_over_all": GAIN, "loss_per_set": LOSS},
           **tables(rows, SETS, block, "better_fit", GAIN, LOSS)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
