"""Which camera for a loosely fitted scan: the rigid fit's, or the one the network agrees with? (issue 12)

    python experiments/views_agreement.py run --set procedural11|procedural12|humans|loso [--shard i/n]
    python experiments/views_agreement.py summary   # -> reports/eval/nested/views_agreement.json

The default pipeline's view step gives a single-view partial whose rigid fit is loose the full shape's
view from the fitted camera (``views_region == "view"``). On the leave-one-subject-out test pairs this
path is bimodal: a right camera gives 0.5-0.9, a wrong one (a human's front for its back, a rotational
symmetry of a star) a disjoint view near 0; ``views_flips.py`` (session 11) showed that the best of the
fit's 20 continued hypotheses is far above its choice (0.50 against 0.28 on human scans) and that no
*extrinsic or pointwise-intrinsic* score picks it. A rigid residual cannot tell a front from a back of a
body in another pose; the network's region (intrinsic, blind to the mirror but not to front and back)
might. Scores of each continued fit's region ``r`` (the full shape's view from its camera), the lowest
rank chosen:

* ``fit``: the view step's own score (today's choice);
* ``agree_region``: minus the area IoU of ``r`` with the region the pipeline would give without the
  view step (expected-IoU mask of the network's probability, union ZoomOut's region);
* ``agree_prob``: minus the soft area IoU of ``r`` with the network's probability ``p``:
  ``sum a r p / sum a max(r, p)``;
* ``fit+agree``: the rank sum of ``fit`` and ``agree_region`` (ties by ``fit``);
* ``net``: not a camera: the network path's region itself (the view step placing no loose fit).

Pairs (training side): ``procedural11`` / ``procedural12``: engine scans and mixtures of the
procedural subjects ``synthetic_subjects(11)`` / ``(12)`` (8 a subject, seeds 3100 / 3200, never drawn
before), the shipped model (it never saw a procedural subject); ``humans``: fresh engine scans of the
TOSCA humans david, michael and victoria, partial and full in different poses (6 a subject, seed 3300),
the shipped model (which trained on these subjects' other partials: the network's agreement is
flattered there, so this set can only veto). Only pairs the view step places by the view
(single-view share >= 0.85, fit score above the gate) can change; the others are recorded as skipped.

The rule, written before any pair ran: a score other than ``fit`` is a candidate if over
``procedural11``'s view-placed pairs its mean IoU is at least ``GAIN_CHOOSE`` above ``fit``'s; the
candidate of highest mean is adopted as the view step's choice if over ``procedural12``'s view-placed
pairs it is at least ``GAIN_CONFIRM`` above ``fit`` and over ``humans``' at most ``LOSS`` below.
``loso`` (the protocol's test scans and mixtures, each subject with its leave-one-subject-out model,
``runs/ood``, ``runs/loso_v5/ckpt``) is a test reading: it runs only after the summary wrote the
verdict, and chooses nothing.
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

from experiments.records import run_summary_main, verdict_gate  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "views_agreement_per_pair.jsonl"
SUMMARY = OUT / "views_agreement.json"
SETS = ("procedural11", "procedural12", "humans", "loso")
SCORES = ("fit", "agree_region", "agree_prob", "fit+agree")
CHOICES = (*SCORES, "net")
GAIN_CHOOSE, GAIN_CONFIRM, LOSS = 0.03, 0.02, 0.01
HUMANS = ("david", "michael", "victoria")


def pairs(which: str):
    """(name, kind, checkpoint, partial, full, gt_full) of set ``which``, in a fixed order."""
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects, synthetic_subjects
    from mmpartial.inference import SHIPPED_DIR

    shipped = SHIPPED_DIR / "default.ckpt"
    st = PartialitySettings.from_dict(SETTINGS)
    if which.startswith("procedural"):
        seed = int(which[len("procedural"):])
        samples = engine_pairs(synthetic_subjects(seed), 8, 100 * seed + 2000, kinds=("scan", "mixed"), settings=st)
    elif which == "humans":
        real = load_subjects(REPO.parent / "shared" / "data" / "tosca" / "tosca_hires_76.tar.xz", None, 6000,
                             OperatorCache(), subjects=HUMANS)
        samples = engine_pairs(real, 6, 3300, kinds=("scan",), settings=st, null_share=0.0)
    elif which == "loso":
        yield from loso_pairs()
        return
    else:
        raise ValueError(f"unknown set {which!r}; known: {SETS}")
    for s in samples:
        yield s.name, s.meta["kind"], shipped, s.partial, s.full, s.gt_full


def loso_pairs():
    """The protocol's test scans and mixtures (``runs/ood/<subject>``), each with its subject's model."""
    from experiments.pair_sets import kind_of, loso_items

    for s, ck in loso_items():
        if kind_of(s.name) in ("scan", "mixed"):
            yield s.name, kind_of(s.name), ck, s.partial, s.full, s.gt_full


def soft_iou(region: np.ndarray, prob: np.ndarray, mass: np.ndarray) -> float:
    """sum a r p / sum a max(r, p): the area IoU of a binary region (n,) with a probability (n,)."""
    r = region.astype(float)
    return float((mass * r * prob).sum() / max((mass * np.maximum(r, prob)).sum(), 1e-300))


def choose(fits: list, key: str) -> int:
    """Index of the fit that score ``key`` chooses (lowest rank; ``fit+agree`` ties broken by ``fit``)."""
    if key == "fit":
        return int(np.argmin([f["fit"] for f in fits]))
    if key in ("agree_region", "agree_prob"):
        return int(np.argmax([f[key] for f in fits]))
    r_fit = np.argsort(np.argsort([f["fit"] for f in fits], kind="stable"), kind="stable")
    r_agree = np.argsort(np.argsort([-f["agree_region"] for f in fits], kind="stable"), kind="stable")
    return int(np.argmin(r_fit + r_agree + 1e-3 * r_fit))


def measure(name, kind, checkpoint, partial, full, gt) -> dict:
    """One record: where the view step places the pair and, for a loose single view, every fit's IoU
    and scores, the network path's IoU and the trivial baselines."""
    from experiments.loose_views import loose_fits, record_head
    from experiments.pair_sets import as_sample, initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    lf = loose_fits(partial, full)
    row, early = record_head(lf, name, kind, checkpoint)
    if early is not None:
        return early
    mass = lumped_mass(full.V, full.F)
    net = localize_pair(partial, full, PipelineConfig(views="off", second_opinion="off"),
                        initializer=initializer(checkpoint))
    rows = [{"iou": iou(r, gt, mass), "fit": m.score, "agree_region": iou(r, net.mask, mass),
             "agree_prob": soft_iou(r, net.prob, mass)} for m, r in zip(lf.fits, lf.regions)]
    base = trivial_baselines(as_sample(name, kind, partial, full, gt), mass=mass, n_draws=5)
    return {**row, "placed": "view", "fit_score": lf.fit_score, "fits": rows,
            **{k: rows[choose(rows, k)]["iou"] for k in SCORES}, "net": iou(net.mask, gt, mass),
            "best": max(f["iou"] for f in rows), "all_ones": base["all_ones_iou"],
            "random_region": base["random_region_iou"], "seconds": time.perf_counter() - lf.started}


