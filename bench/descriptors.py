"""Benchmark: dual-spectrum descriptors of all TOSCA shapes, decimated vs full resolution.

Measures, in one run and from a fresh operator cache:
  1. the descriptors of every shape (LBO, SI-LBO for every alpha of the sweep, self functional map)
     at the decimation target, cold (nothing cached) and warm (operators and spectra cached);
  2. the baseline: the same descriptors at full resolution on a few shapes, timed alike, giving the
     per-shape speed-up of decimation;
  3. whether decimation changes the result: for those shapes, the distance between the full-resolution
     and the decimated descriptor, against the mean intra-class distance and the shape's nearest-
     neighbour distance in the decimated collection, and whether the nearest neighbour's class stays
     the same when the full-resolution descriptor replaces the decimated one.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 nice -n 10 python bench/descriptors.py \
        --shapes ../shared/data/tosca/tosca_hires_76.tar.xz

Writes bench/results/descriptors.json.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial import descriptors as d  # noqa: E402
from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.data.tosca import load_shapes  # noqa: E402

BASELINE = ["cat0", "dog0", "horse0", "centaur0", "michael0", "victoria0"]


def _intra_mean(D, labels):
    iu = np.triu_indices(D.shape[0], 1)
    same = labels[iu[0]] == labels[iu[1]]
    return float(D[iu][same].mean())


def _timed(shapes, cache, n_vertices, args, alphas):
    t0 = time.perf_counter()
    data = d.compute_collection(shapes, k=args.k, alphas=alphas, alpha=args.alpha, bc="neumann",
                                n_vertices=n_vertices, cache=cache)
    return data, time.perf_counter() - t0


def _descriptor(data, i, kind, alpha):
    if kind == "lbo":
        return data["lbo"][i]
    if kind == "si":
        return data["si"][alpha][i]
    if kind == "both":
        return np.concatenate([data["lbo"][i], data["si"][alpha][i]])
    return data["sfm"][i].ravel()


def _collection(data, kind, alpha):
    return np.stack([_descriptor(data, i, kind, alpha) for i in range(len(data["names"]))])


def fidelity(dec, full, alphas, alpha):
    """Full-resolution vs decimated descriptors of the baseline shapes, per descriptor kind."""
    labels = dec["labels"]
    index = {n: i for i, n in enumerate(dec["names"])}
    out = {}
    kinds = [("lbo", 0.0)] + [(k, a) for a in alphas for k in ("si", "both")] + [("sfm", alpha)]
    for kind, a in kinds:
        X = _collection(dec, kind, a)
        D = d.descriptor_distances(X)
        intra = _intra_mean(D, labels)
        rows = []
        for j, name in enumerate(full["names"]):
            i = index[name]
            x_full = _descriptor(full, j, kind, a)
            gap = float(np.linalg.norm(x_full - X[i]))
            others = np.arange(len(labels)) != i
            d_full = np.linalg.norm(X[others] - x_full, axis=1)
            nn_dec = labels[others][np.argmin(D[i, others])]
            nn_full = labels[others][np.argmin(d_full)]
            rows.append({"shape": name, "gap": gap, "gap_over_intra": gap / intra,
                         "gap_over_nn_distance": gap / float(D[i, others].min()),
                         "nn_class_decimated": str(nn_dec), "nn_class_full": str(nn_full)})
        key = kind if kind in ("lbo",) else f"{kind}@{a:g}"
        out[key] = {"mean_intra_class_distance": intra,
                    "max_gap_over_intra": max(r["gap_over_intra"] for r in rows),
                    "nn_class_unchanged": sum(r["nn_class_decimated"] == r["nn_class_full"] for r in rows),
                    "of": len(rows), "shapes": rows}
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--shapes", default=str(REPO.parent / "shared/data/tosca/tosca_hires_76.tar.xz"))
    p.add_argument("--k", type=int, default=d.DEFAULT_K)
    p.add_argument("--alpha", type=float, default=0.33)
    p.add_argument("--alphas", default="0,0.1,...,1")
    p.add_argument("--n-vertices", type=int, default=d.DEFAULT_N_VERTICES)
    p.add_argument("--baseline", default=",".join(BASELINE), help="shapes timed at full resolution")
    p.add_argument("--out", default=str(REPO / "bench/results/descriptors.json"))
    args = p.parse_args(argv)
    alphas = d.parse_alphas(args.alphas)
    baseline = [s for s in args.baseline.split(",") if s]

    with tempfile.TemporaryDirectory(prefix="mmpartial-bench-", dir="/tmp") as tmp:
        t0 = time.perf_counter()
        shapes = load_shapes(args.shapes, extract_dir=Path(tmp) / "shapes")
        t_read = time.perf_counter() - t0
        cache = OperatorCache(Path(tmp) / "cache")
        dec, t_cold = _timed(shapes, cache, args.n_vertices, args, alphas)
        dec_warm, t_warm = _timed(shapes, cache, args.n_vertices, args, alphas)
        assert np.array_equal(dec_warm["lbo"], dec["lbo"])
        by_name = {s.name: s for s in shapes}
        base_shapes = [by_name[n] for n in baseline]
        # per-shape times on the baseline shapes, both resolutions, fresh caches
        dec_b, t_dec_b = _timed(base_shapes, OperatorCache(Path(tmp) / "cache_dec_b"), args.n_vertices, args, alphas)
        full_b, t_full_b = _timed(base_shapes, OperatorCache(Path(tmp) / "cache_full_b"), None, args, alphas)
        assert np.allclose(dec_b["lbo"], [dec["lbo"][dec["names"].index(n)] for n in baseline])

    all_alphas = sorted(dec["si"])
    result = {
        "command": "python bench/descriptors.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "machine": d.machine_info(),
        "note": "2-core machine shared with 4 other engineers' jobs during the run: wall times are noisy; "
                "TOSCA here has 76 shapes, 8 classes (the 4 gorilla shapes are missing)",
        "params": {"k": args.k, "alpha": args.alpha, "alphas": all_alphas, "bc": "neumann",
                   "decimation_target_vertices": args.n_vertices,
                   "per_shape_work": f"1 LBO + {len(all_alphas)} SI eigenvalue solves of {args.k + 1} pairs, "
                                     f"2 eigenvector solves ({args.k} pairs) for the self functional map"},
        "n_shapes": len(shapes),
        "seconds": {"read_all": t_read, "descriptors_cold": t_cold, "descriptors_warm": t_warm,
                    "read_plus_descriptors_cold": t_read + t_cold, "stages_cold": dec["seconds"]},
        "baseline": {"shapes": baseline,
                     "n_vertices_full": [int(v) for v in full_b["n_vertices"]],
                     "n_vertices_decimated": [int(v) for v in dec_b["n_vertices"]],
                     "seconds_full_resolution": t_full_b, "seconds_decimated": t_dec_b,
                     "speedup": t_full_b / t_dec_b,
                     "stages_full": full_b["seconds"], "stages_decimated": dec_b["seconds"]},
        "fidelity": fidelity(dec, full_b, all_alphas, args.alpha),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: result[k] for k in ("seconds", "n_shapes")}, indent=1))
    print(json.dumps({k: v for k, v in result["baseline"].items() if not k.startswith("stages")}, indent=1))
    for key, f in result["fidelity"].items():
        print(f"{key:>10}: max gap / intra = {f['max_gap_over_intra']:.3f}, nn class unchanged {f['nn_class_unchanged']}/{f['of']}")


if __name__ == "__main__":
    main()
