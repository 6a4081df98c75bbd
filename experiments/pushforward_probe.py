"""Diagnosis (session 26): does the network's *matching* know the region better than its mask head?

For the eighth recipe's leave-one-subject-out models (cat and michael held out, ``checkpoints/loso_v8``) on
fresh engine partials of procedural subjects no model trained on (``synthetic_subjects(57)``, ``(58)``, 4 a
subject, pair seed 8800; never drawn before), the full shape's region three ways, at the working resolution
then carried to the original vertices:

* ``network``: the mask head, threshold 0.5;
* ``push``: the partial's area pushed through the soft map of the extractor features (the ones the InfoNCE
  loss trains): ``P_ij = softmax_j(<f_i, g_j> / T)``, unit-normalised features, T = 0.07 (the training
  temperature); density ``d_j = sum_i a_i P_ij / b_j`` (``a``, ``b`` vertex areas); the region is the
  densest full vertices holding the partial's area (the pair's units: the full shape of unit area);
* ``push_nn``: the same with the hard nearest neighbour (``P`` one-hot at the arg-max).

A diagnosis: it chooses nothing by itself; if the pushed region beats the head on these unseen subjects, a
head that can only match (the region from the map) is worth a recipe (rule written before its training).

    python experiments/pushforward_probe.py run --set cat|michael [--shard K/N]
    python experiments/pushforward_probe.py summary
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import kind_of  # noqa: E402
from experiments.records import run_pairs, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "generalisation"
LINES = OUT / "pushforward_probe_per_pair.jsonl"
SUMMARY = OUT / "pushforward_probe.json"
SETS = ("cat", "michael")
PAIR_SEED, PROCEDURAL, PER_SUBJECT, TEMPERATURE = 8800, (57, 58), 4, 0.07
KEYS = ("network", "push", "push_nn", "all_ones", "random_region")


def items(which: str):
    from experiments.pair_sets import fresh_engine_pairs

    for seed in PROCEDURAL:
        for s in fresh_engine_pairs(True, PAIR_SEED, seed, PER_SUBJECT, 0):
            yield s, which


def area_region(density: np.ndarray, mass: np.ndarray, area: float) -> np.ndarray:
    """(n,) bool: the densest vertices whose areas ``mass`` (n,) add up to ``area`` (same units)."""
    order = np.argsort(-density, kind="stable")
    keep = np.cumsum(mass[order]) <= area
    keep[0] = True
    mask = np.zeros(density.size, bool)
    mask[order[keep]] = True
    return mask


def pushed_density(fp: np.ndarray, ff: np.ndarray, ap: np.ndarray, af: np.ndarray, hard: bool) -> np.ndarray:
    """(n_f,) area density on the full shape of the partial's area ``ap`` (n_p,) pushed through the
    feature map of ``fp`` (n_p, W) onto ``ff`` (n_f, W); ``af`` (n_f,) full vertex areas."""
    fp = fp / np.linalg.norm(fp, axis=1, keepdims=True).clip(1e-12)
    ff = ff / np.linalg.norm(ff, axis=1, keepdims=True).clip(1e-12)
    s = fp @ ff.T / TEMPERATURE
    if hard:
        P = np.zeros_like(s)
        P[np.arange(s.shape[0]), s.argmax(axis=1)] = 1.0
    else:
        P = np.exp(s - s.max(axis=1, keepdims=True))
        P /= P.sum(axis=1, keepdims=True)
    return (ap @ P) / af


def record(which: str, s, subject) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou, trivial_baselines

    init = initializer(REPO / "checkpoints" / "loso_v8" / f"loso_{subject}.ckpt")
    pair = init.prepare(s.partial, s.full)
    fp, ff, lp, lf = init.features(pair.tensors)
    ap = np.asarray(pair.tensors["mass_p"], float)
    af = np.asarray(pair.tensors["mass_f"], float)
    mass = lumped_mass(s.full.V, s.full.F)
    r = init.predict_with_features(pair, (fp, ff, lp, lf))[0]
    row = {"set": which, "name": s.name, "kind": kind_of(s.name), "network": iou(r.mask, s.gt_full, mass)}
    for key, hard in (("push", False), ("push_nn", True)):
        coarse = area_region(pushed_density(fp, ff, ap, af, hard), af, ap.sum()).astype(float)
        fine = (coarse[pair.fine_idx_f] * pair.fine_w_f).sum(axis=1) >= 0.5
        row[key] = iou(fine, s.gt_full, mass)
    row["area_ratio"] = float(ap.sum() / af.sum())
    b = trivial_baselines(s, mass=mass, n_draws=5)
    row["all_ones"], row["random_region"] = b["all_ones_iou"], b["random_region_iou"]
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec,
              lambda r: (f"network {r['network']:.3f}", f"push {r['push']:.3f}", f"nn {r['push_nn']:.3f}"))


def block(rows: list) -> dict:
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in KEYS}}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    out = {"command": "python experiments/pushforward_probe.py run --set cat; ... --set michael; ... summary",
           "per_set": {s: block([r for r in rows if r["set"] == s]) for s in SETS},
           "per_kind": {k: block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})},
           "pooled": block(rows)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
