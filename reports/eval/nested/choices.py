"""Re-make the refinement's non-checkpoint choices on the nested validation pairs (issue 16).

    python reports/eval/nested/choices.py run        # refinements (resumable) -> runs/nested_choices/
    python reports/eval/nested/choices.py summary    # -> reports/eval/nested/choices.{json,_per_shape.jsonl}

The historical choices (docs/protocol.md) were made on CUTS shapes that are test shapes of some fold:
the potential -> mask rule (threshold, min_component, rings) on shapes 2 and 3 of every class, the
working resolution ``n_work`` and the optimiser on ``cuts_cat_shape_1`` / ``cuts_centaur_shape_1``.
Here they are made again, the same way, on the pairs that pick the nested checkpoints
(``configs/train/nested.yaml``: engine plane cuts of the 8 SHREC'16 null shapes, seed 2000; no CUTS
partial of any fold), the first 2 of the 4 per class (16 pairs; the CPU budget):

* starts: the ground truth corrupted as in the historical study (erode 3 rings, dilate 3 rings, 20 %
  moved to a random blob; :func:`mmpartial.data.corrupt.corrupt_gt`, the evaluation's definition);
* variants: ``n_work`` 1000 / 1500 / 2500 with L-BFGS, and Adam at 1500 (every other field at
  ``RefineConfig``'s defaults);
* ``n_work`` and optimiser: the variant of highest mean refined IoU (default mask rule);
* mask rule: the historical grid and objective (``experiments/refinement.py tune --objective
  min_improvement --grid fine``: the largest worst-corruption gain over the start, ties by mean IoU)
  on the potentials of the chosen variant.

The verdict per choice ("confirmed" or the new value) is in ``choices.json``; a changed value would
need the nested table's dual row re-run with it (``reports/eval/nested/run.sh``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
sys.path.insert(0, str(REPO / "experiments"))

from refinement import (CORRUPTIONS, FINE_THRESHOLDS, MIN_COMPONENTS, RINGS, _objective_key,  # noqa: E402
                        _rule_row, corrupt)
from mmpartial.align import Refiner, cleanup_mask, x_from_mask  # noqa: E402
from mmpartial.align_settings import RefineConfig  # noqa: E402
from mmpartial.models.datamodule import nested_validation  # noqa: E402
from mmpartial.models.train_settings import load_settings  # noqa: E402
from mmpartial.operators import lumped_mass  # noqa: E402
from mmpartial.scores import iou  # noqa: E402

RUNS = REPO / "runs" / "nested_choices"
VARIANTS = {"lbfgs_1000": {"n_work": 1000}, "lbfgs_1500": {"n_work": 1500}, "lbfgs_2500": {"n_work": 2500},
            "adam_1500": {"n_work": 1500, "optimizer": "adam"}}


PER_CLASS = 2  # of the 4 validation pairs per class, the first 2 (CPU budget: 16 pairs x 12 runs)


def pairs():
    cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
    out, seen = [], {}
    for s in nested_validation(cfg.data, progress=False):
        seen[s.cls] = seen.get(s.cls, 0) + 1
        if seen[s.cls] <= PER_CLASS:
            out.append(s)
    return out


def run() -> None:
    RUNS.mkdir(parents=True, exist_ok=True)
    (RUNS / "u").mkdir(exist_ok=True)
    log = RUNS / "runs.jsonl"
    done = {json.loads(x)["tag"] for x in log.open()} if log.is_file() else set()
    for i, s in enumerate(pairs()):
        mass = lumped_mass(s.full.V, s.full.F)
        for variant, fields in VARIANTS.items():
            cfg = dataclasses.replace(RefineConfig(), **fields)
            r = None
            for kind in CORRUPTIONS:
                tag = f"{variant}_{kind}_{s.name}"
                if tag in done:
                    continue
                r = r or Refiner(s.partial, s.full, cfg)
                init = corrupt(s.gt_full, s.full.F, mass, kind, seed=10 * i + CORRUPTIONS.index(kind), V=s.full.V)
                t0 = time.perf_counter()
                res = r.run(x_from_mask(r.work.mask_to_work(init), cfg.x_in, cfg.x_out))
                rec = {"tag": tag, "variant": variant, "kind": kind, "name": s.name, "cls": s.cls,
                       "init_iou": iou(init, s.gt_full, mass), "iou": iou(res.mask, s.gt_full, mass),
                       "cost": res.cost, "seconds": time.perf_counter() - t0 + r.setup_seconds,
                       "n_iter": res.n_iter, "n_eval": res.n_eval}
                np.savez_compressed(RUNS / "u" / f"{tag}.npz", u_full=res.u_full.astype(np.float32))
                with log.open("a") as fh:
                    fh.write(json.dumps(rec) + "\n")
                print(f"{tag}: {rec['init_iou']:.3f} -> {rec['iou']:.3f} ({rec['seconds']:.1f} s)", flush=True)


def rule_table(recs, samples) -> list[dict]:
    """Every (threshold, min_component, rings) of the historical fine grid on ``recs``' potentials."""
    u = {r["tag"]: np.load(RUNS / "u" / f"{r['tag']}.npz")["u_full"] for r in recs}
    table = []
    for th in FINE_THRESHOLDS:
        for mc in MIN_COMPONENTS:
            for rings in RINGS:
                ious = []
                for r in recs:
                    s, mass = samples[r["name"]]
                    ious.append(iou(cleanup_mask(u[r["tag"]] < th, s.full.F, mass, mc, rings), s.gt_full, mass))
                table.append(_rule_row(recs, ious, (th, mc, rings)))  # the historical study's grid row
    return table


