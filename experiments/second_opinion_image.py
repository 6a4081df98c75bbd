"""Step 7 with the fitted partial's image instead of the search's region (issues 12 and 13).

    python experiments/second_opinion_image.py run --set earlier|procedural8|real4|clean5 [--shard i/n]
    python experiments/second_opinion_image.py summary   # -> reports/eval/nested/second_opinion_image.json

Step 7 of the pipeline (``second_opinion: proposals``, session 16) keeps the axiomatic search's region
where the partial fits it rigidly, tightly (score <= 0.10) and better than the network's region. On the
pairs where it does, the search's region is right in place but coarse: on session 16's 200 validation
pairs the taken cuts scored 0.75 and the taken holes 0.40-0.79, because a proposal is one smooth
connected blob, with neither the partial's holes nor its exact boundary. A tight rigid fit says more
than "this region": it says where every partial vertex lies. So the variant here:

* ``image``: where step 7 takes the search's region, the region is instead the image of the partial
  moved by the rigid fit that scored the search's region (:func:`mmpartial.pipeline.opinion_region`,
  the view step's :func:`mmpartial.views.fit_region`); the choice of *whether* to take is unchanged.

Pairs (all training side). ``earlier``: session 16's 200 records
(``default_or_proposals{,_gated}_per_pair.jsonl``: procedural6, real, clean3, procedural7, real3,
clean4); only the pairs where step 7 takes can change, so only they are re-run (the search's region
must reproduce its recorded IoU), the others keep their recorded default. Fresh, never drawn before:
``procedural8`` (``synthetic_subjects(8)``, 6 a subject, seed 2900, shipped model), ``real4`` (the real
TOSCA subjects, partial and full in different poses, 4 a subject, seed 2900, shipped model),
``clean5`` (32 null-shape cuts, seed 2400, nested fold-0 checkpoint).

The rule, written before any pair ran: ``image`` replaces ``proposals`` as step 7's default if (a) over
the 200 earlier pairs its mean is at least ``GAIN`` above ``proposals``' and it is at most ``LOSS`` below
on each of the six sets, and (b) the same holds on the 100 fresh pairs (over all, and on each of their
three sets). The earlier pairs chose step 7's bound, so (b) is the clean test. Per pair:
``second_opinion_image_per_pair.jsonl``.

A second question, its rule also written before any fresh pair ran: with the image, a taken pair gains
more than with the search's region, so a looser bound may pay. Every record where the search's region
fits better than the default's, at any score up to ``max(TAUS)``, holds both regions' IoU
(``*_if_better``); the earlier set re-runs those pairs too. ``tau_image`` is the grid value ``TAUS`` of
highest mean ``image`` IoU over the 200 earlier pairs (ties: the smaller); it replaces 0.10 if on the
100 fresh pairs it is at least ``GAIN`` above ``image`` at 0.10 over all and at most ``LOSS`` below on
each of their sets.
"""
from __future__ import annotations

import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments import default_or_proposals as dop  # noqa: E402
from experiments.records import choose_on_grid, done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "second_opinion_image_per_pair.jsonl"
SUMMARY = OUT / "second_opinion_image.json"
EARLIER = {  # set -> (records, seed, procedural seed, clean seed) of session 16
    "procedural6": ("default_or_proposals_per_pair.jsonl", 2700, 6, 2200),
    "real": ("default_or_proposals_per_pair.jsonl", 2700, 6, 2200),
    "clean3": ("default_or_proposals_per_pair.jsonl", 2700, 6, 2200),
    "procedural7": ("default_or_proposals_gated_per_pair.jsonl", 2800, 7, 2300),
    "real3": ("default_or_proposals_gated_per_pair.jsonl", 2800, 7, 2300),
    "clean4": ("default_or_proposals_gated_per_pair.jsonl", 2800, 7, 2300),
}
FRESH = ("procedural8", "real4", "clean5")
SEED, PROCEDURAL_SEED, CLEAN_SEED = 2900, 8, 2400
TAU = 0.10  # step 7's bound (PipelineConfig.second_opinion_fit), unchanged
TAUS = (0.06, 0.07, 0.08, 0.09, 0.10, 0.11, 0.12, 0.14, 0.16, 0.20)
VARIANTS = ("default", "proposals", "image")
GAIN, LOSS = 0.01, 0.005


