"""The rigid gate on coarse meshes: a threshold of its own for fits on densified full shapes (issue 13's density item)

    python experiments/gate_density.py run --set clean|procedural|noisy|clean2|procedural4|real2 [--shard i/n]
    python experiments/gate_density.py summary     # -> reports/eval/nested/gate_density.json

``experiments/union_density.py`` found, on validation, where the default pipeline loses at 10 % of the
vertices: the view step places fewer pairs (73 of 112 at 100 %, 59 at 10 %; the clean nested cuts 22
and 16, their mean 0.907 and 0.811), while the union with the network's mask is not the cause. Session
12 fits coarse meshes on midpoint-densified copies, which removes the sampling part of the fit score
but not the decimation's own error: a correct fit of two independently decimated surfaces scores
higher than at full resolution, and tau (chosen at full resolution) rejects it.

Candidate: ``ViewConfig.rigid_score_densified``, the gate's threshold where the full shape was fitted
on a densified copy (fewer than ``min_full_vertices``), tau elsewhere. Chosen as tau was: among tau
(today's) and the deciles of the choosing pairs' fit scores, the best gated mean (ties: the smaller).

Pairs, all at 10 % of their vertices (both shapes, :func:`mmpartial.data.decimated.decimated_sample`,
as the density study). Choosing: ``clean`` (the 32 clean nested validation cuts, fold-0 nested
checkpoint), ``procedural`` and ``noisy`` (the 80 distinct pairs, shipped model). Confirming, never
used before at 10 %: ``clean2`` (32 new engine cuts of the SHREC'16 null shapes, the nested protocol's
settings with seed 2100, fold-0 nested checkpoint), ``procedural4`` and ``real2`` (the 84 fresh pairs of
``experiments/articulated_tied.py``, seed 1600, shipped model). Per pair: the fit score on the working
copies, the rigid image's IoU, the single-view share and the fitted camera's view's IoU, the network
path (``views: off``), the trivial baselines; the pipeline at any threshold is then
rigid image if score <= threshold, else the view if share >= 0.85, else the network path.

Rule, written before the run: adopt if on the 116 confirming pairs the chosen threshold beats today's
pipeline by >= 0.01 and no confirming set loses more than 0.005. No validation full shape at 100 % is
below ``min_full_vertices`` (``view_density.json``, ``union_density.json``), so full resolution is
unchanged by construction.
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

from experiments.records import done, pending, run_summary_main, write_summary  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "gate_density_per_pair.jsonl"
SUMMARY = OUT / "gate_density.json"
CHOOSE, CONFIRM = ("clean", "procedural", "noisy"), ("clean2", "procedural4", "real2")
SETS = CHOOSE + CONFIRM
FRACTION = 0.1


def clean2():
    """32 new engine cuts of the SHREC'16 null shapes: the nested validation's settings, seed 2100."""
    import dataclasses

    from mmpartial.models.datamodule import nested_validation
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
    data = dataclasses.replace(cfg.data, nested=dataclasses.replace(cfg.data.nested, seed=2100))
    return nested_validation(data, progress=False)


def items(which: str):
    """(Sample, checkpoint) of set ``which`` in a fixed order (module docstring)."""
    from experiments.articulated_tied import fresh_pairs
    from experiments.pair_sets import as_sample, distinct_samples
    from experiments.refine_k import CHECKPOINT

    from mmpartial.inference import SHIPPED_DIR

    if which in ("clean", "procedural", "noisy"):
        for name, kind, ckpt, partial, full, gt in distinct_samples(which):
            yield as_sample(name, kind, partial, full, gt), ckpt
    elif which == "clean2":
        for s in clean2():
            yield s, CHECKPOINT
    else:
        for s in fresh_pairs(which):
            yield s, SHIPPED_DIR / "default.ckpt"


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer

    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig, fit_region, match_view, single_view, view_region, working_copies

    t0 = time.perf_counter()
    d = decimated_sample(s, FRACTION)
    vc = ViewConfig()
    mass = lumped_mass(d.full.V, d.full.F)
    p_n, f_n, _ = normalize_pair(d.partial, d.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    share, camera = single_view(p_w.V, p_w.F, vc)
    fit = match_view(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=(share, camera))
    view = fit.region if f_w is f_n else view_region(f_n.V, f_n.F, fit.camera)
    net = localize_pair(d.partial, d.full, PipelineConfig(second_opinion="off", views="off"), initializer=initializer(ckpt))
    return {"set": which, "name": s.name, "kind": s.meta.get("kind", s.cls),
            "n_vertices": [d.partial.n_vertices, d.full.n_vertices], "densified_full": f_w.n_vertices != f_n.n_vertices,
            "score": fit.score, "share": share,
            "rigid": iou(fit_region(p_n.V, p_n.F, f_n, fit, vc), d.gt_full, mass),
            "view": iou(view, d.gt_full, mass), "network_path": iou(net.mask, d.gt_full, mass),
            "all_ones": iou(np.ones_like(d.gt_full), d.gt_full, mass), "seconds": time.perf_counter() - t0}


def run(which: str, spec: str) -> None:
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s, ckpt in pending(list(items(which)), spec, finished, lambda it: (which, it[0].name)):
            row = record(which, s, ckpt)
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, {k: round(row[k], 3) for k in ("score", "rigid", "view", "network_path")}, flush=True)


def gated(rows, tau_densified: float) -> list[float]:
    """The pipeline's IoU per row with gate threshold ``tau_densified`` where the full shape was fitted
    densified, today's tau elsewhere (module docstring)."""
    from mmpartial.views import ViewConfig

    vc = ViewConfig()
    out = []
    for r in rows:
        t = tau_densified if r["densified_full"] else vc.rigid_score
        out.append(r["rigid"] if r["score"] <= t else r["view"] if r["share"] >= vc.detect_fraction else r["network_path"])
    return out


