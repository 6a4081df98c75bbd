"""The rigid region only where the rigid fit is tight (issue 12; after ``rigid_region.py``)

    python experiments/rigid_gate.py choose                          # threshold from the first validation pairs
    python experiments/rigid_gate.py run --set procedural2|real [--shard i/n]   # fit scores of the fresh pairs
    python experiments/rigid_gate.py summary                         # -> reports/eval/nested/rigid_gate.json

``rigid_region.py`` found the rigid fit's image far ahead of the current pipeline on fresh procedural
pairs (0.777 against 0.681) and far behind on fresh pairs of the real TOSCA poses (0.448 against
0.550), where the poses differ more: rule not met (+0.018 overall). A rigid fit knows how well it
fits: its score (trimmed 6-D distances both ways, :func:`mmpartial.views.match_view`, unit-area full
shape) is lower where the partial and the full shape are rigidly alike. The gate: the rigid region
where the score is at most tau, the current pipeline elsewhere.

* ``choose`` picks tau on the first validation pairs (the 104 procedural and noisy pairs, whose fit
  scores ``scan_views_per_pair.jsonl`` and rigid regions ``rigid_zoomout_per_pair.jsonl`` hold, with the
  same fit): among the deciles of their scores, the one with the highest mean of the gated pipeline
  (ties: the smaller tau).
* ``run`` recomputes the (deterministic) fit on the fresh pairs of ``rigid_region.py`` for its score.
* Rule, written before ``run``: the gate is adopted if on the fresh pairs it beats the current
  pipeline by >= 0.03 mean, is at most 0.01 below it on the fresh real-pose pairs and on the holes
  pairs, and on the 32 clean nested cuts at most 0.005 below the default.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.records import done, pending  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "rigid_gate_per_pair.jsonl"
SUMMARY = OUT / "rigid_gate.json"
CHOICE = OUT / "rigid_gate_choice.json"
SHARE = 0.85


def first_pairs() -> list[dict]:
    """The 136 first validation pairs: fit score, rigid region's IoU, current pipeline's IoU."""
    sv = {(r["set"], r["name"]): r for r in map(json.loads, (OUT / "scan_views_per_pair.jsonl").open())}
    out = []
    for r in map(json.loads, (OUT / "rigid_zoomout_per_pair.jsonl").open()):
        s = sv[(r["set"], r["name"])]
        cur = s["view"] if s["share"] >= SHARE else s["default"]
        out.append({"set": r["set"], "kind": r["kind"], "score": s["score"], "rigid": r["rigid"], "current": cur})
    return out


def gated(rows, tau):
    return [r["rigid"] if r["score"] <= tau else r["current"] for r in rows]


def choose() -> dict:
    rows = [r for r in first_pairs() if r["set"] in ("procedural", "noisy")]
    scores = np.array([r["score"] for r in rows])
    grid = [float(np.quantile(scores, q)) for q in np.arange(1, 11) / 10]
    means = [float(np.mean(gated(rows, t))) for t in grid]
    best = int(np.argmax(means))  # first maximum: the smaller tau on ties
    out = {"command": "python experiments/rigid_gate.py choose", "n": len(rows), "grid": grid, "means": means,
           "tau": grid[best], "gated": means[best], "current": float(np.mean([r["current"] for r in rows])),
           "rigid": float(np.mean([r["rigid"] for r in rows]))}
    CHOICE.write_text(json.dumps(out, indent=1) + "\n")
    return out


def run(which: str, spec: str) -> None:
    from experiments.rigid_region import fresh_pairs
    from mmpartial.pipeline import normalize_pair
    from mmpartial.views import match_view

    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s in pending(list(fresh_pairs(which)), spec, finished, lambda s: (which, s.name)):
            p_n, f_n, _ = normalize_pair(s.partial, s.full)
            fit = match_view(p_n.V, p_n.F, f_n.V, f_n.F)
            print(json.dumps({"set": which, "name": s.name, "score": fit.score, "share": fit.fraction}), file=f,
                  flush=True)
            print(which, s.name, round(fit.score, 4), flush=True)


def summary() -> dict:
    tau = json.loads(CHOICE.read_text())["tau"]
    scores = {(r["set"], r["name"]): r["score"] for r in map(json.loads, LINES.open())}
    rows = [{**r, "score": scores[(r["set"], r["name"])]} for r in map(json.loads, (OUT / "rigid_region_per_pair.jsonl").open())
            if (r["set"], r["name"]) in scores]
    for r in rows:
        r["gated"] = r["rigid"] if r["score"] <= tau else r["current"]
    clean = [r for r in first_pairs() if r["set"] == "clean"]
    clean_gated = float(np.mean(gated(clean, tau)))
    clean_default = float(np.mean([r["current"] for r in clean]))

    def part(rs):
        return {"n": len(rs), "taken": int(sum(r["score"] <= tau for r in rs)),
                **{k: float(np.mean([r[k] for r in rs])) for k in ("gated", "current", "rigid", "all_ones")}}

    out = {"command": "python experiments/rigid_gate.py choose && ... run --set procedural2 && ... --set real && "
                      "... summary", "tau": tau, "all": part(rows),
           "per_set": {s: part([r for r in rows if r["set"] == s]) for s in ("procedural2", "real")},
           "per_kind": {k: part([r for r in rows if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")},
           "clean_cuts": {"n": len(clean), "gated": clean_gated, "default": clean_default}}
    a, real, holes = out["all"], out["per_set"]["real"], out["per_kind"]["holes"]
    out["passed"] = bool(a["gated"] >= a["current"] + 0.03 and real["gated"] >= real["current"] - 0.01
                         and holes["gated"] >= holes["current"] - 0.01 and clean_gated >= clean_default - 0.005)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["choose", "run", "summary"])
    p.add_argument("--set", choices=["procedural2", "real"], default="procedural2")
    p.add_argument("--shard", default="0/1")
    a = p.parse_args()
    if a.command == "run":
        run(a.set, a.shard)
    else:
        print(json.dumps(choose() if a.command == "choose" else summary(), indent=1))
