"""Collect ``loso_committed.sh``: the leave-one-subject-out protocol with the committed models.

    python reports/generalisation/loso_committed.py   # -> loso_committed.json, loso_committed_per_pair.jsonl
    python reports/generalisation/loso_committed.py --recipe loso_v8   # -> loso_v8_committed.json, ..._per_pair.jsonl

Per pair, with the committed models (``checkpoints/loso_v5/``): the default pipeline's IoU, the
network's alone (its p >= 0.5 mask) and that mask refined by the dual alignment or by ZoomOut (issue 13's
out-of-distribution line), the trivial baselines, and the default's IoU in session 20's records
(``rigid_agreement_per_pair.jsonl``) beside it, with how many pairs agree within 0.001. Means
over all pairs, per subject and per partiality kind. A test reading: nothing is chosen from it.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from loose_features import _new, _rows  # noqa: E402

REPO = HERE.parents[1]
SETS = REPO / "runs" / "ood"
OLD = HERE / "rigid_agreement_per_pair.jsonl"
RECIPES = ("loso_v5", "loso_v8")


def paths(recipe: str) -> tuple[Path, Path, Path]:
    """(evaluation folder of loso_committed.sh, per-pair lines, summary) of ``recipe``."""
    stem = "loso_committed" if recipe == "loso_v5" else f"{recipe}_committed"
    return REPO / "runs" / "eval" / stem, HERE / f"{stem}_per_pair.jsonl", HERE / f"{stem}.json"
RUNS_OF = ("default", "network", "dual", "zoomout")  # the run folders of loso_committed.sh, per subject
KEYS = (*RUNS_OF, "session20_default", "all_ones", "random_region")


def _block(rows: list) -> dict:
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in KEYS},
            "placed_by_view_step": sum(r["views_region"] is not None for r in rows),
            "same_as_session20": sum(abs(r["default"] - r["session20_default"]) < 1e-3 for r in rows),
            "largest_difference_from_session20": float(max(abs(r["default"] - r["session20_default"]) for r in rows))}


def collect(recipe: str = "loso_v5") -> dict:
    RUNS, LINES, SUMMARY = paths(recipe)
    old = {r["name"]: r for r in _rows(OLD) if r["set"] == "loso"}
    manifest = json.loads((REPO / "checkpoints" / recipe / "MANIFEST.json").read_text())
    rows = []
    for subject in sorted(manifest):
        runs = {k: _new(RUNS / subject / k) for k in RUNS_OF}
        kinds = {m["name"]: m["kind"] for m in map(json.loads, (SETS / subject / "meta.jsonl").open())}
        if any(set(r) != set(kinds) for r in runs.values()):
            raise SystemExit(f"{subject}: not every pair run yet (RECIPE={recipe} bash reports/generalisation/"
                             f"loso_committed.sh {subject})")
        for name in sorted(kinds):
            d = runs["default"][name]
            if {runs[k][name].get("model_sha256") for k in RUNS_OF} != {manifest[subject]["sha256"]}:
                raise SystemExit(f"{subject}/{name}: made with another model than the committed one")
            rows.append({"subject": subject, "name": name, "kind": kinds[name], "views_region": d.get("views_region"),
                         **{k: runs[k][name]["iou"] for k in RUNS_OF},
                         "session20_default": old[name]["after"], "all_ones": d["all_ones_iou"],
                         "random_region": d["random_region_iou"]})
    command = "bash reports/generalisation/loso_committed.sh && python reports/generalisation/loso_committed.py"
    if recipe != "loso_v5":
        command = (f"RECIPE={recipe} bash reports/generalisation/loso_committed.sh && "
                   f"python reports/generalisation/loso_committed.py --recipe {recipe}")
    out = {"command": command, "recipe": recipe,
           "models": {s: manifest[s]["sha256"] for s in sorted(manifest)}, "all": _block(rows),
           "per_subject": {s: _block([r for r in rows if r["subject"] == s]) for s in sorted(manifest)},
           "per_kind": {k: _block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})}}
    LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--recipe", choices=RECIPES, default="loso_v5")
    print(json.dumps(collect(p.parse_args().recipe)["all"], indent=1))
