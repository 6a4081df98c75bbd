"""The fitted partial's image: snapped to full-shape vertices, or placed on the surface? (issues 12 and 13)

    python experiments/image_projection.py run --set clean|procedural|noisy|procedural15|real7|clean8 [--shard i/n]
    python experiments/image_projection.py baselines # the trivial baselines of the recorded pairs
    python experiments/image_projection.py summary   # -> reports/eval/nested/image_projection.json

Where the view step's rigid fit is tight the region is the fitted partial's image
(:func:`mmpartial.views.fit_region`): each moved partial vertex is *snapped* to its nearest full
vertex (positions and weighted normals), and the ground-truth rule
(:func:`mmpartial.data.groundtruth.region_from_image`) makes the region of the triangle soup on those
vertices. Snapping moves every image point by up to half an edge of the full shape, so the region's
boundary is off by about half a vertex ring; at 10 % of the vertices a ring holds ten times the area
(``density_floor.py``: the truth moved by one ring scores 0.85 / 0.82 there, 0.95 at full resolution),
and a same-pose cut whose fit is exact loses 0.02-0.05 at 10 % (a first look on 8 clean validation
pairs, printed, not committed, before this script: 0.840 snapped against 0.860 unsnapped at 10 %,
0.994 against 1.000 at full resolution). Variants of the image (the region rule unchanged):

* ``snap``: today's;
* ``moved``: the moved partial's vertices themselves (off the surface by the fit's residual);
* ``ring``: snapped as today, then the closest point on the faces around the snapped vertex (on the
  surface, on the sheet the normals chose, to sub-vertex accuracy).

Only pairs the rigid gate places (``placed: rigid``) can change; the others are recorded as such. Each
pair is measured at full resolution and with both shapes at 10 % of their vertices
(:func:`mmpartial.data.decimated.decimated_sample`), no network. Sets: choosing: ``clean`` (the 32
nested validation cuts), ``procedural`` and ``noisy`` (the 80 distinct procedural and noisy validation
pairs, :func:`experiments.pair_sets.distinct_samples`); confirming, fresh: ``procedural15``
(``synthetic_subjects(15)``, 6 a subject), ``real7`` (real TOSCA subjects, partial and full in different
poses, 4 a subject), ``clean8`` (32 null-shape cuts), seed 3700.

The rule, written before any pair ran: of ``moved`` and ``ring`` the one of higher mean over the
choosing sets' placed pairs at 10 % is adopted if, over the placed pairs of the choosing sets and,
separately, of the confirming sets, it is at least ``GAIN`` above ``snap`` at 10 % and at most ``LOSS_FULL``
below it at full resolution, and on no set at either resolution more than ``LOSS`` below it.
Per pair: ``image_projection_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments import default_or_proposals as dop  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "image_projection_per_pair.jsonl"
BASELINES = OUT / "image_projection_baselines.jsonl"   # the trivial baselines of the same pairs, both resolutions
SUMMARY = OUT / "image_projection.json"
CHOOSING, CONFIRMING = ("clean", "procedural", "noisy"), ("procedural15", "real7", "clean8")
SETS = (*CHOOSING, *CONFIRMING)
VARIANTS = ("snap", "moved", "ring")
FRACTIONS = (1.0, 0.1)
SEED, GAIN, LOSS_FULL, LOSS = 3700, 0.005, 0.002, 0.005


def items(which: str):
    """Samples of set ``which`` (module docstring)."""
    from experiments.pair_sets import as_sample, distinct_samples

    if which in CHOOSING:
        for name, kind, _, partial, full, gt in distinct_samples(which):
            yield as_sample(name, kind, partial, full, gt)
        return
    for s, _ in dop.items(which, SEED, 15, SEED):
        yield s


def ring_points(X: np.ndarray, snapped: np.ndarray, V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(k, 3): for each point ``X[i]``, its closest point on the faces around full vertex ``snapped[i]``."""
    import scipy.sparse as sp

    from mmpartial.data.groundtruth import closest_points_on_triangles

    inc = sp.csr_matrix((np.ones(F.size), (F.ravel(), np.repeat(np.arange(F.shape[0]), 3))),
                        shape=(V.shape[0], F.shape[0]))
    rows = inc[snapped]
    counts = np.diff(rows.indptr)
    owner = np.repeat(np.arange(X.shape[0]), counts)
    tri = V[F[rows.indices]]
    Q, _ = closest_points_on_triangles(X[owner], tri[:, 0], tri[:, 1], tri[:, 2])
    d = np.linalg.norm(X[owner] - Q, axis=1)
    out = V[snapped].copy()
    order = np.lexsort((d, owner))                  # per point, its nearest face first
    first = order[np.r_[True, owner[order][1:] != owner[order][:-1]]]
    out[owner[first]] = Q[first]
    return out


def images(partial, full, match, config) -> dict:
    """{variant: region (n_full,) bool} of the partial moved by ``match`` (module docstring)."""
    from scipy.spatial import cKDTree

    from mmpartial.data.groundtruth import region_from_image
    from mmpartial.mesh import face_areas
    from mmpartial.operators import vertex_normals
    from mmpartial.views import _oriented

    w = config.normal_weight * float(np.sqrt(face_areas(full.V, full.F).sum()))
    tree = cKDTree(_oriented(full.V, vertex_normals(full.V, full.F), w))
    X, N = match.move(partial.V, vertex_normals(partial.V, partial.F))
    snapped = tree.query(_oriented(X, N, w))[1]
    points = {"snap": full.V[snapped], "moved": X, "ring": ring_points(X, snapped, full.V, full.F)}
    return {v: region_from_image(full, P, partial.F) for v, P in points.items()}


