"""Collect ``loose_features.sh``: the default pipeline with session 19's loose-view choice on the test sets.

    python reports/generalisation/loose_features.py names loso SUBJECT | names cuts 1|0.1   # the pairs to run
    python reports/generalisation/loose_features.py collect   # -> loose_features.json, loose_features_per_pair.jsonl

The change acts only where the view step places a pair by a loosely fitted single view
(``views_region == "view"``), so those pairs of the committed default-pipeline records are run again and
every other pair keeps its committed record: the leave-one-subject-out protocol
(``loso_second_opinion_per_pair.jsonl``, column ``proposals``: the default with step 7) and SHREC'16 CUTS
with the nested checkpoints at full resolution and at 10 % of the vertices
(``reports/eval/nested/views_second_opinion{,_10}_per_shape.jsonl``). Means are over all pairs of each
set, before and after, with the trivial baselines of the same pairs. Test readings: nothing is chosen.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
RUNS = REPO / "runs" / "eval" / "loose_features"
LINES, SUMMARY = HERE / "loose_features_per_pair.jsonl", HERE / "loose_features.json"
LOSO = HERE / "loso_second_opinion_per_pair.jsonl"
CUTS = {"1": REPO / "reports/eval/nested/views_second_opinion_per_shape.jsonl",
        "0.1": REPO / "reports/eval/nested/views_second_opinion_10_per_shape.jsonl"}


def _rows(path: Path) -> list:
    return [json.loads(line) for line in path.open()]


def names(which: str, key: str) -> list:
    """The names of the committed records of ``which`` ("loso" with a subject, "cuts" with "1" / "0.1")
    that a loose single view placed."""
    if which == "loso":
        return [r["name"] for r in _rows(LOSO) if r["subject"] == key and r["views_region"] == "view"]
    return [r["shape"] for r in _rows(CUTS[key]) if r["views_region"] == "view"]


def _new(folder: Path) -> dict:
    """{name: eval.py record} of a run folder; a decimated sample's ``_dec<percent>`` suffix dropped, as the
    committed per-shape files name it."""
    recs = (json.loads(f.read_text()) for f in sorted((folder / "per_shape").glob("*.json")))
    return {re.sub(r"_dec\d+$", "", r["name"]): r for r in recs}


def _mean(values) -> float:
    return float(np.mean(list(values)))


def _block(rows: list) -> dict:
    return {"n": len(rows), "before": _mean(r["before"] for r in rows), "after": _mean(r["after"] for r in rows),
            "rerun": sum(r["rerun"] for r in rows), "all_ones": _mean(r["all_ones"] for r in rows),
            "random_region": _mean(r["random_region"] for r in rows)}


def collect() -> dict:
    out_rows = []
    new = {s: _new(RUNS / "loso" / s) for s in sorted({r["subject"] for r in _rows(LOSO)})
           if (RUNS / "loso" / s / "per_shape").is_dir()}
    for r in _rows(LOSO):
        n = new.get(r["subject"], {}).get(r["name"]) if r["views_region"] == "view" else None
        if r["views_region"] == "view" and n is None:
            raise SystemExit(f"{r['subject']}/{r['name']}: not run yet (bash reports/generalisation/loose_features.sh)")
        out_rows.append({"set": "loso", "subject": r["subject"], "name": r["name"], "kind": r["kind"],
                         "views_region": r["views_region"], "before": r["proposals"],
                         "after": n["iou"] if n else r["proposals"], "rerun": n is not None,
                         "all_ones": r["all_ones_iou"], "random_region": r["random_region_iou"]})
    for key, path in CUTS.items():
        runs = _new(RUNS / f"cuts-{key}") if (RUNS / f"cuts-{key}" / "per_shape").is_dir() else {}
        for r in _rows(path):
            n = runs.get(r["shape"]) if r["views_region"] == "view" else None
            if r["views_region"] == "view" and n is None:
                raise SystemExit(f"cuts {key} {r['shape']}: not run yet (bash reports/generalisation/loose_features.sh)")
            out_rows.append({"set": f"cuts-{key}", "subject": r["shape"].split("_")[1], "name": r["shape"],
                             "kind": "cut", "fold": r["fold"], "views_region": r["views_region"], "before": r["iou"],
                             "after": n["iou"] if n else r["iou"], "rerun": n is not None,
                             "all_ones": r["all_ones_iou"], "random_region": r["random_region_iou"]})
    LINES.write_text("".join(json.dumps(r) + "\n" for r in out_rows))
    loso = [r for r in out_rows if r["set"] == "loso"]
    summary = {"command": "bash reports/generalisation/loose_features.sh && python reports/generalisation/loose_features.py collect",
               "loso": {"all": _block(loso),
                        "per_subject": {s: _block([r for r in loso if r["subject"] == s]) for s in sorted({r["subject"] for r in loso})},
                        "per_kind": {k: _block([r for r in loso if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")},
                        "rerun_pairs": _block([r for r in loso if r["rerun"]])}}
    for key in CUTS:
        rows = [r for r in out_rows if r["set"] == f"cuts-{key}"]
        summary[f"cuts-{key}"] = {"all": _block(rows), "rerun_pairs": _block([r for r in rows if r["rerun"]]),
                                  "per_fold": {str(f): _block([r for r in rows if r["fold"] == f]) for f in (0, 1, 2)}}
    summary["cuts_density"] = density(summary)
    SUMMARY.write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def density(summary: dict) -> dict:
    """CUTS at 10 % minus at full resolution, before and after (``summary``'s "cuts-0.1" / "cuts-1" blocks)."""
    a, b = summary["cuts-0.1"]["all"], summary["cuts-1"]["all"]
    return {"before": a["before"] - b["before"], "after": a["after"] - b["after"]}


def main(doc: str, names, collect, argv=None) -> None:
    """``names loso SUBJECT | names cuts 1|0.1`` prints a list for eval.py's ``--names``; ``collect`` prints the summary."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["names"]:
        print("[" + ", ".join(names(argv[1], argv[2])) + "]")
    elif argv[:1] == ["collect"]:
        print(json.dumps(collect(), indent=1))
    else:
        raise SystemExit(doc)


if __name__ == "__main__":
    main(__doc__, names, collect)
