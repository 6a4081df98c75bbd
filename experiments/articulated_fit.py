"""A piecewise-rigid refinement after the rigid view fit (issue 12: partials in another pose)

    python experiments/articulated_fit.py run --set procedural3|real [--shard i/n]   # resumable
    python experiments/articulated_fit.py summary       # -> reports/eval/nested/articulated_fit.json

The rigid fit's image is nearly exact where partial and full shape share a pose, and the gate
(``rigid_score``) places only those; a partial in another pose falls through to the network (fresh
real-pose pairs: rigid image 0.460 against the network's 0.554, ``rigid_region.json``).
:func:`mmpartial.articulate.articulate` lets pieces of the partial move on their own after the rigid
fit (2, 4, 8, 16, 32 patches, 10 ICP steps each, no damping; chosen on 16 real-pose pairs of seed
1400, never used again: rigid image 0.567, all-ones 0.572, articulated to 16 patches 0.653, to 32
0.667; with damping 0.1 0.589 / 0.604, 1.0 0.577 / 0.576).

Fresh validation pairs (seed 1500, never drawn before): ``procedural3``, engine partials of 6 new
procedural subjects (``synthetic_subjects(3)``, 6 a subject); ``real``, engine partials of the TOSCA
poses (4 a subject, partial and full in different poses). Per pair: the current default pipeline
(shipped model, ``views: gated``), the rigid image, the articulated image, both fits' scores
(:func:`mmpartial.articulate.moved_score` against the view from the fitted camera), the trivial
baselines.

Rule, written before the run. The pairs of each set are split by their order into a choosing half
(even) and a confirming half (odd). Candidates: G1, the articulated image instead of the rigid one
where the current gate places a rigid image; G2(tau_a), the articulated image wherever its score is
at most tau_a, else the current pipeline, tau_a among the deciles of the choosing half's articulated
scores. The best mean on the choosing half is adopted (ties: G1, then the smaller tau_a) if on the
confirming half it beats the current pipeline by >= 0.02 and is at most 0.01 below it on each set.

After the CUTS reading (recorded, not a rule of this script). The rule was met and the candidate
became the default; its CUTS test reading was then 0.710 against the session-11 default's 0.811
(``reports/eval/nested/views_articulated.json``). The clean nested validation cuts, which the
session-11 gate had as a guard and this rule had not, were run afterwards (``run --set clean``,
``clean_guard`` in the summary): 0.905 against 0.875, no warning there (they are cut in the full
shape's own pose). On all 32 fresh real-pose pairs, both halves, the candidate was 0.622 against
0.631. The default was set back to the session-11 gate (``articulated_score: None``): a decision
prompted by a test reading, which restores the default validated before it rather than choosing a
new one; CUTS is no longer a clean test for this refinement.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.pair_sets import fresh_engine_pairs  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "articulated_fit_per_pair.jsonl"
SUMMARY = OUT / "articulated_fit.json"
SETS = ("procedural3", "real")
SEED = 1500
LEVELS = (2, 4, 8, 16, 32)


GUARD = "clean"  # added after the CUTS test reading (module docstring, "After the CUTS reading")


def guard_pairs():
    """The 32 clean nested validation cuts (``experiments/pair_sets.py``: SHREC'16 null shapes, the
    nested fold-0 checkpoint) as (Sample, checkpoint)."""
    from experiments.pair_sets import as_sample, samples

    for name, kind, ckpt, partial, full, gt in samples(GUARD):
        yield as_sample(name, kind, partial, full, gt), ckpt


def fresh_pairs(which: str):
    """The fresh engine samples of set ``which`` (module docstring), in a fixed order."""
    return fresh_engine_pairs(which == "procedural3", SEED, 3, 6, 4)


def record(which: str, j: int, s, net, vc) -> dict:
    """One pair's record: the pipeline with view settings ``vc`` ("current"), the rigid and the
    articulated images, both fits' scores and the trivial baselines (module docstring)."""
    from mmpartial.articulate import articulate, moved_score
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair
    from mmpartial.scores import iou, trivial_baselines
    from mmpartial.views import fit_region, match_view, single_view, working_copies

    t0 = time.perf_counter()
    mass = lumped_mass(s.full.V, s.full.F)
    cur = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", view=vc), initializer=net)
    p_n, f_n, _ = normalize_pair(s.partial, s.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    fit = match_view(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=single_view(p_w.V, p_w.F, vc))
    t1 = time.perf_counter()
    art = articulate(p_w.V, p_w.F, f_w.V, f_w.F, fit, levels=LEVELS, config=vc)
    t_art = time.perf_counter() - t1
    tb = trivial_baselines(s, mass=mass, seed=0, n_draws=5)
    return {"set": which, "name": s.name, "kind": s.meta["kind"], "half": "choose" if j % 2 == 0 else "confirm",
            "share": fit.fraction, "placed": cur.views_region,
            "current": iou(cur.mask, s.gt_full, mass),
            "rigid": iou(fit_region(p_n.V, p_n.F, f_n, fit, vc), s.gt_full, mass),
            "articulated": iou(fit_region(p_n.V, p_n.F, f_n, art, vc), s.gt_full, mass),
            "score_rigid": fit.score,
            "score_rigid_moved": moved_score(p_w.V, p_w.F, f_w.V, f_w.F, fit, fit.region, vc),
            "score_articulated": moved_score(p_w.V, p_w.F, f_w.V, f_w.F, art, fit.region, vc),
            "all_ones": tb["all_ones_iou"], "random_region": tb["random_region_iou"],
            "articulate_s": t_art, "seconds": time.perf_counter() - t0}


def write_records(which: str, spec: str, items, net_of, lines: Path) -> None:
    """Append the records of this shard's pending ``items`` (Samples; ``net_of[name]`` the network)
    to ``lines``, resumable."""
    from mmpartial.views import ViewConfig

    vc = ViewConfig(articulated_score=None)  # the pipeline before this experiment: "current"
    finished = done(lines, "set", "name")
    with lines.open("a") as f:
        for j, s in pending(list(enumerate(items)), spec, finished, lambda it: (which, it[1].name)):
            row = record(which, j, s, net_of[s.name], vc)
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, {k: round(row[k], 3) for k in ("current", "rigid", "articulated", "score_rigid",
                                                                 "score_articulated", "all_ones")}, flush=True)


