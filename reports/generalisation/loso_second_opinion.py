"""Collect ``loso_second_opinion.sh``: step 7 on the leave-one-subject-out test pairs of the subjects run.

    python reports/generalisation/loso_second_opinion.py [--runs runs/eval/loso_second_opinion]

Reads ``<runs>/<subject>/{off,proposals}/per_shape/*.json`` (eval.py, the retrained fifth-recipe model,
the default pipeline without / with step 7) and writes, beside this file,
``loso_second_opinion_per_pair.jsonl`` (one line per pair: subject, kind, both IoUs, whether step 7 took
the search's region, the baselines, and the committed session-11 default-pipeline IoU of the same pair,
``per_shape.jsonl`` setting ``loso_v5_default_gated``, made with session 8's checkpoint of the same
recipe) and ``loso_second_opinion.json`` (means over all, per subject and per kind). Without records
under ``--runs`` the committed per-pair file is summarised again.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
LINES, SUMMARY = HERE / "loso_second_opinion_per_pair.jsonl", HERE / "loso_second_opinion.json"
KEYS = ("off", "proposals", "committed_default", "all_ones_iou", "random_region_iou")


def records(runs: Path) -> list:
    committed = {(r["subject"], r["name"]): r for r in map(json.loads, (HERE / "per_shape.jsonl").open())
                 if r["setting"] == "loso_v5_default_gated"}
    rows = []
    for sub in sorted(p.name for p in runs.iterdir() if p.is_dir()):
        runs_of = {so: {r["name"]: r for r in (json.loads(f.read_text()) for f in (runs / sub / so / "per_shape").glob("*.json"))}
                   for so in ("off", "proposals")}
        for name in sorted(set(runs_of["off"]) & set(runs_of["proposals"])):
            off, on, c = runs_of["off"][name], runs_of["proposals"][name], committed[(sub, name)]
            rows.append({"subject": sub, "name": name, "kind": c["kind"], "off": off["iou"], "proposals": on["iou"],
                         "taken": bool(on.get("second_opinion_taken")), "views_region": on.get("views_region"),
                         "committed_default": c["iou"], "all_ones_iou": off["all_ones_iou"],
                         "random_region_iou": off["random_region_iou"], "model": off["model"]})
    return rows


def means(rows: list) -> dict:
    return {"n": len(rows), "taken": sum(r["taken"] for r in rows),
            **{k: float(np.mean([r[k] for r in rows])) for k in KEYS}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", default=str(REPO / "runs" / "eval" / "loso_second_opinion"))
    a = p.parse_args(argv)
    if Path(a.runs).is_dir():
        rows = records(Path(a.runs))
        LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "bash reports/generalisation/loso_second_opinion.sh cat centaur david dog && bash "
                      "reports/generalisation/loso_second_opinion.sh horse michael && bash "
                      "reports/generalisation/loso_second_opinion.sh victoria wolf && "
                      "python reports/generalisation/loso_second_opinion.py",
           "all": means(rows),
           "per_subject": {s: means([r for r in rows if r["subject"] == s]) for s in sorted({r["subject"] for r in rows})},
           "per_kind": {k: means([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})}}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
