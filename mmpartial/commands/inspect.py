"""``mmpartial inspect --data-root ...``: check and show the SHREC'16 cuts ground truth (the checks and
the report are :mod:`mmpartial.data.inspect`); also ``python -m mmpartial.data.inspect``."""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from ..data.inspect import inspect_shrec16, print_report, render_examples, resolve_root
from ..data.shrec16 import list_cuts, parse_name


def run(args) -> int:
    t0 = time.time()
    root = resolve_root(args.data_root)
    names = None
    if args.classes:
        names = [n for n in list_cuts(root) if parse_name(n)[0] in args.classes.split(",")]
    result = inspect_shrec16(root, names=names, sym=not args.no_sym, progress=args.progress,
                             baselines=not args.no_baselines, seed=args.seed)
    print_report(result)
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {
        "command": "mmpartial inspect " + " ".join(sys.argv[2:] if sys.argv[1:2] == ["inspect"] else sys.argv[1:]),
        "data_root": str(root),
        "definition": "area_ratio = sum of full-shape vertex masses (lumped, barycentric) in the ground-truth "
                      "region / area of the partial shape; image_area_ratio = area of the partial's triangles "
                      "mapped onto the full shape by baryc_gt / area of the partial shape",
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "seconds": round(time.time() - t0, 1),
        "summary": result["summary"],
        "shapes": result["shapes"],
    }
    (out_dir / "gt_area.json").write_text(json.dumps(doc, indent=1) + "\n")
    png = out_dir / "gt_regions.png"
    if not args.no_png:
        render_examples(root, result, png)
        print(f"wrote {out_dir / 'gt_area.json'} and {png}")
        if not args.no_baselines:
            from ..scores import plot_cumulative_iou

            curve = out_dir / "baselines_cumulative_iou.png"
            plot_cumulative_iou(curve, {
                "all-ones mask": [s["baseline_all_ones_iou"] for s in result["shapes"]],
                "random connected region": [s["baseline_random_region_iou"] for s in result["shapes"]]},
                title=f"trivial baselines, SHREC'16 cuts ({len(result['shapes'])} shapes)")
            print(f"wrote {curve}")
    else:
        print(f"wrote {out_dir / 'gt_area.json'}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("--data-root", required=True, help="SHREC'16 folder (holding cuts/ and null/) or its parent")
    p.add_argument("--out-dir", default="reports/data", help="where gt_area.json and gt_regions.png go")
    p.add_argument("--classes", default=None, help="comma-separated classes (default: all)")
    p.add_argument("--no-sym", action="store_true", help="skip the symmetric ground truth")
    p.add_argument("--no-png", action="store_true", help="do not render the PNG")
    p.add_argument("--no-baselines", action="store_true", help="skip the trivial baselines")
    p.add_argument("--seed", type=int, default=0, help="seed of the random-region baseline")
    p.add_argument("--progress", action="store_true", help="progress bar")


def register(sub) -> None:
    p = sub.add_parser("inspect", help="check the SHREC'16 cuts ground truth: counts, area ratios, folds, PNG")
    add_arguments(p)
    p.set_defaults(func=run)


def main(argv=None) -> int:
    """``python -m mmpartial.data.inspect``: the same command with a parser of its own."""
    from ..data import inspect as library

    p = argparse.ArgumentParser(prog="python -m mmpartial.data.inspect", description=library.__doc__.split("\n")[0])
    add_arguments(p)
    return run(p.parse_args(argv))
