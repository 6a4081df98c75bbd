"""Which rule turns the network's probabilities into a mask? Chosen on training-side validation only.

    python reports/generalisation/mask_rules.py      # after dump_predictions.py validation / test

Rules (``fraction`` = area(partial) / area(full), known from the two meshes in the same units):

* ``threshold``: prob >= 0.5 (the rule of every model so far; empty -> the area cut);
* ``area``: the highest-probability vertices holding ``fraction`` of the area (graph.area_cut);
* ``grow``: the connected region of ``fraction`` of the area grown best-first from the most
  probable vertex (graph.grow_by_score);
* ``area@f`` / ``grow@f``: the same with ``f * fraction``;
* ``expected_iou``: the most probable vertices maximising the expected IoU (graph.expected_iou_cut);
* ``zoomout``: the network's features + ZoomOut (fmaps.py), for reference;
* ``zoomout|expected_iou``: the union of the ZoomOut region and the ``expected_iou`` mask (a hedge:
  where the two disagree, both regions are kept).

The rule is chosen by the mean IoU over the ``validation`` split (the leave-one-subject-out models on
engine pairs of their seven training subjects and on procedural subjects); the ``test`` split (each
model on its held-out subject, runs/ood) is only reported. Writes mask_rules.json (means, per kind,
per split, the choice) and mask_rules_per_shape.jsonl.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mmpartial.graph import area_cut, expected_iou_cut, grow_by_score
from mmpartial.scores import iou, trivial_baselines

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "runs" / "mask_rules"
OUT = REPO / "reports" / "generalisation"
FACTORS = (0.8, 0.9, 1.1)


def rules(d) -> dict[str, np.ndarray]:
    prob, mass, F = d["prob"], d["mass"], d["F"]
    frac = min(float(d["ratio"]), 1.0)
    thr = prob >= 0.5
    out = {"threshold": thr if thr.any() else area_cut(prob, mass, frac),
           "area": area_cut(prob, mass, frac), "grow": grow_by_score(F, prob, mass, frac),
           "expected_iou": expected_iou_cut(prob, mass),
           "zoomout": d["zoomout"], "zoomout|expected_iou": d["zoomout"] | expected_iou_cut(prob, mass),
           "all_ones": np.ones(prob.size, bool)}
    for f in FACTORS:
        out[f"area@{f}"] = area_cut(prob, mass, min(f * frac, 1.0))
        out[f"grow@{f}"] = grow_by_score(F, prob, mass, min(f * frac, 1.0))
    return out


def score_split(split: str) -> list[dict]:
    rows = []
    for path in sorted((RUNS / split).glob("*/*.npz")):
        d = np.load(path)
        gt, mass = d["gt"], d["mass"]
        row = {"split": split, "model": f"loso_{path.parent.name}", "name": path.stem,
               "subject": str(d["subject"]), "kind": str(d["kind"]), "fraction": float(d["ratio"])}
        row.update({k: iou(m, gt, mass) for k, m in rules(d).items()})
        row["random_region"] = trivial_baselines(gt, mass=mass, F=d["F"], V=d["V"], n_draws=5)["random_region_iou"]
        rows.append(row)
    return rows


def means(rows, keys) -> dict:
    out = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    out["n"] = len(rows)
    out["per_kind"] = {kind: {k: float(np.mean([r[k] for r in rows if r["kind"] == kind])) for k in keys}
                       for kind in sorted({r["kind"] for r in rows})}
    return out


def main() -> int:
    result = {"command": "python reports/generalisation/mask_rules.py", "splits": {}}
    all_rows = []
    for split in ("validation", "test"):
        rows = score_split(split)
        if not rows:
            continue
        all_rows += rows
        keys = [k for k in rows[0] if k not in ("split", "model", "name", "subject", "kind", "fraction")]
        result["splits"][split] = means(rows, keys)
        result["splits"][split]["pairs_per_model"] = {m: sum(r["model"] == m for r in rows)
                                                      for m in sorted({r["model"] for r in rows})}
    val = result["splits"].get("validation")
    if val is None:
        raise SystemExit("no validation predictions: run dump_predictions.py validation first")
    candidates = [k for k, v in val.items() if isinstance(v, float)
                  and k not in ("zoomout", "zoomout|expected_iou", "all_ones", "random_region")]
    result["chosen_with_zoomout"] = max(candidates + ["zoomout", "zoomout|expected_iou"], key=lambda k: val[k])
    result["chosen"] = max(candidates, key=lambda k: val[k])
    result["chosen_on"] = "validation split only (training subjects' engine pairs + procedural subjects)"
    (OUT / "mask_rules.json").write_text(json.dumps(result, indent=1))
    (OUT / "mask_rules_per_shape.jsonl").write_text("".join(json.dumps(r) + "\n" for r in all_rows))
    for split, m in result["splits"].items():
        print(split, m["n"], {k: round(v, 3) for k, v in m.items() if isinstance(v, float)})
    print("chosen:", result["chosen"], "with ZoomOut:", result["chosen_with_zoomout"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
