"""ZoomOut's settings and basis, chosen on out-of-distribution validation pairs (issues 12 and 13)

    python experiments/zoomout_variants.py run --set procedural27|real9|clean10|procedural28|real10|clean11 [--shard i/n]
    python experiments/zoomout_variants.py summary   # -> reports/eval/nested/zoomout_variants.json

Where the view step does not place a pair, the default pipeline's region is the expected-IoU mask of
the network's probability united with ZoomOut's region (:class:`mmpartial.fmaps.ZoomOutRefiner`).
ZoomOut's settings (16 -> 64 full eigenfunctions by 4, the initial feature map restricted to full
vertices of probability >= 0.5) were fixed on CUTS-era data and never measured out of distribution,
and its basis is the LBO's only, in a project about two metrics. Variants of ZoomOut, each put into
the same union, all from the same network pass:

* ``lbo``: the pipeline's ZoomOut (the library's code; the baseline);
* ``k8``, ``k24``: 8 or 24 full eigenfunctions for the initial map (then ZoomOut to 64 as before);
* ``t03``, ``t07``, ``tall``: the initial map restricted to probability >= 0.3, >= 0.7, or not at all;
* ``si``: ZoomOut in the scale-invariant metric's Neumann eigenbasis (the SI-LBO, alpha 0.33, of the
  same working meshes; the partial's eigenfunctions counted below the full shape's k-th eigenvalue, as
  for the LBO), the pipeline's schedule;
* ``dual``: both bases at once: each iteration's point map is the nearest neighbour in the
  concatenation of the two spectral embeddings (each basis orthonormal in its own metric's mass), and
  each basis' functional map follows that one point map.

``own_lbo`` (this script's ZoomOut loop in the LBO basis, the code ``si`` and ``dual`` use) is recorded
beside ``lbo`` to show the loop is ZoomOut's. Pairs, all fresh training-side pairs (never drawn
before), the sets of ``mask_pieces.py`` at new seeds: choosing, seed 5700: ``procedural27``
(``synthetic_subjects(27)``, 6 a subject, shipped model), ``real9`` (the real TOSCA subjects, partial
and full in different poses, 4 a subject, shipped model), ``clean10`` (32 null-shape cuts, nested fold-0
checkpoint); confirming, seed 5800: ``procedural28``, ``real10``, ``clean11``. Step 7 (the axiomatic
search's second opinion) is off in these records: it would run after the union and take a few pairs.

The rule, written before any pair ran, over the pairs the view step does not place: the variant of
highest mean union IoU over the choosing pairs is adopted (as ZoomOut's default settings, or its basis)
if over the choosing pairs and, separately, over the confirming pairs its union is at least ``GAIN``
above ``lbo``'s and on each of the six sets at most ``LOSS`` below it. Test readings (CUTS, the
leave-one-subject-out pairs) come only after the verdict, and choose nothing.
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
from experiments.records import group_rule, run_pairs, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "zoomout_variants_per_pair.jsonl"
SUMMARY = OUT / "zoomout_variants.json"
CHOOSING = {"procedural27": (5700, 27), "real9": (5700, 27), "clean10": (5700, 27)}
CONFIRMING = {"procedural28": (5800, 28), "real10": (5800, 28), "clean11": (5800, 28)}
SETS = (*CHOOSING, *CONFIRMING)
SETTINGS = {"k8": {"k_full": 8}, "k24": {"k_full": 24}, "t03": {"threshold": 0.3}, "t07": {"threshold": 0.7},
            "tall": {"threshold": 0.0}}
VARIANTS = ("lbo", *SETTINGS, "si", "dual")
GAIN, LOSS = 0.01, 0.005


def items(which: str):
    return dop.items_at(which, CHOOSING | CONFIRMING)


def spectral_zoomout(corr: np.ndarray, bases: list, k_full: int, k_full_max: int, step: int) -> np.ndarray:
    """ZoomOut from the point map ``corr`` (n_p,) partial -> full vertex in one or more bases at once.

    ``bases``: [(evals_f (K,), evecs_f (n_f, K), evals_p (K_p,), evecs_p (n_p, K_p), mass_p (n_p,))], each
    basis orthonormal in its own mass; the full basis grows from ``k_full`` to ``k_full_max`` by ``step``
    and each partial basis follows by :func:`mmpartial.fmaps.partial_k`. Each step: every basis' map
    ``C = Phi_p^T M_p Phi_f[corr]`` from the current point map, then the point map is the nearest
    neighbour of the partial's concatenated embeddings among the full's ``Phi_f C^T``. Returns (n_p,)."""
    from scipy.spatial import cKDTree

    from mmpartial.fmaps import partial_k

    def sizes(k):
        return [(min(k, ef.shape[1]), min(partial_k(min(k, ef.shape[1]), lf, lp), ep.shape[1]))
                for lf, ef, lp, ep, _ in bases]

    k = k_full
    while True:
        s = sizes(k)
        Cs = [ep[:, :kp].T @ (m[:, None] * ef[corr, :kf]) for (_, ef, _, ep, m), (kf, kp) in zip(bases, s)]
        emb_f = np.hstack([ef[:, :kf] @ C.T for (_, ef, _, _, _), (kf, _), C in zip(bases, s, Cs)])
        emb_p = np.hstack([ep[:, :kp] for (_, _, _, ep, _), (_, kp) in zip(bases, s)])
        corr = cKDTree(emb_f).query(emb_p)[1]
        if k >= k_full_max:
            return corr
        k = min(k + step, k_full_max)


def si_basis(mesh, k: int, scale: float):
    """(evals (k,), evecs (n, k), SI mass (n,)) of the SI-LBO (Neumann) of ``mesh`` scaled by ``scale``."""
    import dataclasses

    from mmpartial.descriptors import SpectralShape
    from mmpartial.operators import DEFAULT_ALPHA

    sh = SpectralShape(dataclasses.replace(mesh, V=mesh.V * scale))
    evals, evecs = sh.eigenpairs(k, "si", DEFAULT_ALPHA)
    return evals, evecs, sh.bundle(DEFAULT_ALPHA).mass_si


def variant_regions(partial, full, net, start: np.ndarray) -> dict:
    """{variant: ZoomOut region (n_full,) bool} and ``own_lbo`` for one pair (module docstring)."""
    import dataclasses

    from mmpartial.data.groundtruth import region_from_image
    from mmpartial.fmaps import ZoomOutConfig, ZoomOutRefiner, feature_map
    from mmpartial.inference import sigmoid
    from mmpartial.mesh import face_areas

    pair = net.prepare(partial, full)
    feats = net.features(pair.tensors)
    base = ZoomOutConfig().fitted(net.settings.k)
    out = {"lbo": ZoomOutRefiner(config=base, initializer=net).run(partial, full, pair, feats).mask}
    for name, change in SETTINGS.items():
        zc = dataclasses.replace(base, **change)
        out[name] = ZoomOutRefiner(config=zc, initializer=net).run(partial, full, pair, feats).mask
    t = pair.tensors
    lbo = (t["evals_f"].double().numpy(), t["evecs_f"].double().numpy(), t["evals_p"].double().numpy(),
           t["evecs_p"].double().numpy(), t["mass_p"].double().numpy())
    dec_f, dec_p = pair.coarse_f, pair.coarse_p
    scale = 1.0 / np.sqrt(face_areas(dec_f.V, dec_f.F).sum())
    k = lbo[1].shape[1]
    lf, ef, mf = si_basis(dec_f, k, scale)
    lp, ep, mp = si_basis(dec_p, lbo[3].shape[1], scale)
    si = (lf, ef, lp, ep, mp)
    corr0 = feature_map(feats[0], feats[1], sigmoid(feats[3]) >= base.threshold)
    for name, bases in (("own_lbo", [lbo]), ("si", [si]), ("dual", [lbo, si])):
        corr = spectral_zoomout(corr0, bases, base.k_full, base.k_full_max, base.step)
        out[name] = np.asarray(region_from_image(full, dec_f.V[corr], dec_p.F), bool)
    return out


def record(which: str, s, ckpt) -> dict:
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    net = initializer(ckpt)   # loaded once per process
    mass = lumped_mass(s.full.V, s.full.F)
    res = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off"), initializer=net)
    row = {"set": which, "name": s.name, "kind": s.meta.get("kind", "cut"), "placed": res.views_region}
    base = trivial_baselines(s.gt_full, mass=mass, F=s.full.F, V=s.full.V)
    row.update(all_ones=base["all_ones_iou"], random_region=base["random_region_iou"], pipeline=iou(res.mask, s.gt_full, mass))
    if res.views_region is None:
        regions = variant_regions(s.partial, s.full, net, res.start)
        row["zoomout"] = {k: iou(m, s.gt_full, mass) for k, m in regions.items()}
        row["union"] = {k: iou(m | res.start, s.gt_full, mass) for k, m in regions.items()}
        row["lbo_matches_pipeline"] = bool(np.array_equal(regions["lbo"] | res.start, res.mask))
    row["seconds"] = time.perf_counter() - t0
    return row


def run(which: str, spec: str) -> None:
    run_pairs(LINES, which, items(which), record, spec, lambda row: (
        row["kind"], row["placed"], round(row["pipeline"], 3), {k: round(v, 3) for k, v in row.get("union", {}).items()}))


def block(rows: list) -> dict:
    out = {"n": len(rows), "all_ones": float(np.mean([r["all_ones"] for r in rows])),
           "random_region": float(np.mean([r["random_region"] for r in rows]))}
    for k in (*VARIANTS, "own_lbo"):
        out[k] = float(np.mean([r["union"][k] for r in rows]))
        out[f"{k}_alone"] = float(np.mean([r["zoomout"][k] for r in rows]))
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    net_path = [r for r in rows if r["placed"] is None]
    per_set = {s: block([r for r in net_path if r["set"] == s]) for s in SETS if any(r["set"] == s for r in net_path)}
    groups = {g: block([r for r in net_path if r["set"] in sets]) for g, sets in (("choosing", CHOOSING), ("confirming", CONFIRMING))
              if any(r["set"] in sets for r in net_path)}
    out = {"command": "python experiments/zoomout_variants.py run --set SET (procedural27, real9, clean10, procedural28, "
                      "real10, clean11) && python experiments/zoomout_variants.py summary",
           "n": len(rows), "network_path": len(net_path), "groups": groups, "per_set": per_set,
           "per_kind": {k: block([r for r in net_path if r["kind"] == k]) for k in sorted({r["kind"] for r in net_path})},
           "lbo_matches_pipeline": sum(r["lbo_matches_pipeline"] for r in net_path),
           "rule_bars": {"gain": GAIN, "loss_per_set": LOSS}}
    if all(s in per_set for s in SETS):
        pick, rule = group_rule(groups, per_set, VARIANTS[1:], "lbo", GAIN, LOSS)
        out["pick"], out["rule"], out["adopted"] = pick, rule, all(rule.values())
        out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
