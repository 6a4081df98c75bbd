"""``mmpartial retrieval --shapes DIR --out DIR``: shape retrieval with LBO / SI-LBO / dual spectra
(paper §4; the study itself is :func:`mmpartial.retrieval_study.run_retrieval`)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ..descriptors import BOUNDARY_CONDITIONS, DEFAULT_ALPHA, DEFAULT_EPS, DEFAULT_K
from ..retrieval_study import parse_alphas, run_retrieval


def run(args) -> int:
    command = "mmpartial " + " ".join(sys.argv[1:])
    try:
        alphas = parse_alphas(args.alphas)
        summary = run_retrieval(
            args.shapes, args.out, k=args.k, alphas=alphas, alpha=args.alpha, eps=args.eps, bc=args.bc,
            n_vertices=args.n_vertices or None, labels=args.labels, cache=args.cache, command=command,
            progress=not args.quiet, save_descriptors=args.save_descriptors,
        )
    except ValueError as exc:  # bad options, unreadable collections (ToscaError), bad meshes (MeshError)
        print(f"mmpartial retrieval: error: {exc}", file=sys.stderr)
        return 2
    print(summary["note"])
    print(f"{'descriptor':<10} {'nn_acc':>7} {'mAP':>7} {'separation':>11} {'sep/sep(0)':>11}")
    for name, s in summary["per_descriptor"].items():
        norm = s.get("separation_normalised")
        print(f"{name:<10} {s['nn_accuracy']:>7.3f} {s['map']:>7.3f} {s['separation']:>11.3f} "
              f"{'' if norm is None else f'{norm:.3f}':>11}")
    print(f"wrote {Path(args.out) / 'summary.json'}, mds.png, separation_vs_alpha.png")
    return 0


def register(sub) -> None:
    p = sub.add_parser("retrieval", help="shape retrieval with LBO / SI-LBO / dual spectra (paper §4)")
    p.add_argument("--shapes", required=True, help="folder of mesh files or a .tar.xz archive (e.g. TOSCA)")
    p.add_argument("--labels", default="from-filename",
                   help="'from-filename' (name without trailing digits) or a name,class CSV / JSON file")
    p.add_argument("--k", type=int, default=DEFAULT_K, help="eigenvalues per metric (default 20)")
    p.add_argument("--alphas", default="0,0.1,...,1", help="SI exponents of the sweep, e.g. '0,0.1,...,1'")
    p.add_argument("--alpha", type=float, default=DEFAULT_ALPHA,
                   help="SI exponent of the per-descriptor table and MDS plots (default 0.33)")
    p.add_argument("--eps", type=float, default=DEFAULT_EPS, help="SI metric regulariser (default 1e-8)")
    p.add_argument("--bc", choices=BOUNDARY_CONDITIONS, default="neumann", help="boundary condition (default neumann)")
    p.add_argument("--n-vertices", type=int, default=0,
                   help="decimate larger meshes to about this many vertices (e.g. 5000, ~8x faster on TOSCA, "
                        "but the scores change); default 0 = full resolution")
    p.add_argument("--cache", default=os.environ.get("MMPARTIAL_CACHE", "/tmp/mmpartial-cache"),
                   help="operator cache folder (default $MMPARTIAL_CACHE or /tmp/mmpartial-cache)")
    p.add_argument("--out", required=True, help="output folder for summary.json and the PNGs")
    p.add_argument("--save-descriptors", action="store_true", help="also write descriptors.npz")
    p.add_argument("--quiet", action="store_true", help="no per-shape progress on stderr")
    p.set_defaults(func=run)
