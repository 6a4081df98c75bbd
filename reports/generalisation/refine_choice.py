"""Which refinement should the default pipeline run? Measured on training-side validation only.

    python reports/generalisation/refine_choice.py [--models cat,david,horse,wolf] [--split validation]

For each leave-one-subject-out model ``loso_<s>`` (a subset: ``--models``), on the validation pairs
of dump_predictions.py (engine pairs of the seven training subjects, seed 1000, and the procedural
subjects; nothing of subject ``s``, no test draw), through :func:`mmpartial.pipeline.localize_pair`:

* ``network``: the network mask (threshold 0.5), no refinement;
* ``zoomout``: the network's features + ZoomOut;
* ``dual``: the dual-spectra refinement of the network mask (the shipped default until now);
* ``zoomout+dual``: the dual-spectra refinement started from the ZoomOut mask (issue 13, item 4);
* with ``--extra``: ``dual_soft`` (the dual refinement started from the network's probability) and
  ``dual_prior`` (from the threshold mask, with the prior ``prior_weight`` 1 towards the probability);
* ``default``: the default pipeline (expected-IoU mask ∪ ZoomOut, from dump_predictions.py) on the
  same pairs, for the comparison that chose it;
* ``min_cost``: of these four masks, the one of lowest dual-spectra cost (``Refiner.mask_cost``: the
  binary masks as step potentials against the same partial targets; no ground truth), and
  ``oracle``: the best of the four per pair (an upper bound, not a method).

One JSON line per (model, pair, setting) in ``runs/refine_choice/<split>.jsonl`` (resumable); the
summary (means, per kind, beside all-ones and random regions) in
``reports/generalisation/refine_choice.json``, per-shape records beside it.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.inference import TorchInitializer  # noqa: E402
from mmpartial.operators import lumped_mass  # noqa: E402
from mmpartial.pipeline import PipelineConfig, localize_pair  # noqa: E402
from mmpartial.scores import iou, trivial_baselines  # noqa: E402

SETTINGS = ("network", "zoomout", "dual", "zoomout+dual")
OUT = REPO / "reports" / "generalisation"


def run_pair(s, init) -> dict:
    mass = lumped_mass(s.full.V, s.full.F)
    out = {}
    for name, cfg in (("network", PipelineConfig(second_opinion="off", refine="off")), ("zoomout", PipelineConfig(second_opinion="off", refine="zoomout")),
                      ("dual", PipelineConfig(second_opinion="off", refine="dual"))):
        t0 = time.perf_counter()
        r = localize_pair(s.partial, s.full, cfg, initializer=init)
        out[name] = (r.mask, time.perf_counter() - t0)
    t0 = time.perf_counter()
    zd = localize_pair(s.partial, s.full, PipelineConfig(init="given", refine="dual"), init_mask=out["zoomout"][0])
    out["zoomout+dual"] = (zd.mask, time.perf_counter() - t0 + out["zoomout"][1])
    row = {k: iou(m, s.gt_full, mass) for k, (m, _) in out.items()}
    # the dual-spectra cost of each binary mask (Refiner.mask_cost; the same targets for all four),
    # for selection by cost: network and dual from the first run, zoomout and zoomout+dual from the second
    row["cost"] = {"network": r.refined.init_mask_cost, "dual": r.refined.mask_cost,
                   "zoomout": zd.refined.init_mask_cost, "zoomout+dual": zd.refined.mask_cost}
    row.update({f"{k}_s": t for k, (_, t) in out.items()})
    b = trivial_baselines(s, mass=mass, n_draws=5)
    row.update(all_ones=b["all_ones_iou"], random_region=b["random_region_iou"])
    return row


EXTRA = ("dual_soft", "dual_prior")  # the network's probability as start / as a prior (weight 1, fixed beforehand)


def run_extra(s, init) -> dict:
    """The dual refinement from the network's probability: as the start (``start="probability"``)
    and as a prior (``prior_weight`` 1, fixed before measuring; the threshold mask as start)."""
    import dataclasses

    from mmpartial.align import RefineConfig

    mass = lumped_mass(s.full.V, s.full.F)
    out = {}
    for name, rc in (("dual_soft", RefineConfig(start="probability")), ("dual_prior", RefineConfig(prior_weight=1.0))):
        t0 = time.perf_counter()
        r = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", refine="dual", mask_rule="threshold", union=False,
                                                            refinement=dataclasses.replace(rc, mode="dual")),
                          initializer=init)
        out[name], out[f"{name}_s"] = iou(r.mask, s.gt_full, mass), time.perf_counter() - t0
    return out


def add_default(rows) -> list[dict]:
    """Each row with ``default``: the default pipeline's region (expected-IoU mask ∪ ZoomOut) on the
    same pair, from the network probabilities and ZoomOut masks of dump_predictions.py (same model,
    same pair), when that dump exists."""
    from mmpartial.graph import expected_iou_cut

    out = []
    for r in rows:
        f = REPO / "runs" / "mask_rules" / "validation" / r["model"].removeprefix("loso_") / f"{r['name']}.npz"
        if f.is_file():
            d = np.load(f)
            r = {**r, "default": iou(d["zoomout"] | expected_iou_cut(d["prob"], d["mass"]), d["gt"], d["mass"])}
        out.append(r)
    return out


def summarize(rows) -> dict:
    keys = list(SETTINGS) + ["all_ones", "random_region"]
    with_default = [r for r in rows if "default" in r]
    if with_default:  # on the pairs that have it (all, once the dumps cover the models)
        sub = {k: float(np.mean([r[k] for r in with_default])) for k in keys + ["default"]}
        sub["n"] = len(with_default)
    out = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    out["median_seconds"] = {k: float(np.median([r[f"{k}_s"] for r in rows])) for k in SETTINGS}
    out["n"] = len(rows)
    out["per_kind"] = {kind: {k: float(np.mean([r[k] for r in rows if r["kind"] == kind])) for k in keys}
                       for kind in sorted({r["kind"] for r in rows})}
    out["wins_over_network"] = {k: int(sum(r[k] > r["network"] + 1e-9 for r in rows)) for k in SETTINGS[1:]}
    # selection by the dual-spectra cost among the four masks (no ground truth involved)
    out["min_cost"] = float(np.mean([r[min(r["cost"], key=r["cost"].get)] for r in rows]))
    out["min_cost_of_network_zoomout"] = float(np.mean(
        [r["network"] if r["cost"]["network"] <= r["cost"]["zoomout"] else r["zoomout"] for r in rows]))
    out["oracle"] = float(np.mean([max(r[k] for k in SETTINGS) for r in rows]))
    if with_default:
        out["with_default_pipeline"] = sub
    with_extra = [r for r in rows if all(k in r for k in EXTRA)]
    if with_extra:
        out["with_probability_refinements"] = {
            "n": len(with_extra), **{k: float(np.mean([r[k] for r in with_extra]))
                                     for k in ("network", "dual", *EXTRA, "all_ones")}}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--models", default="cat,david,horse,wolf")
    p.add_argument("--split", default="validation", choices=["validation"])
    p.add_argument("--per-model", type=int, default=None, help="at most this many pairs per model")
    p.add_argument("--extra", action="store_true", help="also the dual refinement from the probability (EXTRA)")
    p.add_argument("--data", default=str(REPO.parent / "shared" / "data"))
    a = p.parse_args(argv)
    from validate import validation_sets

    runs = REPO / "runs" / "refine_choice"
    runs.mkdir(parents=True, exist_ok=True)
    log = runs / f"{a.split}.jsonl"
    done = {(r["model"], r["name"]) for r in map(json.loads, log.open())} if log.is_file() else set()
    cache = OperatorCache()
    sets = validation_sets(Path(a.data), cache)
    for subj in a.models.split(","):
        model = f"loso_{subj}"
        init = TorchInitializer(REPO / "runs" / "loso" / "ckpt" / f"{model}.ckpt", cache=cache)
        samples = sets["synthetic"] + [x for x in sets["engine"] if x.cls != subj]
        if a.per_model:
            samples = samples[:: max(1, len(samples) // a.per_model)][: a.per_model]
        for s in samples:
            if (model, s.name) in done:
                continue
            row = {"model": model, "name": s.name, "subject": s.cls, "kind": s.meta["kind"], **run_pair(s, init)}
            with log.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
        if a.extra:
            extra_log = runs / f"{a.split}_extra.jsonl"
            have = {(r["model"], r["name"]) for r in map(json.loads, extra_log.open())} if extra_log.is_file() else set()
            for s in samples:
                if (model, s.name) in have:
                    continue
                with extra_log.open("a") as fh:
                    fh.write(json.dumps({"model": model, "name": s.name, **run_extra(s, init)}) + "\n")
        print(model, "done", flush=True)
    rows = add_default([r for r in map(json.loads, log.open())])
    extra_log = runs / f"{a.split}_extra.jsonl"
    if extra_log.is_file():
        extra = {(r["model"], r["name"]): r for r in map(json.loads, extra_log.open())}
        rows = [{**r, **{k: v for k, v in extra.get((r["model"], r["name"]), {}).items() if k not in r}} for r in rows]
    result = {"command": "python reports/generalisation/refine_choice.py " + " ".join(argv or sys.argv[1:]),
              "split": a.split, "chosen_on": "training-side validation pairs only (no test draw, no held-out subject)",
              "summary": summarize(rows)}
    m = result["summary"]
    scores = {k: m[k] for k in list(SETTINGS) + ["min_cost", "min_cost_of_network_zoomout"]}
    if m.get("with_default_pipeline", {}).get("n") == m["n"]:  # the default on every pair: it competes too
        scores["default"] = m["with_default_pipeline"]["default"]
    result["chosen"] = max(scores, key=scores.get)
    result["note"] = ("all-ones is higher than every method on this subset (baselines are reported, not chosen); "
                      "the default pipeline was adopted on the larger mask-rule validation (mask_rules.json)")
    (OUT / "refine_choice.json").write_text(json.dumps(result, indent=1))
    (OUT / "refine_choice_per_shape.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    print({k: round(v, 3) for k, v in m.items() if isinstance(v, float)}, "chosen:", result["chosen"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
