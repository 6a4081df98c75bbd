"""Does re-sampling a coarse input up to the network's working density help? (issues 12 and 13: density)

    python experiments/upsample_density.py [--fractions 1 0.25 0.1] [--methods none midpoint loop]
        [--checkpoint checkpoints/nested_fold0.ckpt] [--out runs/upsample_density]

At 10 % of the vertices a SHREC'16 full shape has about 1000 vertices and its partial about 500:
half the network's working resolution (2000 / 1000), which the network never saw in training.
Here an input below the working resolution is subdivided (midpoint: the surface is unchanged; Loop:
smoothed) until it has more vertices than the target, then quadric-decimated to the target; the
maps back to the input are closest-point projections, as for any decimation. Measured on the
nested validation pairs (engine plane cuts of the SHREC'16 null shapes, ``configs/train/nested.yaml``,
no CUTS partial), network alone, per fraction and method: mean area-weighted IoU and the all-ones
baseline. Per-pair lines go to ``<out>/per_pair.jsonl``, means to ``<out>/summary.json``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial import decimate as dec  # noqa: E402
from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.data.decimated import decimated_sample  # noqa: E402
from mmpartial.inference import make_initializer  # noqa: E402
from mmpartial.mesh import Mesh  # noqa: E402
from mmpartial.models import dataset as ds  # noqa: E402
from mmpartial.models.datamodule import nested_validation  # noqa: E402
from mmpartial.operators import lumped_mass  # noqa: E402
from mmpartial.pipeline import PipelineConfig, localize_pair  # noqa: E402
from mmpartial.scores import iou  # noqa: E402
from mmpartial.models.train_settings import load_settings  # noqa: E402


def subdivide(mesh: Mesh, method: str) -> Mesh:
    import trimesh

    if method == "midpoint":
        V, F = trimesh.remesh.subdivide(mesh.V, mesh.F)
    else:
        V, F = trimesh.remesh.subdivide_loop(mesh.V, mesh.F, iterations=1)
    return Mesh.from_arrays(np.asarray(V, float), np.asarray(F, np.int64), name=f"{mesh.name}_sub", quiet=True)


def resample(mesh: Mesh, n_vertices: int, method: str) -> dec.Decimation:
    """Decimate to ``n_vertices``; below it, subdivide first (``method``), maps to ``mesh``."""
    if method == "none" or n_vertices <= mesh.n_vertices:
        return dec.decimate(mesh, n_vertices=n_vertices)
    fine = mesh
    while fine.n_vertices < 1.5 * n_vertices:
        fine = subdivide(fine, method)
    coarse = dec.decimate(fine, n_vertices=n_vertices).coarse
    return dec.Decimation(coarse=coarse, to_coarse=dec.project(mesh.V, coarse.V, coarse.F),
                          to_fine=dec.project(coarse.V, mesh.V, mesh.F))


def patched(method: str):
    def cached_decimation(mesh, n_vertices, cache=None):
        return resample(mesh, n_vertices, method)
    return cached_decimation


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fractions", type=float, nargs="+", default=[1.0, 0.25, 0.1])
    p.add_argument("--methods", nargs="+", default=["none", "midpoint", "loop"])
    p.add_argument("--checkpoint", default=str(REPO / "checkpoints" / "nested_fold0.ckpt"))
    p.add_argument("--out", default=str(REPO / "runs" / "upsample_density"))
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
    samples = list(nested_validation(cfg.data, progress=False))
    init = make_initializer(args.checkpoint, cache=OperatorCache())
    original = ds.cached_decimation
    lines = []
    for frac in args.fractions:
        cache = {}  # decimated_sample's full-shape cache holds one fraction
        pairs = [decimated_sample(s, frac, cache) for s in samples]
        for method in args.methods:
            ds.cached_decimation = original if method == "none" else patched(method)
            try:
                for s in pairs:
                    r = localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", refine="off"), init)
                    m = lumped_mass(s.full.V, s.full.F)
                    lines.append({"pair": s.name, "cls": s.cls, "fraction": frac, "method": method,
                                  "n_full": s.full.n_vertices, "n_partial": s.partial.n_vertices,
                                  "iou": iou(r.mask, s.gt_full, m),
                                  "all_ones_iou": iou(np.ones_like(s.gt_full), s.gt_full, m)})
            finally:
                ds.cached_decimation = original
            mine = [x for x in lines if x["fraction"] == frac and x["method"] == method]
            print(f"fraction {frac:g} {method:8s} n={len(mine)} iou {np.mean([x['iou'] for x in mine]):.3f} "
                  f"all-ones {np.mean([x['all_ones_iou'] for x in mine]):.3f}", flush=True)
    (out / "per_pair.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    summary = {f"{f:g}/{m}": float(np.mean([x["iou"] for x in lines if x["fraction"] == f and x["method"] == m]))
               for f in args.fractions for m in args.methods}
    (out / "summary.json").write_text(json.dumps({"command": "python " + " ".join(sys.argv), "mean_iou": summary},
                                               indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
