"""The committed leave-one-subject-out models (checkpoints/loso_v5/, and the eighth recipe's in
checkpoints/loso_v8/ once committed) are the ones their manifest names, load as overlap networks, and record a
complete training curve."""
import hashlib
import json
from pathlib import Path

import pytest

from mmpartial.inference import load_checkpoint

CHECKPOINTS = Path(__file__).resolve().parents[1] / "checkpoints"
EPOCHS = {"loso_v5": 12, "loso_v8": 5, "loso_v9": 5}  # the recipes' epochs
RECIPES = [r for r in EPOCHS if (CHECKPOINTS / r / "MANIFEST.json").is_file()]


def manifest(recipe):
    return json.loads((CHECKPOINTS / recipe / "MANIFEST.json").read_text())


def test_the_protocols_models_are_committed():
    assert "loso_v5" in RECIPES


@pytest.mark.parametrize("recipe", RECIPES)
def test_manifest_lists_every_committed_model(recipe):
    on_disk = {p.stem.removeprefix("loso_") for p in (CHECKPOINTS / recipe).glob("loso_*.ckpt")}
    assert on_disk == set(manifest(recipe))


@pytest.mark.parametrize("recipe,subject", [(r, s) for r in RECIPES for s in sorted(manifest(r))])
def test_committed_model_matches_its_manifest(recipe, subject):
    entry, path = manifest(recipe)[subject], CHECKPOINTS / recipe / f"loso_{subject}.ckpt"
    assert hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"]
    assert len(entry["val_iou"]) == EPOCHS[recipe] and entry["best_val_iou"] == max(entry["val_iou"])
    net, settings, info = load_checkpoint(path)
    assert info["fold"] == "all" and settings.n_full == 2000 and settings.n_partial == 1000
    assert sum(p.numel() for p in net.parameters()) > 0
