"""The rigid fit's image where the network's features agree along its map, not only where the fit is tight (issue 12)

    python experiments/rigid_features_gate.py run --set procedural29|real11|clean12|procedural30|real12|clean13 [--shard i/n]
    python experiments/rigid_features_gate.py summary   # -> reports/eval/nested/rigid_features_gate.json

The view step takes the rigid fit's image only where the fit is tight (score <= ``ViewConfig.rigid_score``);
elsewhere the network path decides. Where partial and full shape differ in pose no fit is tight, yet a
roughly right fit's image can be far better than the network's region (session 19's look,
``nicp_look.json``: rigid images of 0.81-0.99 on pose-changed cuts and holes whose all-ones masks are
0.6-0.8) while a wrong one is far worse (0.10-0.45). Session 19 found that the network's extractor
features tell right maps from wrong ones among a loose single view's hypotheses
(``views_features.json``). Here they judge the rigid fit of every partial the view step does not place:

* ``default``: the default pipeline (the view step with session 19's loose-view choice, the network
  path's expected-IoU mask ∪ ZoomOut, step 7);
* ``gate(tau)``: the fitted partial's image (:func:`mmpartial.views.fit_region`, the best fit of
  :func:`mmpartial.views.fit_views`) where the area-weighted mean feature cosine along its map
  (:func:`mmpartial.view_choice.feature_agreement`) is at least ``tau``, else ``default``.

Pairs, all fresh training-side pairs (never drawn before), the sets of ``zoomout_variants.py`` at new
seeds: choosing, seed 5900: ``procedural29`` (``synthetic_subjects(29)``, 6 a subject, shipped model),
``real11`` (the real TOSCA subjects, partial and full in different poses, 4 a subject, shipped model),
``clean12`` (32 null-shape cuts, nested fold-0 checkpoint); confirming, seed 6000: ``procedural30``,
``real12``, ``clean13``. The rule, written before any pair ran: ``tau`` is the grid value (the deciles of
the choosing pairs' cosines on the network path, and +inf: never) of highest mean over the choosing
pairs the view step does not place (ties to the larger); it is adopted as a gate of the view step if
over the confirming pairs the view step does not place its mean is at least ``GAIN`` above
``default``'s and on each confirming set at most ``LOSS`` below it. Test readings come only after the
verdict and choose nothing: ``loso`` (after the verdict) scores the gate at the chosen tau on the
leave-one-subject-out pairs the default pipeline leaves to the network path, each subject with its own
model, against the committed default records of the same pairs (``reports/generalisation/
loose_features_per_pair.jsonl``).

Verdict (``rigid_features_gate.json``): tau 0.488, confirming +0.042 but ``real12`` -0.0051: not adopted.
Session 20 asked the failed question alone on fresh real-pose pairs (``rigid_gate_real.py``: +0.011,
rule +0.005), and the gate became the default (``ViewConfig.rigid_agreement``).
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
from experiments.records import run_pairs, run_summary_main, verdict_gate  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "rigid_features_gate_per_pair.jsonl"
SUMMARY = OUT / "rigid_features_gate.json"
CHOOSING = {"procedural29": (5900, 29), "real11": (5900, 29), "clean12": (5900, 29)}
CONFIRMING = {"procedural30": (6000, 30), "real12": (6000, 30), "clean13": (6000, 30)}
SETS = (*CHOOSING, *CONFIRMING, "loso")
GAIN, LOSS = 0.01, 0.005
COMMITTED = REPO / "reports" / "generalisation" / "loose_features_per_pair.jsonl"


def items(which: str):
    if which == "loso":
        return loso_items()
    return dop.items_at(which, CHOOSING | CONFIRMING)


def loso_items():
    """(Sample, checkpoint) of the protocol's pairs that the committed default records leave to the network path."""
    from mmpartial.data.pairs import load_pairs

    left = {r["name"] for r in map(json.loads, COMMITTED.open()) if r["set"] == "loso" and r["views_region"] is None}
    for sub in sorted(p.name for p in (REPO / "runs" / "ood").iterdir() if p.is_dir()):
        ck = REPO / "runs" / "loso_v5" / "ckpt" / f"loso_{sub}.ckpt"
        for s in load_pairs(REPO / "runs" / "ood" / sub):
            if s.name in left:
                yield s, ck


