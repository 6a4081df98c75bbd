"""The network path's region: the union of two masks, or one cut of their average? (issue 12)

    python experiments/soft_union.py run --set procedural16|real8|clean9|procedural17|real9|clean10 [--shard i/n]
    python experiments/soft_union.py summary   # -> reports/eval/nested/soft_union.json

For a pair the view step does not place, the default pipeline's region is the expected-IoU mask of the
network's probability ``p`` united with ZoomOut's region ``z``. The union was chosen (session 4,
``mask_rules.json``) because a missed part costs more than a margin; on unseen subjects it is one piece
too large (leave-one-subject-out cuts: area 0.71 of the full shape against the truth's 0.56; precision
0.75, recall 0.92; ``mask_pieces.py`` found no islands to drop). The expected-IoU rule already widens
the mask where ``p`` is spread, and the union widens it again. Variants (``m`` the vertex masses):

* ``union``: today's, ``expected_iou_cut(p) | z``;
* ``soft``: ``expected_iou_cut((p + z) / 2)``: one expected-IoU cut of the two opinions averaged (a
  vertex both hold is certain, one either holds is a coin);
* ``threshold_union``: ``(p >= 0.5) | z``: the union with the accuracy-optimal mask, which does not widen.

Pairs the view step places are recorded as such and keep their region in every variant (step 7 off: it
is measured without it). Sets (training side, never drawn before; :func:`default_or_proposals.items`):
choosing, seed 3900: ``procedural16`` (``synthetic_subjects(16)``, 6 a subject), ``real8`` (the real
TOSCA subjects, partial and full in different poses, 4 a subject; the shipped network trained on other
draws of them), ``clean9`` (32 null-shape cuts, nested fold-0 checkpoint); confirming, seed 4000:
``procedural17``, ``real9``, ``clean10``. The rule, written before any pair ran: of ``soft`` and
``threshold_union`` the one of higher mean over the choosing pairs replaces ``union`` if over the
choosing pairs and, separately, over the confirming pairs it is at least ``GAIN`` above ``union``, and
on each of the six sets at most ``LOSS`` below it. Per pair: ``soft_union_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments import default_or_proposals as dop  # noqa: E402
from experiments.records import done, group_rule, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "soft_union_per_pair.jsonl"
SUMMARY = OUT / "soft_union.json"
CHOOSING = {"procedural16": (3900, 16), "real8": (3900, 16), "clean9": (3900, 16)}
CONFIRMING = {"procedural17": (4000, 17), "real9": (4000, 17), "clean10": (4000, 17)}
SETS = (*CHOOSING, *CONFIRMING)
VARIANTS = ("union", "soft", "threshold_union")
GAIN, LOSS = 0.01, 0.005


def regions(prob: np.ndarray, zoomout: np.ndarray, mass: np.ndarray) -> dict:
    """{variant: (n,) bool} from the network's probability ``prob`` (n,) and ZoomOut's region (n,) bool."""
    from mmpartial.graph import expected_iou_cut

    return {"union": expected_iou_cut(prob, mass) | zoomout,
            "soft": expected_iou_cut(0.5 * (prob + zoomout), mass),
            "threshold_union": (prob >= 0.5) | zoomout}


def run(which: str, spec: str) -> None:
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    seed, procedural_seed = (CHOOSING | CONFIRMING)[which]
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s, ck in pending(dop.items(which, seed, procedural_seed, seed), spec, finished, lambda it: (which, it[0].name)):
            t0 = time.perf_counter()
            res = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off"), initializer=initializer(ck))
            mass = lumped_mass(s.full.V, s.full.F)
            if res.views_region is not None:
                masks = {v: res.mask for v in VARIANTS}
            else:
                masks = regions(res.prob, np.asarray(res.refined.mask, bool), mass)
                if not np.array_equal(masks["union"], res.mask):
                    raise SystemExit(f"{s.name}: the recomputed union differs from the pipeline's region")
            base = trivial_baselines(s, mass=mass, n_draws=5)
            line = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "views_region": res.views_region,
                    **{v: iou(m, s.gt_full, mass) for v, m in masks.items()},
                    **{f"area_{v}": float(mass[m].sum() / mass.sum()) for v, m in masks.items()},
                    "gt_area": float(mass[s.gt_full].sum() / mass.sum()),
                    "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
                    "seconds": time.perf_counter() - t0}
            print(json.dumps(line), file=f, flush=True)
            print(which, s.name, res.views_region, {v: round(line[v], 3) for v in VARIANTS}, flush=True)


def block(rows: list) -> dict:
    keys = (*VARIANTS, "all_ones", "random_region")
    net = [r for r in rows if r["views_region"] is None]
    return {"n": len(rows), "network_path": len(net), **{k: float(np.mean([r[k] for r in rows])) for k in keys},
            "on_network_path": {k: float(np.mean([r[k] for r in net])) for k in (*keys, "gt_area", *(f"area_{v}" for v in VARIANTS))}
            if net else None}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    per = {s: block([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}
    groups = {g: block([r for r in rows if r["set"] in sets]) for g, sets in (("choosing", CHOOSING), ("confirming", CONFIRMING))
              if any(r["set"] in sets for r in rows)}
    out = {"command": "python experiments/soft_union.py run --set SET (each of the six) && python experiments/soft_union.py summary",
           "per_set": per, **groups,
           "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})}}
    if all(s in per for s in CHOOSING):
        pick, rule = group_rule(groups, per, VARIANTS[1:], "union", GAIN, LOSS)
        out["pick"], out["rule"] = pick, rule
        out["adopted"] = all(rule.values()) and all(s in per for s in SETS)
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
