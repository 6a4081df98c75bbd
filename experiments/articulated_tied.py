"""The piecewise-rigid refinement tied to the rigid fit's score (issue 12: partials in another pose)

    python experiments/articulated_tied.py run --set procedural4|real2 [--shard i/n]   # resumable
    python experiments/articulated_tied.py summary     # -> reports/eval/nested/articulated_tied.json

Session 12 (``experiments/articulated_fit.py``) took the articulated image wherever its own score was
low; on CUTS that placed 66 of 120 shapes, many wrongly: a free patchwork fits almost anywhere
locally, so its score stays low for a wrong global fit. Its docstring proposed a score a patchwork
cannot lower: the rigid fit's. Here the articulated image is taken only where the *rigid* fit is
nearly tight, i.e. the global placement is already right and only limbs disagree.

Candidates G3(tau_r, tau_a), for pairs the current gate does not place by the rigid image (rigid
score above ``ViewConfig.rigid_score``): the articulated image where the rigid score is at most tau_r
and the articulated score at most tau_a, else the current pipeline; a tight rigid fit keeps its rigid
image. tau_r among the deciles of the choosing pairs' rigid scores above the gate, tau_a among the
deciles of their articulated scores and no limit.

Rule, written before the fresh pairs below were drawn. Choosing pairs: all 68 fresh pairs of session
12 (``articulated_fit_per_pair.jsonl``, sets ``procedural3`` and ``real``, both halves; validation,
never a test set). The best mean there is chosen (ties: smaller tau_r, then smaller tau_a). It is
adopted if, on the fresh pairs drawn here (seed 1600, never drawn before: ``procedural4``, engine
partials of 6 new procedural subjects, ``synthetic_subjects(4)``, 6 a subject; ``real2``, engine
partials of the TOSCA poses, 6 a subject, partial and full in different poses), it beats the current
pipeline by >= 0.02 overall, is at most 0.01 below it on ``procedural4`` and **not below it** on
``real2`` (the set like CUTS, which warned too weakly in session 12), and on the 32 clean nested
validation cuts (session 12's records, ``clean``) at most 0.005 below it.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.articulated_fit import LINES as CHOOSING_LINES  # noqa: E402
from experiments.articulated_fit import write_records  # noqa: E402
from experiments.pair_sets import fresh_engine_pairs  # noqa: E402
from experiments.records import run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "articulated_tied_per_pair.jsonl"
SUMMARY = OUT / "articulated_tied.json"
SETS = ("procedural4", "real2")
SEED = 1600
GATE = 0.0665  # ViewConfig.rigid_score, the current gate


def fresh_pairs(which: str) -> list:
    """The fresh engine samples of set ``which`` (module docstring), in a fixed order."""
    return fresh_engine_pairs(which == "procedural4", SEED, 4, 6, 6)


def run(which: str, spec: str) -> None:
    from mmpartial.inference import SHIPPED_DIR, make_initializer

    items = list(fresh_pairs(which))
    net = make_initializer(SHIPPED_DIR / "default.ckpt")
    write_records(which, spec, items, {s.name: net for s in items}, LINES)


def g3(rows, tau_r: float, tau_a: float) -> list[float]:
    """Per row the IoU of candidate G3(tau_r, tau_a) (module docstring)."""
    return [r["articulated"] if (r["placed"] != "rigid" and r["score_rigid"] <= tau_r
                                 and r["score_articulated"] <= tau_a) else r["current"] for r in rows]


def _mean(values) -> float:
    return float(np.mean(list(values)))


def choose(rows) -> tuple[float, float, dict]:
    """(tau_r, tau_a, {candidate: mean}) chosen on ``rows`` by the rule of the module docstring."""
    loose = [r["score_rigid"] for r in rows if r["placed"] != "rigid"]
    taus_r = [float(np.quantile(loose, q)) for q in np.arange(1, 11) / 10]
    taus_a = [float(np.quantile([r["score_articulated"] for r in rows], q)) for q in np.arange(1, 10) / 10]
    taus_a.append(float("inf"))
    means = {(tr, ta): _mean(g3(rows, tr, ta)) for tr in taus_r for ta in taus_a}
    tr, ta = max(means, key=lambda k: (round(means[k], 12), -k[0], -k[1]))
    return tr, ta, {f"G3({a:.4f}, {b:.4f})": m for (a, b), m in means.items()}


def summary() -> dict:
    old = [json.loads(line) for line in CHOOSING_LINES.open()]
    choosing = [r for r in old if r["set"] in ("procedural3", "real")]
    clean = [r for r in old if r["set"] == "clean"]
    tr, ta, cands = choose(choosing)
    fresh = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    keys = ("current", "rigid", "articulated", "all_ones", "random_region")

    def block(rs):
        if not rs:
            return {"n": 0}
        return {"n": len(rs), **{k: _mean(r[k] for r in rs) for k in keys}, "chosen": _mean(g3(rs, tr, ta)),
                "articulated_taken": sum(r["placed"] != "rigid" and r["score_rigid"] <= tr
                                         and r["score_articulated"] <= ta for r in rs)}

    per_set = {s: block([r for r in fresh if r["set"] == s]) for s in SETS}
    out = {"command": "python experiments/articulated_tied.py run --set procedural4|real2; ... summary",
           "choosing": {"n": len(choosing), "tau_rigid": tr, "tau_articulated": None if np.isinf(ta) else ta,
                        **block(choosing), "candidates": cands},
           "fresh": block(fresh), "fresh_per_set": per_set,
           "fresh_per_kind": {k: block([r for r in fresh if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")},
           "clean_guard": block(clean)}
    if all(per_set[s]["n"] for s in SETS):
        f, c = out["fresh"], out["clean_guard"]
        rule = {"+0.02 on the fresh pairs": f["chosen"] >= f["current"] + 0.02,
                "procedural4 >= current - 0.01": per_set["procedural4"]["chosen"] >= per_set["procedural4"]["current"] - 0.01,
                "real2 >= current": per_set["real2"]["chosen"] >= per_set["real2"]["current"],
                "clean >= current - 0.005": c["chosen"] >= c["current"] - 0.005}
        out["rule"], out["adopted"] = rule, all(rule.values())
        out["median_seconds"] = float(np.median([r["seconds"] for r in fresh]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
