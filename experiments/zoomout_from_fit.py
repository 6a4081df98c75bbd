"""ZoomOut started from the rigid fit's map, not the network's features (issue 12, unseen subjects)

    python experiments/zoomout_from_fit.py run --set procedural39|real39|procedural40|real40|procedural41|real41 [--shard i/n]
    python experiments/zoomout_from_fit.py summary   # -> reports/eval/nested/zoomout_from_fit.json

Two kinds of pair hold most of the distance to issue 12's 0.75 on the leave-one-subject-out protocol:
single views whose rigid fit is loose (the region is the fitted camera's view; 47 of 128 pairs at 0.455)
and pairs the view step leaves to the network path (48 at 0.637), where ZoomOut starts from the
network's feature matches, mostly wrong on a subject it never saw (session 21's anchors did not mend
them). The view step's best rigid fit is a map that needs no training: each partial vertex, moved by
the fit, lands on a full vertex. In another pose it is right on the body and wrong on the limbs that
moved; ZoomOut's spectral refinement is intrinsic, so it can carry the right part of such a map to the
rest. Here ZoomOut (the pipeline's settings, on the network's working meshes and eigenbases) starts
from that map instead, and its map's image is the region:

* a single view placed by its view (``placed`` "view"): ``view`` (today's region), ``zo_fit`` (ZoomOut
  from the placing fit), ``zo_fit_view`` (the two in common);
* a pair left to the network path (``placed`` None): ``network`` (today's region: the expected-IoU mask
  united with ZoomOut from the features), ``zo_fit`` (ZoomOut from the best rigid fit), ``union_fit``
  (the expected-IoU mask united with ``zo_fit``).

Sets (training-side, never drawn before; all kinds): ``procedural39`` / ``real39`` (pair seed 7200)
choose; ``procedural40`` / ``real40`` (7300) and ``procedural41`` / ``real41`` (7400) confirm.
Procedural subjects ``synthetic_subjects(39..41)``, 8 pairs a subject (the users' case: subjects the
shipped model never saw); real TOSCA subjects, partial and full in different poses, 4 a subject;
shipped model.

The rule, written before any pair ran, for each group (view-placed, network path) on its own: the
variant with the highest mean IoU on the choosing sets' pairs of the group is its candidate if it beats
today's region there by at least ``GAIN``; it becomes the default for the group if on the confirming
sets' pairs of the group it beats today's region by at least ``GAIN`` too and on neither kind
(procedural, real) of the confirming sets loses more than ``LOSS``.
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
LINES = OUT / "zoomout_from_fit_per_pair.jsonl"
SUMMARY = OUT / "zoomout_from_fit.json"
SEEDS = {f"{kind}{n}": (seed, n) for n, seed in ((39, 7200), (40, 7300), (41, 7400)) for kind in ("procedural", "real")}
SETS = tuple(SEEDS)
CHOOSING = ("procedural39", "real39")
CONFIRMING = ("procedural40", "real40", "procedural41", "real41")
GROUPS = {"view": ("view", "zo_fit", "zo_fit_view"), "network": ("network", "zo_fit", "union_fit")}
GAIN, LOSS = 0.02, 0.01


def items(which: str):
    from experiments.pair_sets import fresh_engine_pairs

    from mmpartial.inference import SHIPPED_DIR

    seed, procedural_seed = SEEDS[which]
    for s in fresh_engine_pairs(which.startswith("procedural"), seed, procedural_seed, 8, 4):
        yield s, SHIPPED_DIR / "default.ckpt"


def fit_map(partial_n, full_n, fit) -> np.ndarray:
    """(n_partial,) full vertex each partial vertex lands on once moved by ``fit`` (the view step's rule)."""
    from mmpartial.views import ViewConfig, image_vertices

    return image_vertices(partial_n.V, partial_n.F, full_n, [fit], ViewConfig().normal_weight)[0]


def zoomout_from_map(partial, full, net, corr_fine: np.ndarray) -> np.ndarray:
    """(n_full,) bool: the region of ZoomOut's map started from ``corr_fine`` (n_partial,) partial ->
    full vertex on the original meshes, carried to the network's working meshes by nearest vertices."""
    from scipy.spatial import cKDTree

    from mmpartial.data.groundtruth import region_from_image
    from mmpartial.fmaps import ZoomOutConfig, zoomout

    pair = net.prepare(partial, full)
    dec_p, dec_f, t = pair.coarse_p, pair.coarse_f, pair.tensors
    fine_of_coarse_p = cKDTree(partial.V).query(dec_p.V)[1]
    coarse_of_fine_f = cKDTree(dec_f.V).query(full.V)[1]
    corr0 = coarse_of_fine_f[corr_fine[fine_of_coarse_p]]
    c = ZoomOutConfig().fitted(net.settings.k)
    arr = lambda k: t[k].double().numpy()  # noqa: E731
    corr, _ = zoomout(corr0, arr("evals_f"), arr("evecs_f"), arr("evals_p"), arr("evecs_p"), arr("mass_p"),
                      c.k_full, c.k_full_max, c.step)
    return np.asarray(region_from_image(full, dec_f.V[corr], dec_p.F), bool)


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, _view_step, localize_pair, normalize_pair
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    net, cfg = initializer(ckpt), PipelineConfig()
    d = localize_pair(s.partial, s.full, cfg, initializer=net)
    mass = lumped_mass(s.full.V, s.full.F)
    b = trivial_baselines(s.gt_full, mass=mass, F=s.full.F, V=s.full.V)
    row = {"set": which, "name": s.name, "kind": s.meta.get("kind"), "placed": d.views_region,
           "default": iou(d.mask, s.gt_full, mass), "fit_score": d.view_fit_score,
           "all_ones": b["all_ones_iou"], "random_region": b["random_region_iou"]}
    partial_n, full_n, _ = normalize_pair(s.partial, s.full)
    if d.views_region == "view":
        zo = zoomout_from_map(s.partial, s.full, net, fit_map(partial_n, full_n, d.refined))
        today = d.mask.astype(bool)
        row |= {"view": row["default"], "zo_fit": iou(zo, s.gt_full, mass), "zo_fit_view": iou(zo & today, s.gt_full, mass)}
    elif d.views_region is None:
        found = _view_step(partial_n, full_n, cfg, {}, None)[1]
        if found is not None:
            zo = zoomout_from_map(s.partial, s.full, net, fit_map(partial_n, full_n, found))
            start = np.zeros_like(zo) if d.start is None else np.asarray(d.start, bool)
            row |= {"network": row["default"], "zo_fit": iou(zo, s.gt_full, mass),
                    "union_fit": iou(zo | start, s.gt_full, mass), "second_opinion_taken":
                    bool(d.second_opinion and d.second_opinion.get("taken"))}
    row["seconds"] = time.perf_counter() - t0
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec, lambda row: (row["kind"], row["placed"], round(row["default"], 3),
                                    {k: round(row[k], 3) for k in ("zo_fit", "zo_fit_view", "union_fit") if k in row}))


