"""Does the dual-spectra cost know which region is right? (issue 13, item 4)

    python reports/refinement/cost_vs_truth.py            # writes cost_vs_truth.json beside this file
    python reports/refinement/cost_vs_truth.py --check    # recompute and compare

Reads the committed per-shape records of the nested CUTS evaluation
(``reports/eval/nested/per_shape.jsonl``, made by ``bash reports/eval/nested/run.sh`` and
``redesign.sh``): every dual refinement from a network mask, with the cost of three binary masks,
each as a step potential at the working resolution (:meth:`mmpartial.align.Refiner.mask_cost`):
the network's initial mask (``init_mask_cost``), the refined mask (``mask_cost``) and the ground
truth (``gt_mask_cost``). Per setting it counts

* ``refined_cheaper_than_initial``: the optimiser lowered the cost (it did its job);
* ``truth_cheaper_than_refined``: a cheaper region existed and the search missed it (a search failure);
  the complement is a *model* failure: the cost prefers a region that is not the truth;
* ``p_gain_if_cheaper`` / ``p_gain_if_not``: how often the IoU rose, split by whether the cost fell
  (the safeguard's acceptance test is this split);
* ``spearman_cost_ratio_vs_gain``: rank correlation of ``log(mask_cost / init_mask_cost)`` with the
  IoU change (negative would mean "a larger cost drop, a larger gain").

Nothing is chosen here: it is a diagnosis on test folds, reported as such.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
RECORDS = REPO / "reports" / "eval" / "nested" / "per_shape.jsonl"
OUT = HERE / "cost_vs_truth.json"
sys.path.insert(0, str(RECORDS.parent))

from collect import check_summary  # noqa: E402  (reports/eval/nested/collect.py)

SETTINGS = {  # (protocol, setting) of the records -> label
    ("test_fold", "learned-dual"): "historical checkpoints + dual (default settings)",
    ("nested", "learned-dual"): "nested checkpoints + dual (default settings)",
    ("nested", "learned-dual-nested"): "nested checkpoints + dual (settings re-chosen on nested validation)",
    ("nested_redesign", "learned-dual"): "nested design choice (no match score) + dual (default settings)",
}
TIE = 1e-6  # an IoU change below this counts as no gain


def diagnose(rows: list[dict]) -> dict:
    """The counts of the module docstring for one setting's rows (each with iou, init_iou and the
    three mask costs)."""
    iou = np.array([r["iou"] for r in rows])
    init = np.array([r["init_iou"] for r in rows])
    c_init = np.array([r["init_mask_cost"] for r in rows])
    c_ref = np.array([r["mask_cost"] for r in rows])
    c_gt = np.array([r["gt_mask_cost"] for r in rows])
    gain = iou - init > TIE
    cheaper = c_ref < c_init
    rho = spearmanr(np.log(c_ref / c_init), iou - init).statistic
    return {
        "n": len(rows),
        "iou": float(iou.mean()),
        "init_iou": float(init.mean()),
        "guarded_iou": float(np.where(cheaper, iou, init).mean()),
        "refined_cheaper_than_initial": int(cheaper.sum()),
        "truth_cheaper_than_initial": int((c_gt < c_init).sum()),
        "truth_cheaper_than_refined": int((c_gt < c_ref).sum()),
        "iou_gain": int(gain.sum()),
        "p_gain_if_cheaper": float(gain[cheaper].mean()) if cheaper.any() else None,
        "p_gain_if_not": float(gain[~cheaper].mean()) if (~cheaper).any() else None,
        "spearman_cost_ratio_vs_gain": float(rho),
    }


def build(rows: list[dict]) -> dict:
    out = {}
    for (protocol, setting), label in SETTINGS.items():
        mine = [r for r in rows if r.get("protocol") == protocol and r["setting"] == setting
                and r.get("init_mask_cost") is not None]
        if mine:
            out[f"{protocol}/{setting}"] = {"label": label, **diagnose(mine)}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="recompute from the records and compare")
    args = p.parse_args(argv)
    if args.check:
        return check_summary(OUT, RECORDS, build)
    rows = [json.loads(x) for x in RECORDS.read_text().splitlines() if x]
    settings = json.loads(json.dumps(build(rows)))
    OUT.write_text(json.dumps({
        "command": "python reports/refinement/cost_vs_truth.py",
        "records": str(RECORDS.relative_to(REPO)),
        "note": "mask costs are the refinement's cost of binary masks as step potentials at the working "
                "resolution (1500 vertices); CUTS test folds, a diagnosis only (nothing chosen on it)",
        "settings": settings,
    }, indent=1) + "\n")
    for k, v in settings.items():
        print(k, {kk: (round(vv, 3) if isinstance(vv, float) else vv) for kk, vv in v.items() if kk != "label"})
    return 0


if __name__ == "__main__":
    sys.exit(main())
