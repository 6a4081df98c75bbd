"""``mmpartial localize PARTIAL FULL --out DIR``: find the region of FULL that PARTIAL covers
(:func:`mmpartial.localize.localize`, whose module docstring describes the stages and the output
folder). What ``localize`` shares with ``demo`` (:mod:`mmpartial.commands.demo`) lives here:
:func:`add_common`, :func:`parse_settings`, :func:`errors`, :func:`message`, :func:`network_alone`."""
from __future__ import annotations

import argparse
import sys

from ..localize import DEFAULT, INIT_CHOICES, REFINE_CHOICES, LocalizeError, localize
from ..mesh import MeshError
from ..pipeline import MASK_RULES, SECOND_OPINIONS, VIEWS, PipelineError
from ..settings import parse_overrides

FORCE_HELP = ("write into an existing non-empty output folder: an earlier run's outputs are replaced; in a folder "
              "with other files only the output files are replaced, the other files are kept")


def parse_settings(items) -> dict:
    """``["max_iter=20", "n_work=800"]`` -> {"max_iter": 20, "n_work": 800} (values parsed as YAML)."""
    return dict(parse_overrides(items or (), LocalizeError, "--set expects KEY=VALUE"))


def errors():
    """The errors a command reports as one line (exit 2); evaluated only when one is raised, so
    ``ModelError`` (from the torch-importing :mod:`mmpartial.inference`) costs nothing otherwise."""
    from ..inference import ModelError

    return (LocalizeError, MeshError, ModelError, PipelineError, OSError)


def message(exc) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.filename + ': ' if exc.filename else ''}{exc.strerror}"
    return str(exc)


def network_alone(s) -> str:
    if s.get("init_scores") is None or s.get("refine") == "off":
        return ""
    return f" (network alone {s['init_scores']['iou']:.3f})"


def run(args) -> int:
    try:
        s = localize(args.partial, args.full, args.out, model=args.model, refine=args.refine,
                     refine_config=args.refine_config, refine_overrides=parse_settings(args.set), gt=args.gt,
                     cache=None if args.cache == "none" else args.cache, threshold=args.threshold,
                     force=args.force, quiet=args.quiet, up=args.up, max_area_ratio=args.max_area_ratio,
                     threads=args.threads, init=args.init, partial_scale=args.partial_scale,
                     mask_rule=args.mask_rule, union=args.union, views=args.views, adapt=args.adapt,
                     second_opinion=args.second_opinion)
    except errors() as exc:
        print(f"mmpartial localize: error: {message(exc)}", file=sys.stderr)
        return 2
    line = f"region: {100 * s['area_fraction']:.1f} % of the full shape's area"
    if "iou" in s:
        b = s["baselines"]
        line += (f"; IoU {s['iou']:.3f}" + network_alone(s) + f"; baselines on this pair: all-ones "
                 f"{b['all_ones_iou']:.3f}, random region {b['random_region_iou']:.3f}")
    for w in s.get("warnings") or ():
        if "trained on this partial" in w:
            print(f"mmpartial localize: warning: {w}", file=sys.stderr)
    print(f"{line}; wrote {args.out}/mask.ply, mask.npy, summary.json, view.png")
    return 0


def add_common(p) -> None:
    """The options of both ``localize`` and ``demo``."""
    p.add_argument("--init", choices=INIT_CHOICES, default="network",
                   help="network (default) or multistart (axiomatic, no network)")
    p.add_argument("--model", default=None, help="ONNX file or checkpoint (default: the shipped model)")
    p.add_argument("--refine", choices=REFINE_CHOICES, default=None,
                   help=f"refinement (default {DEFAULT.refine}; dual with --init multistart)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="refinement setting override, e.g. --set max_iter=50 (repeatable)")
    p.add_argument("--cache", default="default", help="operator cache folder, or 'none'")
    p.add_argument("--adapt", action="store_true",
                   help="fine-tune the network on engine partials of FULL first (template adaptation; a "
                        "checkpoint, default the shipped one; about a minute once per full shape, cached)")
    p.add_argument("--second-opinion", choices=SECOND_OPINIONS, default=DEFAULT.second_opinion,
                   help="proposals: also run the axiomatic search and keep its region where the partial fits it "
                        "rigidly better than the network's, and tightly (a few seconds more); image: the same choice, "
                        "the region the fitted partial covers (keeps its holes; measured, not the default); off: the "
                        f"network's region (default {DEFAULT.second_opinion})")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def register(sub) -> None:
    p = sub.add_parser("localize", help="find the region of FULL that PARTIAL covers (mask.ply, view.png, ...)")
    p.add_argument("partial", help="partial shape (OFF/PLY/OBJ/STL)")
    p.add_argument("full", help="full shape (OFF/PLY/OBJ/STL)")
    p.add_argument("--out", required=True, help="output folder (absent or empty, or use --force)")
    add_common(p)
    p.add_argument("--refine-config", default=None,
                   help="YAML file of RefineConfig fields (default: RefineConfig's defaults)")
    p.add_argument("--gt", default=None, help="ground truth (.npy/.txt 0/1 per full vertex, .map, .baryc_gt)")
    p.add_argument("--threshold", type=float, default=0.5, help="network probability threshold (default 0.5)")
    p.add_argument("--mask-rule", choices=MASK_RULES, default=DEFAULT.mask_rule,
                   help=f"network probability -> mask: threshold (>= --threshold) or expected_iou (default "
                        f"{DEFAULT.mask_rule})")
    p.add_argument("--views", choices=VIEWS, default=DEFAULT.views,
                   help="single: a partial that one camera sees whole (a range scan) is placed by a rigid fit "
                        "of the full shape's camera views; gated: also a partial whose rigid fit is tight, by "
                        "its fitted image; rigid: every partial; off: never, the network decides "
                        f"(default {DEFAULT.views})")
    p.add_argument("--union", action=argparse.BooleanOptionalAction, default=DEFAULT.union,
                   help=f"final region = refined region together with the initial mask (default {DEFAULT.union})")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--up", choices=["z", "y"], default="z", help="up axis for the picture")
    p.add_argument("--max-area-ratio", type=float, default=1.1,
                   help="refuse a partial whose area exceeds this multiple of the full shape's (default 1.1)")
    p.add_argument("--threads", type=int, default=None, help="onnxruntime intra-op threads")
    p.add_argument("--partial-scale", type=float, default=1.0, metavar="FACTOR",
                   help="multiply the partial's coordinates by FACTOR before everything else (a partial in other "
                        "units, e.g. 0.001 for millimetres against metres; the file is not changed)")
    p.set_defaults(func=run)
