"""``mmpartial demo``: localize a synthetic pair with the shipped model, print the IoU and write a
picture (:func:`mmpartial.localize.demo`; options shared with ``localize``: :mod:`mmpartial.commands.localize`)."""
from __future__ import annotations

import sys

from ..localize import demo
from .localize import FORCE_HELP, add_common, errors, message, network_alone, parse_settings


def run(args) -> int:
    try:
        s = demo(args.out, model=args.model, seed=args.seed, n_vertices=args.n_vertices, refine=args.refine,
                 refine_overrides=parse_settings(args.set), quiet=args.quiet,
                 cache=None if args.cache == "none" else args.cache, init=args.init, force=args.force,
                 adapt=args.adapt, second_opinion=args.second_opinion)
    except errors() as exc:
        print(f"mmpartial demo: error: {message(exc)}", file=sys.stderr)
        return 2
    b = s["baselines"]
    print(f"demo pair {s['sample']}: IoU {s['iou']:.3f}{network_alone(s)}; baselines on this pair: "
          f"all-ones {b['all_ones_iou']:.3f}, random region {b['random_region_iou']:.3f}; "
          f"{s['total_seconds']:.0f} s; picture: {args.out}/view.png")
    return 0


def register(sub) -> None:
    d = sub.add_parser("demo", help="localize a synthetic pair with the shipped model; print IoU, write a PNG")
    d.add_argument("--out", default="mmpartial-demo",
                   help="output folder (default ./mmpartial-demo); absent, empty or an earlier demo's, or use --force")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--n-vertices", type=int, default=2000, help="about how many vertices the full shape has")
    d.add_argument("--force", action="store_true", help=FORCE_HELP)
    add_common(d)
    d.set_defaults(func=run)
