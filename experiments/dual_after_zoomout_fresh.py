"""Does the dual refinement, behind its cost safeguard, improve ZoomOut's mask? Fresh pairs (issue 13, item 4)

    python experiments/dual_after_zoomout_fresh.py run --set nested23|clean42 [--shard i/n]   # resumable
    python experiments/dual_after_zoomout_fresh.py summary     # -> reports/eval/nested/dual_after_zoomout_fresh.json
    python experiments/dual_after_zoomout_fresh.py run --set cuts|loso   # test readings, only after the verdict
    python experiments/dual_after_zoomout_fresh.py pictures  # -> reports/eval/nested/dual_after_zoomout_fresh_<set>.png

Issue 13 asks the dual refinement to improve what it is given. From the network's mask it does not (CUTS,
nested: 0.771 against the network's 0.787 and ZoomOut's 0.820); from the true region it holds 0.90-0.93
(sessions 8-9), so it is a local method whose basin is narrower than the network's errors. ZoomOut's mask
is the best start this project makes on CUTS. Session 9 (``dual_after_zoomout.py``, 16 nested validation
pairs) refined it in four variants; the best, ``zo_dual_fine_safeguard`` (k = 40 per metric on 4000
working vertices, ZoomOut's mask kept unless the refined binary mask costs less), gave 0.736 against
ZoomOut's 0.721: +0.015, below that study's +0.02 bar for a CUTS run, on few pairs. This study asks the
question again on pairs that study did not see, with two of its variants, fixed before any run:

* ``zo_dual_safeguard``: the default refinement (k = 20 per metric, 1500 working vertices), safeguarded;
* ``zo_dual_fine_safeguard``: k = 40, 4000 working vertices, safeguarded.

Each pair also records the network's threshold mask (``network``) and ZoomOut's (``zoomout``) exactly as
the nested CUTS table makes them (``eval.py --init learned --refine off|zoomout``: threshold 0.5, no
union, no view step, no second opinion), and the unguarded refinements' IoU (``*_unguarded``).

Validation pairs (the nested fold-0 checkpoint, as session 9): ``nested23``: the nested validation pairs
of index 2 and 3 of each class (16; session 9 used index 0 and 1), ``clean42``: 32 fresh engine plane cuts
of the SHREC'16 null shapes with the nested validation's settings at seed 8200 (never drawn before). No
CUTS partial. The rule, written before any pair ran: the variant of higher mean IoU over the 48 pairs
(ties: the cheaper) passes if it is at least ``GAIN`` above ZoomOut there and better than ZoomOut by 0.01
on more pairs than it is worse by 0.01. Only then are the test readings allowed to run: ``cuts`` (the 120
SHREC'16 CUTS shapes, each fold's nested checkpoint; issue 13's acceptance line "network + dual >= network
+ 0.02 and >= network + ZoomOut", read for network -> ZoomOut -> dual) and ``loso`` (the 128 protocol
pairs, each subject's committed model: the out-of-distribution line). They choose nothing.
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

from experiments.pair_sets import KINDS, kind_of  # noqa: E402  (the protocol pairs' records written before
# kind_of was used say "cut" whatever their kind; summary() reads every kind from the name)
from experiments.records import run_pairs, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "dual_after_zoomout_fresh_per_pair.jsonl"
SUMMARY = OUT / "dual_after_zoomout_fresh.json"
VALIDATION = ("nested23", "clean42")
TESTS = ("cuts", "loso")
SETS = (*VALIDATION, *TESTS)
GAIN = 0.01
CLEAN_SEED = 8200


def variants() -> dict:
    """name -> RefineConfig overrides of the dual refinement started from ZoomOut's mask (cheaper first). Each
    runs unguarded and the guard is applied after, by the comparison ``RefineConfig.safeguard`` makes
    (ZoomOut's mask unless the refined mask's binary cost is lower), so one run gives both IoUs."""
    return {"zo_dual_safeguard": {}, "zo_dual_fine_safeguard": dict(k=40, n_work=4000)}


def items(which: str):
    """(Sample, checkpoint) of set ``which`` in a fixed order (module docstring)."""
    from experiments.default_or_proposals import clean_cuts
    from experiments.refine_k import CHECKPOINT, _index_in_class, pairs

    if which == "nested23":
        for s in pairs():
            if _index_in_class(s.name) in (2, 3):
                yield s, CHECKPOINT
    elif which == "clean42":
        for s in clean_cuts(CLEAN_SEED):
            yield s, CHECKPOINT
    elif which == "cuts":
        from experiments.pair_sets import cuts_items

        yield from cuts_items()
    elif which == "loso":
        from experiments.pair_sets import loso_items

        yield from loso_items()
    else:
        raise ValueError(f"unknown set {which!r}; known: {SETS}")


def record(which: str, s, ckpt) -> dict:
    """One pair: the network's and ZoomOut's masks as the nested CUTS table makes them, each variant from
    ZoomOut's mask (guarded and not), costs, seconds and the trivial baselines."""
    from experiments.pair_sets import initializer
    from mmpartial.align import RefineConfig
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    mass = lumped_mass(s.full.V, s.full.F)
    plain = dict(mask_rule="threshold", union=False, views="off", second_opinion="off")
    init = initializer(ckpt)
    row = {"set": which, "name": s.name, "kind": kind_of(s.name),
           "model": str(Path(ckpt).relative_to(REPO)), "seconds": {}}
    t0 = time.perf_counter()
    net = localize_pair(s.partial, s.full, PipelineConfig(refine="off", **plain), initializer=init)
    row["seconds"]["network"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    zo = localize_pair(s.partial, s.full, PipelineConfig(refine="zoomout", **plain), initializer=init)
    row["seconds"]["zoomout"] = time.perf_counter() - t0
    row["network"], row["zoomout"] = iou(net.mask, s.gt_full, mass), iou(zo.mask, s.gt_full, mass)
    for name, over in variants().items():
        cfg = PipelineConfig(init="given", refine="dual", refinement=RefineConfig(**over), **plain)
        t0 = time.perf_counter()
        r = localize_pair(s.partial, s.full, cfg, init_mask=zo.mask, gt_mask=s.gt_full)
        row["seconds"][name] = time.perf_counter() - t0
        rf = r.refined
        kept = not rf.mask_cost < rf.init_mask_cost
        row[name] = iou(zo.mask if kept else r.mask, s.gt_full, mass)
        row[f"{name}_unguarded"] = iou(r.mask, s.gt_full, mass)
        row[f"{name}_kept_zoomout"] = bool(kept)
        row[f"{name}_costs"] = {"zoomout": rf.init_mask_cost, "refined": rf.mask_cost, "truth": rf.gt_mask_cost}
    b = trivial_baselines(s, mass=mass, n_draws=5)
    row["all_ones"], row["random_region"] = b["all_ones_iou"], b["random_region_iou"]
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec,
              lambda r: tuple(f"{k} {r[k]:.3f}" for k in ("network", "zoomout", *variants())))


