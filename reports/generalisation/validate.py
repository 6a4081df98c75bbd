"""Training-side validation of network checkpoints: the data every choice of issue 12 was made on.

    python reports/generalisation/validate.py NAME=CKPT [NAME=CKPT ...] [--out reports/generalisation/validation.json]

Two validation sets, neither a test set of the protocol:

* ``synthetic``: engine partials (all kinds, 8 per subject, seed 1000) of 6 *procedural* subjects
  (:func:`mmpartial.data.sources.synthetic_subjects`, seed 1: quadruped, biped, star, hexapod,
  snake, tripod, 3 poses each), against another pose. No real subject is touched, so a choice made
  here cannot leak any test subject;
* ``engine``: engine partials (4 per subject, seed 1000) of the TOSCA poses of the 8 real subjects:
  the draws the training recipe validates on (not the test draws, seed 7, of make_sets.py). Models
  trained with ``holdout_subjects`` have seen the other subjects' training draws (seed 0);
* ``null`` (session 5): engine partials (4 per subject, all kinds, seed 3000: no training or
  checkpoint-selection draw) of the SHREC'16 null shapes against themselves: the subjects and full
  shapes of SHREC'16 with partiality other than its plane cuts (holes, scans, mixtures).

Per checkpoint: the network's mask at threshold 0.5 scored by area-weighted IoU (``iou``) and the
default pipeline's region (``pipeline_iou``: expected-IoU mask ∪ ZoomOut, `PipelineConfig(second_opinion="off")`),
beside the all-ones and random-region baselines; per kind; per-shape records in the JSON.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from mmpartial.cache import OperatorCache
from mmpartial.data.partiality import PartialitySettings
from mmpartial.data.sources import engine_pairs, load_subjects, synthetic_subjects
from mmpartial.inference import make_initializer, sha256
from mmpartial.operators import lumped_mass
from mmpartial.pipeline import PipelineConfig, localize_pair
from mmpartial.scores import iou, trivial_baselines

REPO = Path(__file__).resolve().parents[2]
SETTINGS = {"n_vertices": [400, 3000], "noise": 0.1}


def validation_sets(data: Path, cache, null: bool = False) -> dict:
    """{set name: samples}; ``null`` adds the null-shape set (session 5; the earlier studies that
    import this function use the first two only)."""
    settings = PartialitySettings.from_dict(SETTINGS)
    real = load_subjects(data / "tosca" / "tosca_hires_76.tar.xz", None, 6000, cache)
    sets = {"synthetic": engine_pairs(synthetic_subjects(1), 8, 1000, settings=settings),
            "engine": engine_pairs(real, 4, 1000, settings=settings, null_share=0.0)}
    if null:
        nulls = load_subjects(None, data / "shrec16" / "null", 6000, cache)
        sets["null"] = engine_pairs(nulls, 4, 3000, settings=settings, null_share=1.0)
    return sets


def score(model, samples, cache, pipeline: bool = False) -> list[dict]:
    init = make_initializer(model, cache=cache)
    rows = []
    for s in samples:
        mass = lumped_mass(s.full.V, s.full.F)
        b = trivial_baselines(s, mass=mass, n_draws=5)
        # with the pipeline, its own network pass gives the network's mask too (PairResult.init), unless
        # the view step placed the pair before the network was asked (init None; since session 11)
        found = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off"), initializer=init) if pipeline else None
        r = found.init if pipeline and found.init is not None else init.predict(s.partial, s.full)
        row = {"name": s.name, "subject": s.cls, "kind": s.meta["kind"], "iou": iou(r.mask, s.gt_full, mass),
               "all_ones_iou": b["all_ones_iou"], "random_region_iou": b["random_region_iou"]}
        if pipeline:
            row["pipeline_iou"] = iou(found.mask, s.gt_full, mass)
        rows.append(row)
    return rows


def _means(rows) -> dict:
    keys = [k for k in ("iou", "pipeline_iou", "all_ones_iou", "random_region_iou") if k in rows[0]]
    out = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    kinds = sorted({r["kind"] for r in rows})
    out["per_kind"] = {k: float(np.mean([r["iou"] for r in rows if r["kind"] == k])) for k in kinds}
    if "pipeline_iou" in rows[0]:
        out["pipeline_per_kind"] = {k: float(np.mean([r["pipeline_iou"] for r in rows if r["kind"] == k]))
                                    for k in kinds}
    out["n"] = len(rows)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("models", nargs="+", help="NAME=CHECKPOINT_OR_ONNX")
    p.add_argument("--out", default=str(REPO / "reports" / "generalisation" / "validation.json"))
    p.add_argument("--data", default=str(REPO.parent / "shared" / "data"))
    p.add_argument("--v2", action="store_true",
                   help="session 5: add the null-shape set and the default pipeline's IoU (--out validation_v2.json)")
    a = p.parse_args(argv)
    out = Path(a.out)
    result = json.loads(out.read_text()) if out.is_file() else {"models": {}}
    result["command"] = "python reports/generalisation/validate.py " + " ".join(argv or sys.argv[1:])
    cache = OperatorCache()
    sets = validation_sets(Path(a.data), cache, null=a.v2)
    for spec in a.models:
        name, path = spec.split("=", 1)
        entry = {"model": path, "sha256": sha256(path)}
        for set_name, samples in sets.items():
            rows = score(path, samples, cache, pipeline=a.v2)
            entry[set_name] = _means(rows)
            entry[set_name + "_per_shape"] = rows
        result["models"][name] = entry
        print(name, {k: {m: round(entry[k][m], 3) for m in ("iou", "all_ones_iou")} for k in sets})
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
