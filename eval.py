"""Fold evaluation: initial masks (network, ONNX, multi-start, corrupted ground truth), refinement, scores.

    python eval.py --config configs/eval/default.yaml --fold {0,1,2,all} \\
        --init {learned,onnx,multistart,gt-corrupt,none} --refine {dual,lbo,si,zoomout,off} [--key value ...]
    python eval.py --merge DIR [DIR ...] --out OUT     # join shard folders and summarise
    python eval.py --collect DIR [DIR ...] --out reports/eval [--labels ...]   # one report of several settings

Every setting is in the YAML (see mmpartial/evaluation.py); any can be overridden as ``--key value``
or ``--section.key value`` (values parsed as YAML), e.g. ``--refine_settings.max_iter 30``.
Writes per-shape JSON, summary.json, per_class.md and cumulative_iou.png to the output folder;
shapes already there are skipped unless --force. --jobs N runs shapes in N processes (joblib);
--shard i/n evaluates every n-th shape from the i-th (merge the folders with --merge).
"""
from __future__ import annotations

import argparse
import json
import sys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default=None, help="YAML settings (configs/eval/default.yaml)")
    p.add_argument("--fold", default=None, help="0, 1, 2 or all")
    p.add_argument("--init", default=None, help="learned | onnx | multistart | gt-corrupt | none")
    p.add_argument("--refine", default=None, help="dual | lbo | si | zoomout | off")
    p.add_argument("--dataset", default=None, help="shrec16 | pairs | synthetic")
    p.add_argument("--out", default=None, help="output folder (with --merge: the merged folder)")
    p.add_argument("--jobs", default=None, help="parallel processes over shapes (joblib)")
    p.add_argument("--shard", default=None, help="i/n: evaluate every n-th shape from the i-th")
    p.add_argument("--force", action="store_true", help="recompute shapes already in the output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--merge", nargs="+", default=None, metavar="DIR", help="merge these output folders into --out")
    p.add_argument("--collect", nargs="+", default=None, metavar="DIR",
                   help="gather finished evaluation folders (one setting each) into the report folder --out")
    p.add_argument("--labels", nargs="+", default=None, help="with --collect: a label per folder")
    p.add_argument("--panels", nargs="+", default=None, metavar="L1,L2,...",
                   help="with --collect: labels of one PNG panel per argument (comma-separated)")
    args, rest = p.parse_known_args(argv)
    from mmpartial.cli import configure_logging
    from mmpartial.evaluation import EvalError, collect, load_settings, merge, run
    from mmpartial.inference import ModelError
    from mmpartial.mesh import MeshError

    configure_logging()
    try:
        if args.collect:
            if not args.out:
                p.error("--collect needs --out")
            rep = collect(args.collect, args.out, args.labels,
                          [g.split(",") for g in args.panels] if args.panels else None)
            print(json.dumps({k: v["mean"] for k, v in rep["settings"].items()}, indent=1))
            return 0
        if args.merge:
            if not args.out:
                p.error("--merge needs --out")
            summary = merge(args.merge, args.out)
        else:
            over = list(rest)
            for key in ("fold", "init", "refine", "dataset", "out", "jobs", "shard"):
                val = getattr(args, key)
                if val is not None:
                    over += [f"--{key}", json.dumps(str(val)) if key != "jobs" else str(val)]
            if args.no_progress:
                over += ["--progress", "false"]
            cfg = load_settings(args.config, over)
            summary = run(cfg, force=args.force)
    except (EvalError, ModelError, MeshError, OSError) as exc:
        print(f"eval.py: error: {exc}", file=sys.stderr)
        return 2
    if summary is None:
        print("eval.py: shard done; merge the shard folders with: python eval.py --merge DIR ... --out OUT")
        return 0
    brief = {"n_shapes": summary["n_shapes"], "missing": len(summary["missing"]), "mean": summary["mean"],
             "mean_over_folds": summary["mean_over_folds"]}
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