KEYS = ("network", "zoomout", *variants(), *(f"{v}_unguarded" for v in variants()), "all_ones", "random_region")


def block(rows: list) -> dict:
    out = {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in KEYS}}
    for v in variants():
        out[f"{v}_better_by_0.01"] = sum(r[v] > r["zoomout"] + 0.01 for r in rows)
        out[f"{v}_worse_by_0.01"] = sum(r[v] < r["zoomout"] - 0.01 for r in rows)
        out[f"{v}_refined_taken"] = sum(not r[f"{v}_kept_zoomout"] for r in rows)
        out[f"{v}_median_seconds"] = float(np.median([r["seconds"][v] + r["seconds"]["zoomout"] for r in rows])) if rows else None
    return out


def reproduction(rows: list) -> dict:
    """How this script's network and ZoomOut masks on CUTS compare with the nested table's committed records
    (``reports/eval/nested/per_shape.jsonl``, settings network-alone and learned-zoomout): the largest IoU
    difference and the shapes within 1e-6."""
    table = {(r["shape"], r["setting"]): r["iou"] for r in map(json.loads, (OUT / "per_shape.jsonl").open())
             if r.get("protocol") == "nested"}
    out = {}
    for key, setting in (("network", "network-alone"), ("zoomout", "learned-zoomout")):
        d = [abs(r[key] - table[(r["name"], setting)]) for r in rows]
        out[key] = {"largest_difference": float(max(d)), "within_1e-6": int(sum(x <= 1e-6 for x in d)), "n": len(d)}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    per = {s: block([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}
    val = block([r for r in rows if r["set"] in VALIDATION])
    out = {"command": "python experiments/dual_after_zoomout_fresh.py run --set nested23|clean42 && ... summary "
                      "(then run --set cuts|loso, summary)", "variants": variants(), "per_set": per, "validation": val}
    if all(s in per for s in VALIDATION):
        names = list(variants())
        pick = max(names, key=lambda v: (val[v], -names.index(v)))
        rule = {f"{pick} >= zoomout + {GAIN}": val[pick] >= val["zoomout"] + GAIN,
                f"{pick} better by 0.01 on more pairs than worse": val[f"{pick}_better_by_0.01"] > val[f"{pick}_worse_by_0.01"]}
        out["pick"], out["rule"], out["passed"] = pick, rule, all(rule.values())
    if "loso" in per:
        out["loso_per_kind"] = {k: block([r for r in rows if r["set"] == "loso" and kind_of(r["name"]) == k])
                                for k in KINDS}
    if "cuts" in per:
        out["cuts_per_fold"] = {f: block([r for r in rows if r["set"] == "cuts" and r["model"].endswith(f"fold{f}.ckpt")])
                                for f in range(3)}
        out["cuts_against_the_nested_table"] = reproduction([r for r in rows if r["set"] == "cuts"])
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def allowed(which: str):
    """A test set runs only once the validation's rule has passed."""
    if which not in TESTS:
        return None
    if SUMMARY.is_file() and json.loads(SUMMARY.read_text()).get("passed"):
        return None
    return f"{which} runs only after the validation's rule passed (run {VALIDATION}, then summary)"


def pictures() -> None:
    """Cumulative IoU per set (validation, CUTS, leave-one-subject-out) -> ``dual_after_zoomout_fresh_<set>.png``:
    network, ZoomOut and the chosen chain, the trivial baselines dashed."""
    from mmpartial.scores import plot_cumulative_iou

    rows = [json.loads(line) for line in LINES.open()]
    pick = json.loads(SUMMARY.read_text()).get("pick", "zo_dual_fine_safeguard")
    for name, sets in (("validation", VALIDATION), ("cuts", ("cuts",)), ("loso", ("loso",))):
        rs = [r for r in rows if r["set"] in sets]
        if not rs:
            continue
        curves = {"network": [r["network"] for r in rs], "+ ZoomOut": [r["zoomout"] for r in rs],
                  "+ ZoomOut + dual (guarded)": [r[pick] for r in rs],
                  "all-ones": [r["all_ones"] for r in rs], "random region": [r["random_region"] for r in rs]}
        plot_cumulative_iou(OUT / f"dual_after_zoomout_fresh_{name}.png", curves,
                            title=f"{name}: {len(rs)} pairs (dual_after_zoomout_fresh.py)",
                            panels=[["network", "+ ZoomOut", "+ ZoomOut + dual (guarded)"]])


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, allowed=allowed, extra={"pictures": pictures}))
