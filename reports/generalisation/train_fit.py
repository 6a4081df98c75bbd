"""Does the leave-one-subject-out network fit its own training pairs? (issue 12, diagnosis)

    python reports/generalisation/train_fit.py cat david [--recipes loso_v3 loso_v5 loso_v6]
        # -> reports/generalisation/train_fit.json

For each held-out subject s and recipe R (default: the third, ``loso_v3``), the model
``runs/R/ckpt/loso_<s>.ckpt`` scores the engine pairs it was trained on: the same sources, settings
and seed as its training (``configs/train/engine.yaml`` + the data overrides that loso_v3.sh,
loso_v5.sh and loso_v6.sh share; every sixth of the 24 draws per subject), network alone,
threshold mask. Beside it, the all-ones mask on the same pairs. A
network that is near the all-ones mask on its own training pairs is under-fitting, not (only)
failing to generalise. Per pair: ``train_fit_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

OUT = REPO / "reports" / "generalisation"
OVERRIDES = ["--data.sources.null", "../shared/data/shrec16/null", "--data.sources.stretch", "0.15",
             "--data.sources.pairs_per_subject", "24"]


def fit_rows(subject: str, cache, recipes=("loso_v3",)) -> list[dict]:
    from mmpartial.data.sources import SUBJECTS, engine_pairs, load_subjects
    from mmpartial.inference import TorchInitializer
    from mmpartial.models.datamodule import repo_path
    from mmpartial.models.train_settings import load_settings
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    cfg = load_settings(REPO / "configs" / "train" / "engine.yaml", OVERRIDES + ["--data.holdout_subjects", f"[{subject}]"])
    src = cfg.data.sources
    keep = [x for x in SUBJECTS if x != subject]
    subjects = load_subjects(repo_path(src.tosca), repo_path(src.null), int(src.template_vertices), cache, keep)
    pairs = engine_pairs(subjects, int(src.pairs_per_subject), int(src.seed), settings=src.partiality,
                         stretch=float(src.stretch))[::6]
    rows = []
    for recipe in recipes:
        init = TorchInitializer(REPO / "runs" / recipe / "ckpt" / f"loso_{subject}.ckpt", cache=cache)
        for x in pairs:
            mass = lumped_mass(x.full.V, x.full.F)
            r = init.predict(x.partial, x.full)
            rows.append({"model": f"{recipe}_{subject}", "name": x.name, "subject": x.cls, "kind": x.meta.get("kind"),
                         "iou": iou(r.mask, x.gt_full, mass),
                         "all_ones_iou": iou(np.ones_like(x.gt_full), x.gt_full, mass)})
    return rows


def main(argv=None) -> int:
    from mmpartial.cache import OperatorCache

    import argparse

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("subjects", nargs="*", default=["cat", "david"])
    p.add_argument("--recipes", nargs="+", default=["loso_v3"])
    a = p.parse_args(argv)
    subjects = a.subjects
    cache = OperatorCache()
    rows = [r for s in subjects for r in fit_rows(s, cache, a.recipes)]
    (OUT / "train_fit_per_pair.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    per = {m: {"n": len(v), "iou": float(np.mean([r["iou"] for r in v])),
               "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in v]))}
           for m in sorted({r["model"] for r in rows}) for v in [[r for r in rows if r["model"] == m]]}
    out = {"command": "python reports/generalisation/train_fit.py " + " ".join(sys.argv[1:] if argv is None else argv),
           "what": "network alone on its own training engine pairs (every sixth draw), threshold mask",
           "per_model": per, "iou": float(np.mean([r["iou"] for r in rows])),
           "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in rows])), "n": len(rows)}
    (OUT / "train_fit.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
