"""Collect the nested-protocol CUTS runs (issue 16) into committed records.

    python reports/eval/nested/collect.py [--runs runs/eval/nested] [--train runs/train-nested]

Reads the per-shape JSON of eval.py (``<runs>/<setting>/per_shape/*.json``) and the fold reports of
train.py (``<train>/fold<k>/report.json``); writes, beside this file,

* ``per_shape.jsonl``: one line per shape and setting (shape, class, fold, setting, iou, precision,
  recall, init_iou, refine_cost, seconds, model, model_sha256, all_ones_iou, random_region_iou, ...);
* ``summary.json``: means (all shapes, per fold, per class), the counts derived from the lines
  (refined better / worse than its initial mask, truth cheaper than the result), the training
  reports (validation set, chosen epoch, times) and, under ``previous_protocol``, the numbers of
  ``reports/eval/summary.json`` (checkpoints chosen on the test fold) and ``same_code_rerun``: the
  historical ``checkpoints/fold<k>.ckpt`` through the same settings and code as the nested rows
  (lines with ``"protocol": "test_fold"``), so that a difference is the checkpoint's alone;
  ``selection``: per fold, the network's test IoU of the chosen and of the final epoch (the final
  weights are scored in memory by train.py and not saved: Lightning's ``last.ckpt`` is only written
  when the monitored checkpoint improves), nested and historical.

Every number in summary.json is recomputed from per_shape.jsonl by :func:`summarise`, so a count
quoted elsewhere can be checked with ``python reports/eval/nested/collect.py --check``.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
SETTINGS = ("network-alone", "learned-zoomout", "learned-dual", "learned-dual-nested", "learned-dual-fullres")
FIELDS = ("iou", "precision", "recall", "init_iou", "iou_best_of_sym", "all_ones_iou", "random_region_iou",
          "guarded_iou", "refine_cost", "mask_cost", "gt_mask_cost", "init_mask_cost", "refine_iterations", "init_s",
          "refine_s", "views_region", "view_fit_score")
TIE = 1e-6  # |refined - initial IoU| below this counts as unchanged


def records(runs: Path, protocol: str = "nested", settings=SETTINGS) -> list[dict]:
    rows = []
    for setting in settings:
        folder = runs / setting / "per_shape"
        if not folder.is_dir():
            print(f"collect: {folder}: missing, setting skipped", file=sys.stderr)
            continue
        for path in sorted(folder.glob("*.json")):
            r = json.loads(path.read_text())
            row = {"shape": r["name"], "class": r["cls"], "fold": r["fold"], "setting": setting, "protocol": protocol}
            row.update({k: r.get(k) for k in FIELDS if r.get(k) is not None})
            row.update({"seconds": r.get("total_s"), "model": r.get("model"), "model_sha256": r.get("model_sha256"),
                        "notes": r.get("notes") or []})
            rows.append(row)
    return rows


def check_summary(summary: Path, lines: Path, build) -> int:
    """0 when ``summary``'s "settings" equal ``build`` of the per-shape ``lines`` (JSONL), else 1;
    the ``--check`` of the collectors beside this one."""
    rows = [json.loads(x) for x in lines.read_text().splitlines() if x]
    ok = json.loads(summary.read_text())["settings"] == json.loads(json.dumps(build(rows)))
    print(f"{summary.name} {'matches' if ok else 'does NOT match'} {lines.name}")
    return 0 if ok else 1


def _mean(rows, key):
    vals = [r[key] for r in rows if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def summarise(rows: list[dict], protocol: str = "nested", settings=SETTINGS) -> dict:
    out = {}
    for setting in settings:
        mine = [r for r in rows if r["setting"] == setting and r.get("protocol", "nested") == protocol]
        if not mine:
            continue
        keys = ("iou", "precision", "recall", "init_iou", "iou_best_of_sym", "all_ones_iou", "random_region_iou",
                "guarded_iou")
        s = {"n": len(mine), "mean": {k: _mean(mine, k) for k in keys if _mean(mine, k) is not None},
             "per_fold": {str(f): {"n": len(g), **{k: _mean(g, k) for k in ("iou", "precision", "recall",
                                                                          "all_ones_iou", "random_region_iou")}}
                          for f in sorted({r["fold"] for r in mine})
                          for g in [[r for r in mine if r["fold"] == f]]},
             "per_class_iou": {c: _mean([r for r in mine if r["class"] == c], "iou")
                               for c in sorted({r["class"] for r in mine})},
             "seconds_median": float(np.median([r["seconds"] for r in mine])),
             "models": sorted({(r["model"], r["model_sha256"]) for r in mine})}
        s["per_fold_mean_of_folds_iou"] = float(np.mean([v["iou"] for v in s["per_fold"].values()]))
        if setting != "network-alone" and all(r.get("init_iou") is not None for r in mine):
            d = [r["iou"] - r["init_iou"] for r in mine]
            s["counts"] = {"better_than_init": int(sum(x > TIE for x in d)),
                           "worse_than_init": int(sum(x < -TIE for x in d)),
                           "unchanged": int(sum(abs(x) <= TIE for x in d)), "tie_tolerance": TIE,
                           "better_by_more_than_0.01": int(sum(x > 0.01 for x in d)),
                           "worse_by_more_than_0.01": int(sum(x < -0.01 for x in d))}
        if all(r.get("gt_mask_cost") is not None and r.get("mask_cost") is not None for r in mine):
            s.setdefault("counts", {})["truth_cheaper_than_result"] = int(
                sum(r["gt_mask_cost"] < r["mask_cost"] for r in mine))
        out[setting] = s
    return out


def previous() -> dict:
    path = REPO / "reports" / "eval" / "summary.json"
    old = json.loads(path.read_text())["settings"]
    out = {"source": "reports/eval/summary.json",
           "protocol": "checkpoints/fold<k>.ckpt, chosen by val_iou on the test fold K (configs/train/default.yaml)"}
    for s in (s for s in SETTINGS if s in old):
        m = old[s]["mean"]
        out[s] = {"n": m["n"], **{k: m[k] for k in ("iou", "precision", "recall", "init_iou", "all_ones_iou",
                                                    "random_region_iou")},
                  "per_fold_iou": {f: v["iou"] for f, v in old[s]["per_fold"].items()},
                  "commit": old[s].get("commit")}
    return out


def training(train: Path) -> dict:
    out = {}
    for k in (0, 1, 2):
        path = train / f"fold{k}" / "report.json"
        if not path.is_file():
            continue
        rep = json.loads(path.read_text())
        best = Path(rep.get("best_checkpoint") or "").name
        out[str(k)] = {key: rep.get(key) for key in (
            "validation", "n_validation", "validation_names", "n_train", "n_test", "epochs", "global_step",
            "best_val_iou", "mean_iou", "mean_iou_last_epoch", "fit_s", "precompute_s", "commit")}
        out[str(k)]["best_checkpoint"] = best
        out[str(k)]["exported_checkpoint"] = (Path(rep["exported_checkpoint"]).relative_to(REPO).as_posix()
                                              if rep.get("exported_checkpoint") else None)
        out[str(k)]["recipe"] = (rep.get("config") or {}).get("recipe")
        metrics = train / f"fold{k}" / "version_0" / "metrics.csv"
        if metrics.is_file():  # validation IoU (engine cuts) per validated epoch
            import csv

            out[str(k)]["val_iou_by_epoch"] = {r["epoch"]: float(r["val_iou"]) for r in csv.DictReader(metrics.open())
                                               if r.get("val_iou")}
    return out


def selection(train: dict) -> dict:
    """Per fold: network test IoU of the chosen epoch and of the last one, nested and historical."""
    old = json.loads((REPO / "reports" / "training" / "summary.json").read_text())["folds"]
    out = {}
    for k, t in train.items():
        o = old.get(k, {})
        out[k] = {"nested_chosen": t["best_checkpoint"], "nested_best_val_iou": t["best_val_iou"],
                  "nested_test_iou_chosen": t["mean_iou"], "nested_test_iou_last_epoch": t["mean_iou_last_epoch"],
                  "historical_test_iou_chosen": o.get("mean_iou_at_training"),
                  "historical_test_iou_last_epoch": o.get("mean_iou_last_epoch"),
                  "historical_best_val_iou_is_test_iou": o.get("best_val_iou")}
    if out:
        out["mean"] = {key: float(np.mean([v[key] for v in out.values()])) for key in (
            "nested_test_iou_chosen", "nested_test_iou_last_epoch", "historical_test_iou_chosen",
            "historical_test_iou_last_epoch") if all(v[key] is not None for v in out.values())}
    return out


def git(*args) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True).stdout.strip()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", default=str(REPO / "runs" / "eval" / "nested"))
    p.add_argument("--train", default=str(REPO / "runs" / "train-nested"))
    p.add_argument("--baseline-runs", default=str(REPO / "runs" / "eval" / "nested-baseline"),
                   help="the same settings with the historical checkpoints/fold<k>.ckpt, run by the same code")
    p.add_argument("--redesign-runs", default=str(REPO / "runs" / "eval" / "nested-redesign"),
                   help="the same settings with the design that design.sh's validation chose (redesign.sh)")
    p.add_argument("--check", action="store_true",
                   help="recompute summary.json's settings from the committed per_shape.jsonl and compare")
    args = p.parse_args(argv)
    if args.check:
        rows = [json.loads(line) for line in (HERE / "per_shape.jsonl").read_text().splitlines() if line]
        old = json.loads((HERE / "summary.json").read_text())
        ok = old["settings"] == json.loads(json.dumps(summarise(rows)))
        ok &= old["previous_protocol"].get("same_code_rerun", {}) == json.loads(json.dumps(summarise(rows, "test_fold")))
        ok &= old.get("redesign", {}) == json.loads(json.dumps(summarise(rows, "nested_redesign")))
        print("collect: summary.json matches per_shape.jsonl" if ok else "collect: MISMATCH")
        return 0 if ok else 1
    rows = records(Path(args.runs)) + records(Path(args.baseline_runs), "test_fold")
    if Path(args.redesign_runs).is_dir():
        rows += records(Path(args.redesign_runs), "nested_redesign", SETTINGS[:3])
    (HERE / "per_shape.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    summary = {
        "protocol": ("nested (issue 16): checkpoint of fold K chosen by val_iou on engine plane cuts of the SHREC'16 "
                     "null shapes (configs/train/nested.yaml: seed 2000, 4 per class); no CUTS partial of any fold "
                     "is a validation sample. Test: CUTS fold K, area-weighted IoU on the original full shape."),
        "commands": "bash reports/eval/nested/run.sh",
        "not_run": "multistart-* settings (about 1 h each on the 2-core machine; they use no checkpoint, so the "
                   "protocol change does not touch them: see reports/eval/summary.json)",
        "settings": summarise(rows),
        "previous_protocol": previous(),
        "training": training(Path(args.train)),
        "commit_at_collect": git("rev-parse", "HEAD"),
    }
    summary["change"] = {s: {"iou_new": summary["settings"][s]["mean"]["iou"],
                             "iou_previous": summary["previous_protocol"][s]["iou"],
                             "delta": summary["settings"][s]["mean"]["iou"] - summary["previous_protocol"][s]["iou"]}
                         for s in SETTINGS if s in summary["settings"] and summary["settings"][s]["n"] == 120
                         and s in summary["previous_protocol"]}
    summary["previous_protocol"]["same_code_rerun"] = summarise(rows, "test_fold")
    summary["selection"] = selection(summary["training"])
    summary["redesign"] = summarise(rows, "nested_redesign")
    summary["eval_commits"] = {f"{proto}/{s}": json.loads(f.read_text()).get("commit")
                               for proto, base in (("nested", args.runs), ("test_fold", args.baseline_runs))
                               for s in SETTINGS for f in [Path(base) / s / "summary.json"] if f.is_file()}
    summary["change_same_code"] = {
        s: {"iou_new": summary["settings"][s]["mean"]["iou"],
            "iou_previous_checkpoints_same_code": summary["previous_protocol"]["same_code_rerun"][s]["mean"]["iou"]}
        for s in SETTINGS if s in summary["settings"] and s in summary["previous_protocol"]["same_code_rerun"]}
    (HERE / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({s: v["mean"]["iou"] for s, v in summary["settings"].items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