def earlier_records(which: str) -> list:
    lines = OUT / EARLIER[which][0]
    return [r for r in map(json.loads, lines.open()) if r["set"] == which]


def taken(row: dict, tau: float = TAU) -> bool:
    """Whether step 7 with bound ``tau`` takes the search's region in a record (session 16's or this script's)."""
    f = row["fit"]
    return row["placed"] is None and f is not None and f["proposals"] < f["default"] and f["proposals"] <= tau


def earlier_items():
    """(set, Sample, checkpoint, recorded row) of the earlier pairs where step 7 takes at the largest
    bound ``TAUS`` (so at every one), in a fixed order."""
    for which, (_, seed, pseed, cseed) in EARLIER.items():
        rows = {r["name"]: r for r in earlier_records(which) if taken(r, max(TAUS))}
        if not rows:
            continue
        for s, ckpt in dop.items(which, seed=seed, procedural_seed=pseed, clean_seed=cseed):
            if s.name in rows:
                yield which, s, ckpt, rows[s.name]


def fresh_items(which: str):
    pairs = functools.partial(dop.items, seed=SEED, procedural_seed=PROCEDURAL_SEED, clean_seed=CLEAN_SEED)
    for s, ckpt in pairs(which):
        yield which, s, ckpt, None


def measure(which: str, s, ckpt) -> dict:
    """One record: the pipeline before step 7, then step 7 with either region (one search)."""
    from experiments.pair_sets import initializer

    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair, opinion_region, search_and_fits
    from mmpartial.scores import iou, trivial_baselines

    partial, full, gt = s.partial, s.full, s.gt_full
    mass = lumped_mass(full.V, full.F)
    t0 = time.perf_counter()
    d = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=initializer(ckpt))
    t1 = time.perf_counter()
    rec = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "placed": d.views_region,
           "default": iou(d.mask, gt, mass), "fit": None, "taken": False}
    rec["proposals"] = rec["image"] = rec["default"]
    if d.views_region is None:
        p_n, f_n, _ = normalize_pair(partial, full)
        search, fit_default, fit = search_and_fits(p_n, f_n, d.mask, PipelineConfig())
        rec["fit"] = {"default": float(fit_default), "proposals": float(fit.score)}
        rec["taken"] = taken(rec)
        if taken(rec, max(TAUS)):
            rec["proposals_if_better"] = iou(search, gt, mass)
            rec["image_if_better"] = iou(opinion_region(p_n, f_n, search, fit, PipelineConfig(second_opinion="image")),
                                         gt, mass)
        if rec["taken"]:
            rec["proposals"], rec["image"] = rec["proposals_if_better"], rec["image_if_better"]
    base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
    rec.update(all_ones=base["all_ones_iou"], random_region=base["random_region_iou"],
               seconds={"default": t1 - t0, "step7": time.perf_counter() - t1})
    return rec


def run(which: str, spec: str) -> None:
    finished = done(LINES, "set", "name")
    items = earlier_items() if which == "earlier" else fresh_items(which)
    with LINES.open("a") as f:
        for w, s, ckpt, row in pending(items, spec, finished, lambda t: (t[0], t[1].name)):
            rec = measure(w, s, ckpt)
            if row is not None:  # the search's region must reproduce session 16's record
                rec["recorded"] = {"default": row["default"], "proposals": row["proposals"], "fit": row["fit"]}
            print(json.dumps(rec), file=f, flush=True)
            print(f"{w} {s.name} ({rec['kind']}, placed {rec['placed']}, taken {rec['taken']}): default "
                  f"{rec['default']:.3f}, proposals {rec['proposals']:.3f}, image {rec['image']:.3f}", flush=True)


def earlier_rows(measured: list) -> list:
    """The 200 earlier pairs as records of this script: re-run where step 7 takes, else the recorded default."""
    by_key = {(r["set"], r["name"]): r for r in measured}
    out = []
    for which in EARLIER:
        for r in earlier_records(which):
            if taken(r, max(TAUS)):
                if (which, r["name"]) in by_key:
                    out.append(by_key[(which, r["name"])])
                continue
            v = r["default"]
            out.append({"set": which, "name": r["name"], "kind": r["kind"], "placed": r["placed"], "taken": False,
                        "default": v, "proposals": v, "image": v, "all_ones": r["all_ones"],
                        "random_region": r["random_region"], "fit": r["fit"]})
    return out


