"""How much of the 10 % density drop is the metric's, not the pipeline's? (issue 13, density; a diagnosis)

    python experiments/density_floor.py run --set clean|cuts [--shard i/n]
    python experiments/density_floor.py baselines # the clean pairs' trivial baselines
    python experiments/density_floor.py summary   # -> reports/eval/nested/density_floor.json

Issue 13 asks the default pipeline at 10 % of the vertices to stay within 0.03 of its IoU at full
resolution (the paper's Fig. 8). The IoU is an area ratio of *vertex* masks, and at 10 % every vertex
carries ten times the area: on the clean validation cuts, moving the true region's boundary by one
vertex ring costs 0.05 at full resolution and 0.15-0.18 at 10 %. A region that is right to within the
same geometric tolerance is therefore scored lower on the coarse mesh. To separate the two, each pair
here gets

* ``full``: the default pipeline's IoU at full resolution (region ``m``);
* ``transferred``: ``m`` carried to the 10 % mesh by the very rule that makes the 10 % ground truth
  (:meth:`mmpartial.decimate.Decimation.mask_to_coarse`: each coarse vertex takes the barycentric
  average of the fine mask where it projects, thresholded at 0.5), scored there: the IoU a method that
  found exactly the full-resolution answer would get at 10 %;
* ``coarse``: the default pipeline run on the 10 % pair itself (``clean``: run here; ``cuts``: the
  committed record of the same shape, ``views_second_opinion_10_per_shape.jsonl``, which the
  README's density table reports; ``recorded_full`` is its full-resolution record, which ``full`` must
  reproduce).

``full - transferred`` is the metric's share of the drop, ``transferred - coarse`` the pipeline's.
Sets: ``clean``, the 32 nested validation pairs (engine cuts of the null shapes, nested fold-0
checkpoint); ``cuts``, the 120 CUTS shapes with their folds' nested checkpoints (a test reading: it
chooses nothing, and nothing here is chosen). Per pair: ``density_floor_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "density_floor_per_pair.jsonl"
SUMMARY = OUT / "density_floor.json"
SETS = ("clean", "cuts")
FRACTION = 0.1
COARSE_RECORDS = OUT / "views_second_opinion_10_per_shape.jsonl"
FULL_RECORDS = OUT / "views_second_opinion_per_shape.jsonl"
BASELINES = OUT / "density_floor_baselines.jsonl"   # ``clean``: the trivial baselines at both resolutions


def items(which: str):
    """(Sample, checkpoint) of set ``which``."""
    if which == "clean":
        from experiments.refine_k import CHECKPOINT, pairs

        for s in pairs():
            yield s, CHECKPOINT
    elif which == "cuts":
        from experiments.pair_sets import cuts_items

        yield from cuts_items()
    else:
        raise ValueError(f"unknown set {which!r}; known: {SETS}")


def ring_costs(sample) -> tuple[float, float]:
    """(IoU of the true region dilated by one vertex ring, eroded by one) against the truth."""
    from mmpartial.graph import adjacency, dilate, erode
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    A, m, g = adjacency(sample.full.F, sample.full.n_vertices), lumped_mass(sample.full.V, sample.full.F), sample.gt_full
    return iou(dilate(g, A, 1), g, m), iou(erode(g, A, 1), g, m)


def run(which: str, spec: str) -> None:
    from experiments.pair_sets import initializer
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import localize_pair
    from mmpartial.scores import iou

    recorded, recorded_full = {}, {}
    if which == "cuts":
        recorded = {r["shape"]: r["iou"] for r in map(json.loads, COARSE_RECORDS.open())}
        recorded_full = {r["shape"]: r["iou"] for r in map(json.loads, FULL_RECORDS.open())}
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for s, ck in pending(items(which), spec, finished, lambda it: (which, it[0].name)):
            t0 = time.perf_counter()
            init = initializer(ck)
            m = localize_pair(s.partial, s.full, initializer=init).mask
            cache: dict = {}
            c = decimated_sample(s, FRACTION, cache)
            dec = cache[id(s.full)]
            mass, mass_c = lumped_mass(s.full.V, s.full.F), lumped_mass(c.full.V, c.full.F)
            coarse = recorded[s.name] if which == "cuts" else \
                iou(localize_pair(c.partial, c.full, initializer=init).mask, c.gt_full, mass_c)
            line = {"set": which, "name": s.name, "n_full": s.full.n_vertices, "n_full_coarse": c.full.n_vertices,
                    "full": iou(m, s.gt_full, mass), "transferred": iou(dec.mask_to_coarse(m), c.gt_full, mass_c),
                    "coarse": coarse, "recorded_full": recorded_full.get(s.name), "ring_full": ring_costs(s), "ring_coarse": ring_costs(c),
                    "seconds": time.perf_counter() - t0}
            print(json.dumps(line), file=f, flush=True)
            print(which, s.name, {k: round(line[k], 3) for k in ("full", "transferred", "coarse")}, flush=True)


def baselines() -> None:
    """``python experiments/density_floor.py baselines``: the all-ones mask and a random connected region
    of the true area (:func:`mmpartial.scores.trivial_baselines`, 5 draws) of the recorded ``clean``
    pairs at both resolutions, into ``BASELINES`` (CUTS takes them from the committed records)."""
    from mmpartial.data.decimated import decimated_sample
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import trivial_baselines

    finished = done(BASELINES, "set", "name")
    with BASELINES.open("a") as f:
        for s, _ in items("clean"):
            if ("clean", s.name) in finished:
                continue
            line = {"set": "clean", "name": s.name}
            for key, c in (("full", s), ("coarse", decimated_sample(s, FRACTION))):
                b = trivial_baselines(c, mass=lumped_mass(c.full.V, c.full.F), n_draws=5)
                line[key] = {"all_ones": b["all_ones_iou"], "random_region": b["random_region_iou"]}
            print(json.dumps(line), file=f, flush=True)


def _baselines(which: str) -> dict:
    """{name: {"full"|"coarse": {"all_ones", "random_region"}}} of set ``which``."""
    if which == "clean":
        return {r["name"]: r for r in map(json.loads, BASELINES.open())} if BASELINES.is_file() else {}
    out = {}
    for key, path in (("full", FULL_RECORDS), ("coarse", COARSE_RECORDS)):
        for r in map(json.loads, path.open()):
            out.setdefault(r["shape"], {})[key] = {"all_ones": r["all_ones_iou"], "random_region": r["random_region_iou"]}
    return out


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/density_floor.py run --set clean && python experiments/density_floor.py "
                      "run --set cuts && python experiments/density_floor.py summary", "fraction": FRACTION}
    for s in SETS:
        rs = [r for r in rows if r["set"] == s]
        if not rs:
            continue
        b = {k: float(np.mean([r[k] for r in rs])) for k in ("full", "transferred", "coarse")}
        b |= {"n": len(rs), "drop": b["full"] - b["coarse"], "metric_share": b["full"] - b["transferred"],
              "pipeline_share": b["transferred"] - b["coarse"],
              "one_ring_full": [float(np.mean([r["ring_full"][i] for r in rs])) for i in (0, 1)],
              "one_ring_coarse": [float(np.mean([r["ring_coarse"][i] for r in rs])) for i in (0, 1)]}
        base = _baselines(s)
        if all(r["name"] in base for r in rs):
            b |= {f"{k}_{res}": float(np.mean([base[r["name"]][res][k] for r in rs]))
                  for k in ("all_ones", "random_region") for res in ("full", "coarse")}
        out[s] = b
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS, extra={"baselines": baselines}))
