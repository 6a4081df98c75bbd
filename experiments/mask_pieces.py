"""Does the default pipeline's region carry stray pieces, and does dropping them pay? (issues 12 and 13)

    python experiments/mask_pieces.py run --set procedural13|real5|clean6|procedural14|real6|clean7 [--shard i/n]
    python experiments/mask_pieces.py summary   # -> reports/eval/nested/mask_pieces.json

On the leave-one-subject-out pairs the network path's regions are too large (cuts: area 0.71 of the
full shape against the truth's 0.56; precision 0.75, recall 0.92). The union of the expected-IoU mask
and ZoomOut's region is never cleaned: both can leave islands away from the region (a ZoomOut point
that lands on the wrong limb, a stray high-probability patch), each counted in full against the IoU,
while a connected partial's true region is one piece. Variants of the default pipeline's final region
``m`` (full-shape vertex graph, areas by vertex mass), with ``c`` the partial's number of pieces:

* ``default``: ``m`` as it is;
* ``largest``: the ``c`` largest pieces of ``m`` (by area);
* ``share20``: the pieces of ``m`` of at least 20 % of the largest piece's area.

Pairs (training side, never drawn before), the sets of ``default_or_proposals.py`` at new seeds:
choosing, seed 3400: ``procedural13`` (``synthetic_subjects(13)``, 6 a subject), ``real5`` (the real
TOSCA subjects, partial and full in different poses, 4 a subject), ``clean6`` (32 null-shape cuts,
nested fold-0 checkpoint); confirming, seed 3500: ``procedural14``, ``real6``, ``clean7``. The rule,
written before any pair ran: the variant of higher mean over the choosing pairs is adopted as a
last step of the pipeline if over the choosing pairs and, separately, over the confirming pairs it is
at least ``GAIN`` above ``default`` and on each of the six sets at most ``LOSS`` below it. Per pair:
``mask_pieces_per_pair.jsonl``.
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
LINES = OUT / "mask_pieces_per_pair.jsonl"
SUMMARY = OUT / "mask_pieces.json"
CHOOSING = {"procedural13": (3400, 13), "real5": (3400, 13), "clean6": (3400, 13)}
CONFIRMING = {"procedural14": (3500, 14), "real6": (3500, 14), "clean7": (3500, 14)}
SETS = (*CHOOSING, *CONFIRMING)
VARIANTS = ("default", "largest", "share20")
GAIN, LOSS, SHARE = 0.01, 0.005, 0.2


def pieces(mask: np.ndarray, F: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(labels (n,) of the pieces of ``mask`` (-1 outside), areas of pieces 0..p-1)."""
    from mmpartial.graph import adjacency, components

    lab = components(adjacency(F, mass.size), mask)
    lab = np.where(mask, lab, -1)
    return lab, np.bincount(lab[mask], weights=mass[mask]) if mask.any() else np.zeros(0)


def variant(mask: np.ndarray, F: np.ndarray, mass: np.ndarray, n_partial_pieces: int, which: str) -> np.ndarray:
    """The region of variant ``which`` (module docstring) from the final region ``mask`` (n,) bool."""
    lab, area = pieces(mask, F, mass)
    if which == "default" or area.size <= 1:
        return mask
    if which == "largest":
        keep = np.argsort(-area, kind="stable")[:max(n_partial_pieces, 1)]
    else:
        keep = np.flatnonzero(area >= SHARE * area.max())
    return np.isin(lab, keep)


def items(which: str):
    return dop.items_at(which, CHOOSING | CONFIRMING)


def run(which: str, spec: str) -> None:
    from experiments.pair_sets import initializer
    from mmpartial.graph import adjacency, components
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import localize_pair
    from mmpartial.scores import iou, trivial_baselines

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s, ck in pending(items(which), spec, finished, lambda it: (which, it[0].name)):
            t0 = time.perf_counter()
            res = localize_pair(s.partial, s.full, initializer=initializer(ck))
            mass = lumped_mass(s.full.V, s.full.F)
            c = int(components(adjacency(s.partial.F, s.partial.n_vertices)).max() + 1)
            _, area = pieces(res.mask, s.full.F, mass)
            base = trivial_baselines(s, mass=mass, n_draws=5)
            line = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "model": str(Path(ck).relative_to(REPO)),
                    "views_region": res.views_region, "partial_pieces": c, "mask_pieces": int(area.size),
                    "largest_share": float(area.max() / area.sum()) if area.size else None,
                    **{v: iou(variant(res.mask, s.full.F, mass, c, v), s.gt_full, mass) for v in VARIANTS},
                    "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
                    "seconds": time.perf_counter() - t0}
            print(json.dumps(line), file=f, flush=True)
            print(which, s.name, line["mask_pieces"], {v: round(line[v], 3) for v in VARIANTS}, flush=True)


def block(rows: list) -> dict:
    out = {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in (*VARIANTS, "all_ones", "random_region")}}
    out["several_pieces"] = sum(r["mask_pieces"] > r["partial_pieces"] for r in rows)
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    per_set = {s: block([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}
    groups = {g: [r for r in rows if r["set"] in sets] for g, sets in (("choosing", CHOOSING), ("confirming", CONFIRMING))}
    out = {"command": "python experiments/mask_pieces.py run --set SET (each of the six) && "
                      "python experiments/mask_pieces.py summary",
           "per_set": per_set, **{g: block(rs) for g, rs in groups.items() if rs},
           "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})}}
    if all(s in per_set for s in SETS):
        pick, rule = group_rule({g: out[g] for g in groups}, per_set, VARIANTS[1:], "default", GAIN, LOSS)
        out["pick"], out["rule"], out["adopted"] = pick, rule, all(rule.values())
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
