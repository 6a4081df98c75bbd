"""``mmpartial spectrum MESH``: print the LBO and SI-LBO spectra of a mesh file."""
from __future__ import annotations

import json

from ..cache import operator_bundle
from ..io import read_mesh
from ..mesh import MeshError
from ..spectra import SpectralError


def run(args) -> int:
    if args.k < 1:
        raise MeshError(f"--k must be at least 1, got {args.k}")
    mesh = read_mesh(args.mesh)
    bundle = operator_bundle(mesh, alpha=args.alpha, eps=args.eps, cache=args.cache)
    # the eigen-solver needs more free vertices (positive mass, not pinned by the boundary condition)
    # than eigenpairs; say so here, naming the file, rather than fail inside the solver
    for metric in ("lbo", "si"):
        free = int(((bundle.metric_mass(metric) > 0) & ~bundle.pinned(args.bc)).sum())
        if free <= args.k:
            hint = (f"; {int(bundle.boundary.sum())} of its {mesh.n_vertices} vertices are on the boundary, pinned "
                    "by --bc dirichlet (try --bc neumann)" if args.bc == "dirichlet" and bundle.boundary.any() else "")
            raise MeshError(f"{mesh.path}: {free} free vertices, too few for {args.k} eigenvalues (ask for fewer "
                            f"with --k){hint}")
    try:
        ev, _ = bundle.spectrum(args.k, "lbo", args.bc)
        ev_si, _ = bundle.spectrum(args.k, "si", args.bc)
    except SpectralError as exc:
        raise SpectralError(f"{mesh.path}: {exc}") from exc
    if args.json:
        print(json.dumps({"mesh": str(args.mesh), "n_vertices": mesh.n_vertices, "bc": args.bc,
                          "alpha": args.alpha, "lbo": ev.tolist(), "si": ev_si.tolist()}))
        return 0
    print(f"{mesh.path}: {mesh.n_vertices} vertices, {mesh.n_faces} faces, "
          f"{int(bundle.boundary.sum())} boundary vertices, bc={args.bc}, alpha={args.alpha}")
    print(f"{'i':>3} {'LBO':>14} {'SI-LBO':>14}")
    for i, (a, b) in enumerate(zip(ev, ev_si)):
        print(f"{i:>3} {a:>14.6g} {b:>14.6g}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("spectrum", help="print the LBO and SI-LBO spectra of a mesh file")
    p.add_argument("mesh", help="OFF/PLY/OBJ/STL file")
    p.add_argument("--k", type=int, default=20, help="number of eigenvalues (default 20)")
    p.add_argument("--alpha", type=float, default=0.33, help="SI metric exponent in [0, 1]")
    p.add_argument("--eps", type=float, default=1e-8, help="SI metric regulariser")
    p.add_argument("--bc", choices=["dirichlet", "neumann"], default="dirichlet",
                   help="boundary condition on boundary vertices (default dirichlet)")
    p.add_argument("--cache", default=None, help="operator cache folder (default: no cache)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)
