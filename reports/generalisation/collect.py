"""Collect the out-of-distribution evaluations into reports/generalisation/.

    python reports/generalisation/collect.py [--runs runs/eval] [--sets runs/ood] [--out reports/generalisation]

Reads the per-shape records that ``eval.py`` wrote for each setting (``SETTINGS`` below: folder
patterns under ``--runs``, one folder per test subject) and the engine metadata of each test pair
(``--sets/<subject>/meta.jsonl``: kind, area fraction), and writes

* ``per_shape.jsonl``: one line per (setting, pair): subject, kind, IoU, precision, recall, the
  initial IoU, the all-ones and random-region IoU of the same pair, seconds, model;
* ``summary.json``: per setting the mean IoU over all pairs, per subject, per kind and per
  subject x kind, with the baselines on the same pairs, and the pair counts;
* ``cumulative_iou.png``: one curve per setting, baselines dashed.

A setting with no records under ``--runs`` keeps the rows the previous ``per_shape.jsonl`` holds for
it (listed under ``kept``; ``runs/`` is not committed, so a fresh checkout has only the runs made
since), or is left out when there are none (``missing``); validation curves are merged likewise.
``--fresh`` rebuilds from ``--runs`` alone.
"""
from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
# setting -> (folder pattern under --runs with {subject}, what it is)
SETTINGS = {
    "loso_network": ("loso/{subject}/learned-off", "leave-one-subject-out model, network alone"),
    "loso_zoomout": ("loso/{subject}/learned-zoomout", "leave-one-subject-out model + ZoomOut"),
    "loso_dual": ("loso/{subject}/learned-dual", "leave-one-subject-out model + dual refinement"),
    "loso_network_eiou": ("loso/{subject}/learned-off-eiou",
                          "leave-one-subject-out model, network alone, expected-IoU mask rule"),
    "loso_zoomout_eiou_union": ("loso/{subject}/learned-zoomout-eiou-union",
                                "leave-one-subject-out model + ZoomOut, together with the expected-IoU "
                                "network mask (the new default pipeline)"),
    "loso_v2_network": ("loso_v2/{subject}/learned-off",
                        "leave-one-subject-out model, second recipe (WKS, 48 pairs, 3 epochs), network alone"),
    "loso_v2_default": ("loso_v2/{subject}/learned-zoomout-eiou-union",
                        "leave-one-subject-out model, second recipe, the default pipeline"),
    "loso_v3_network": ("loso_v3/{subject}/learned-off",
                        "leave-one-subject-out model, third recipe (null shapes + stretch 0.15), network alone"),
    "loso_v3_default": ("loso_v3/{subject}/learned-zoomout-eiou-union",
                        "leave-one-subject-out model, third recipe, the default pipeline"),
    "loso_v4_network": ("loso_v4/{subject}/learned-off",
                        "leave-one-subject-out model, fourth recipe (third + procedural training subjects; "
                        "cat and david), network alone"),
    "loso_v4_default": ("loso_v4/{subject}/learned-zoomout-eiou-union",
                        "leave-one-subject-out model, fourth recipe, the default pipeline"),
    "loso_v5_network": ("loso_v5/{subject}/learned-off",
                        "leave-one-subject-out model, fifth recipe (third, 12 epochs; all eight subjects), network alone"),
    "loso_v5_default": ("loso_v5/{subject}/learned-zoomout-eiou-union",
                        "leave-one-subject-out model, fifth recipe, the default pipeline"),
    "loso_v6_network": ("loso_v6/{subject}/learned-off",
                        "leave-one-subject-out model, sixth recipe (fifth, width 128; cat, centaur, david), network alone"),
    "loso_v6_default": ("loso_v6/{subject}/learned-zoomout-eiou-union",
                        "leave-one-subject-out model, sixth recipe, the default pipeline"),
    "loso_v7_network": ("loso_v7/{subject}/learned-off",
                        "leave-one-subject-out model, seventh recipe (fifth, per-shape standardised inputs; cat, "
                        "centaur, david), network alone"),
    "loso_v7_default": ("loso_v7/{subject}/learned-zoomout-eiou-union",
                        "leave-one-subject-out model, seventh recipe, the default pipeline"),
    "axiomatic_proposals": ("axiomatic/{subject}/multistart-dual",
                            "the axiomatic search (region proposals, session 10's default; no network, nothing "
                            "trained, so every subject is unseen)"),
    "axiomatic_fit": ("axiomatic-fit/{subject}/multistart-dual",
                      "the axiomatic search since session 15 (region proposals, the best rigid fit of the 10 "
                      "cheapest, refined; no network, nothing trained)"),
    "old_all_network": ("ood-old/{subject}/learned-off",
                        "previous shipped model (all.ckpt, CUTS only; it trained on every subject's CUTS "
                        "partials, so this is not leave-one-subject-out), network alone"),
    "shipped_network": ("ood-shipped/{subject}/learned-off",
                        "new shipped model (engine.ckpt; trained on every subject, other draws and poses), "
                        "network alone"),
}
# composite setting -> (folder pattern of a views-only run, base setting, what it is): the pipeline's
# single-view step (views: single) decides before anything else, so a pair it takes has the views run's
# record and every other pair the base setting's record (the same pipeline with views off)
COMPOSITES = {
    "loso_v5_default_views": ("views/{subject}/none-off", "loso_v5_default",
                              "leave-one-subject-out model, fifth recipe, the default pipeline with the single-view "
                              "step (session 11: scans placed by a rigid fit of camera views, no network)"),
    "loso_v5_default_gated": ("views-gated/{subject}/none-off", "loso_v5_default",
                              "leave-one-subject-out model, fifth recipe, the default pipeline since session 11 "
                              "(views: gated: the rigid fit's image where the fit is tight, a single view's view, "
                              "else the network)"),
    "loso_v5_default_articulated": ("views-articulated/{subject}/none-off", "loso_v5_default",
                                    "leave-one-subject-out model, fifth recipe, the default pipeline since session 12 "
                                    "(the view step with its piecewise-rigid refinement's image where that scores "
                                    "<= 0.0914, coarse meshes densified, else the network)"),
}
BASELINES = ("all_ones_iou", "random_region_iou")
LOSO_RECIPES = ("loso", "loso_v2", "loso_v3", "loso_v4", "loso_v5", "loso_v6", "loso_v7")  # their trainings: runs/<recipe>/train/<s>
LOSO_TRAININGS = tuple(f"{r}/train/" for r in LOSO_RECIPES)


