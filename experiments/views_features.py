"""The loose view fit's camera by the network's features along each hypothesis' map (issue 12)

    python experiments/views_features.py run --set procedural21|...|procedural26|humans2|loso [--shard i/n]
    python experiments/views_features.py summary   # -> reports/eval/nested/views_features.json

Where the view step places a single-view partial by a loose rigid fit (``views_region == "view"``), the
best of the fit's 20 continued hypotheses is far above the one of lowest fit score (leave-one-subject-out
test pairs: 0.563 against 0.419, session 18), and nine scores measured so far did not pick better
(``views_agreement.py``, ``views_scores.py``, ``views_consensus.py``, ``views_flips.py``). Those judged a
hypothesis by its residual, its region, or the network's *region*. Here each hypothesis is judged by the
network's *pointwise features* along the map it implies: the fitted partial's vertices land on full
vertices (nearest by position and weighted normal, as :func:`mmpartial.views.fit_region` does), and the
network's extractor features (trained with the InfoNCE correspondence loss; intrinsic, so blind to a
mirror but not to a front against a back) should agree along a right map:

* ``fit``: the view step's own choice (lowest fit score; today's);
* ``cos``: the highest area-weighted mean cosine between each partial vertex's feature and that of the
  full vertex it lands on (features at the network's working resolution, carried to the original
  vertices by the decimation maps, unit-normalised);
* ``dmed``: the lowest median distance (unit-area full shape) between the full vertex a partial vertex
  lands on and the full vertex of nearest feature (the network's own point map);
* ``fit+cos``, ``fit+dmed``: rank sums with ``fit`` (ties by ``fit``).

Pairs, all fresh (never drawn before): ``procedural21`` ... ``procedural26``: engine scans of the
procedural subjects ``synthetic_subjects(21)`` ... ``(26)`` (12 a subject, pair seeds 5100 ... 5600),
the shipped model (it never saw a procedural subject); ``humans2``: ``views_consensus.py``'s fresh scans of
the TOSCA humans (6 a subject, seed 4100, not run there), the shipped model, which trained on these
subjects' other partials, so its features are flattered there and this set can only veto. Only pairs
the view step places by the view count; the others are recorded as placed. A look before this script
(``runs/``, not committed as a result: session 18's procedural11/12 and humans view-placed pairs, which
chose those studies' verdicts) gave on 10 procedural pairs fit 0.41, cos 0.36, dmed 0.48, and on 18
human scans fit 0.28, cos 0.38, dmed 0.34; that look chose the four candidates, nothing else.

The rule, written before any pair below ran: the candidate of highest mean IoU over the view-placed
pairs of ``procedural21``-``23`` (choosing) is adopted as the view step's choice if there it is at
least ``GAIN`` above ``fit``, over those of ``procedural24``-``26`` (confirming) at least
``GAIN_CONFIRM`` above it, and over ``humans2``'s at most ``LOSS`` below it. ``loso`` (the protocol's
test scans and mixtures, each subject with its leave-one-subject-out model) is a test reading: it runs
only after the summary wrote the verdict, and chooses nothing.

Verdict (``views_features.json``): ``fit+cos`` adopted (choosing 0.664 against 0.593, confirming 0.592
against 0.537, humans2 0.307 against 0.311); it is the library's ``ViewConfig.loose_choice`` "features"
(:mod:`mmpartial.view_choice`, the same computation). The LOSO reading afterwards: 0.455 against 0.419.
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
LINES = OUT / "views_features_per_pair.jsonl"
SUMMARY = OUT / "views_features.json"
CHOOSING = ("procedural21", "procedural22", "procedural23")
CONFIRMING = ("procedural24", "procedural25", "procedural26")
SETS = (*CHOOSING, *CONFIRMING, "humans2", "loso")
CANDIDATES = ("cos", "dmed", "fit+cos", "fit+dmed")
CHOICES = ("fit", *CANDIDATES)
GAIN, GAIN_CONFIRM, LOSS = 0.03, 0.02, 0.01
PER_SUBJECT = 12


def pairs(which: str):
    """(name, kind, checkpoint, partial, full, gt_full) of set ``which``, in a fixed order."""
    from experiments import views_agreement as va
    from experiments import views_consensus as vc

    if which in ("humans2", "loso"):
        for name, kind, ck, partial, full, gt in (vc.pairs(which) if which == "humans2" else va.loso_pairs()):
            yield name, kind, ck if ck is not None else _shipped(), partial, full, gt
        return
    from validate import SETTINGS

    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, synthetic_subjects

    seed = int(which[len("procedural"):])
    st = PartialitySettings.from_dict(SETTINGS)
    for s in engine_pairs(synthetic_subjects(seed), PER_SUBJECT, 100 * seed + 3000, kinds=("scan",), settings=st):
        yield s.name, s.meta["kind"], _shipped(), s.partial, s.full, s.gt_full


def _shipped():
    from mmpartial.inference import SHIPPED_DIR

    return SHIPPED_DIR / "default.ckpt"


def hypothesis_scores(lf, partial, full, feat_p, feat_f) -> list[dict]:
    """Per continued fit of ``lf`` (:class:`experiments.loose_views.LooseFits`): its ``cos`` (the library's
    :func:`mmpartial.view_choice.feature_agreement`) and ``dmed`` (module docstring) on the normalised pair."""
    from scipy.spatial import cKDTree

    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.views import image_vertices

    p_n, f_n, _ = normalize_pair(partial, full)
    a = lumped_mass(p_n.V, p_n.F)
    by_feature = cKDTree(feat_f).query(feat_p)[1]
    return [{"cos": float((a * (feat_p * feat_f[j]).sum(axis=1)).sum() / a.sum()),
             "dmed": float(np.median(np.linalg.norm(f_n.V[j] - f_n.V[by_feature], axis=1)))}
            for j in image_vertices(p_n.V, p_n.F, f_n, lf.fits, lf.config.normal_weight)]


def _ranks(values) -> np.ndarray:
    return np.argsort(np.argsort(values, kind="stable"), kind="stable")


def choose(hyps: list, key: str) -> int:
    """Index of the hypothesis (fit-score order) that choice ``key`` picks (module docstring)."""
    fit = _ranks([h["fit"] for h in hyps])
    if key == "fit":
        return int(np.argmin(fit))
    own = {"cos": _ranks([-h["cos"] for h in hyps]), "dmed": _ranks([h["dmed"] for h in hyps])}
    if key in own:
        return int(np.argmin(own[key] + 1e-3 * fit))
    return int(np.argmin(fit + own[key.split("+")[1]] + 1e-3 * fit))


def own_scores(lf, partial, full, feat_p, feat_f) -> tuple[list, dict]:
    """(per hypothesis this study's scores, no extra record fields): :func:`measure`'s default ``scores``."""
    return hypothesis_scores(lf, partial, full, feat_p, feat_f), {}


def measure(name, kind, checkpoint, partial, full, gt, scores=own_scores, choices=CHOICES, pick=None) -> dict:
    """One record: where the view step places the pair and, for a loose single view, every hypothesis'
    IoU and scores, each choice's IoU and the trivial baselines. ``scores(lf, partial, full, feat_p, feat_f)
    -> (per hypothesis a dict of scores, extra record fields)``; ``pick(hyps, choice) -> index`` (default
    :func:`choose`) for each of ``choices`` (``views_spectra.py`` measures its own scores and choices here)."""
    from experiments.loose_views import loose_fits, record_head
    from experiments.pair_sets import as_sample, initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou, trivial_baselines
    from mmpartial.view_choice import vertex_features

    lf = loose_fits(partial, full)
    row, early = record_head(lf, name, kind, checkpoint)
    if early is not None:
        return early
    feat_p, feat_f = vertex_features(initializer(checkpoint), partial, full)
    mass = lumped_mass(full.V, full.F)
    per, extra = scores(lf, partial, full, feat_p, feat_f)
    hyps = [{"iou": iou(r, gt, mass), "fit": m.score, **s} for m, r, s in zip(lf.fits, lf.regions, per)]
    base = trivial_baselines(as_sample(name, kind, partial, full, gt), mass=mass, n_draws=5)
    pick = pick or choose
    return {**row, "placed": "view", "fit_score": lf.fit_score, "hyps": hyps,
            **{k: hyps[pick(hyps, k)]["iou"] for k in choices}, "best": max(h["iou"] for h in hyps),
            "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
            **extra, "seconds": time.perf_counter() - lf.started}


def run(which: str, spec: str) -> None:
    from experiments.loose_views import run_set

    run_set(which, spec, LINES, pairs(which), lambda it: measure(*it), (*CHOICES, "best"))


def block(rows: list) -> dict:
    keys = (*CHOICES, "best", "all_ones", "random_region")
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in keys}}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    placed = {s: {p: sum(r["placed"] == p for r in rows if r["set"] == s) for p in ("not single", "tight", "view")}
              for s in SETS if any(r["set"] == s for r in rows)}
    view = [r for r in rows if r["placed"] == "view"]
    per = {s: block([r for r in view if r["set"] == s]) for s in placed}
    groups = {"choosing": CHOOSING, "confirming": CONFIRMING}
    out = {"command": "python experiments/views_features.py run --set SET (procedural21 ... procedural26, humans2) "
                      "&& python experiments/views_features.py summary (then --set loso)",
           "placed": placed, "per_set": per,
           **{g: block([r for r in view if r["set"] in sets]) for g, sets in groups.items()},
           "rule_bars": {"choosing_gain": GAIN, "confirming_gain": GAIN_CONFIRM, "humans2_loss": LOSS}}
    if "loso" in per:
        out["loso_per_kind"] = {k: block([r for r in view if r["set"] == "loso" and r["kind"] == k])
                                for k in ("scan", "mixed")}
    complete = all(s in placed for s in (*CHOOSING, *CONFIRMING, "humans2"))
    if complete:
        c, f, h = out["choosing"], out["confirming"], per["humans2"]
        pick = max(CANDIDATES, key=lambda k: (c[k], -CANDIDATES.index(k)))
        rule = {f"choosing: {pick} >= fit + {GAIN}": c[pick] >= c["fit"] + GAIN,
                f"confirming: {pick} >= fit + {GAIN_CONFIRM}": f[pick] >= f["fit"] + GAIN_CONFIRM,
                f"humans2: {pick} >= fit - {LOSS}": h[pick] >= h["fit"] - LOSS}
        out["pick"], out["rule"], out["adopted"] = pick, rule, all(rule.values())
        out["median_seconds"] = float(np.median([r["seconds"] for r in view]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, allowed=verdict_gate(SUMMARY, "adopted", "loso")))
