"""The loose view fit's camera by consensus of its hypotheses (issue 12)

    python experiments/views_consensus.py run --set humans|procedural11|procedural12|humans2|loso [--shard i/n]
    python experiments/views_consensus.py summary   # -> reports/eval/nested/views_consensus.json

``views_agreement.py`` and ``views_scores.py`` (session 18) found no score that picks a loosely fitted
scan's camera among the view fit's 20 continued hypotheses better than the fit's own lowest score, while
the best hypothesis is far above it (humans 0.464 against 0.281). Those scores judge each hypothesis
alone. Here the hypotheses vote: the region ``r_h`` of each (the full shape's view from its camera) is
compared with every other one, and the choice is the one of highest mean area IoU with the others (the
medoid: the region that maximises the expected IoU if the truth were one of them, each equally likely):

* ``fit``: the lowest fit score (today's choice);
* ``consensus20``: the medoid of all 20 continued fits;
* ``consensus5``: the medoid of the 5 of lowest fit score.

Pairs: ``views_agreement.py``'s sets (``humans``, seed 3300; ``procedural11`` / ``procedural12``, seeds
3100 / 3200; only pairs the view step places by a loose single-view fit count), and ``humans2``: fresh
engine scans of the TOSCA humans (6 a subject, seed 4100, never drawn before). No network runs. The
rule, written before any pair ran: of the two consensus choices, the one of higher mean over the
choosing pairs (``humans``, ``procedural11``, ``procedural12``) is adopted as the view step's choice if
there it is at least ``GAIN`` above ``fit`` and on ``humans2`` at least ``GAIN_CONFIRM`` above it.
``loso`` (the protocol's test scans and mixtures) is a test reading, run after the verdict.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments import views_agreement as va  # noqa: E402
from experiments.records import run_summary_main, verdict_gate  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "views_consensus_per_pair.jsonl"
SUMMARY = OUT / "views_consensus.json"
CHOOSING = ("humans", "procedural11", "procedural12")
SETS = (*CHOOSING, "humans2", "loso")
CHOICES = ("fit", "consensus20", "consensus5")
GAIN, GAIN_CONFIRM = 0.03, 0.02


def pairs(which: str):
    if which != "humans2":
        yield from va.pairs(which)
        return
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects

    real = load_subjects(REPO.parent / "shared" / "data" / "tosca" / "tosca_hires_76.tar.xz", None, 6000,
                         OperatorCache(), subjects=va.HUMANS)
    for s in engine_pairs(real, 6, 4100, kinds=("scan",), settings=PartialitySettings.from_dict(SETTINGS), null_share=0.0):
        yield s.name, s.meta["kind"], None, s.partial, s.full, s.gt_full


def medoid(regions: list, mass: np.ndarray) -> int:
    """Index of the region (n,) bool of highest mean area IoU with the others (ties: the first)."""
    from mmpartial.scores import iou

    k = len(regions)
    M = np.array([[iou(regions[i], regions[j], mass) if i != j else 0.0 for j in range(k)] for i in range(k)])
    return int(np.argmax(M.sum(axis=1) / max(k - 1, 1)))


def measure(name, kind, partial, full, gt) -> dict:
    from experiments.loose_views import loose_fits, record_head
    from experiments.pair_sets import as_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou, trivial_baselines

    lf = loose_fits(partial, full)
    row, early = record_head(lf, name, kind)
    if early is not None:
        return early
    mass, regions = lumped_mass(full.V, full.F), lf.regions
    ious = [iou(r, gt, mass) for r in regions]
    base = trivial_baselines(as_sample(name, kind, partial, full, gt), mass=mass, n_draws=5)
    return {**row, "placed": "view", "ious": ious, "scores": [m.score for m in lf.fits], "fit": ious[0],
            "consensus20": ious[medoid(regions, mass)], "consensus5": ious[medoid(regions[:5], mass)],
            "best": max(ious), "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
            "seconds": time.perf_counter() - lf.started}


def run(which: str, spec: str) -> None:
    from experiments.loose_views import run_set

    run_set(which, spec, LINES, pairs(which), lambda it: measure(it[0], it[1], *it[3:]), (*CHOICES, "best"))


def block(rows: list) -> dict:
    keys = (*CHOICES, "best", "all_ones", "random_region")
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in keys}}


def summary() -> dict:
    rows = [r for r in map(json.loads, LINES.open()) if r["placed"] == "view"]
    per = {s: block([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}
    out = {"command": "python experiments/views_consensus.py run --set SET (humans, procedural11, procedural12, "
                      "humans2) && python experiments/views_consensus.py summary (then --set loso)",
           "per_set": per, "choosing": block([r for r in rows if r["set"] in CHOOSING])}
    c = out["choosing"]
    if c["n"]:
        pick = max(CHOICES[1:], key=lambda k: c[k])
        rule = {f"choosing gain >= {GAIN}": c[pick] - c["fit"] >= GAIN}
        if "humans2" in per:
            rule[f"humans2 gain >= {GAIN_CONFIRM}"] = per["humans2"][pick] - per["humans2"]["fit"] >= GAIN_CONFIRM
        out["pick"], out["rule"] = pick, rule
        out["adopted"] = all(rule.values()) and "humans2" in per
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, allowed=verdict_gate(SUMMARY, "adopted", "loso")))
