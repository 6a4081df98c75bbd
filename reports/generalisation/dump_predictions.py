"""Dump the network's per-vertex probabilities (and its ZoomOut mask) for the mask-rule study.

    python reports/generalisation/dump_predictions.py validation   # training-side sets, LOSO models
    python reports/generalisation/dump_predictions.py test         # LOSO test sets (runs/ood/<s>)

``validation``: for each leave-one-subject-out model ``loso_<s>``, the engine validation pairs
(seed 1000, validate.py) of the *other seven* subjects and the procedural subjects' pairs; no draw
of a test set and nothing of subject ``s``. ``test``: ``loso_<s>`` on ``runs/ood/<s>``.
One ``.npz`` per (model, pair) under ``runs/mask_rules/<split>/<s>/`` (resumable): prob (n_full,),
zoomout (n_full,) bool, gt (n_full,) bool, mass (n_full,), ratio (area(partial)/area(full)), and
the full shape (V, F), so that mask_rules.py scores any rule without the network.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.data.pairs import load_pairs  # noqa: E402
from mmpartial.data.sources import SUBJECTS  # noqa: E402
from mmpartial.inference import TorchInitializer  # noqa: E402
from mmpartial.fmaps import ZoomOutRefiner  # noqa: E402
from mmpartial.operators import face_areas, lumped_mass  # noqa: E402


def dump(model: Path, samples, out: Path, cache) -> None:
    out.mkdir(parents=True, exist_ok=True)
    init = TorchInitializer(model, cache=cache)
    zo = ZoomOutRefiner(initializer=init)
    for s in samples:
        path = out / f"{s.name}.npz"
        if path.is_file():
            continue
        r = init.predict(s.partial, s.full)
        z = zo.run(s.partial, s.full)
        ratio = face_areas(s.partial.V, s.partial.F).sum() / face_areas(s.full.V, s.full.F).sum()
        kind = (s.meta or {}).get("kind", s.name.split("_")[-2] if "_" in s.name else "")
        tmp = path.with_name(path.stem + ".part.npz")
        np.savez(tmp, prob=r.prob_full.astype(np.float32), zoomout=z.mask, gt=s.gt_full,
                 mass=lumped_mass(s.full.V, s.full.F), ratio=float(ratio), F=s.full.F.astype(np.int32), V=s.full.V,
                 subject=s.cls, kind=str(kind))
        tmp.replace(path)
    print(out, len(samples), flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("split", choices=["validation", "test"])
    p.add_argument("--subjects", default=",".join(SUBJECTS))
    p.add_argument("--data", default=str(REPO.parent / "shared" / "data"))
    a = p.parse_args(argv)
    cache = OperatorCache()
    if a.split == "validation":
        from validate import validation_sets

        sets = validation_sets(Path(a.data), cache)
    for s in a.subjects.split(","):
        model = REPO / "runs" / "loso" / "ckpt" / f"loso_{s}.ckpt"
        out = REPO / "runs" / "mask_rules" / a.split / s
        if a.split == "test":
            import json

            meta = {m["name"]: m for m in map(json.loads, open(REPO / "runs" / "ood" / s / "meta.jsonl"))}
            samples = load_pairs(REPO / "runs" / "ood" / s)
            for x in samples:
                x.meta = meta[x.name]
        else:
            samples = sets["synthetic"] + [x for x in sets["engine"] if x.cls != s]
        dump(model, samples, out, cache)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