def summary() -> dict:
    recs = [json.loads(x) for x in (RUNS / "runs.jsonl").open()]
    default = RefineConfig()
    names = {r["name"] for r in recs}
    samples = {s.name: (s, lumped_mass(s.full.V, s.full.F)) for s in pairs() if s.name in names}
    complete = [n for n in sorted(names) if sum(r["name"] == n for r in recs) == len(VARIANTS) * len(CORRUPTIONS)]
    recs = [r for r in recs if r["name"] in complete]
    per_variant = {}
    for v in VARIANTS:
        mine = [r for r in recs if r["variant"] == v]
        per_variant[v] = {"n": len(mine), "mean_iou": float(np.mean([r["iou"] for r in mine])),
                          "mean_init_iou": float(np.mean([r["init_iou"] for r in mine])),
                          "median_seconds": float(np.median([r["seconds"] for r in mine])),
                          "per_corruption_iou": {k: float(np.mean([r["iou"] for r in mine if r["kind"] == k]))
                                                 for k in CORRUPTIONS}}
    best = max(per_variant, key=lambda v: per_variant[v]["mean_iou"])
    table = rule_table([r for r in recs if r["variant"] == best], samples)
    rule = max(table, key=_objective_key("min_improvement"))
    current = {"threshold": default.threshold, "min_component": default.min_component, "rings": default.rings}
    cur_row = next(t for t in table if all(t[k] == v for k, v in current.items()))
    chosen_fields = VARIANTS[best]
    return {
        "command": "python reports/eval/nested/choices.py run && python reports/eval/nested/choices.py summary",
        "made_on": f"{len(complete)} engine plane cuts of the SHREC'16 null shapes (configs/train/nested.yaml: "
                   f"seed 2000, the first {PER_CLASS} of 4 per class), corrupted ground-truth starts; no CUTS partial",
        "variants": per_variant,
        "working_resolution_and_optimiser": {
            "chosen": best, "current": f"{default.optimizer}_{default.n_work}",
            "verdict": "confirmed" if (chosen_fields.get("optimizer", "lbfgs") == default.optimizer
                                       and chosen_fields["n_work"] == default.n_work) else "changed"},
        "mask_rule": {"objective": "min over corruptions of (mean refined IoU - mean initial IoU), ties by mean IoU",
                      "on_variant": best, "chosen": {k: rule[k] for k in ("threshold", "min_component", "rings")},
                      "chosen_row": rule, "current": current, "current_row": cur_row,
                      "verdict": "confirmed" if all(rule[k] == v for k, v in current.items()) else "changed",
                      "top5": sorted(table, key=_objective_key("min_improvement"), reverse=True)[:5]},
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("step", choices=["run", "summary"])
    a = p.parse_args(argv)
    if a.step == "run":
        run()
        return 0
    result = summary()
    (HERE / "choices.json").write_text(json.dumps(result, indent=1) + "\n")
    recs = [json.loads(x) for x in (RUNS / "runs.jsonl").open()]
    (HERE / "choices_per_shape.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    print(json.dumps({k: result[k] for k in ("working_resolution_and_optimiser",)}, indent=1))
    print(json.dumps({k: v for k, v in result["mask_rule"].items() if k in ("chosen", "current", "verdict")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
