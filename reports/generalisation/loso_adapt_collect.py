"""Collect ``loso_adapt.sh``'s records: template adaptation on held-out subjects (a test reading)

    python reports/generalisation/loso_adapt_collect.py [--recipe loso_v7]
    -> reports/generalisation/<recipe>_adapt.json, <recipe>_adapt_per_shape.jsonl

Per pair (the subjects whose two runs are complete): the default pipeline without and with ``--adapt``,
the network alone (expected-IoU mask) of both, whether the view step placed the pair, the adaptation's
seconds, the trivial baselines, and the partiality kind (``runs/ood/<subject>/meta.jsonl``). Means over
all pairs, per kind, per subject and over the pairs the view step does not place.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
KEYS = ("default", "adapted", "network", "network_adapted", "all_ones", "random_region")


def records(run: Path) -> dict:
    return {p.stem: json.loads(p.read_text()) for p in sorted((run / "per_shape").glob("*.json"))}


def rows(recipe: str) -> list:
    out = []
    for sub in sorted((REPO / "runs" / "eval" / f"{recipe}_adapt").glob("*")):
        base, adapted = records(sub / "adapt-false"), records(sub / "adapt-true")
        meta = {m["name"]: m for m in map(json.loads, (REPO / "runs" / "ood" / sub.name / "meta.jsonl").open())}
        if not base or set(base) != set(adapted) or set(base) != set(meta):
            print(f"{sub}: incomplete ({len(base)} / {len(adapted)} of {len(meta)} pairs), left out", file=sys.stderr)
            continue
        for name in sorted(base):
            b, a = base[name], adapted[name]
            out.append({"name": name, "subject": sub.name, "kind": meta[name]["kind"], "default": b["iou"],
                        "adapted": a["iou"], "network": b.get("init_iou"), "network_adapted": a.get("init_iou"),
                        "placed": b.get("views_region"), "adapt_s": a.get("adapt_s"),
                        "all_ones": b["all_ones_iou"], "random_region": b["random_region_iou"],
                        "model_sha256": b["model_sha256"]})
    return out


def mean(rs, key):
    vals = [r[key] for r in rs if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def block(rs) -> dict:
    return {"n": len(rs), **{k: mean(rs, k) for k in KEYS}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--recipe", default="loso_v7")
    a = p.parse_args(argv)
    rs = rows(a.recipe)
    if not rs:
        raise SystemExit(f"no complete subject under runs/eval/{a.recipe}_adapt")
    unplaced = [r for r in rs if r["placed"] is None]
    out = {"command": f"RECIPE={a.recipe} bash reports/generalisation/loso_adapt.sh cat centaur david; "
                      f"python reports/generalisation/loso_adapt_collect.py --recipe {a.recipe}",
           "recipe": a.recipe, "subjects": sorted({r["subject"] for r in rs}), "all": block(rs),
           "not_placed": block(unplaced),
           "per_kind": {k: block([r for r in rs if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")},
           "per_subject": {s: block([r for r in rs if r["subject"] == s]) for s in sorted({r["subject"] for r in rs})},
           "median_adapt_s": float(np.median([r["adapt_s"] for r in rs if r["adapt_s"]]))
           if any(r["adapt_s"] for r in rs) else None,
           "note": "default: the default pipeline (views gated, expected-IoU mask ∪ ZoomOut); adapted: the same with "
                   "--adapt; network*: the expected-IoU mask of the network alone (absent where the view step placed "
                   "the pair). A test reading: nothing was chosen on it."}
    folder = REPO / "reports" / "generalisation"
    (folder / f"{a.recipe}_adapt.json").write_text(json.dumps(out, indent=1) + "\n")
    with (folder / f"{a.recipe}_adapt_per_shape.jsonl").open("w") as f:
        for r in rs:
            print(json.dumps(r), file=f)
    print(json.dumps({k: out[k] for k in ("subjects", "all", "not_placed")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
