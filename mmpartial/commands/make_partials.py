"""``mmpartial make-partials``: partial shapes with exact ground truth from any full mesh (the
partiality engine, :mod:`mmpartial.data.partiality`), written in the pair format.

    mmpartial make-partials FULL.off --out DIR [--kinds cut,holes,scan,mixed] [--n 2] [--seed 0]
        [--target OTHER_POSE.off] [--noise 0.1] [--n-vertices 500,3000] [--scale 0.5,2]

Writes ``DIR/shapes/*.off``, ``DIR/maps/<partial>_<full>.map`` (see :mod:`mmpartial.data.pairs`)
and ``DIR/meta.jsonl`` (kind, kept area fraction, motion, re-projection distance per partial), so
``eval.py --config configs/eval/pairs.yaml --root DIR`` scores any model on them. ``--target``: a
mesh with FULL's vertex order (another pose) that the partials are paired with instead of FULL.
An existing non-empty ``DIR`` is refused unless ``--force`` (which only adds and replaces files).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..data.pairs import write_pairs
from ..data.partiality import KINDS, PartialityError, PartialitySettings, make_partial
from ..io import read_mesh


def _pair(text: str, cast=float):
    parts = [cast(x) for x in text.split(",")]
    if len(parts) != 2:
        raise ValueError(f"expected LOW,HIGH, got {text!r}")
    return tuple(parts)


def run(args) -> int:
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.force:
        print(f"mmpartial make-partials: error: {out}: already exists and is not empty (use --force to add "
              "to it)", file=sys.stderr)
        return 2
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        print(f"mmpartial make-partials: error: unknown kinds {bad}; choose from {list(KINDS)}", file=sys.stderr)
        return 2
    try:
        settings = PartialitySettings(
            n_vertices=_pair(args.n_vertices, int), noise=args.noise,
            scale=_pair(args.scale) if args.scale else None)
    except (ValueError, PartialityError) as exc:
        print(f"mmpartial make-partials: error: {exc}", file=sys.stderr)
        return 2
    source = read_mesh(args.full)
    target = read_mesh(args.target) if args.target else source
    samples = []
    try:
        for kind in kinds:
            for i in range(args.n):
                samples.append(make_partial(source, kind, [args.seed, KINDS.index(kind), i], settings,
                                            full=target, name=f"{source.name}_{kind}{i}"))
    except PartialityError as exc:
        print(f"mmpartial make-partials: error: {exc}", file=sys.stderr)
        return 2
    write_pairs(out, samples)
    with open(out / "meta.jsonl", "a") as fh:
        for s in samples:
            fh.write(json.dumps({"name": s.name, **s.meta}) + "\n")
    print(f"{out}: {len(samples)} partial shapes of {source.path or source.name} "
          f"(kinds {','.join(kinds)}) against {target.path or target.name}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("make-partials", help="partial shapes with exact ground truth from a full mesh (pair format)")
    p.add_argument("full", help="the full mesh (OFF/PLY/OBJ/STL)")
    p.add_argument("--out", required=True, help="output folder (shapes/, maps/, meta.jsonl)")
    p.add_argument("--kinds", default="cut,holes,scan,mixed", help="comma-separated kinds (default all four)")
    p.add_argument("--n", type=int, default=2, help="partials per kind (default 2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--target", default=None, help="pair with this mesh (FULL's vertex order, e.g. another pose)")
    p.add_argument("--noise", type=float, default=0.0, help="normal noise, in mean edge lengths (default 0)")
    p.add_argument("--n-vertices", default="500,3000", help="LOW,HIGH vertex count of each partial")
    p.add_argument("--scale", default=None, help="LOW,HIGH log-uniform rescale of each partial (default none)")
    p.add_argument("--force", action="store_true", help="write into a non-empty folder")
    p.set_defaults(func=run)
