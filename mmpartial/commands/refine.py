"""``mmpartial refine PARTIAL FULL --out MASK``: the dual-Hamiltonian spectral alignment alone
(:func:`mmpartial.align.refine` from ``--init-mask``, else :func:`mmpartial.multistart.multistart`); torch
is imported when the command runs, not to build the parser."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..align_settings import MODES, RefineConfig
from ..io import read_mesh
from ..settings import load


def load_mask_file(path, n: int) -> np.ndarray:
    """(n,) bool mask from ``.npy`` (bool or 0/1) or text (one 0/1 per line)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such mask file")
    try:
        arr = np.load(path) if path.suffix == ".npy" else np.loadtxt(path)
    except Exception as exc:
        raise ValueError(f"{path}: unreadable mask ({exc})") from exc
    arr = np.asarray(arr).ravel()
    if arr.shape != (n,):
        raise ValueError(f"{path}: mask has {arr.size} entries, the full shape has {n} vertices")
    if not np.all(np.isin(arr, (0, 1))):
        raise ValueError(f"{path}: mask entries must be 0/1 or bool")
    return arr.astype(bool)


def run(args) -> int:
    from ..align import refine
    from ..multistart import multistart

    try:
        cfg = load(RefineConfig, args.config, list(args.set or ()) + ([f"mode={args.mode}"] if args.mode else []))
        partial, full = read_mesh(args.partial), read_mesh(args.full)
        if args.init_mask:
            init = load_mask_file(args.init_mask, full.n_vertices)
            res = refine(partial, full, init, cfg)
        else:
            res = multistart(partial, full, cfg)
    except (ValueError, TypeError) as exc:
        print(f"mmpartial refine: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".npy":
        np.save(out, res.mask)
    else:
        np.savetxt(out, res.mask.astype(int), fmt="%d")
    summary = {"out": str(out), "n_full": int(full.n_vertices), "region_vertices": int(res.mask.sum()),
               "cost": res.cost, "seconds": round(res.seconds, 3), "eigen_seconds": round(res.eigen_seconds, 3),
               "n_iter": res.n_iter, "mode": cfg.mode, "init": "mask" if args.init_mask else "multistart"}
    print(json.dumps(summary) if args.json else
          f"{out}: {summary['region_vertices']} / {summary['n_full']} vertices in the region, "
          f"cost {res.cost:.3g}, {res.seconds:.1f} s ({res.eigen_seconds:.1f} s eigen-solves)")
    return 0


def register(sub) -> None:
    p = sub.add_parser("refine", help="find the region of FULL that PARTIAL is (dual-Hamiltonian spectral alignment)")
    p.add_argument("partial", help="partial shape mesh file")
    p.add_argument("full", help="full shape mesh file")
    p.add_argument("--init-mask", default=None,
                   help="initial mask on FULL (.npy bool or text 0/1 per vertex); without it: multi-start")
    p.add_argument("--out", required=True, help="output mask (.npy, or text 0/1 per line)")
    p.add_argument("--config", default=None, help="YAML file of RefineConfig fields (default: RefineConfig's defaults)")
    p.add_argument("--mode", choices=MODES, default=None, help="dual | lbo | si (default from config)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config field (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)