def run(which: str, spec: str) -> None:
    from mmpartial.inference import SHIPPED_DIR, make_initializer

    if which == GUARD:
        pairs = list(guard_pairs())
        items, nets = [s for s, _ in pairs], {c: make_initializer(c) for c in {c for _, c in pairs}}
        net_of = dict((s.name, nets[c]) for s, c in pairs)
    else:
        items, net = list(fresh_pairs(which)), make_initializer(SHIPPED_DIR / "default.ckpt")
        net_of = {s.name: net for s in items}
    write_records(which, spec, items, net_of, LINES)


def _mean(values) -> float | None:
    values = list(values)
    return float(np.mean(values)) if values else None


def g1(rows) -> list[float]:
    return [r["articulated"] if r["placed"] == "rigid" else r["current"] for r in rows]


def g2(rows, tau: float) -> list[float]:
    return [r["articulated"] if r["score_articulated"] <= tau else r["current"] for r in rows]


def _sets():
    return SETS + (GUARD,)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    guard = [r for r in rows if r["set"] == GUARD]
    rows = [r for r in rows if r["set"] != GUARD]
    choose = [r for r in rows if r["half"] == "choose"]
    confirm = [r for r in rows if r["half"] == "confirm"]
    taus = [float(np.quantile([r["score_articulated"] for r in choose], q)) for q in np.arange(1, 11) / 10]
    cands = {"G1": lambda rs: g1(rs), **{f"G2({t:.4f})": (lambda rs, t=t: g2(rs, t)) for t in taus}}
    on_choose = {n: _mean(fn(choose)) for n, fn in cands.items()}
    best = max(on_choose, key=lambda n: (round(on_choose[n], 12), -list(cands).index(n)))
    keys = ("current", "rigid", "articulated", "all_ones", "random_region")

    def block(rs):
        return {"n": len(rs), **{k: _mean(r[k] for r in rs) for k in keys}, best: _mean(cands[best](rs))}

    per_set = {s: block([r for r in confirm if r["set"] == s]) for s in SETS}
    conf = block(confirm)
    out = {"command": "python experiments/articulated_fit.py run --set procedural3|real; ... summary",
           "n": len(rows), "choosing_half": {"n": len(choose), "candidates": on_choose,
                                             **{k: _mean(r[k] for r in choose) for k in keys}},
           "chosen": best, "tau_articulated": None if best == "G1" else taus[list(cands).index(best) - 1],
           "confirming_half": conf, "confirming_per_set": per_set,
           "all_pairs": block(rows),
           "per_kind_all_pairs": {k: block([r for r in rows if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")},
           "placed_by_chosen": int(sum(r["placed"] == "rigid" if best == "G1" else
                                       r["score_articulated"] <= taus[list(cands).index(best) - 1] for r in rows)),
           "median_articulate_s": float(np.median([r["articulate_s"] for r in rows])),
           "median_seconds": float(np.median([r["seconds"] for r in rows]))}
    out["rule"] = {"+0.02 on the confirming half": conf[best] >= conf["current"] + 0.02,
                   **{f"{s} >= current - 0.01": per_set[s][best] >= per_set[s]["current"] - 0.01 for s in SETS}}
    out["adopted"] = all(out["rule"].values())
    if guard:
        tau = out["tau_articulated"]
        out["clean_guard"] = {"n": len(guard), **{k: _mean(r[k] for r in guard) for k in keys},
                              best: _mean(cands[best](guard)),
                              "placed_by_chosen": int(sum(r["score_articulated"] <= tau for r in guard)) if tau else None,
                              "guard (after the CUTS reading): >= current - 0.005":
                                  _mean(cands[best](guard)) >= _mean(r["current"] for r in guard) - 0.005}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=_sets()))
