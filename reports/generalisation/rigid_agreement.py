"""Collect ``rigid_agreement.sh``: the default pipeline with session 20's rigid image by feature agreement.

    python reports/generalisation/rigid_agreement.py names loso SUBJECT | names cuts 1|0.1   # the pairs to run
    python reports/generalisation/rigid_agreement.py collect   # -> rigid_agreement.json, rigid_agreement_per_pair.jsonl
    python reports/generalisation/rigid_agreement.py chance    # the features' chance agreement on the placed pairs

The change acts only on a pair the view step leaves to the network path (``views_region`` None), so those
pairs of session 19's default records (``loose_features_per_pair.jsonl``, column ``after``: the
leave-one-subject-out protocol and SHREC'16 CUTS with the nested checkpoints at full resolution and at
10 % of the vertices) are run again and every other pair keeps its record. Means are over all pairs of
each set, before and after, with the trivial baselines of the same pairs; ``placed``: how many re-run
pairs the new branch placed. Test readings: nothing is chosen.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from loose_features import _block, _new, _rows, density, main  # noqa: E402

REPO = HERE.parents[1]
RUNS = REPO / "runs" / "eval" / "rigid_agreement"
BASE = HERE / "loose_features_per_pair.jsonl"
LINES, SUMMARY = HERE / "rigid_agreement_per_pair.jsonl", HERE / "rigid_agreement.json"
SETS = ("loso", "cuts-1", "cuts-0.1")


def names(which: str, key: str) -> list:
    """The names of session 19's default records of ``which`` ("loso" with a subject, "cuts" with "1" /
    "0.1") that the view step left to the network path."""
    want = "loso" if which == "loso" else f"cuts-{key}"
    return [r["name"] for r in _rows(BASE) if r["set"] == want and r["views_region"] is None
            and (which != "loso" or r["subject"] == key)]


def _folder(r: dict) -> Path:
    return RUNS / "loso" / r["subject"] if r["set"] == "loso" else RUNS / r["set"]


def collect() -> dict:
    rows, runs = [], {}
    for r in _rows(BASE):
        n = None
        if r["views_region"] is None:
            f = _folder(r)
            runs.setdefault(f, _new(f) if (f / "per_shape").is_dir() else {})
            n = runs[f].get(r["name"])
            if n is None:
                raise SystemExit(f"{r['set']} {r['name']}: not run yet (bash reports/generalisation/rigid_agreement.sh)")
        rows.append({**{k: r[k] for k in ("set", "subject", "name", "kind", "all_ones", "random_region")},
                     **({"fold": r["fold"]} if "fold" in r else {}), "views_region": n["views_region"] if n else r["views_region"],
                     "before": r["after"], "after": n["iou"] if n else r["after"], "rerun": n is not None})
    LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = {"command": "bash reports/generalisation/rigid_agreement.sh && python reports/generalisation/rigid_agreement.py collect"}
    for s in SETS:
        part = [r for r in rows if r["set"] == s]
        rerun = [r for r in part if r["rerun"]]
        out[s] = {"all": _block(part), "rerun_pairs": _block(rerun),
                  "placed": sum(r["views_region"] == "rigid_features" for r in rerun),
                  "placed_pairs": _block([r for r in rerun if r["views_region"] == "rigid_features"])
                  if any(r["views_region"] == "rigid_features" for r in rerun) else None}
    loso = [r for r in rows if r["set"] == "loso"]
    out["loso"]["per_subject"] = {s: _block([r for r in loso if r["subject"] == s]) for s in sorted({r["subject"] for r in loso})}
    out["loso"]["per_kind"] = {k: _block([r for r in loso if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")}
    for s in ("cuts-1", "cuts-0.1"):
        out[s]["per_fold"] = {str(f): _block([r for r in rows if r["set"] == s and r["fold"] == f]) for f in (0, 1, 2)}
    out["cuts_density"] = density(out)
    if SUMMARY.is_file() and "chance_on_placed" in (old := json.loads(SUMMARY.read_text())):
        out["chance_on_placed"] = old["chance_on_placed"]   # written by ``chance``
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def chance() -> dict:
    """The features' chance agreement (:func:`mmpartial.view_choice.chance_agreement`, each pair with its own
    model, the samples as eval.py loads them) on every pair the new branch placed: the pipeline leaves a pair
    to the network path where chance reaches ``rigid_agreement`` (a guard added after these runs), so these
    records stand as long as none does. Written to the summary under ``chance_on_placed``."""
    import numpy as np

    from mmpartial.evaluation import load_samples, load_settings
    from mmpartial.inference import make_initializer
    from mmpartial.pipeline import normalize_pair
    from mmpartial.view_choice import chance_agreement, vertex_features
    from mmpartial.views import ViewConfig

    placed = [r for r in _rows(LINES) if r["rerun"] and r["views_region"] == "rigid_features"]
    values = []
    for (which, key), group in _groups(placed).items():
        config, argv = (("pairs", ["--root", str(REPO / "runs" / "ood" / key)]) if which == "loso" else
                        ("default", ["--fold", "all", "--decimate", key]))
        cfg = load_settings(REPO / "configs" / "eval" / f"{config}.yaml",
                            argv + ["--names", "[" + ", ".join(r["name"] for r in group) + "]"])
        for s in load_samples(cfg):
            ck = REPO / (f"runs/loso_v5/ckpt/loso_{key}.ckpt" if which == "loso" else f"checkpoints/nested_fold{s.fold}.ckpt")
            p_n, f_n, _ = normalize_pair(s.partial, s.full)
            values.append(chance_agreement(p_n, f_n, *vertex_features(make_initializer(ck, threads=1), s.partial, s.full)))
    out = json.loads(SUMMARY.read_text())
    tau = ViewConfig().rigid_agreement
    out["chance_on_placed"] = {"n": len(values), "expected": len(placed), "max": float(np.max(values)),
                               "median": float(np.median(values)), "at_or_above_tau": int(sum(v >= tau for v in values))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out["chance_on_placed"]


def _groups(rows: list) -> dict:
    """{("loso", subject) | ("cuts", "1" / "0.1"): rows} in a fixed order."""
    out = {}
    for r in rows:
        out.setdefault(("loso", r["subject"]) if r["set"] == "loso" else ("cuts", r["set"].split("-", 1)[1]), []).append(r)
    return out


if __name__ == "__main__":
    if sys.argv[1:2] == ["chance"]:
        print(json.dumps(chance(), indent=1))
    else:
        main(__doc__, names, collect)
