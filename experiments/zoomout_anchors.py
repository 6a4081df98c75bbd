"""ZoomOut's initial map from geodesically consistent anchors, confirmed on fresh pairs (issue 12)

    python experiments/zoomout_anchors.py run --set procedural33|real33|clean33|procedural34|real34|clean34 [--shard i/n]
    python experiments/zoomout_anchors.py summary   # -> reports/eval/nested/zoomout_anchors.json

Where the view step does not place a pair, the default pipeline's region is the expected-IoU mask of the
network's probability united with ZoomOut's region, and ZoomOut starts from each partial vertex's
nearest full vertex in feature space. On subjects the network never saw most of those matches are
wrong. ``ZoomOutConfig.init = "anchors"`` (:mod:`mmpartial.anchors`) starts ZoomOut instead from the
feature matches that preserve geodesic distances (spectral matching of 48 partial samples x 5
candidates) and maps every partial vertex from its distances to them.

How the settings were chosen (development pairs, training-side, never drawn before and not used
again): a prototype on the pairs of ``procedural31`` / ``real31`` (seed 6500) and ``procedural32`` /
``real32`` (seed 6550), shipped model; on their 28 network-path pairs the union with the anchors'
ZoomOut 0.655 against 0.619 with the features' (all-ones 0.500). Four variants were measured there
(more samples and candidates, 32 nearest anchors, relative tolerance 0.10: 0.646, 0.646, 0.656); the
module's first settings were kept (within 0.001 of the best). Then the library's code (Euclidean
candidate separation, a final pruning of anchors inconsistent with their nearest ones, written for
``tests/test_anchors.py``) re-measured through the pipeline on the same development pairs, with
``clean31`` (32 null-shape cuts, nested fold-0 checkpoint) added as the guard's kind: 35 network-path
pairs 0.646 against 0.629. Those development scripts and their records lived under ``runs/anchors/``
(not committed) and were lost with the session's machine; the numbers above are from its log and
are not reproducible from this checkout. They chose the settings only; the verdict below is on
fresh pairs, by this committed script.

This script: fresh training-side pairs at new seeds, the sets of ``zoomout_variants.py``'s kinds:
``procedural33`` (``synthetic_subjects(33)``, 6 a subject) / ``real33`` (the real TOSCA subjects, partial
and full in different poses, 4 a subject) / ``clean33`` (32 null-shape cuts) at seed 6600, and
``procedural34`` / ``real34`` / ``clean34`` at seed 6700; shipped model for procedural and real, nested
fold-0 checkpoint for clean. Each pair runs the default pipeline with step 7 (the axiomatic search's
second opinion) off, as in ``zoomout_variants.py``; where the view step leaves it to the network path,
the same pipeline again with ``ZoomOutConfig.init = "anchors"``.

The rule, written before any of these pairs ran, over the network-path pairs of the six sets: the
anchors become ZoomOut's default if their pooled mean IoU is at least ``GAIN`` above the features', and
on each kind of set (procedural, real, clean; both seeds together) at most ``LOSS`` below it. A paired
bootstrap interval of the pooled gain is reported beside it (it decides nothing). Test readings (the
leave-one-subject-out pairs, CUTS, the synthetic benchmark, the demo) come only after the verdict and
choose nothing.

Result (session 21): 39 of the 200 pairs reach the network path; pooled 0.555 against 0.552 (+0.003),
procedural -0.066, real +0.015, clean +0.058: **not adopted** (``init`` stays "features"; "anchors" is
an option). No test reading was made.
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

from experiments import default_or_proposals as dop  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "zoomout_anchors_per_pair.jsonl"
SUMMARY = OUT / "zoomout_anchors.json"
SEEDS = {f"{kind}{n}": (seed, n) for n, seed in ((33, 6600), (34, 6700)) for kind in ("procedural", "real", "clean")}
SETS = tuple(SEEDS)
KINDS = ("procedural", "real", "clean")
GAIN, LOSS = 0.02, 0.005


def set_kind(which: str) -> str:
    return next(k for k in KINDS if which.startswith(k))


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.fmaps import ZoomOutConfig
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    net = initializer(ckpt)  # loaded once per process
    mass = lumped_mass(s.full.V, s.full.F)
    base = PipelineConfig(second_opinion="off", zoomout=ZoomOutConfig(init="features").fitted(net.settings.k))
    d = localize_pair(s.partial, s.full, base, initializer=net)
    b = trivial_baselines(s.gt_full, mass=mass, F=s.full.F, V=s.full.V)
    row = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "placed": d.views_region,
           "features": iou(d.mask, s.gt_full, mass), "all_ones": b["all_ones_iou"],
           "random_region": b["random_region_iou"]}
    if d.views_region is None:
        t1 = time.perf_counter()
        cfg = PipelineConfig(second_opinion="off", zoomout=ZoomOutConfig(init="anchors").fitted(net.settings.k))
        a = localize_pair(s.partial, s.full, cfg, initializer=net)
        row["anchors"] = iou(a.mask, s.gt_full, mass)
        row["anchors_seconds"] = time.perf_counter() - t1
    row["seconds"] = time.perf_counter() - t0
    return row


def run(which: str, spec: str) -> None:
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s, ckpt in pending(dop.items_at(which, SEEDS), spec, finished, lambda t: (which, t[0].name)):
            row = record(which, s, ckpt)
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, row["kind"], row["placed"], round(row["features"], 3),
                  round(row.get("anchors", np.nan), 3), flush=True)


def block(rows: list) -> dict:
    keys = ("features", "anchors", "all_ones", "random_region")
    out = {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in keys}}
    out["gain"] = out["anchors"] - out["features"]
    out["better_by_0.01"] = sum(r["anchors"] > r["features"] + 0.01 for r in rows)
    out["worse_by_0.01"] = sum(r["anchors"] < r["features"] - 0.01 for r in rows)
    return out


def bootstrap_gain(rows: list, n: int = 10000, seed: int = 0) -> list:
    """90 % paired bootstrap interval of the mean gain (anchors minus features) over ``rows``."""
    g = np.array([r["anchors"] - r["features"] for r in rows])
    rng = np.random.default_rng(seed)
    means = g[rng.integers(0, g.size, (n, g.size))].mean(axis=1)
    return [float(np.quantile(means, 0.05)), float(np.quantile(means, 0.95))]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    net = [r for r in rows if r["placed"] is None]
    out = {"command": "python experiments/zoomout_anchors.py run --set SET (" + ", ".join(SETS) + ") && "
                      "python experiments/zoomout_anchors.py summary",
           "n": len(rows), "network_path": len(net), "rule_bars": {"gain": GAIN, "loss_per_kind_of_set": LOSS},
           "all_pairs": {k: float(np.mean([r.get("anchors", r["features"]) if k == "anchors" else r[k] for r in rows]))
                         for k in ("features", "anchors", "all_ones", "random_region")} if rows else {}}
    if net:
        out["pooled"] = block(net)
        out["per_set"] = {s: block([r for r in net if r["set"] == s]) for s in SETS if any(r["set"] == s for r in net)}
        out["per_kind_of_set"] = {k: block([r for r in net if set_kind(r["set"]) == k]) for k in KINDS
                                  if any(set_kind(r["set"]) == k for r in net)}
        out["per_partiality"] = {k: block([r for r in net if r["kind"] == k]) for k in sorted({r["kind"] for r in net})}
        out["pooled_gain_90ci"] = bootstrap_gain(net)
    if {r["set"] for r in rows} == set(SETS):
        rule = {f"pooled gain >= {GAIN}": out["pooled"]["gain"] >= GAIN}
        rule |= {f"{k} loss <= {LOSS}": b["gain"] >= -LOSS for k, b in out["per_kind_of_set"].items()}
        out["rule"], out["adopted"] = rule, all(rule.values())
        out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
        out["median_anchor_pipeline_seconds"] = float(np.median([r["anchors_seconds"] for r in net]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
