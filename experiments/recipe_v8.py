"""Three times the distinct engine pairs at the same training budget: the eighth recipe's validation (issue 12)

    bash reports/generalisation/loso_v8.sh cat michael                       # the two trainings (resumable)
    python experiments/recipe_v8.py run --set cat|michael [--shard i/n]      # resumable
    python experiments/recipe_v8.py summary       # -> reports/generalisation/recipe_v8.json

Session 24's over-fitting probe: the overlap network trained on 8 engine pairs (2 subjects) fits them (0.91
IoU, all-ones 0.51) while other draws of the same subjects stay at its first epoch's level; the
leave-one-subject-out models of the fifth recipe (24 draws a subject, 12 epochs) score their own training
pairs barely above all-ones (``train_fit.json``). The eighth recipe (``loso_v8.sh``) keeps the fifth's
budget (about 3000 optimiser steps) and draws three times the pairs (72 a subject, 5 epochs).

Validation (training side only; written before either training ended): the leave-one-subject-out models
with cat and with michael held out, fifth recipe (``checkpoints/loso_v5``, committed) against eighth
(``runs/loso_v8/ckpt``), on

* fresh engine partials of procedural subjects no model trained on: ``synthetic_subjects(49)`` and
  ``(50)``, 4 a subject (all kinds, the validation sets' partiality settings, pair seed 8400; never drawn
  before): the network's mask at threshold 0.5 and the expected-IoU mask, area-weighted IoU;
* each training's own validation curve (engine draws of its training subjects, seed 1000): best IoU.

Rule: pooled over the two held-out models, the eighth recipe's network-alone IoU on the procedural pairs
at least ``GAIN`` (0.02) above the fifth's, **and** its mean best validation IoU no more than 0.01 below
the fifth's. Only then are the six other subjects trained with it and the protocol read (a test reading);
otherwise the fifth recipe stays. Per pair: ``recipe_v8_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.pair_sets import kind_of  # noqa: E402
from experiments.records import run_pairs, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "generalisation"
LINES = OUT / "recipe_v8_per_pair.jsonl"
SUMMARY = OUT / "recipe_v8.json"
SETS = ("cat", "michael")
SEED, PROCEDURAL = 8400, (49, 50)
GAIN, VAL_LOSS = 0.02, 0.01


def models(subject: str) -> dict:
    """recipe -> checkpoint of the model with ``subject`` held out."""
    return {"v5": REPO / "checkpoints" / "loso_v5" / f"loso_{subject}.ckpt",
            "v8": REPO / "runs" / "loso_v8" / "ckpt" / f"loso_{subject}.ckpt"}


def items(which: str):
    from experiments.pair_sets import fresh_engine_pairs

    for seed in PROCEDURAL:
        for s in fresh_engine_pairs(True, SEED, seed, 4, 0):
            yield s, which


def record(which: str, s, subject) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.graph import expected_iou_cut
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou, trivial_baselines

    mass = lumped_mass(s.full.V, s.full.F)
    row = {"set": which, "name": s.name, "kind": kind_of(s.name)}
    for recipe, ckpt in models(subject).items():
        if not ckpt.is_file():
            raise SystemExit(f"{ckpt}: no such model (bash reports/generalisation/loso_v8.sh {subject})")
        r = initializer(ckpt).predict(s.partial, s.full)
        row[recipe] = iou(r.prob_full >= 0.5, s.gt_full, mass)
        row[f"{recipe}_expected_iou"] = iou(expected_iou_cut(r.prob_full, mass), s.gt_full, mass)
    b = trivial_baselines(s, mass=mass, n_draws=5)
    row["all_ones"], row["random_region"] = b["all_ones_iou"], b["random_region_iou"]
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec, lambda r: (f"v5 {r['v5']:.3f}", f"v8 {r['v8']:.3f}"))


KEYS = ("v5", "v8", "v5_expected_iou", "v8_expected_iou", "all_ones", "random_region")


def block(rows: list) -> dict:
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in KEYS}}


def best_validation(subject: str) -> dict:
    """recipe -> best validation IoU of its training (v5: the committed manifest; v8: the training report)."""
    manifest = json.loads((REPO / "checkpoints" / "loso_v5" / "MANIFEST.json").read_text())
    out = {"v5": manifest[subject]["best_val_iou"]}
    report = REPO / "runs" / "loso_v8" / "train" / subject / "foldall" / "report.json"
    if report.is_file():
        out["v8"] = json.loads(report.read_text())["best_val_iou"]
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    out = {"command": "bash reports/generalisation/loso_v8.sh cat michael && python experiments/recipe_v8.py run "
                      "--set cat|michael && ... summary",
           "per_set": {s: block([r for r in rows if r["set"] == s]) for s in SETS},
           "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})},
           "pooled": block(rows), "best_validation": {s: best_validation(s) for s in SETS}}
    val = out["best_validation"]
    if all(len(b) == 2 for b in val.values()) and all(out["per_set"][s]["n"] == 48 for s in SETS):
        pooled = out["pooled"]
        v5, v8 = (float(np.mean([val[s][r] for s in SETS])) for r in ("v5", "v8"))
        out["rule"] = {f"procedural: v8 >= v5 + {GAIN}": pooled["v8"] >= pooled["v5"] + GAIN,
                       f"best validation: v8 >= v5 - {VAL_LOSS}": v8 >= v5 - VAL_LOSS}
        out["mean_best_validation"] = {"v5": v5, "v8": v8}
        out["passed"] = all(out["rule"].values())
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    sys.exit(run_summary_main(__doc__, run, summary, sets=SETS))
