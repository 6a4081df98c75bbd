"""A single view's region: the fitted camera's view, or a variant of it? (issue 12, scans and mixtures)

    python experiments/view_region_variants.py run --set procedural35|real35|procedural36|real36|... [--shard i/n]
    python experiments/view_region_variants.py summary   # -> reports/eval/nested/view_region_variants.json

Where the partial is a single view (a scan, or a mixture with a scan in it) and its rigid fit is not
tight, the default pipeline's region is the full shape's view from the fitted camera (``views_region``
"view"). On the leave-one-subject-out protocol those pairs are the largest gap to issue 12's 0.75 (47
of 128 pairs at 0.455). A scan in one pose seen against a template in another does not see the same
faces: a limb that moved, or the camera's direction a little off. This study keeps the fitted camera and
asks which region to make from it, for the pairs the view step places by a view (no other pair changes):

* ``view``: today's region (the default pipeline's mask, which it is);
* ``image``: the fitted partial's image (:func:`mmpartial.views.fit_region`, the rigid branch's region);
* ``union`` / ``inter``: view and image together / in common;
* ``dilate1`` / ``dilate2`` / ``erode1``: the view grown by one or two vertex rings, or shrunk by one;
* ``cone_any`` / ``cone_all``: faces seen from any / every one of 7 cameras, the fitted one and 6 at
  ``CONE_DEG`` around it (largest piece).

Sets (training-side, drawn fresh; only the kinds that can be single views, scans and mixtures, are run):
``procedural35`` / ``real35`` (pair seed 6800) and ``procedural36`` / ``real36`` (6900) choose;
``procedural37`` / ``real37`` (7000) and ``procedural38`` / ``real38`` (7100) confirm. Procedural
subjects ``synthetic_subjects(35..38)``, 8 pairs a subject; real TOSCA subjects (partial and full in
different poses), 4 a subject; shipped model (the view step learns nothing; its loose-view camera
choice uses the network's features).

The rule, written before any pair ran: on the choosing sets' view-placed pairs the variant with the
highest mean IoU is the candidate, if it beats ``view`` there by at least ``GAIN``; it becomes the
default if on the confirming sets' view-placed pairs it beats ``view`` by at least ``GAIN`` too, and
on neither kind (procedural, real) of the confirming sets loses more than ``LOSS``.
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
LINES = OUT / "view_region_variants_per_pair.jsonl"
SUMMARY = OUT / "view_region_variants.json"
SEEDS = {f"{kind}{n}": (seed, n) for n, seed in ((35, 6800), (36, 6900), (37, 7000), (38, 7100))
         for kind in ("procedural", "real")}
SETS = tuple(SEEDS)
CHOOSING = ("procedural35", "real35", "procedural36", "real36")
CONFIRMING = ("procedural37", "real37", "procedural38", "real38")
VARIANTS = ("view", "image", "union", "inter", "dilate1", "dilate2", "erode1", "cone_any", "cone_all")
KINDS_RUN = ("scan", "mixed")
CONE_DEG = 10.0
GAIN, LOSS = 0.02, 0.01


def items(which: str):
    from experiments.pair_sets import fresh_engine_pairs

    from mmpartial.inference import SHIPPED_DIR

    seed, procedural_seed = SEEDS[which]
    for s in fresh_engine_pairs(which.startswith("procedural"), seed, procedural_seed, 8, 4):
        if s.meta.get("kind") in KINDS_RUN:
            yield s, SHIPPED_DIR / "default.ckpt"


def cone(direction: np.ndarray, degrees: float, n: int = 6) -> list:
    """The unit ``direction`` (3,) and ``n`` directions at ``degrees`` around it."""
    d = direction / np.linalg.norm(direction)
    a = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(d, a)
    t = np.radians(degrees)
    return [d] + [np.cos(t) * d + np.sin(t) * (np.cos(p) * a + np.sin(p) * b)
                  for p in np.linspace(0, 2 * np.pi, n, endpoint=False)]


def variants(partial_n, full_n, found, view: np.ndarray) -> dict:
    """(n_full,) bool regions of every variant (module docstring) from the fitted ViewMatch ``found``."""
    from mmpartial.graph import adjacency, components, dilate
    from mmpartial.views import MeshViews, ViewConfig, fit_region

    A = adjacency(full_n.F, full_n.n_vertices)
    image = fit_region(partial_n.V, partial_n.F, full_n, found, ViewConfig())
    views = MeshViews(full_n.V, full_n.F)
    seen = np.array([views.faces(d) for d in cone(found.camera, CONE_DEG)])

    def largest(faces):
        m = np.zeros(full_n.n_vertices, bool)
        m[full_n.F[faces].ravel()] = True
        if not m.any():
            return m
        lab = components(A, m)
        return lab == np.bincount(lab[m]).argmax()

    return {"view": view, "image": image, "union": view | image, "inter": view & image,
            "dilate1": dilate(view, A, 1), "dilate2": dilate(view, A, 2), "erode1": ~dilate(~view, A, 1),
            "cone_any": largest(seen.any(axis=0)), "cone_all": largest(seen.all(axis=0))}


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    net = initializer(ckpt)
    d = localize_pair(s.partial, s.full, PipelineConfig(), initializer=net)
    mass = lumped_mass(s.full.V, s.full.F)
    b = trivial_baselines(s.gt_full, mass=mass, F=s.full.F, V=s.full.V)
    row = {"set": which, "name": s.name, "kind": s.meta.get("kind"), "placed": d.views_region,
           "default": iou(d.mask, s.gt_full, mass), "all_ones": b["all_ones_iou"],
           "random_region": b["random_region_iou"], "gt_area": float(mass[s.gt_full.astype(bool)].sum() / mass.sum())}
    if d.views_region == "view":
        partial_n, full_n, _ = normalize_pair(s.partial, s.full)
        regions = variants(partial_n, full_n, d.refined, d.mask.astype(bool))
        row |= {k: iou(m, s.gt_full, mass) for k, m in regions.items()}
        row["area"] = {k: float(mass[m].sum() / mass.sum()) for k, m in regions.items()}
    row["seconds"] = time.perf_counter() - t0
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec, lambda row: (row["kind"], row["placed"], round(row["default"], 3),
                                    {k: round(row[k], 3) for k in VARIANTS if k in row}))


def block(rows: list) -> dict:
    keys = VARIANTS + ("all_ones", "random_region", "gt_area")
    out = {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in keys}} if rows else {"n": 0}
    if rows:
        out["area"] = {k: float(np.mean([r["area"][k] for r in rows])) for k in VARIANTS}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    placed = [r for r in rows if r["placed"] == "view"]
    group = lambda names: [r for r in placed if r["set"] in names]  # noqa: E731
    out = {"command": "python experiments/view_region_variants.py run --set SET (" + ", ".join(SETS) + ") && "
                      "python experiments/view_region_variants.py summary",
           "n": len(rows), "view_placed": len(placed), "rule_bars": {"gain": GAIN, "loss_per_kind": LOSS},
           "per_set": {s: block(group([s])) for s in SETS if any(r["set"] == s for r in rows)},
           "choosing": block(group(CHOOSING))}
    if out["choosing"]["n"]:
        best = max(VARIANTS[1:], key=lambda k: out["choosing"][k])
        out["candidate"] = best if out["choosing"][best] >= out["choosing"]["view"] + GAIN else None
    if {r["set"] for r in rows} >= set(CONFIRMING) and out.get("candidate"):
        c, conf = out["candidate"], block(group(CONFIRMING))
        out["confirming"] = conf
        kinds = {k: block([r for r in group(CONFIRMING) if r["set"].startswith(k)]) for k in ("procedural", "real")}
        out["confirming_per_kind"] = kinds
        rule = {f"confirming gain >= {GAIN}": conf[c] >= conf["view"] + GAIN}
        rule |= {f"{k} loss <= {LOSS}": b[c] >= b["view"] - LOSS for k, b in kinds.items()}
        out["rule"], out["adopted"] = rule, all(rule.values())
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
