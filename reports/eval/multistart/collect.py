"""Collect the multi-start CUTS runs (issues 13 and 16) into committed records.

    python reports/eval/multistart/collect.py [--runs runs/eval/multistart] [--check]

Reads eval.py's per-shape JSON (``<runs>/<setting>/per_shape/*.json``, made by ``run.sh`` beside this
file) and writes, beside this file, ``per_shape.jsonl`` (one line per shape and setting: shape, class,
fold, setting, iou, precision, recall, iou_best_of_sym, refine cost, the binary-mask cost of the
result and of the ground truth, seconds, baselines) and ``summary.json`` (means, per fold, per class,
median seconds and ``truth_cheaper_than_result``: shapes whose ground-truth region costs less than the
chosen one, so the search and not the cost failed there), recomputed from the lines by the nested
collector's ``summarise``; ``--check`` recomputes and compares. A setting is in the summary once its
folder exists; ``complete`` says whether it has all 120 shapes. A setting with no folder under
``--runs`` keeps the rows the committed ``per_shape.jsonl`` holds for it (listed under ``kept``;
``runs/`` is not committed); ``--fresh`` rebuilds from ``--runs`` alone.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(HERE.parent / "nested"))

from collect import check_summary, records, summarise  # noqa: E402  (reports/eval/nested/collect.py)

SETTINGS = ("multistart-dual", "multistart-lbo", "multistart-si", "multistart-dual-full", "multistart-lbo-full",
            "multistart-si-full", "multistart-dual-wide", "proposals-dual", "proposals-lbo", "proposals-si",
            "proposals-dual-gated", "proposals-fit-dual", "proposals-fit-lbo", "proposals-fit-si",
            "proposals-fit-dual-gated")
SEARCH = {
    "multistart-dual": "RefineConfig defaults: 41 starts screened 5 iterations, the best 2 continued 80, SHOT selection",
    "multistart-lbo": "as multistart-dual, mode lbo (40 LBO eigenvalues)",
    "multistart-si": "as multistart-dual, mode si (40 SI eigenvalues)",
    "multistart-dual-full": "every one of the 41 starts optimised until the stopping rule (or 150 iterations), SHOT selection",
    "multistart-lbo-full": "as multistart-dual-full, mode lbo (40 LBO eigenvalues)",
    "multistart-si-full": "as multistart-dual-full, mode si (40 SI eigenvalues)",
    "multistart-dual-wide": "41 starts screened 10 iterations, the best 6 continued 80, SHOT selection",
    "proposals-dual": "region proposals (session 10 default): 200 binary regions ranked by cost, the cheapest 8 refined, "
                      "the lowest final cost",
    "proposals-lbo": "as proposals-dual, mode lbo (40 LBO eigenvalues)",
    "proposals-si": "as proposals-dual, mode si (40 SI eigenvalues)",
    "proposals-dual-gated": "the gated rigid view step first (the pipeline's views: gated, as `mmpartial localize "
                            "--init multistart` ran it in session 13), then proposals-dual for the shapes it does not place",
    "proposals-fit-dual": "region proposals (session 15 default): of the 10 cheapest by cost, the one the partial fits "
                          "best rigidly (mmpartial/region_fit.py), refined",
    "proposals-fit-lbo": "as proposals-fit-dual, mode lbo (40 LBO eigenvalues)",
    "proposals-fit-si": "as proposals-fit-dual, mode si (40 SI eigenvalues)",
    "proposals-fit-dual-gated": "the gated rigid view step first, then proposals-fit-dual (what `mmpartial localize "
                                "--init multistart` runs since session 15)",
}


def build(rows: list[dict]) -> dict:
    present = [s for s in SETTINGS if any(r["setting"] == s for r in rows)]
    out = summarise(rows, "axiomatic", present)
    for s, v in out.items():
        v["search"] = SEARCH[s]
        v["complete"] = v["n"] == 120
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", default=str(REPO / "runs" / "eval" / "multistart"))
    p.add_argument("--check", action="store_true")
    p.add_argument("--fresh", action="store_true", help="rebuild from --runs alone (default: keep the committed "
                                                          "rows of settings with no runs there)")
    a = p.parse_args(argv)
    if a.check:
        return check_summary(HERE / "summary.json", HERE / "per_shape.jsonl", build)
    rows = records(Path(a.runs), "axiomatic", SETTINGS)
    fresh = {r["setting"] for r in rows}
    lines = HERE / "per_shape.jsonl"
    kept = [r for r in map(json.loads, lines.open()) if r["setting"] not in fresh] if lines.is_file() and not a.fresh \
        else []
    rows = sorted(kept + rows, key=lambda r: (SETTINGS.index(r["setting"]), r["shape"]))
    lines.write_text("".join(json.dumps(r) + "\n" for r in rows))
    previous = json.loads((HERE / "summary.json").read_text()).get("eval_commits", {}) if kept else {}
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
    summary = {"protocol": "SHREC'16 CUTS, all 120 partial shapes (3 folds); axiomatic: no network, no checkpoint; "
                           "area-weighted IoU on the original full shape",
               "commands": "bash reports/eval/multistart/run.sh && python reports/eval/multistart/collect.py",
               "settings": build(rows),
               "eval_commits": {**{s: c for s, c in previous.items() if s not in fresh},
                                **{s: json.loads(f.read_text()).get("commit") for s in SETTINGS
                                   for f in [Path(a.runs) / s / "summary.json"] if f.is_file()}},
               "kept": sorted({r["setting"] for r in kept}),
               "commit_at_collect": commit.strip()}
    (HERE / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({s: (v["n"], round(v["mean"]["iou"], 3)) for s, v in summary["settings"].items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
