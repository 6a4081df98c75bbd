"""Can the overlap network fit a handful of engine pairs? (issue 12, a diagnosis; nothing chosen)

    python experiments/overfit_probe.py      # -> reports/generalisation/overfit_probe.json (+ _per_pair.jsonl)

The fifth recipe's leave-one-subject-out models score their own training pairs barely above the all-ones
mask (``train_fit.json``). Is that a model or pipeline fault (a network that cannot represent the task, or
an inference path that differs from training) or a data-budget one? The probe trains the engine recipe
(``configs/train/engine.yaml``) on 8 engine pairs only (subjects cat and wolf, 4 draws each, seed 0; no
CUTS; 40 epochs; validation: 2 other draws a subject, seed 1000) and scores, through the library's
inference path (:class:`mmpartial.inference.TorchInitializer`, threshold 0.5), its own 8 training pairs and
the 4 validation pairs with the weights of the last epoch and of the best validation epoch (the exported
checkpoint), beside the all-ones mask. A training-side diagnosis: no test pair is touched.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

OUT = REPO / "reports" / "generalisation"
RUN = REPO / "runs" / "overfit_probe"
KEEP, PAIRS, VAL_PAIRS, EPOCHS = ("cat", "wolf"), 4, 2, 40


def overrides() -> list:
    """train.py flags of the probe: no CUTS, ``PAIRS`` / ``VAL_PAIRS`` draws a subject, every subject but ``KEEP`` out."""
    from mmpartial.data.sources import SUBJECTS

    return ["--data.sources.shrec16", "null", "--data.sources.pairs_per_subject", str(PAIRS),
            "--data.sources.validation_pairs_per_subject", str(VAL_PAIRS),
            "--data.holdout_subjects", "[" + ",".join(s for s in SUBJECTS if s not in KEEP) + "]"]


def train() -> None:
    if (RUN / "ckpt" / "best.ckpt").is_file():
        return
    subprocess.run([sys.executable, str(REPO / "train.py"), "--config", str(REPO / "configs/train/engine.yaml"),
                    "--fold", "all", "--no-progress", *overrides(), "--trainer.max_epochs", str(EPOCHS),
                    "--checkpoint.export_dir", str(RUN / "ckpt"), "--checkpoint.name", "best.ckpt",
                    "--output.dir", str(RUN / "train")], check=True, cwd=REPO)


def export_last() -> Path:
    """The last epoch's weights with the exported checkpoint's metadata (working resolution, recipe)."""
    import torch

    best = torch.load(RUN / "ckpt" / "best.ckpt", map_location="cpu", weights_only=False)
    last = torch.load(RUN / "train" / "foldall" / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    best.update(state_dict=last["state_dict"], epoch=last["epoch"], global_step=last["global_step"])
    path = RUN / "ckpt" / "last.ckpt"
    torch.save(best, path)
    return path


def pairs():
    """(role, Sample): the training draws (seed 0) and the validation draws (seed 1000), as train.py makes them."""
    from mmpartial.cache import OperatorCache
    from mmpartial.data.sources import engine_pairs, load_subjects
    from mmpartial.models.datamodule import repo_path
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "engine.yaml", overrides())
    src = cfg.data.sources
    subjects = load_subjects(repo_path(src.tosca), None, int(src.template_vertices), OperatorCache(), list(KEEP))
    for role, n, seed in (("train", PAIRS, int(src.seed)), ("validation", VAL_PAIRS, int(src.seed) + 1000)):
        for s in engine_pairs(subjects, n, seed, settings=src.partiality, stretch=float(src.stretch)):
            yield role, s


def main() -> dict:
    from mmpartial.inference import TorchInitializer
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    train()
    nets = {"last_epoch": TorchInitializer(export_last()), "best_validation_epoch": TorchInitializer(RUN / "ckpt" / "best.ckpt")}
    rows = []
    for role, s in pairs():
        mass = lumped_mass(s.full.V, s.full.F)
        row = {"role": role, "name": s.name, "all_ones": iou(np.ones(s.full.n_vertices, bool), s.gt_full, mass)}
        for key, net in nets.items():
            row[key] = iou(net.predict(s.partial, s.full).prob_full >= 0.5, s.gt_full, mass)
        rows.append(row)
    report = json.loads((RUN / "train" / "foldall" / "report.json").read_text())
    val_curve = curve(RUN)
    out = {"command": "python experiments/overfit_probe.py", "subjects": list(KEEP), "epochs": EPOCHS,
           "best_validation_epoch": int(np.argmax(val_curve)), "validation_curve": val_curve,
           "global_step": report["global_step"]}
    for role in ("train", "validation"):
        rs = [r for r in rows if r["role"] == role]
        out[role] = {"n": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in ("last_epoch", "best_validation_epoch", "all_ones")}}
    (OUT / "overfit_probe_per_pair.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (OUT / "overfit_probe.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


def curve(run: Path) -> list:
    """The validation IoU per epoch from the training's CSV log."""
    import csv

    rows = csv.DictReader((run / "train" / "foldall" / "version_0" / "metrics.csv").open())
    return [float(r["val_iou"]) for r in rows if r.get("val_iou")]


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
