"""Coarse meshes: should a tight fit on a densified full shape also need the network's agreement? (issue 13, density)

    python experiments/density_agreement.py run --set dev [--shard i/n]
    python experiments/density_agreement.py summary     # -> reports/eval/nested/density_agreement.json

At 10 % of the vertices the view step fits the full shape on a densified copy and places a pair by the
fitted partial's image where the fit scores at most ``rigid_score_densified`` (0.0989, session 13),
looser than full resolution's 0.0665. On the training side that gate places wrong fits too:
``gate_density_per_pair.jsonl`` (session 13) has 17 of the 76 procedural pairs it places at 10 % with
an image below 0.4 IoU (none of the clean or noisy ones). Session 20's gate for *loose* fits asks the
network's features to agree along the fit's map (cosine >= ``rigid_agreement`` 0.488); the question
here is whether the same test, with the same threshold, tells the wrong tight fits on densified copies
from the right ones.

``dev`` (a look, no rule: it decides only whether a study is worth its pairs): the pairs of
gate_density's choosing sets (``clean``, ``procedural``, ``noisy``; session 13 chose its threshold on
them) that the densified gate places at 10 %. Per pair: the fit score, the feature agreement along the
best fit's map and the features' chance agreement (:mod:`mmpartial.view_choice`, the pipeline's
model for the set), the image's IoU, and from gate_density's record what the pair would get without
the image (the view if a single view, else gate_density's network path, ``views: off``).

**The look (session 22), stopped after 38 of its pairs (the 25 clean ones and 13 procedural): no study.**
The wrong images agree with the features as much as the right ones (cosine 0.51 on the 4 below 0.4 IoU,
0.48 on the 34 above); the three wrong biped fits (a scan and a mixture fitted onto the other side of a
left-right symmetric body) agree at 0.50-0.59, as intrinsic features must for a mirror image, and what
they would get without the image is no better (0.08). With the threshold the veto removes 15 right
clean images (0.958 -> 0.761) and 1 wrong one. Records: ``density_agreement_per_pair.jsonl``; summary
``density_agreement.json``.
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

from experiments.records import run_pairs, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "density_agreement_per_pair.jsonl"
SUMMARY = OUT / "density_agreement.json"
GATE = OUT / "gate_density_per_pair.jsonl"
SETS = ("dev",)
FRACTION = 0.1


def _gate_rows() -> dict:
    """{(set, name): gate_density record} of its choosing pairs the densified gate places."""
    from mmpartial.views import ViewConfig

    tau = ViewConfig().rigid_score_densified
    rows = (json.loads(line) for line in GATE.open())
    return {(r["set"], r["name"]): r for r in rows
            if r["set"] in ("clean", "procedural", "noisy") and r["densified_full"] and r["score"] <= tau}


def items(which: str):
    from experiments.pair_sets import as_sample, distinct_samples

    placed = _gate_rows()
    for set_name in ("clean", "procedural", "noisy"):
        for name, kind, ckpt, partial, full, gt in distinct_samples(set_name):
            if (set_name, name) in placed:
                yield as_sample(name, kind, partial, full, gt), (set_name, ckpt)


def record(which: str, s, tagged) -> dict:
    from experiments.pair_sets import initializer

    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.view_choice import chance_agreement, feature_agreement, vertex_features
    from mmpartial.views import ViewConfig, fit_region, fit_views, single_view, working_copies

    set_name, ckpt = tagged
    t0 = time.perf_counter()
    d, vc, net = decimated_sample(s, FRACTION), ViewConfig(), initializer(ckpt)
    p_n, f_n, _ = normalize_pair(d.partial, d.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    share, camera = single_view(p_w.V, p_w.F, vc)
    fit = fit_views(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=(share, camera))[0]
    feat_p, feat_f = vertex_features(net, d.partial, d.full)
    g = _gate_rows()[(set_name, s.name)]
    return {"set": which, "source_set": set_name, "name": s.name, "kind": g["kind"], "score": fit.score,
            "gate_score": g["score"], "share": share,
            "cos": float(feature_agreement([fit], p_n, f_n, feat_p, feat_f, vc.normal_weight)[0]),
            "chance": float(chance_agreement(p_n, f_n, feat_p, feat_f)),
            "rigid": iou(fit_region(p_n.V, p_n.F, f_n, fit, vc), d.gt_full, lumped_mass(d.full.V, d.full.F)),
            "without": g["view"] if g["share"] >= vc.detect_fraction else g["network_path"],
            "all_ones": g["all_ones"], "seconds": time.perf_counter() - t0}


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec,
              lambda row: (row["kind"], round(row["score"], 4), round(row["cos"], 3), round(row["rigid"], 3)))


def summary() -> dict:
    from mmpartial.views import ViewConfig

    tau = ViewConfig().rigid_agreement
    rows = [json.loads(line) for line in LINES.open()]
    wrong = [r for r in rows if r["rigid"] < 0.4]
    right = [r for r in rows if r["rigid"] >= 0.4]

    def block(rs):
        return {"n": len(rs), "vetoed": sum(r["cos"] < tau for r in rs),
                "cos_mean": float(np.mean([r["cos"] for r in rs])) if rs else None,
                "today": float(np.mean([r["rigid"] for r in rs])) if rs else None,
                "with_veto": float(np.mean([r["without"] if r["cos"] < tau else r["rigid"] for r in rs])) if rs else None}

    out = {"command": "python experiments/density_agreement.py run --set dev; ... summary", "fraction": FRACTION,
           "rigid_agreement": tau, "all": block(rows), "image_below_0.4": block(wrong), "image_from_0.4": block(right),
           "per_source_set": {k: block([r for r in rows if r["source_set"] == k]) for k in ("clean", "procedural", "noisy")},
           "score_reproduces_gate_density": float(np.max(np.abs([r["score"] - r["gate_score"] for r in rows]))) if rows else None}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
