"""The loose view fit's camera by the dual Dirichlet spectra of each hypothesis' region (issue 12)

    python experiments/views_spectra.py run --set procedural42|...|procedural47|humans3 [--shard i/n]
    python experiments/views_spectra.py summary   # -> reports/eval/nested/views_spectra.json
    python experiments/views_spectra.py run --set loso   # a test reading, only after the summary's verdict

Where the view step places a single-view partial by a loose rigid fit, the library picks among the fit's
20 continued hypotheses by the rank sum of the fit score and the network's feature agreement along each
hypothesis' map (``ViewConfig.loose_choice: features``, session 19; :mod:`mmpartial.view_choice`). Both
judges see the *map*; neither sees whether the *region* the hypothesis gives is the shape of the
partial. This project's own measurement does: the partial's Dirichlet LBO and SI-LBO eigenvalues are
those of its region on the full shape up to the deformation, whatever the pose (isometry invariance),
while a rigid residual is spoiled by the pose and the network by the unseen subject. Per hypothesis:

* ``spec``: the mean relative error of the region's first 20 Dirichlet eigenvalues against the partial's,
  LBO plus SI-LBO (the largest edge-connected piece of the faces with all three vertices in the region,
  on the normalised pair: both shapes scaled by the full shape's area, so the same units);
  ``lbo`` and ``si``: each metric's half alone.

Choices (ties to the better fit): ``fit+cos`` (today's default; the baseline), and the candidates
``fit+cos+spec``, ``fit+cos+lbo``, ``fit+cos+si``: three-way rank sums. A look before this script (on
session 19's view-placed pairs of ``procedural22``, ``procedural23`` and 10 of the 18 of ``humans2``,
which chose that session's verdict; records in ``runs/``, not a result) gave 38 pairs: fit 0.549,
fit+cos 0.601, fit+cos+spec 0.625, spec alone 0.473, fit+spec 0.515 (best of 20: 0.715). That look
chose the candidates, nothing else: the region's spectra are a weak judge alone and may add to the
other two.

Pairs, all fresh (never drawn before): ``procedural42`` ... ``procedural47``: engine scans of the
procedural subjects ``synthetic_subjects(42)`` ... ``(47)`` (12 a subject, pair seeds 7500, 7600, ...,
8000), the shipped model (it never saw a procedural subject); ``humans3``: engine scans of the TOSCA
humans (6 a subject, seed 8100), the shipped model, which trained on these subjects' other partials,
so this set can only veto. Only pairs the view step places by a loose view count.

The rule, written before any pair below ran: the candidate of highest mean IoU over the view-placed
pairs of ``procedural42``-``44`` (choosing; ties to the order above) is adopted as the view step's
choice if there it is at least ``GAIN`` above ``fit+cos``, over those of ``procedural45``-``47``
(confirming) at least ``GAIN_CONFIRM`` above it, and over ``humans3``'s at most ``LOSS`` below it.
``loso`` (the protocol's test scans and mixtures, each subject with its leave-one-subject-out model)
is a test reading: it runs only after the summary wrote the verdict, and chooses nothing.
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
LINES = OUT / "views_spectra_per_pair.jsonl"
SUMMARY = OUT / "views_spectra.json"
CHOOSING = ("procedural42", "procedural43", "procedural44")
CONFIRMING = ("procedural45", "procedural46", "procedural47")
SETS = (*CHOOSING, *CONFIRMING, "humans3", "loso")
BASE = "fit+cos"
CANDIDATES = ("fit+cos+spec", "fit+cos+lbo", "fit+cos+si")
CHOICES = ("fit", "spec", BASE, *CANDIDATES)
GAIN, GAIN_CONFIRM, LOSS = 0.03, 0.02, 0.01
PER_SUBJECT, PER_HUMAN, K = 12, 6, 20


def pair_seed(which: str) -> int:
    """The engine seed of set ``procedural<s>``: 7500 for s = 42, then 100 more per subject seed."""
    return 7500 + 100 * (int(which[len("procedural"):]) - 42)


def pairs(which: str):
    """(name, kind, checkpoint, partial, full, gt_full) of set ``which``, in a fixed order."""
    from validate import SETTINGS

    from experiments import views_agreement as va
    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects, synthetic_subjects
    from mmpartial.inference import SHIPPED_DIR

    shipped = SHIPPED_DIR / "default.ckpt"
    st = PartialitySettings.from_dict(SETTINGS)
    if which == "loso":
        yield from va.loso_pairs()
        return
    if which == "humans3":
        real = load_subjects(REPO.parent / "shared" / "data" / "tosca" / "tosca_hires_76.tar.xz", None, 6000,
                             OperatorCache(), subjects=va.HUMANS)
        samples = engine_pairs(real, PER_HUMAN, 8100, kinds=("scan",), settings=st, null_share=0.0)
    else:
        samples = engine_pairs(synthetic_subjects(int(which[len("procedural"):])), PER_SUBJECT, pair_seed(which),
                               kinds=("scan",), settings=st)
    for s in samples:
        yield s.name, s.meta["kind"], shipped, s.partial, s.full, s.gt_full


def region_errors(partial, full, regions) -> list[dict]:
    """Per region (n_full,) bool on ``full``: the relative Dirichlet eigenvalue errors ``lbo``, ``si``
    (k = ``K`` each) of its largest piece against ``partial``'s (module docstring); inf where the piece
    has fewer than 3 K vertices or its spectra fail."""
    from experiments.region_spectra_selection import region_mesh, relative_error
    from mmpartial.descriptors import spectra

    target = spectra(partial, K, bc="dirichlet")
    out = []
    for r in regions:
        mesh = region_mesh(full, np.asarray(r, bool))
        row = {"lbo": np.inf, "si": np.inf}
        if mesh is not None and mesh.n_vertices >= 3 * K:
            try:
                ev = spectra(mesh, K, bc="dirichlet")
                row = {"lbo": relative_error(ev[0], target[0]), "si": relative_error(ev[1], target[1])}
            except Exception as exc:  # a degenerate region: it cannot be chosen
                row["error"] = str(exc)[:200]
        row["spec"] = row["lbo"] + row["si"]
        out.append(row)
    return out


def _ranks(values) -> np.ndarray:
    return np.argsort(np.argsort(np.asarray(values, float), kind="stable"), kind="stable")


def choose(hyps: list, key: str) -> int:
    """Index of the hypothesis (fit-score order) that choice ``key`` picks: the lowest sum of the named
    scores' ranks (fit, spec, lbo, si ascending; cos descending), ties to the better fit."""
    fit = _ranks([h["fit"] for h in hyps])
    total = np.zeros(len(hyps))
    for part in key.split("+"):
        total += _ranks([-h["cos"] for h in hyps]) if part == "cos" else _ranks([h[part] for h in hyps])
    return int(np.argmin(total + 1e-3 * fit))


