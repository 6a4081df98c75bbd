"""The rigid fit as the dual refinement's acceptance test (issue 13, item 4: "an acceptance test that is
not a coin toss"; "dual after ZoomOut").

    python experiments/dual_fit_acceptance.py run --set validation [--shard i/n]   # resumable
    python experiments/dual_fit_acceptance.py run --set ood [--shard i/n]          # reported beside it
    python experiments/dual_fit_acceptance.py summary          # -> reports/eval/nested/dual_fit_acceptance.json
    python experiments/dual_fit_acceptance.py run --set cuts [--shard i/n]         # only after validation chose

Session 9 kept the refined mask where it agreed with the network's (tau 0.5: CUTS 0.776 against the
network's 0.787) and by its cost (which keeps almost nothing). Session 15 found that a rigid fit of the
partial onto a region (:class:`mmpartial.region_fit.RegionFitter`) tells a right region of the partial's
area from a wrong one where the spectra cannot (the axiomatic search's choice, 0.676 -> 0.756). Here the
same score judges the refinement: per pair, four candidate regions of the full shape, all through
:func:`mmpartial.pipeline.localize_pair` with the view step off, the network's threshold mask and no
union (as the CUTS nested table's rows):

* ``network``: the network's mask (``N``); ``dual``: the dual refinement from it (``D``);
* ``zoomout``: ZoomOut on the network's features (``Z``); ``zo_dual``: the dual refinement from ``Z``.

Each gets its fit score (the partial and the full shape normalised as the pipeline does; 300 points,
seed 0). Rules, written before any run:

* ``accept``: ``D`` if ``fit(D) < fit(N)``, else ``N`` (the refinement with a fit acceptance test);
* ``zo_accept``: ``DZ`` if ``fit(DZ) < fit(Z)``, else ``Z`` (dual after ZoomOut, accepted by fit);
* ``best_fit``: the lowest fit of the four (ties to the earlier of N, Z, D, DZ).

Bars on the 64 validation pairs (the 32 nested validation cuts of the SHREC'16 null shapes and the 32
TOSCA pose cuts of seed 2600 of ``proposals_metric.py``; nested fold-0 checkpoint on both; never a CUTS
partial): ``accept`` is adopted if it is at least ``MIN_OVER_NETWORK`` above the network and
``MIN_OVER_DUAL`` above the plain refinement over the 64, and no more than ``MAX_LOSS`` below the
network on either set; ``zo_accept`` / ``best_fit`` (the better one) if at least ``MIN_OVER_ZOOMOUT``
above ZoomOut over the 64 and no more than ``MAX_LOSS`` below it on either set. CUTS (120 shapes,
each fold's nested checkpoint) runs only if one is adopted, and chooses nothing. ``ood`` (the 48
procedural-subject pairs and the 32 distinct noisy pairs of ``pair_sets``, shipped model) is reported
beside it for issue 13's out-of-distribution clause and chooses nothing either.
Per pair: ``dual_fit_acceptance_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import distinct_samples, initializer, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main, validation_gate  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "dual_fit_acceptance_per_pair.jsonl"
SUMMARY = OUT / "dual_fit_acceptance.json"
CANDIDATES = ("network", "zoomout", "dual", "zo_dual")
MIN_OVER_NETWORK, MIN_OVER_DUAL, MIN_OVER_ZOOMOUT, MAX_LOSS = 0.02, 0.01, 0.01, 0.005
SETS = ("validation", "ood", "cuts")


def pairs(which: str):
    """(subset, name, checkpoint, partial, full, gt) of set ``which`` in a fixed order."""
    if which == "validation":
        from experiments.proposals_metric import samples as fit_samples
        from experiments.refine_k import CHECKPOINT

        for name, _, ckpt, partial, full, gt in samples("clean"):
            yield "clean", name, ckpt, partial, full, gt
        for name, partial, full, gt in fit_samples("poses"):
            yield "poses", name, CHECKPOINT, partial, full, gt
    elif which == "ood":
        for sub in ("procedural", "noisy"):
            for name, kind, ckpt, partial, full, gt in distinct_samples(sub):
                yield f"{sub}:{kind}", name, ckpt, partial, full, gt
    else:
        for name, _, ckpt, partial, full, gt in samples("cuts"):
            yield "cuts", name, ckpt, partial, full, gt


def candidates(partial, full, ckpt) -> tuple[dict, dict]:
    """The four candidate masks (module docstring) and their seconds."""
    from mmpartial.pipeline import PipelineConfig, localize_pair

    net = initializer(ckpt)
    base = dict(mask_rule="threshold", union=False, views="off")
    t0 = time.perf_counter()
    z = localize_pair(partial, full, PipelineConfig(second_opinion="off", refine="zoomout", **base), initializer=net)
    t1 = time.perf_counter()
    d = localize_pair(partial, full, PipelineConfig(second_opinion="off", refine="dual", **base), initializer=net)
    t2 = time.perf_counter()
    dz = localize_pair(partial, full, PipelineConfig(init="given", refine="dual", **base), init_mask=z.mask)
    t3 = time.perf_counter()
    masks = {"network": z.start, "zoomout": z.mask, "dual": d.mask, "zo_dual": dz.mask}
    return masks, {"zoomout": t1 - t0, "dual": t2 - t1, "zo_dual": t3 - t2}


def run(which: str, spec: str) -> None:
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.region_fit import RegionFitter
    from mmpartial.scores import iou, trivial_baselines

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for sub, name, ckpt, partial, full, gt in pending(pairs(which), spec, finished, lambda t: (which, t[1])):
            mass = lumped_mass(full.V, full.F)
            masks, seconds = candidates(partial, full, ckpt)
            t0 = time.perf_counter()
            fitter = RegionFitter(*normalize_pair(partial, full)[:2], seed=0)
            fits = {k: fitter.score(m) for k, m in masks.items()}
            seconds["fit"] = time.perf_counter() - t0
            tb = trivial_baselines(gt, mass=mass, F=full.F, V=full.V, seed=0, n_draws=5)
            row = {"set": which, "subset": sub, "name": name, "checkpoint": str(Path(ckpt).relative_to(REPO)),
                   "iou": {k: iou(m, gt, mass) for k, m in masks.items()}, "fit": fits,
                   "area": {k: float(mass[m].sum() / mass.sum()) for k, m in masks.items()},
                   "all_ones_iou": tb["all_ones_iou"], "random_region_iou": tb["random_region_iou"],
                   "seconds": seconds}
            print(json.dumps(row), file=f, flush=True)
            print(which, sub, name, {k: round(v, 3) for k, v in row["iou"].items()},
                  {k: round(v, 4) for k, v in fits.items()}, flush=True)


def choose(row: dict, rule: str) -> str:
    """The candidate that rule ``rule`` keeps for the record ``row``."""
    fit = row["fit"]
    if rule == "accept":
        return "dual" if fit["dual"] < fit["network"] else "network"
    if rule == "zo_accept":
        return "zo_dual" if fit["zo_dual"] < fit["zoomout"] else "zoomout"
    if rule == "best_fit":
        return min(("network", "zoomout", "dual", "zo_dual"), key=lambda k: fit[k])
    return rule  # a candidate by name


def table(rows: list) -> dict:
    """Mean IoUs of the candidates, the rules, the oracle and the baselines over ``rows``."""
    out = {"n": len(rows)}
    for rule in CANDIDATES + ("accept", "zo_accept", "best_fit"):
        out[rule] = float(np.mean([r["iou"][choose(r, rule)] for r in rows]))
    out["oracle"] = float(np.mean([max(r["iou"].values()) for r in rows]))
    out["all_ones"] = float(np.mean([r["all_ones_iou"] for r in rows]))
    out["random_region"] = float(np.mean([r["random_region_iou"] for r in rows]))
    out["dual_kept_by_accept"] = int(sum(choose(r, "accept") == "dual" for r in rows))
    out["zo_dual_kept_by_zo_accept"] = int(sum(choose(r, "zo_accept") == "zo_dual" for r in rows))
    out["median_seconds"] = {k: float(np.median([r["seconds"][k] for r in rows])) for k in rows[0]["seconds"]}
    return out


def verdict(sets: dict) -> dict:
    """The rules of the module docstring on the validation tables ``sets``."""
    v, parts = sets["all"], [sets[k] for k in ("clean", "poses")]
    accept = {"over_network": v["accept"] >= v["network"] + MIN_OVER_NETWORK,
              "over_dual": v["accept"] >= v["dual"] + MIN_OVER_DUAL,
              "each_set": all(p["accept"] >= p["network"] - MAX_LOSS for p in parts)}
    zo = max(("zo_accept", "best_fit"), key=lambda k: v[k])
    after = {"rule": zo, "over_zoomout": v[zo] >= v["zoomout"] + MIN_OVER_ZOOMOUT,
             "each_set": all(p[zo] >= p["zoomout"] - MAX_LOSS for p in parts)}
    return {"accept": accept, "accept_adopted": all(accept.values()), "after_zoomout": after,
            "after_zoomout_adopted": after["over_zoomout"] and after["each_set"]}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/dual_fit_acceptance.py run --set validation|ood|cuts && ... summary",
           "rules": {"accept": "D if fit(D) < fit(N) else N", "zo_accept": "DZ if fit(DZ) < fit(Z) else Z",
                     "best_fit": "the lowest fit of N, Z, D, DZ"},
           "bars": {"min_over_network": MIN_OVER_NETWORK, "min_over_dual": MIN_OVER_DUAL,
                    "min_over_zoomout": MIN_OVER_ZOOMOUT, "max_loss_per_set": MAX_LOSS}, "sets": {}}
    for which in SETS:
        rs = [r for r in rows if r["set"] == which]
        if not rs:
            continue
        groups = {"all": rs}
        for r in rs:
            groups.setdefault(r["subset"], []).append(r)
            if which == "ood":
                groups.setdefault(r["subset"].split(":")[0], []).append(r)
        out["sets"][which] = {k: table(g) for k, g in sorted(groups.items())}
    val = out["sets"].get("validation", {})
    if {"clean", "poses"} <= set(val) and val["all"]["n"] == 64:
        out["verdict"] = verdict(val)
        out["cuts_run_warranted"] = out["verdict"]["accept_adopted"] or out["verdict"]["after_zoomout_adopted"]
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv, sets=SETS,
                            allowed=validation_gate(SUMMARY, "cuts_run_warranted"))


if __name__ == "__main__":
    raise SystemExit(main())