def block(rows: list, variants: tuple) -> dict:
    if not rows:
        return {"n": 0}
    keys = variants + ("all_ones", "random_region")
    return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in keys}}


def group_rows(rows: list, group: str, sets) -> list:
    placed = "view" if group == "view" else None
    return [r for r in rows if r["placed"] == placed and r["set"] in sets and GROUPS[group][1] in r]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/zoomout_from_fit.py run --set SET (" + ", ".join(SETS) + ") && "
                      "python experiments/zoomout_from_fit.py summary",
           "n": len(rows), "rule_bars": {"gain": GAIN, "loss_per_kind": LOSS},
           "all_pairs": block(rows, ("default",)), "groups": {}}
    complete = {r["set"] for r in rows} >= set(CONFIRMING)
    for g, variants in GROUPS.items():
        ch = block(group_rows(rows, g, CHOOSING), variants)
        res = {"choosing": ch, "per_set": {s: block(group_rows(rows, g, (s,)), variants) for s in SETS}}
        if ch["n"]:
            best = max(variants[1:], key=lambda k: ch[k])
            res["candidate"] = best if ch[best] >= ch[variants[0]] + GAIN else None
        if complete and res.get("candidate"):
            c, today = res["candidate"], variants[0]
            conf = block(group_rows(rows, g, CONFIRMING), variants)
            kinds = {k: block(group_rows(rows, g, [s for s in CONFIRMING if s.startswith(k)]), variants)
                     for k in ("procedural", "real")}
            rule = {f"confirming gain >= {GAIN}": conf[c] >= conf[today] + GAIN}
            rule |= {f"{k} loss <= {LOSS}": b["n"] == 0 or b[c] >= b[today] - LOSS for k, b in kinds.items()}
            res |= {"confirming": conf, "confirming_per_kind": kinds, "rule": rule, "adopted": all(rule.values())}
        out["groups"][g] = res
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
