"""The nested re-making of the network design choices (design.sh) -> reports/eval/nested/design.json.

    python reports/eval/nested/design_collect.py

Per design (the shipped one: ``runs/train-nested/fold0``; each alternative:
``runs/train-nested-design/<variant>/fold0``): the validation IoU per epoch on the nested validation
pairs (Lightning's metrics.csv), its best and the epoch of the best. The choice is the design of the
highest best validation IoU; the test fold's IoU is not read.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
RUNS = {"shipped (hks, match score, InfoNCE)": REPO / "runs" / "train-nested" / "fold0",
        "xyz input instead of HKS": REPO / "runs" / "train-nested-design" / "xyz" / "fold0",
        "no match score": REPO / "runs" / "train-nested-design" / "no_match_score" / "fold0",
        "no InfoNCE correspondence loss": REPO / "runs" / "train-nested-design" / "no_infonce" / "fold0"}


def curve(folder: Path) -> dict[int, float]:
    metrics = folder / "version_0" / "metrics.csv"
    if not metrics.is_file():
        return {}
    return {int(r["epoch"]): float(r["val_iou"]) for r in csv.DictReader(metrics.open()) if r.get("val_iou")}


def main() -> int:
    designs = {}
    for name, folder in RUNS.items():
        c = curve(folder)
        if not c:
            continue
        best = max(c, key=c.get)
        designs[name] = {"run": folder.relative_to(REPO).as_posix(), "epochs": len(c), "best_val_iou": c[best],
                         "best_epoch": best, "val_iou_by_epoch": c,
                         "complete": (folder / "report.json").is_file()}
    chosen = max(designs, key=lambda n: designs[n]["best_val_iou"]) if designs else None
    result = {"command": "bash reports/eval/nested/design.sh && python reports/eval/nested/design_collect.py",
              "made_on": "fold 0's training folds (1, 2), configs/train/nested.yaml; validation = 32 engine cuts of "
                         "the SHREC'16 null shapes (seed 2000); no CUTS partial; the test fold is not read",
              "designs": designs, "chosen": chosen,
              "verdict": None if chosen is None else
              ("confirmed" if chosen.startswith("shipped") else "changed")}
    # the folds of the redesign rows (redesign.sh): fold 0 is the design study's own run
    folds = {}
    for k in (0, 1, 2):
        rep = REPO / "runs" / "train-nested-design" / "no_match_score" / f"fold{k}" / "report.json"
        if rep.is_file():
            r = json.loads(rep.read_text())
            folds[str(k)] = {"best_val_iou": r.get("best_val_iou"), "epochs": r.get("epochs"),
                             "best_checkpoint": Path(r.get("best_checkpoint") or "").name, "fit_s": r.get("fit_s")}
    result["redesign_folds_no_match_score"] = folds
    (HERE / "design.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({n: (round(d["best_val_iou"], 3), d["best_epoch"], d["epochs"]) for n, d in designs.items()}),
          "chosen:", chosen)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
