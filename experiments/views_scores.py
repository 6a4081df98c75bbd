"""Does a piecewise-rigid fit tell a loosely fitted scan's right camera from a wrong one? (issue 12; a diagnosis)

    python experiments/views_scores.py run --set humans|procedural11|procedural12|loso [--shard i/n]
    python experiments/views_scores.py summary   # -> reports/eval/nested/views_scores.json

``views_agreement.py`` measured, on the single-view partials the view step places by a loose fit, how
far the fit's choice among its 20 continued hypotheses is from the best one (humans 0.281 against
0.464; the leave-one-subject-out test scans and mixtures 0.419 against 0.563) and that the network's
region does not pick better. A rigid residual cannot separate a right camera from a wrong one where
the partial's limbs are posed differently: both fit the torso and miss the limbs. Let the limbs move,
and the right hypothesis should fit tightly while a front-for-back one still cannot. Scores of each
continued fit (the lowest chosen; its region is the full shape's view from its camera, as today):

* ``fit``: the view step's own (trimmed 6-D distances, both ways; today's choice);
* ``untrimmed``: the same distances without trimming (a flip's worst-fitting parts are in the tail);
* ``art``: :func:`mmpartial.articulate.moved_score` after :func:`mmpartial.articulate.articulate`
  from the hypothesis (``ViewConfig.articulate_levels`` patches, 2 to 32);
* ``art4``: the same with 2 and 4 patches only (torso and limbs; less freedom to fit a wrong side);
* ``fit+art4``: the rank sum of ``fit`` and ``art4`` (ties by ``fit``).

The pairs and the records' other fields are ``views_agreement.py``'s (same sets and seeds; the
network is not run). Nothing is chosen here: a score at least 0.05 above ``fit`` over the ``humans``
and procedural view-placed pairs together would go to a rule of its own on fresh draws. ``loso`` is a
test reading, run after the summary of the validation sets.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.records import run_summary_main  # noqa: E402
from experiments.views_agreement import pairs  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "views_scores_per_pair.jsonl"
SUMMARY = OUT / "views_scores.json"
SETS = ("humans", "procedural11", "procedural12", "loso")
SCORES = ("fit", "untrimmed", "art", "art4", "fit+art4")


def choose(fits: list, key: str) -> int:
    """Index of the fit that score ``key`` chooses (lowest; a rank sum's ties broken by ``fit``)."""
    if "+" not in key:
        return int(np.argmin([f[key] for f in fits]))
    a, b = key.split("+")
    ra, rb = (np.argsort(np.argsort([f[k] for f in fits], kind="stable"), kind="stable") for k in (a, b))
    return int(np.argmin(ra + rb + 1e-3 * ra))


def measure(name, kind, partial, full, gt) -> dict:
    from experiments.loose_views import loose_fits, record_head
    from mmpartial.articulate import articulate, moved_score
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig

    lf = loose_fits(partial, full)
    row, early = record_head(lf, name, kind)
    if early is not None:
        return early
    vc, untrimmed, p_w, f_w = lf.config, ViewConfig(trim=1.0), lf.p_w, lf.f_w
    mass = lumped_mass(full.V, full.F)
    rows = []
    for m, r in zip(lf.fits, lf.regions):
        art = articulate(p_w.V, p_w.F, f_w.V, f_w.F, m, levels=vc.articulate_levels, config=vc)
        art4 = articulate(p_w.V, p_w.F, f_w.V, f_w.F, m, levels=(2, 4), config=vc)
        rows.append({"iou": iou(r, gt, mass), "fit": m.score,
                     "untrimmed": moved_score(p_w.V, p_w.F, f_w.V, f_w.F, m, m.region, untrimmed),
                     "art": moved_score(p_w.V, p_w.F, f_w.V, f_w.F, art, m.region, vc),
                     "art4": moved_score(p_w.V, p_w.F, f_w.V, f_w.F, art4, m.region, vc)})
    return {**row, "placed": "view", "fits": rows, **{k: rows[choose(rows, k)]["iou"] for k in SCORES},
            "best": max(f["iou"] for f in rows), "seconds": time.perf_counter() - lf.started}


def run(which: str, spec: str) -> None:
    from experiments.loose_views import run_set

    run_set(which, spec, LINES, pairs(which), lambda it: measure(it[0], it[1], *it[3:]), (*SCORES, "best"))


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open() if json.loads(line)["placed"] == "view"]
    block = lambda rs: {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in (*SCORES, "best")}}  # noqa: E731
    out = {"command": "python experiments/views_scores.py run --set humans && ... --set procedural11 && ... "
                      "--set procedural12 && python experiments/views_scores.py summary (then --set loso)",
           "per_set": {s: block([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)},
           "validation": block([r for r in rows if r["set"] != "loso"])}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
