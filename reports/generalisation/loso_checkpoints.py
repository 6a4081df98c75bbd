"""The leave-one-subject-out protocol's models, committed: install a retraining, restore it.

    python reports/generalisation/loso_checkpoints.py install   # runs/loso_v5 -> checkpoints/loso_v5/ + MANIFEST.json
    python reports/generalisation/loso_checkpoints.py restore   # checkpoints/loso_v5/ -> runs/loso_v5/ckpt/
    ... --recipe loso_v8 install|restore                        # the eighth recipe's models (session 24)
    ... --recipe loso_v9 install|restore                        # the ninth recipe's (session 25: new draws every epoch)

The protocol's default rows use the fifth recipe's eight models (one per held-out subject,
``loso_retrain.sh``, about 18 min each, two at once on 2 cores). Until session 21 they lived under
``runs/`` (not committed) and every fresh machine retrained them. The retraining of sessions 21-22, with
the same command, is deterministic but does not rebuild all the earlier models: its validation curves
differ from those committed in ``validation_curves.json`` (session 8; already at epoch 0), and it
reproduces session 20's protocol records for victoria and horse only (docs/generalisation.md,
"Sessions 21-22"). ``install`` copies every finished retraining
(all 12 epochs in its ``metrics.csv``) into ``checkpoints/loso_v5/`` and writes ``MANIFEST.json``: per
subject the sha256, the validation IoU per epoch (engine pairs of the training subjects, seed 1000) and
its largest difference from the committed curve. ``restore`` puts the committed models where the
scripts look (``runs/loso_v5/ckpt/loso_<subject>.ckpt``), checking each sha256, and never over a
different file. ``--recipe loso_v8``: the same for the eighth recipe (``loso_v8.sh``, 5 epochs; no earlier
curve to compare with).
"""
from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
from pathlib import Path

from mmpartial.inference import sha256

REPO = Path(__file__).resolve().parents[2]
EPOCHS = {"loso_v5": 12, "loso_v8": 5, "loso_v9": 5}  # recipe -> epochs of a finished training
CURVES = REPO / "reports" / "generalisation" / "validation_curves.json"


def paths(recipe: str) -> tuple[Path, Path, Path]:
    """(runs folder, committed folder, its MANIFEST.json) of ``recipe``."""
    committed = REPO / "checkpoints" / recipe
    return REPO / "runs" / recipe, committed, committed / "MANIFEST.json"


def curve(subject: str, recipe: str = "loso_v5") -> list:
    """[(epoch, val_iou)] of the retraining of ``subject`` under runs/ ([] where there is none)."""
    path = paths(recipe)[0] / "train" / subject / "foldall" / "version_0" / "metrics.csv"
    if not path.is_file():
        return []
    return [(int(r["epoch"]), float(r["val_iou"])) for r in csv.DictReader(path.open()) if r.get("val_iou")]


def install(recipe: str = "loso_v5") -> dict:
    runs, committed, manifest_path = paths(recipe)
    old = json.loads(CURVES.read_text())["curves"]
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    committed.mkdir(parents=True, exist_ok=True)
    for ck in sorted((runs / "ckpt").glob("loso_*.ckpt")):
        subject = ck.stem.removeprefix("loso_")
        mine = curve(subject, recipe)
        if len(mine) != EPOCHS[recipe]:
            continue
        before = {r["epoch"]: r["val_iou"] for r in old.get(f"{recipe}/train/{subject}", [])}
        shutil.copyfile(ck, committed / ck.name)
        manifest[subject] = {"sha256": sha256(ck), "best_val_iou": max(v for _, v in mine),
                             "val_iou": [v for _, v in mine],
                             "max_abs_difference_from_committed_curve": max(abs(v - before[e]) for e, v in mine)
                             if len(before) == EPOCHS[recipe] else None}
    manifest_path.write_text(json.dumps({k: manifest[k] for k in sorted(manifest)}, indent=1) + "\n")
    return manifest


def restore(recipe: str = "loso_v5") -> list:
    """Copy each committed model (sha256 checked against the manifest) to runs/; a different file
    already there is left alone and named in the error."""
    runs, committed, manifest_path = paths(recipe)
    if not manifest_path.is_file():
        raise SystemExit(f"{manifest_path}: no committed models")
    manifest, dest, done, clash = json.loads(manifest_path.read_text()), runs / "ckpt", [], []
    dest.mkdir(parents=True, exist_ok=True)
    for subject, entry in manifest.items():
        src, dst = committed / f"loso_{subject}.ckpt", dest / f"loso_{subject}.ckpt"
        if sha256(src) != entry["sha256"]:
            raise SystemExit(f"{src}: its sha256 is not the one in {manifest_path}")
        if dst.is_file() and sha256(dst) != entry["sha256"]:
            clash.append(str(dst))
            continue
        shutil.copyfile(src, dst)
        done.append(subject)
    if clash:
        raise SystemExit(f"left alone (another model is there): {', '.join(clash)}")
    return done


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=("install", "restore"))
    p.add_argument("--recipe", choices=sorted(EPOCHS), default="loso_v5")
    a = p.parse_args(argv)
    print(json.dumps({"install": install, "restore": restore}[a.command](a.recipe), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
