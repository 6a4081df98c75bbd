"""Collect the CUTS run of the default pipeline since session 11 (``views_gated.sh``).

    python reports/eval/nested/views_gated_collect.py [--runs runs/eval/nested-gated/default-pipeline]

Writes ``reports/eval/nested/views_gated_per_shape.jsonl`` (one line per shape: fold, IoU, what placed
it, the trivial baselines, and the previous default pipeline's IoU of the same shape from
``density_per_shape.jsonl``, setting ``default-pipeline-100``) and ``views_gated.json`` (means overall
and per fold, shapes placed by the rigid image or a view); with the 10 % run (``--runs`` + ``-0.1``,
``DECIMATE=0.1 views_gated.sh``) also ``views_gated_10_per_shape.jsonl`` and the drop from 100 % on
the same shapes (paper Fig. 8; the density acceptance of issue 13). Without records under ``--runs`` the
committed per-shape file is summarised again.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
STEM = "views_gated"   # --stem views_articulated: the session-12 candidate's run (views_gated.sh with VIEW, OUT)


def base_name(shape: str) -> str:
    """The CUTS shape a decimated record is of (eval.py names them ``<shape>_dec<p>``)."""
    head, _, tail = shape.rpartition("_dec")
    return head if head and tail.isdigit() else shape


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", default=str(REPO / "runs" / "eval" / "nested-gated" / "default-pipeline"))
    p.add_argument("--stem", default=STEM, help="names of the outputs: STEM.json, STEM_per_shape.jsonl, STEM_10_per_shape.jsonl")
    a = p.parse_args(argv)
    LINES, LINES10, SUMMARY = (HERE / f"{a.stem}{x}" for x in ("_per_shape.jsonl", "_10_per_shape.jsonl", ".json"))
    density = [json.loads(line) for line in (HERE / "density_per_shape.jsonl").open()]
    before = {r["shape"]: r["iou"] for r in density if r["setting"] == "default-pipeline-100"}
    before10 = {base_name(r["shape"]): r["iou"] for r in density if r["setting"] == "default-pipeline-10"}
    files = sorted(Path(a.runs, "per_shape").glob("*.json"))
    if files:
        rows = []
        for f in files:
            r = json.loads(f.read_text())
            rows.append({"shape": r["name"], "fold": r["fold"], "iou": r["iou"], "views_region": r.get("views_region"),
                         "view_fit_score": r.get("view_fit_score"), "before": before[r["name"]],
                         "all_ones_iou": r["all_ones_iou"], "random_region_iou": r["random_region_iou"],
                         "total_s": r["total_s"], "model": r["model"],
                         "second_opinion_taken": r.get("second_opinion_taken")})
        LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    files10 = sorted(Path(a.runs + "-0.1", "per_shape").glob("*.json"))
    if files10:
        rows10 = []
        for f in files10:
            r = json.loads(f.read_text())
            shape = base_name(r["name"])
            rows10.append({"shape": shape, "fold": r["fold"], "iou": r["iou"], "views_region": r.get("views_region"),
                           "before": before10[shape], "all_ones_iou": r["all_ones_iou"],
                           "random_region_iou": r["random_region_iou"], "total_s": r["total_s"], "model": r["model"],
                           "second_opinion_taken": r.get("second_opinion_taken")})
        LINES10.write_text("".join(json.dumps(r) + "\n" for r in rows10))
    rows = [json.loads(line) for line in LINES.open()]
    rows10 = [json.loads(line) for line in LINES10.open()] if LINES10.is_file() else []

    def means(rs):
        return {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in
                                 ("iou", "before", "all_ones_iou", "random_region_iou")}}

    out = {"command": "bash reports/eval/nested/views_gated.sh && python reports/eval/nested/views_gated_collect.py"
                      + ("" if a.stem == STEM else f" (with VIEW, OUT; --stem {a.stem})"),
           "all": means(rows), "per_fold": {str(k): means([r for r in rows if r["fold"] == k]) for k in (0, 1, 2)},
           "placed": {k: sum(r["views_region"] == k for r in rows) for k in ("rigid", "view", "articulated")},
           "placed_rigid": means([r for r in rows if r["views_region"] == "rigid"]) if any(
               r["views_region"] == "rigid" for r in rows) else None,
           "median_s": float(np.median([r["total_s"] for r in rows]))}
    taken = [r for r in rows if r.get("second_opinion_taken")]
    if a.stem != STEM and any(r.get("second_opinion_taken") is not None for r in rows):
        # session 16: against the default of sessions 12-15 (views_gated_per_shape.jsonl), same shapes
        prev = {r["shape"]: r["iou"] for r in map(json.loads, (HERE / f"{STEM}_per_shape.jsonl").open())}
        out["second_opinion"] = {"taken": len(taken), "previous_default_iou": float(np.mean([prev[r["shape"]] for r in rows])),
                                 "taken_iou": float(np.mean([r["iou"] for r in taken])) if taken else None,
                                 "taken_previous_iou": float(np.mean([prev[r["shape"]] for r in taken])) if taken else None}
    if rows10:
        full = {r["shape"]: r["iou"] for r in rows}
        out["ten_percent"] = {**means(rows10), "placed": {k: sum(r["views_region"] == k for r in rows10)
                                                          for k in ("rigid", "view")},
                              "drop_from_100_same_shapes": float(np.mean([full[r["shape"]] - r["iou"] for r in rows10])),
                              "before_drop_from_100_same_shapes": float(np.mean([before[r["shape"]] - r["before"]
                                                                                 for r in rows10]))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
