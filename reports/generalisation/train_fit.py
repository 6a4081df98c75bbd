"""Does the leave-one-subject-out network fit its own training pairs? (issue 12, diagnosis)

    python reports/generalisation/train_fit.py cat david      # -> reports/generalisation/train_fit.json

For each held-out subject s, the third recipe's model ``runs/loso_v3/ckpt/loso_<s>.ckpt``
(``loso_v3.sh``) scores the engine pairs it was trained on: the same sources, settings and seed as
its training (``configs/train/engine.yaml`` + loso_v3.sh's overrides; every sixth of the 24 draws
per subject), network alone, threshold mask. Beside it, the all-ones mask on the same pairs. A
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


def fit_rows(subject: str, cache) -> list[dict]:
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
    init = TorchInitializer(REPO / "runs" / "loso_v3" / "ckpt" / f"loso_{subject}.ckpt", cache=cache)
    rows = []
    for x in pairs:
        mass = lumped_mass(x.full.V, x.full.F)
        r = init.predict(x.partial, x.full)
        rows.append({"model": f"loso_v3_{subject}", "name": x.name, "subject": x.cls, "kind": x.meta.get("kind"),
                     "iou": iou(r.mask, x.gt_full, mass), "all_ones_iou": iou(np.ones_like(x.gt_full), x.gt_full, mass)})
    return rows


def main(argv=None) -> int:
    from mmpartial.cache import OperatorCache

    subjects = (argv if argv is not None else sys.argv[1:]) or ["cat", "david"]
    cache = OperatorCache()
    rows = [r for s in subjects for r in fit_rows(s, cache)]
    (OUT / "train_fit_per_pair.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    per = {m: {"n": len(v), "iou": float(np.mean([r["iou"] for r in v])),
               "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in v]))}
           for m in sorted({r["model"] for r in rows}) for v in [[r for r in rows if r["model"] == m]]}
    out = {"command": "python reports/generalisation/train_fit.py " + " ".join(subjects),
           "what": "network alone on its own training engine pairs (every sixth draw), threshold mask",
           "per_model": per, "iou": float(np.mean([r["iou"] for r in rows])),
           "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in rows])), "n": len(rows)}
    (OUT / "train_fit.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