def run(which: str, spec: str) -> None:
    from experiments.loose_views import run_set

    run_set(which, spec, LINES, pairs(which), lambda it: measure(*it), (*CHOICES, "best"))


def means(rows: list) -> dict:
    view = [r for r in rows if r["placed"] == "view"]
    out = {"n": len(rows), "view_placed": len(view),
           "placed": {p: sum(r["placed"] == p for r in rows) for p in ("not single", "tight", "view")}}
    for k in (*CHOICES, "best", "all_ones", "random_region"):
        out[k] = float(np.mean([r[k] for r in view])) if view else None
    out["per_kind"] = {kd: {k: float(np.mean([r[k] for r in view if r["kind"] == kd])) for k in (*CHOICES, "all_ones")}
                       for kd in sorted({r["kind"] for r in view})}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    by = {s: means([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}
    out = {"command": "python experiments/views_agreement.py run --set procedural11 && ... --set procedural12 && "
                      "... --set humans && python experiments/views_agreement.py summary (then --set loso)",
           "sets": by, "rule": {"gain_choose": GAIN_CHOOSE, "gain_confirm": GAIN_CONFIRM, "loss": LOSS}}
    choose_set = by.get("procedural11")
    if choose_set and choose_set["view_placed"]:
        gains = {k: choose_set[k] - choose_set["fit"] for k in CHOICES if k != "fit"}
        cands = [k for k, g in gains.items() if g >= GAIN_CHOOSE]
        pick = max(cands, key=lambda k: choose_set[k]) if cands else None
        out["choose"] = {"gains": gains, "candidates": cands, "candidate": pick}
        if pick and "procedural12" in by and "humans" in by:
            confirm = by["procedural12"][pick] - by["procedural12"]["fit"]
            humans = by["humans"][pick] - by["humans"]["fit"]
            out["confirm"] = {"procedural12_gain": confirm, "humans_gain": humans,
                              "adopted": bool(confirm >= GAIN_CONFIRM and humans >= -LOSS)}
        elif not pick:
            out["confirm"] = {"adopted": False}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, allowed=verdict_gate(SUMMARY, "confirm", "loso")))
