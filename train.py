"""Train the overlap network (DiffusionNet + DPFM-style head) on one SHREC'16 fold.

    python train.py --config configs/train/default.yaml --fold 0 [--resume auto|PATH] [--section.key value ...]

Every hyper-parameter has its default in :mod:`mmpartial.models.train_settings`; the YAML config holds
what differs, and any key can be overridden, e.g. ``--trainer.max_epochs 5`` or
``--trainer.accelerator gpu --trainer.devices 2 --trainer.strategy ddp`` (an unknown key is an error).
``--print-config`` prints every value in effect and stops.
Writes CSV logs and checkpoints under ``output.dir/fold<k>/``, the fold report ``report.json`` there,
and the best checkpoint (weights only) to ``checkpoint.export_dir/fold<k>.ckpt``.
"""
from __future__ import annotations

import argparse
import json
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", required=True, help="YAML config (configs/train/default.yaml)")
    parser.add_argument("--fold", type=lambda x: x if x == "all" else int(x), choices=[0, 1, 2, "all"],
                        help="held-out test fold, or 'all' to train on all 120 shapes (zero-shot model)")
    parser.add_argument("--summarize", action="store_true",
                        help="collect the three fold reports into reports/training/summary.json")
    parser.add_argument("--summary-out", default="reports/training/summary.json")
    parser.add_argument("--resume", default=None,
                        help="checkpoint to resume from, or 'auto' for the fold's last.ckpt if present")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--print-config", action="store_true", help="print the settings in effect (YAML) and stop")
    parser.add_argument("--stamp", default=None, metavar="CKPT",
                        help="write the training-set hashes of this config and --fold into CKPT, then stop")
    args, overrides = parser.parse_known_args(argv)
    from mmpartial.models.training import ConfigError, load_settings, run_fold, split_roles, stamp_checkpoint, summarize

    try:
        cfg = load_settings(args.config, overrides)
    except ConfigError as exc:
        print(f"train.py: {exc}", file=sys.stderr)
        return 2
    cfg.recipe = " ".join(["python train.py", "--config", args.config, "--fold", str(args.fold)] + list(overrides))
    if args.print_config:
        import yaml

        from mmpartial.settings import to_dict

        print(yaml.safe_dump(to_dict(cfg), sort_keys=False), end="")
        return 0
    if args.summarize:
        summary = summarize(cfg, out_path=args.summary_out)
        print(json.dumps({"mean_over_folds": summary["mean_over_folds"],
                          "per_class_iou_all_folds": summary["per_class_iou_all_folds"]}, indent=1))
        return 0
    if args.fold is None:
        parser.error("--fold is required (or --summarize)")
    if args.stamp:
        train, _, _ = split_roles(cfg.data, args.fold, progress=not args.no_progress)
        stamp_checkpoint(args.stamp, train, recipe=cfg.recipe)
        print(f"{args.stamp}: stamped with the training set of {args.config} fold {args.fold} ({len(train)} pairs)")
        return 0
    report = run_fold(cfg, args.fold, resume=args.resume, progress=not args.no_progress)
    brief = {k: report.get(k) for k in ("fold", "mean_iou", "mean_iou_last_epoch", "per_class_iou", "fit_s",
                                        "precompute_s", "epochs", "global_step", "exported_checkpoint")}
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