def _mean(rows, key):
    vals = [r[key] for r in rows if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def _table(rows, keys, by):
    out = {}
    for r in rows:
        out.setdefault(by(r), []).append(r)
    return {k: {**{key: _mean(v, key) for key in keys}, "n": len(v)} for k, v in sorted(out.items())}


def load_meta(sets: Path) -> dict:
    meta = {}
    for path in sorted(sets.glob("*/meta.jsonl")):
        for line in path.read_text().splitlines():
            m = json.loads(line)
            meta[m["name"]] = m
    return meta


def load_setting(runs: Path, pattern: str, meta: dict) -> list[dict]:
    rows = []
    for folder in sorted(glob.glob(str(runs / pattern.format(subject="*")))):
        subject = Path(folder).parent.name
        for f in sorted(Path(folder, "per_shape").glob("*.json")):
            r = json.loads(f.read_text())
            m = meta.get(r["name"], {})
            rows.append({"subject": subject, "name": r["name"], "kind": m.get("kind"),
                         "gt_area_fraction": r.get("gt_area_fraction"), "iou": r["iou"],
                         "precision": r.get("precision"), "recall": r.get("recall"),
                         "init_iou": r.get("init_iou"), "all_ones_iou": r.get("all_ones_iou"),
                         "random_region_iou": r.get("random_region_iou"), "total_s": r.get("total_s"),
                         "model": r.get("model"),
                         **{k: r[k] for k in ("single_view", "views_region") if k in r}})
    return rows


def composite(view_rows: list[dict], base_rows: list[dict]) -> list[dict]:
    """The base setting's rows, each replaced by the views run's row of the same pair where the
    view step placed that pair (its record says ``views_region``, or ``single_view`` in the first
    runs); every pair needs both."""
    views = {(r["subject"], r["name"]): r for r in view_rows}
    out = []
    for b in base_rows:
        v = views.get((b["subject"], b["name"]))
        if v is None:
            raise SystemExit(f"composite: no views record for {b['subject']}/{b['name']}; run views.sh first")
        out.append(v if v.get("views_region") or v.get("single_view") else {**b, "single_view": False})
    return out


def previous_rows(path: Path) -> dict:
    """{setting: rows} of an existing ``per_shape.jsonl`` (empty when there is none)."""
    out = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                out.setdefault(r.pop("setting"), []).append(r)
    return out


def validation_curves(runs_root: Path) -> dict:
    """Validation IoU per epoch of every training under ``runs/`` that the protocol used: the design
    study (procedural validation subjects), the shipped recipe and the leave-one-subject-out models
    (engine validation pairs of their training subjects), from Lightning's metrics.csv."""
    import csv

    out = {}
    for metrics in sorted(runs_root.glob("**/foldall/version_0/metrics.csv")):
        rows = [r for r in csv.DictReader(metrics.open()) if r.get("val_iou")]
        name = str(metrics.relative_to(runs_root).parent.parent.parent)
        if not name.startswith(("design/", "train-engine") + LOSO_TRAININGS):
            continue
        out[name] = [{"epoch": int(r["epoch"]), "val_iou": float(r["val_iou"])} for r in rows]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", default=str(REPO / "runs" / "eval"))
    p.add_argument("--sets", default=str(REPO / "runs" / "ood"))
    p.add_argument("--out", default=str(REPO / "reports" / "generalisation"))
    p.add_argument("--fresh", action="store_true", help="rebuild from --runs alone (drop what only the old files hold)")
    a = p.parse_args(argv)
    runs, out = Path(a.runs), Path(a.out)
    meta = load_meta(Path(a.sets))
    keys = ("iou", "precision", "recall") + BASELINES
    summary = {"command": "python reports/generalisation/collect.py", "settings": {}, "missing": [], "kept": []}
    previous = {} if a.fresh else previous_rows(out / "per_shape.jsonl")
    curves, lines = {}, []
    found = {}
    for setting, (pattern, what) in {**SETTINGS, **{k: (v[0], v[2]) for k, v in COMPOSITES.items()}}.items():
        rows = load_setting(runs, pattern, meta)
        if setting in COMPOSITES and rows:
            rows = composite(rows, found.get(COMPOSITES[setting][1], []))
        if not rows and setting in previous:
            rows = previous[setting]
            summary["kept"].append(setting)
        if not rows:
            summary["missing"].append(setting)
            continue
        found[setting] = rows
        for r in rows:
            lines.append(json.dumps({"setting": setting, **r}))
        per_subject = _table(rows, keys, lambda r: r["subject"])
        summary["settings"][setting] = {
            "what": what, "n_pairs": len(rows), **{k: _mean(rows, k) for k in keys},
            "per_subject": per_subject, "per_kind": _table(rows, keys, lambda r: r["kind"]),
            "per_subject_kind": _table(rows, keys, lambda r: f"{r['subject']}/{r['kind']}"),
            "min_subject_iou": min(v["iou"] for v in per_subject.values()),
        }
        curves[setting] = [r["iou"] for r in rows]
        if "all-ones mask" not in curves:
            curves["all-ones mask"] = [r["all_ones_iou"] for r in rows]
            curves["random region"] = [r["random_region_iou"] for r in rows]
    out.mkdir(parents=True, exist_ok=True)
    (out / "per_shape.jsonl").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    curves_v = validation_curves(runs.parent)
    old_curves = out / "validation_curves.json"
    if not a.fresh and old_curves.is_file():
        curves_v = {**json.loads(old_curves.read_text())["curves"], **curves_v}
    best = {name: max(r["val_iou"] for r in rows) for name, rows in curves_v.items() if rows}
    recipes = {}
    for name, v in best.items():
        if name.startswith(LOSO_TRAININGS):
            recipes.setdefault(name.split("/")[0], []).append(v)
    (out / "validation_curves.json").write_text(json.dumps(
        {"note": "val_iou per epoch; design/*: procedural validation subjects (validation: synthetic); "
                 "train-engine* and loso*/*: engine validation pairs of the training subjects (seed 1000; "
                 "loso_v3 and train-engine_v2 with null-shape draws among them, so their val_iou is on other pairs)",
         "best_val_iou": best,
         "mean_best_val_iou_per_recipe": {k: {"mean": float(np.mean(v)), "n": len(v)} for k, v in recipes.items()},
         "curves": curves_v}, indent=1))
    if curves:
        from mmpartial.scores import plot_cumulative_iou

        plot_cumulative_iou(out / "cumulative_iou.png", curves,
                            title="engine partials of unseen subjects (leave-one-subject-out)")
    brief = {k: {m: v[m] for m in ("n_pairs", "iou", "all_ones_iou", "random_region_iou", "min_subject_iou")}
             for k, v in summary["settings"].items()}
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