def block(rs: list) -> dict:
    t = [r for r in rs if r["taken"]]
    return {"n": len(rs), "taken": len(t), **{k: float(np.mean([r[k] for r in rs])) for k in
                                              VARIANTS + ("all_ones", "random_region")},
            "taken_only": {k: float(np.mean([r[k] for r in t])) for k in VARIANTS} if t else None}


def verdict(rows: list, sets) -> dict | None:
    """Per set and over all, ``image`` against ``proposals`` (module docstring), or None if a set is missing."""
    per = {s: [r for r in rows if r["set"] == s] for s in sets}
    if not all(per.values()):
        return None
    over = block(rows)
    return {"over_all": over["image"] >= over["proposals"] + GAIN,
            "each_set": all(block(rs)["image"] >= block(rs)["proposals"] - LOSS for rs in per.values())}


def part(rows: list, sets) -> dict:
    kinds = sorted({r["kind"] for r in rows})
    return {"all": block(rows) if rows else None,
            "sets": {s: block([r for r in rows if r["set"] == s]) for s in sets if any(r["set"] == s for r in rows)},
            "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in kinds},
            "verdict": verdict(rows, sets)}


def image_at(row: dict, tau: float) -> float:
    """The IoU of step 7 with the image and bound ``tau`` on a record of this script."""
    return row["image_if_better"] if taken(row, tau) else row["default"]


def tau_part(earlier: list, fresh: list) -> dict:
    tau, means = choose_on_grid(TAUS, earlier, image_at)
    out = {"tau_image": tau, "earlier_by_tau": {str(t): m for t, m in means.items()}}
    per = {s: [r for r in fresh if r["set"] == s] for s in FRESH}
    if all(per.values()):
        at = lambda rs, t: float(np.mean([image_at(r, t) for r in rs]))  # noqa: E731
        out["fresh"] = {"image_at_tau": at(fresh, tau), "image_at_0.10": at(fresh, TAU),
                        "sets": {s: {"image_at_tau": at(rs, tau), "image_at_0.10": at(rs, TAU)} for s, rs in per.items()}}
        out["verdict"] = {"over_all": at(fresh, tau) >= at(fresh, TAU) + GAIN,
                          "each_set": all(at(rs, tau) >= at(rs, TAU) - LOSS for rs in per.values())}
        out["adopted"] = tau != TAU and all(out["verdict"].values())
    return out


def measured_rows() -> list:
    """This script's records; the first 38 (run before ``*_if_better`` existed, all taken at 0.10) get
    theirs from ``proposals`` / ``image``, which are the same regions' IoU."""
    rows = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    for r in rows:
        if r["taken"] and "image_if_better" not in r:
            r["proposals_if_better"], r["image_if_better"] = r["proposals"], r["image"]
    return rows


def summary() -> dict:
    measured = measured_rows()
    again = [r for r in measured if "recorded" in r]
    earlier, fresh = earlier_rows(measured), [r for r in measured if r["set"] in FRESH]
    out = {"command": "python experiments/second_opinion_image.py run --set earlier|procedural8|real4|clean5 "
                      "&& ... summary",
           "rule": {"gain_over_all": GAIN, "loss_per_set": LOSS, "tau": TAU},
           "reproduced": {"n": len(again),
                          "largest_proposals_change": max((abs(r["proposals_if_better"] - r["recorded"]["proposals"])
                                                           for r in again if "proposals_if_better" in r), default=None),
                          "taken_differently": sum(r["taken"] != taken(r["recorded"] | {"placed": r["placed"]})
                                                   for r in again)},
           "earlier": part(earlier, tuple(EARLIER)), "fresh": part(fresh, FRESH), "tau": tau_part(earlier, fresh)}
    v = [out["earlier"]["verdict"], out["fresh"]["verdict"]]
    out["adopted"] = None if None in v else all(all(x.values()) for x in v)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=("earlier",) + FRESH))
