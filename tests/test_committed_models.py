"""The committed leave-one-subject-out models (checkpoints/loso_v5/) are the ones their manifest names,
load as overlap networks, and record a complete training curve."""
import hashlib
import json
from pathlib import Path

import pytest

from mmpartial.inference import load_checkpoint

FOLDER = Path(__file__).resolve().parents[1] / "checkpoints" / "loso_v5"
MANIFEST = json.loads((FOLDER / "MANIFEST.json").read_text())


def test_manifest_lists_every_committed_model():
    on_disk = {p.stem.removeprefix("loso_") for p in FOLDER.glob("loso_*.ckpt")}
    assert on_disk == set(MANIFEST)


@pytest.mark.parametrize("subject", sorted(MANIFEST))
def test_committed_model_matches_its_manifest(subject):
    entry, path = MANIFEST[subject], FOLDER / f"loso_{subject}.ckpt"
    assert hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"]
    assert len(entry["val_iou"]) == 12 and entry["best_val_iou"] == max(entry["val_iou"])
    net, settings, info = load_checkpoint(path)
    assert info["fold"] == "all" and settings.n_full == 2000 and settings.n_partial == 1000
    assert sum(p.numel() for p in net.parameters()) > 0