def summary() -> dict:
    from mmpartial.views import ViewConfig

    tau = ViewConfig().rigid_score
    rows = [json.loads(line) for line in LINES.open()]
    choose = [r for r in rows if r["set"] in CHOOSE]
    confirm = [r for r in rows if r["set"] in CONFIRM]
    grid = sorted({tau, *(float(np.quantile([r["score"] for r in choose], q)) for q in np.arange(1, 11) / 10)})
    means = {t: float(np.mean(gated(choose, t))) for t in grid}
    best = max(grid, key=lambda t: (round(means[t], 12), -t))

    def block(rs):
        if not rs:
            return {"n": 0}
        return {"n": len(rs), "current": float(np.mean(gated(rs, tau))), "chosen": float(np.mean(gated(rs, best))),
                "placed_current": sum(r["score"] <= tau for r in rs), "placed_chosen": sum(r["score"] <= best for r in rs),
                "densified_full": sum(r["densified_full"] for r in rs),
                **{k: float(np.mean([r[k] for r in rs])) for k in ("rigid", "view", "network_path", "all_ones")}}

    out = {"command": "python experiments/gate_density.py run --set ...; ... summary", "fraction": FRACTION,
           "tau": tau, "grid": {f"{t:.4f}": means[t] for t in grid}, "chosen": best,
           "choosing": {**block(choose), **{s: block([r for r in choose if r["set"] == s]) for s in CHOOSE}},
           "confirming": {**block(confirm), **{s: block([r for r in confirm if r["set"] == s]) for s in CONFIRM}},
           "confirming_per_kind": {k: block([r for r in confirm if r["kind"] == k]) for k in ("cut", "holes", "scan", "mixed")}}
    c = out["confirming"]
    rule = {"+0.01 on the confirming pairs": bool(c["n"]) and c["chosen"] >= c["current"] + 0.01,
            **{f"{s} >= current - 0.005": bool(c[s]["n"]) and c[s]["chosen"] >= c[s]["current"] - 0.005 for s in CONFIRM}}
    return write_summary(out, rule, rows, SUMMARY)


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