def measure(sample, fraction: float) -> dict:
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.views import ViewConfig, match_view, single_view, working_copies

    s = decimated_sample(sample, fraction) if fraction < 1 else sample
    vc = ViewConfig()
    p_n, f_n, _ = normalize_pair(s.partial, s.full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    share, camera = single_view(p_w.V, p_w.F, vc)
    found = match_view(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=(share, camera))
    out = {"fit_score": found.score, "placed": found.score <= vc.gate(f_n.n_vertices)}
    if out["placed"]:
        mass = lumped_mass(s.full.V, s.full.F)
        out |= {v: iou(r, s.gt_full, mass) for v, r in images(p_n, f_n, found, vc).items()}
    return out


def run(which: str, spec: str) -> None:
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s in pending(items(which), spec, finished, lambda it: (which, it.name)):
            t0 = time.perf_counter()
            line = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"),
                    **{f"{int(100 * fr)}": measure(s, fr) for fr in FRACTIONS}, "seconds": time.perf_counter() - t0}
            print(json.dumps(line), file=f, flush=True)
            print(which, s.name, {k: {v: round(line[k][v], 3) for v in VARIANTS if v in line[k]} for k in ("100", "10")},
                  flush=True)


def baselines() -> None:
    """``python experiments/image_projection.py baselines``: the all-ones mask and a random connected
    region of the true area (:func:`mmpartial.scores.trivial_baselines`, 5 draws) of every recorded
    pair, at both resolutions, into ``BASELINES`` (resumable)."""
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import trivial_baselines

    recorded = {(r["set"], r["name"]) for r in map(json.loads, LINES.open())}
    finished = done(BASELINES, "set", "name")
    with BASELINES.open("a") as f:
        for which in SETS:
            if not any(k[0] == which for k in recorded - finished):
                continue
            for s in items(which):
                if (which, s.name) not in recorded or (which, s.name) in finished:
                    continue
                line = {"set": which, "name": s.name}
                for fr in FRACTIONS:
                    c = decimated_sample(s, fr) if fr < 1 else s
                    b = trivial_baselines(c, mass=lumped_mass(c.full.V, c.full.F), n_draws=5)
                    line[f"{int(100 * fr)}"] = {"all_ones": b["all_ones_iou"], "random_region": b["random_region_iou"]}
                print(json.dumps(line), file=f, flush=True)


def block(rows: list, res: str) -> dict:
    base = {(r["set"], r["name"]): r for r in map(json.loads, BASELINES.open())} if BASELINES.is_file() else {}
    placed = [r for r in rows if r[res]["placed"]]
    out = {"n": len(rows), "placed": len(placed), **{v: float(np.mean([p[res][v] for p in placed])) if placed else None
                                                      for v in VARIANTS}}
    if placed and all((p["set"], p["name"]) in base for p in placed):
        out |= {k: float(np.mean([base[(p["set"], p["name"])][res][k] for p in placed])) for k in ("all_ones", "random_region")}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    per = {s: {res: block([r for r in rows if r["set"] == s], res) for res in ("100", "10")}
           for s in SETS if any(r["set"] == s for r in rows)}
    groups = {g: {res: block([r for r in rows if r["set"] in sets], res) for res in ("100", "10")}
              for g, sets in (("choosing", CHOOSING), ("confirming", CONFIRMING))}
    out = {"command": "python experiments/image_projection.py run --set SET (each of the six) && "
                      "python experiments/image_projection.py summary", "per_set": per, **groups}
    if all(s in per for s in CHOOSING) and not all(s in per for s in SETS):
        pick = max(VARIANTS[1:], key=lambda v: groups["choosing"]["10"][v])
        gain = groups["choosing"]["10"][pick] - groups["choosing"]["10"]["snap"]
        if gain < GAIN:   # the choosing sets alone already fail the rule; the confirming ones need not run
            out["pick"], out["adopted"] = pick, False
            out["rule"] = {f"choosing: 10 % gain >= {GAIN}": False}
    if all(s in per for s in SETS):
        pick = max(VARIANTS[1:], key=lambda v: groups["choosing"]["10"][v])
        rule = {}
        for g in groups:
            rule[f"{g}: 10 % gain >= {GAIN}"] = groups[g]["10"][pick] - groups[g]["10"]["snap"] >= GAIN
            rule[f"{g}: full-resolution loss <= {LOSS_FULL}"] = groups[g]["100"][pick] - groups[g]["100"]["snap"] >= -LOSS_FULL
        for s in SETS:
            for res in ("100", "10"):
                if per[s][res]["placed"]:
                    rule[f"{s} at {res} %: loss <= {LOSS}"] = per[s][res][pick] - per[s][res]["snap"] >= -LOSS
        out["pick"], out["rule"], out["adopted"] = pick, rule, all(rule.values())
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, extra={"baselines": baselines}))
