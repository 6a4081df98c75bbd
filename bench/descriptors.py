"""Benchmark: descriptors of all TOSCA shapes, decimated vs full resolution, and what decimation changes.

One run, fresh operator caches under /tmp, single-threaded BLAS recommended:
  A. working-alpha descriptors (LBO + SI-LBO at alpha + self functional map: one eigenpair solve per
     metric) of every shape at the decimation target, cold;
  B. the baseline: the same at full resolution, cold; A / B is the speed-up of decimation;
  C. the full alpha sweep of ``mmpartial retrieval`` (1 LBO + 12 SI solves per shape) at the
     decimation target, cold then warm (everything cached);
  D. whether decimation changes the result: retrieval scores of A against B, and for a few shapes
     decimated to several targets, the distance to the full-resolution descriptor over the mean
     intra-class distance of B's collection, and whether the nearest neighbour's class (in B's
     collection) stays the same.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 nice -n 10 python bench/descriptors.py \\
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
from mmpartial import retrieval_scores as rs  # noqa: E402
from mmpartial import retrieval_study as st  # noqa: E402
from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.data.tosca import load_shapes  # noqa: E402

BASELINE = ["cat0", "dog0", "horse0", "centaur0", "michael0", "victoria0"]


CPU = {}  # CPU seconds of each timed step: on a shared machine, a better estimate of uncontended time


def _run(shapes, cache_dir, n_vertices, args, alphas, label=None):
    t0, c0 = time.perf_counter(), time.process_time()
    data = d.compute_collection(shapes, k=args.k, alphas=alphas, alpha=args.alpha, bc="neumann",
                                n_vertices=n_vertices, cache=OperatorCache(cache_dir))
    if label:
        CPU[label] = time.process_time() - c0
    return data, time.perf_counter() - t0


def _kinds(data, alpha):
    return {"lbo": data["lbo"], "si": data["si"][alpha],
            "both": d.combine(data["lbo"], data["si"][alpha]), "sfm": data["sfm"].reshape(len(data["names"]), -1)}


def _intra_mean(D, labels):
    iu = np.triu_indices(D.shape[0], 1)
    same = labels[iu[0]] == labels[iu[1]]
    return float(D[iu][same].mean())


def fidelity(full, coarse, alpha):
    """Gaps between coarse and full-resolution descriptors of the shapes in ``coarse``."""
    labels = full["labels"]
    index = {n: i for i, n in enumerate(full["names"])}
    F, C = _kinds(full, alpha), _kinds(coarse, alpha)
    out = {}
    for kind in F:
        X = F[kind]
        D = rs.descriptor_distances(X)
        intra = _intra_mean(D, labels)
        rows = []
        for j, name in enumerate(coarse["names"]):
            i = index[name]
            others = np.arange(len(labels)) != i
            gap = float(np.linalg.norm(C[kind][j] - X[i]))
            nn_full = labels[others][np.argmin(D[i, others])]
            nn_coarse = labels[others][np.argmin(np.linalg.norm(X[others] - C[kind][j], axis=1))]
            rows.append({"shape": name, "gap_over_intra": gap / intra,
                         "gap_over_nn_distance": gap / float(D[i, others].min()),
                         "nn_class_full": str(nn_full), "nn_class_coarse": str(nn_coarse)})
        out[kind] = {"mean_intra_class_distance_full": intra,
                     "median_gap_over_intra": float(np.median([r["gap_over_intra"] for r in rows])),
                     "max_gap_over_intra": max(r["gap_over_intra"] for r in rows),
                     "nn_class_unchanged": f"{sum(r['nn_class_full'] == r['nn_class_coarse'] for r in rows)}/{len(rows)}",
                     "shapes": rows}
    return out


def _scores(data, alpha):
    return {kind: rs.retrieval_scores(rs.descriptor_distances(X), data["labels"]) for kind, X in _kinds(data, alpha).items()}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--shapes", default=str(REPO.parent / "shared/data/tosca/tosca_hires_76.tar.xz"))
    p.add_argument("--k", type=int, default=d.DEFAULT_K)
    p.add_argument("--alpha", type=float, default=0.33)
    p.add_argument("--alphas", default="0,0.1,...,1")
    p.add_argument("--n-vertices", type=int, default=d.PREVIEW_N_VERTICES)
    p.add_argument("--targets", default="2500,5000,10000,20000", help="decimation targets of the fidelity study")
    p.add_argument("--baseline", default=",".join(BASELINE), help="shapes of the fidelity study")
    p.add_argument("--out", default=str(REPO / "bench/results/descriptors.json"))
    args = p.parse_args(argv)
    alphas = st.parse_alphas(args.alphas)
    targets = [int(t) for t in args.targets.split(",") if t]
    baseline = [s for s in args.baseline.split(",") if s]
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731

    with tempfile.TemporaryDirectory(prefix="mmpartial-bench-", dir="/tmp") as tmp:
        tmp = Path(tmp)
        t0, c0 = time.perf_counter(), time.process_time()
        shapes = load_shapes(args.shapes, extract_dir=tmp / "shapes")
        t_read = time.perf_counter() - t0
        CPU["read_all"] = time.process_time() - c0
        log(f"read {len(shapes)} shapes in {t_read:.1f} s")
        dec, t_dec = _run(shapes, tmp / "A", args.n_vertices, args, [args.alpha], "working_alpha_decimated_cold")
        log(f"A decimated, working alpha: {t_dec:.1f} s")
        full, t_full = _run(shapes, tmp / "B", None, args, [args.alpha], "working_alpha_full_resolution_cold")
        log(f"B full resolution, working alpha: {t_full:.1f} s")
        sweep, t_sweep_cold = _run(shapes, tmp / "C", args.n_vertices, args, alphas, "sweep_decimated_cold")
        _, t_sweep_warm = _run(shapes, tmp / "C", args.n_vertices, args, alphas, "sweep_decimated_warm")
        log(f"C decimated sweep: cold {t_sweep_cold:.1f} s, warm {t_sweep_warm:.1f} s")
        by_name = {s.name: s for s in shapes}
        study = {}
        for t in targets:
            coarse, _ = _run([by_name[n] for n in baseline], tmp / f"D{t}", t, args, [args.alpha])
            study[str(t)] = {"n_vertices": dict(zip(coarse["names"], map(int, coarse["n_vertices"]))),
                             **fidelity(full, coarse, args.alpha)}
        log("D done")

    all_alphas = sorted(sweep["si"])
    result = {
        "command": "python bench/descriptors.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "machine": st.machine_info(),
        "note": "2-core machine shared with 4 other engineers' jobs during the run: wall times are noisy. "
                "TOSCA here has 76 shapes, 8 classes (the 4 gorilla shapes are missing).",
        "params": {"k": args.k, "alpha": args.alpha, "alphas": all_alphas, "bc": "neumann",
                   "decimation_target_vertices": args.n_vertices},
        "n_shapes": len(shapes),
        "n_vertices_full_total": int(np.sum(full["n_vertices"])),
        "n_vertices_decimated_total": int(np.sum(dec["n_vertices"])),
        "seconds": {
            "read_all": t_read,
            "working_alpha_decimated_cold": t_dec,
            "working_alpha_full_resolution_cold": t_full,
            "speedup_decimation": t_full / t_dec,
            "sweep_decimated_cold": t_sweep_cold,
            "sweep_decimated_warm": t_sweep_warm,
            "cpu_seconds": dict(CPU),
            "speedup_decimation_cpu": CPU["working_alpha_full_resolution_cold"] / CPU["working_alpha_decimated_cold"],
            "stages": {"working_alpha_decimated": dec["seconds"], "working_alpha_full": full["seconds"],
                       "sweep_decimated_cold": sweep["seconds"]},
        },
        "work": {"working_alpha": "per shape: 1 LBO + 1 SI eigenpair solve of k+1 pairs (gives spectra and map)",
                 "sweep": f"per shape: the working-alpha solves + {len(all_alphas) - 1} SI eigenvalue solves"},
        "scores_full_resolution": _scores(full, args.alpha),
        "scores_decimated": _scores(dec, args.alpha),
        "fidelity_by_target": study,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["seconds"], indent=1))
    for name in ("scores_full_resolution", "scores_decimated"):
        print(name, {k: {m: round(v, 3) for m, v in s.items()} for k, s in result[name].items()})
    for t, f in study.items():
        print(t, {k: (round(f[k]["median_gap_over_intra"], 2), round(f[k]["max_gap_over_intra"], 2),
                      f[k]["nn_class_unchanged"]) for k in ("lbo", "si", "both", "sfm")})


if __name__ == "__main__":
    main()