def rigid_and_agreement(s, net) -> dict:
    """The best rigid fit's score, the feature agreement along its map and its image's IoU (module docstring)."""
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.view_choice import feature_agreement, vertex_features
    from mmpartial.views import ViewConfig, fit_region, fit_views, single_view, working_copies

    vc = ViewConfig()
    p_n, f_n, _ = normalize_pair(s.partial, s.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    fit = fit_views(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=single_view(p_w.V, p_w.F, vc))[0]
    cos = feature_agreement([fit], p_n, f_n, *vertex_features(net, s.partial, s.full), vc.normal_weight)[0]
    mass = lumped_mass(s.full.V, s.full.F)
    return {"fit_score": fit.score, "cos": float(cos), "rigid": iou(fit_region(p_n.V, p_n.F, f_n, fit, vc), s.gt_full, mass)}


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    net = initializer(ckpt)   # loaded once per process
    if which == "loso":
        c = next(r for r in map(json.loads, COMMITTED.open()) if r["set"] == "loso" and r["name"] == s.name)
        return {"set": which, "name": s.name, "kind": c["kind"], "subject": c["subject"], "placed": None,
                "default": c["after"], "all_ones": c["all_ones"], "random_region": c["random_region"],
                **rigid_and_agreement(s, net), "seconds": time.perf_counter() - t0}
    mass = lumped_mass(s.full.V, s.full.F)
    res = localize_pair(s.partial, s.full, PipelineConfig(), initializer=net)
    base = trivial_baselines(s.gt_full, mass=mass, F=s.full.F, V=s.full.V)
    row = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "placed": res.views_region,
           "default": iou(res.mask, s.gt_full, mass), "second_opinion_taken": bool((res.second_opinion or {}).get("taken")),
           "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"]}
    if res.views_region is None:
        row.update(rigid_and_agreement(s, net))
    row["seconds"] = time.perf_counter() - t0
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec, lambda row: (row["kind"], row["placed"], round(row["default"], 3),
                                    {k: round(row[k], 3) for k in ("cos", "rigid", "fit_score") if k in row}))


def gated(row: dict, tau: float) -> float:
    return row["rigid"] if row["cos"] >= tau else row["default"]


def block(rows: list, tau: float | None = None) -> dict:
    out = {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None
                              for k in ("default", "rigid", "all_ones", "random_region")}}
    if tau is not None and rows:
        out["gate"] = float(np.mean([gated(r, tau) for r in rows]))
        out["taken"] = sum(r["cos"] >= tau for r in rows)
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    loso = [r for r in rows if r["set"] == "loso"]
    rows = [r for r in rows if r["set"] != "loso"]
    net = [r for r in rows if r["placed"] is None]
    choosing = [r for r in net if r["set"] in CHOOSING]
    out = {"command": "python experiments/rigid_features_gate.py run --set SET (procedural29, real11, clean12, "
                      "procedural30, real12, clean13) && python experiments/rigid_features_gate.py summary",
           "n": len(rows), "network_path": len(net), "rule_bars": {"gain": GAIN, "loss_per_set": LOSS}}
    if all(any(r["set"] == s for r in rows) for s in CHOOSING) and choosing:
        grid = sorted({float(np.quantile([r["cos"] for r in choosing], q)) for q in np.arange(1, 10) / 10}) + [float("inf")]
        means = {t: float(np.mean([gated(r, t) for r in choosing])) for t in grid}
        tau = max(grid, key=lambda t: (round(means[t], 12), t))   # ties to the larger: fewer pairs changed
        out["tau"], out["choosing_by_tau"] = tau, {str(t): m for t, m in means.items()}
        out["choosing"] = block(choosing, tau)
        out["per_set"] = {s: block([r for r in net if r["set"] == s], tau) for s in SETS if any(r["set"] == s for r in net)}
        out["per_kind"] = {k: block([r for r in net if r["kind"] == k], tau) for k in sorted({r["kind"] for r in net})}
        confirming = [r for r in net if r["set"] in CONFIRMING]
        if all(any(r["set"] == s for r in rows) for s in CONFIRMING) and confirming:
            out["confirming"] = c = block(confirming, tau)
            rule = {f"confirming gain >= {GAIN}": c["gate"] - c["default"] >= GAIN}
            rule |= {f"{s} loss <= {LOSS}": out["per_set"][s]["gate"] - out["per_set"][s]["default"] >= -LOSS
                     for s in CONFIRMING if s in out["per_set"]}
            out["rule"], out["adopted"] = rule, all(rule.values())
    if loso and "tau" in out:
        tau, committed = out["tau"], [r for r in map(json.loads, COMMITTED.open()) if r["set"] == "loso"]
        gate = {r["name"]: gated(r, tau) for r in loso}
        out["loso"] = {"reading": "after the verdict; chose nothing", "network_path": block(loso, tau),
                       "per_kind": {k: block([r for r in loso if r["kind"] == k], tau) for k in ("cut", "holes", "scan", "mixed")},
                       "protocol": {"n": len(committed), "default": float(np.mean([r["after"] for r in committed])),
                                    "gate": float(np.mean([gate.get(r["name"], r["after"]) for r in committed]))}}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, allowed=verdict_gate(SUMMARY, "adopted", "loso")))
