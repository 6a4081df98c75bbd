"""Collect the nested-protocol density runs (density.sh) into committed records.

    python reports/eval/nested/density_collect.py [--check]

Writes ``density_per_shape.jsonl`` (one line per shape, setting and density; the 100 % lines of the
network, ZoomOut and dual settings are the nested table's own runs, ``runs/eval/nested``) and
``density.json`` (per setting and density: mean IoU over the shapes present, the baselines, the
shape count, and the drop from 100 % on the same shapes), recomputed from the lines.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(HERE))

from collect import check_summary, records  # noqa: E402  (reports/eval/nested/collect.py)

NAMES = ("network-alone", "learned-zoomout", "learned-dual", "default-pipeline")
PERCENTS = (100, 50, 25, 10)


def base_name(shape: str) -> str:
    """The CUTS shape a (possibly decimated) record is of: eval.py names them ``<shape>_dec<p>``."""
    head, _, tail = shape.rpartition("_dec")
    return head if head and tail.isdigit() else shape


def build(rows: list[dict]) -> dict:
    out = {}
    for name in NAMES:
        full = {r["shape"]: r for r in rows if r["setting"] == f"{name}-100"}
        out[name] = {}
        for p in PERCENTS:
            mine = [r for r in rows if r["setting"] == f"{name}-{p}"]
            if not mine:
                continue
            both = [r for r in mine if base_name(r["shape"]) in full]
            out[name][str(p)] = {
                "n": len(mine), "iou": float(np.mean([r["iou"] for r in mine])),
                "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in mine])),
                "random_region_iou": float(np.mean([r["random_region_iou"] for r in mine])),
                "drop_from_100_same_shapes": (float(np.mean([full[base_name(r["shape"])]["iou"] - r["iou"]
                                                             for r in both])) if both else None)}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true")
    a = p.parse_args(argv)
    if a.check:
        return check_summary(HERE / "density.json", HERE / "density_per_shape.jsonl", build)
    rows = []
    for r in records(REPO / "runs" / "eval" / "nested", "nested", NAMES[:3]):
        rows.append({**r, "setting": f"{r['setting']}-100"})
    rows += records(REPO / "runs" / "eval" / "nested-density", "nested",
                    [f"{n}-{p}" for n in NAMES for p in PERCENTS if not (p == 100 and n in NAMES[:3])])
    (HERE / "density_per_shape.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    result = {"command": "bash reports/eval/nested/density.sh && python reports/eval/nested/density_collect.py",
              "protocol": "nested fold checkpoints (checkpoints/nested_fold<k>.ckpt), all 120 CUTS shapes, the full "
                          "shape decimated to the given % of its vertices (eval.py --decimate)",
              "settings": build(rows)}
    (HERE / "density.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({n: {p: round(v["iou"], 3) for p, v in d.items()} for n, d in result["settings"].items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
