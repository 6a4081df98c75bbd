"""The feature-gated rigid image on fresh real-pose pairs: the confirmation session 19 asked for (issue 12)

    python experiments/rigid_gate_real.py run --set real13|real14|real15|real16 [--shard i/n]
    python experiments/rigid_gate_real.py summary   # -> reports/eval/nested/rigid_gate_real.json
    python experiments/rigid_gate_real.py reproduce # the pipeline's own records of 4 pairs -> the same JSON
    python experiments/rigid_gate_real.py chance    # the features' chance agreement on its pairs -> the same JSON

Session 19's ``rigid_features_gate.py`` gated the rigid fit's image of the pairs the view step does not
place by the network's feature agreement along its map (the area-weighted mean cosine, at least
``tau`` = 0.488, chosen on its choosing pairs). Its confirming pairs gained +0.042 (bar +0.01), and the
gate failed only its per-set guard on real TOSCA poses, the set closest to a user's scan against a
template in another pose: ``real12`` 0.7309 against 0.7360 (-0.0051, at most -0.005 allowed; the
choosing ``real11`` was +0.022). A gate that pays off where poses are shared and is a coin toss where
they differ is not worth shipping, so this study asks only the question that failed, on more pairs:

* Pairs: four fresh sets of engine partials (all kinds) of the 8 real TOSCA subjects, partial and full
  in different poses, 4 a subject (the sets ``real11`` / ``real12`` are drawn the same way), at pair
  seeds 6100, 6200, 6300, 6400 (never drawn before), the shipped model. Records: those of
  ``rigid_features_gate.py`` (its ``record``), the default pipeline and, where the view step does not
  place the pair, the best rigid fit's score, feature agreement and image.
* The rule, written before any pair ran: ``tau`` is session 19's (read from
  ``rigid_features_gate.json``, not re-chosen). Over the network-path pairs of the four sets pooled,
  the gate's mean must be at least ``GAIN`` = 0.005 above the default's. No per-set guard: a set holds
  about 18 network-path pairs, and session 19's -0.0051 on such a set is what sent the question here;
  the pooled 70-odd pairs answer it with four times the pairs. If met, the gate becomes an option of
  the view step, and the default only after the pipeline's own records reproduce it; if not, the
  gate is closed. A paired bootstrap interval of the pooled gain is reported beside it (chooses
  nothing).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments import default_or_proposals as dop  # noqa: E402
from experiments import rigid_features_gate as rfg  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "rigid_gate_real_per_pair.jsonl"
SUMMARY = OUT / "rigid_gate_real.json"
SEEDS = {"real13": (6100, 0), "real14": (6200, 0), "real15": (6300, 0), "real16": (6400, 0)}
SETS = tuple(SEEDS)
GAIN = 0.005


def run(which: str, spec: str) -> None:
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s, ckpt in pending(dop.items_at(which, SEEDS), spec, finished, lambda t: (which, t[0].name)):
            row = rfg.record(which, s, ckpt)
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, row["kind"], row["placed"], round(row["default"], 3),
                  {k: round(row[k], 3) for k in ("cos", "rigid", "fit_score") if k in row}, flush=True)


def bootstrap_gain(rows: list, tau: float, n: int = 10000, seed: int = 0) -> list:
    """The 5th and 95th percentiles of the pooled mean gain (gate - default) over pairs resampled with replacement."""
    d = np.array([rfg.gated(r, tau) - r["default"] for r in rows])
    idx = np.random.default_rng(seed).integers(0, len(d), size=(n, len(d)))
    return [float(q) for q in np.quantile(d[idx].mean(axis=1), [0.05, 0.95])]


def summary() -> dict:
    tau = json.loads(rfg.SUMMARY.read_text())["tau"]
    rows = [json.loads(line) for line in LINES.open()]
    net = [r for r in rows if r["placed"] is None]
    out = {"command": "python experiments/rigid_gate_real.py run --set SET (real13, real14, real15, real16) && "
                      "python experiments/rigid_gate_real.py summary",
           "tau": tau, "tau_from": "reports/eval/nested/rigid_features_gate.json (session 19's choosing pairs)",
           "n": len(rows), "network_path": len(net), "rule_bar": {"pooled gain": GAIN},
           "pooled": rfg.block(net, tau),
           "per_set": {s: rfg.block([r for r in net if r["set"] == s], tau) for s in SETS},
           "per_kind": {k: rfg.block([r for r in net if r["kind"] == k], tau) for k in sorted({r["kind"] for r in net})},
           "all_pairs": {"n": len(rows), "default": float(np.mean([r["default"] for r in rows])),
                         "gate": float(np.mean([rfg.gated(r, tau) if r["placed"] is None else r["default"] for r in rows])),
                         "all_ones": float(np.mean([r["all_ones"] for r in rows])),
                         "random_region": float(np.mean([r["random_region"] for r in rows]))}}
    if net:
        out["pooled_gain_90ci"] = bootstrap_gain(net, tau)
    if all(any(r["set"] == s for r in rows) for s in SETS) and net:
        p = out["pooled"]
        out["rule"] = {f"pooled gain >= {GAIN}": p["gate"] - p["default"] >= GAIN}
        out["adopted"] = all(out["rule"].values())
    old = json.loads(SUMMARY.read_text()) if SUMMARY.is_file() else {}
    out |= {k: old[k] for k in ("pipeline_reproduces", "chance_agreement") if k in old}   # reproduce, chance
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def reproduce(n_each: int = 2) -> dict:
    """The library's gate (``ViewConfig.rigid_agreement`` at this study's tau, through
    :func:`mmpartial.pipeline.localize_pair`) on the first ``n_each`` network-path pairs of ``real13`` that
    the gate takes and that it leaves: their IoU must equal the records' (``gated``); written to the summary."""
    import dataclasses

    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig

    out = json.loads(SUMMARY.read_text())
    tau = out["tau"]
    recs = {r["name"]: r for r in map(json.loads, LINES.open()) if r["set"] == "real13" and r["placed"] is None}
    want = [n for n in recs if recs[n]["cos"] >= tau][:n_each] + [n for n in recs if recs[n]["cos"] < tau][:n_each]
    config = PipelineConfig(view=dataclasses.replace(ViewConfig(), rigid_agreement=round(tau, 3)))
    rows = []
    for s, ckpt in dop.items_at("real13", SEEDS):
        if s.name in want:
            res = localize_pair(s.partial, s.full, config, initializer=initializer(ckpt))
            rows.append({"name": s.name, "record": rfg.gated(recs[s.name], tau), "pipeline": iou(
                res.mask, s.gt_full, lumped_mass(s.full.V, s.full.F)), "placed": res.views_region})
    out["pipeline_reproduces"] = {"rigid_agreement": round(tau, 3), "pairs": rows,
                                  "max_abs_difference": max(abs(r["record"] - r["pipeline"]) for r in rows)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out["pipeline_reproduces"]


def chance() -> dict:
    """The features' chance agreement (:func:`mmpartial.view_choice.chance_agreement`) on every network-path
    pair of the four sets, beside the fit's agreement: the pipeline skips the gate where chance reaches tau
    (a guard for models whose features cannot tell maps apart, fixed before this ran); written to the summary."""
    from experiments.pair_sets import initializer
    from mmpartial.pipeline import normalize_pair
    from mmpartial.view_choice import chance_agreement, vertex_features

    out = json.loads(SUMMARY.read_text())
    recs = {(r["set"], r["name"]): r for r in map(json.loads, LINES.open()) if r["placed"] is None}
    rows = []
    for which in SETS:
        for s, ckpt in dop.items_at(which, SEEDS):
            if (which, s.name) in recs:
                p_n, f_n, _ = normalize_pair(s.partial, s.full)
                c = chance_agreement(p_n, f_n, *vertex_features(initializer(ckpt), s.partial, s.full))
                rows.append({"set": which, "name": s.name, "chance": c, "cos": recs[(which, s.name)]["cos"]})
    ch = np.array([r["chance"] for r in rows])
    out["chance_agreement"] = {"n": len(rows), "min": float(ch.min()), "median": float(np.median(ch)),
                               "max": float(ch.max()), "at_or_above_tau": int((ch >= out["tau"]).sum()),
                               "taken_median_margin": float(np.median([r["cos"] - r["chance"] for r in rows
                                                                       if r["cos"] >= out["tau"]])),
                               "pairs": rows}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return {k: v for k, v in out["chance_agreement"].items() if k != "pairs"}


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, extra={"reproduce": reproduce, "chance": chance}))