def scores(lf, partial, full, feat_p, feat_f) -> tuple[list, dict]:
    """(per hypothesis its ``cos`` and spectral errors, {"spectra_seconds": their time}) for
    :func:`experiments.views_features.measure`."""
    from experiments.views_features import hypothesis_scores
    from mmpartial.pipeline import normalize_pair

    p_n, f_n, _ = normalize_pair(partial, full)
    t0 = time.perf_counter()
    spec = region_errors(p_n, f_n, lf.regions)
    seconds = time.perf_counter() - t0
    cos = hypothesis_scores(lf, partial, full, feat_p, feat_f)
    return [{"cos": c["cos"], **e} for c, e in zip(cos, spec)], {"spectra_seconds": seconds}


def measure(name, kind, checkpoint, partial, full, gt) -> dict:
    """One record: where the view step places the pair and, for a loose single view, every hypothesis'
    IoU and scores, each choice's IoU and the trivial baselines (``views_features.measure`` with
    :func:`scores` and this study's choices)."""
    from experiments.views_features import measure as features_measure

    return features_measure(name, kind, checkpoint, partial, full, gt, scores=scores, choices=CHOICES, pick=choose)


def run(which: str, spec: str) -> None:
    from experiments.loose_views import run_set

    run_set(which, spec, LINES, pairs(which), lambda it: measure(*it), (*CHOICES, "best"))


def block(rows: list) -> dict:
    keys = (*CHOICES, "best", "all_ones", "random_region")
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in keys}}


def resolution(rows: list) -> dict:
    """How far the spectra see the best camera (a diagnosis, never a choice): per pair, the spectral error of the
    hypothesis of highest IoU minus the lowest error, and its rank by error (0: the lowest), medians over ``rows``."""
    gap, rank, low = [], [], []
    for r in rows:
        h = [x for x in r["hyps"] if np.isfinite(x["spec"])]
        best, errs = max(h, key=lambda x: x["iou"]), sorted(x["spec"] for x in h)
        gap.append(best["spec"] - errs[0])
        rank.append(errs.index(best["spec"]))
        low.append(errs[0])
    return {"n": len(rows), "median_gap": float(np.median(gap)), "median_rank": float(np.median(rank)),
            "median_lowest_error": float(np.median(low)), "hypotheses": int(np.median([len(r["hyps"]) for r in rows]))}


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    placed = {s: {p: sum(r["placed"] == p for r in rows if r["set"] == s) for p in ("not single", "tight", "view")}
              for s in SETS if any(r["set"] == s for r in rows)}
    view = [r for r in rows if r["placed"] == "view"]
    per = {s: block([r for r in view if r["set"] == s]) for s in placed}
    groups = {"choosing": CHOOSING, "confirming": CONFIRMING}
    out = {"command": "python experiments/views_spectra.py run --set SET (procedural42 ... procedural47, humans3) "
                      "&& python experiments/views_spectra.py summary (then --set loso)",
           "placed": placed, "per_set": per,
           **{g: block([r for r in view if r["set"] in sets]) for g, sets in groups.items()},
           "rule_bars": {"base": BASE, "choosing_gain": GAIN, "confirming_gain": GAIN_CONFIRM, "humans3_loss": LOSS}}
    if "loso" in per:
        out["loso_per_kind"] = {k: block([r for r in view if r["set"] == "loso" and r["kind"] == k])
                                for k in ("scan", "mixed")}
    if all(s in placed for s in (*CHOOSING, *CONFIRMING, "humans3")):
        c, f, h = out["choosing"], out["confirming"], per["humans3"]
        pick = max(CANDIDATES, key=lambda k: (c[k], -CANDIDATES.index(k)))
        rule = {f"choosing: {pick} >= {BASE} + {GAIN}": c[pick] >= c[BASE] + GAIN,
                f"confirming: {pick} >= {BASE} + {GAIN_CONFIRM}": f[pick] >= f[BASE] + GAIN_CONFIRM,
                f"humans3: {pick} >= {BASE} - {LOSS}": h[pick] >= h[BASE] - LOSS}
        out["pick"], out["rule"], out["adopted"] = pick, rule, all(rule.values())
        out["median_spectra_seconds"] = float(np.median([r["spectra_seconds"] for r in view]))
        out["spectral_resolution"] = resolution([r for r in view if r["set"] != "loso"])
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, allowed=verdict_gate(SUMMARY, "adopted", "loso")))
