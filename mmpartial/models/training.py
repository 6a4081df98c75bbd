"""Fitting and fold evaluation behind ``train.py``: :func:`run_fold` trains one fold, evaluates its
best checkpoint, writes the fold report and exports the weights; :func:`summarize` collects the folds.

The settings are a typed :class:`~mmpartial.models.train_settings.TrainConfig`
(:func:`~mmpartial.models.train_settings.load_settings`: a YAML file of sections ``seed``,
``threads``, ``data``, ``model``, ``loss``, ``optim``, ``augment``, ``trainer``, ``checkpoint``,
``output``, ``recipe``, each overridable as ``--section.key value``); the data are a
:class:`~mmpartial.models.datamodule.PairDataModule`; the module an
:class:`~mmpartial.models.lightning.OverlapModule` taking the typed model, loss, optim and augment
settings. Why not LightningCLI: :mod:`mmpartial.models.datamodule`.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np
import torch

from ..settings import to_dict
from .datamodule import (REPO, PairDataModule, fold_split, load_samples, load_sources, make_loader, training_set,  # noqa: F401
                         nested_validation, operator_cache, reloads, repo_path, split_roles, unwrap, validation_mode)
from .dataset import PairDataset
from .train_settings import ConfigError, TrainConfig, load_settings  # noqa: F401


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        return out.stdout.strip() or None
    except Exception:
        return None


@torch.no_grad()
def evaluate(module, dataset, threshold: float = 0.5) -> list[dict]:
    """Per-pair area-weighted IoU on the original full shape of the thresholded network mask."""
    from .lightning import area_iou

    module.eval()
    rows = []
    for i in range(len(dataset)):
        pair = {k: v.to(module.device) for k, v in dataset[i].items()}
        t0 = time.perf_counter()
        prob = module.predict_full(pair)
        dt = time.perf_counter() - t0
        iou = area_iou(prob >= threshold, pair["fine_gt"], pair["fine_mass"])
        sym = area_iou(prob >= threshold, pair["fine_gt_sym"], pair["fine_mass"]) if "fine_gt_sym" in pair else None
        rows.append({"name": dataset.names[i], "cls": dataset.classes[i], "iou": iou, "iou_sym": sym,
                     "iou_best_of_sym": iou if sym is None else max(iou, sym),
                     "area_fraction_pred": float((pair["fine_mass"] * (prob >= threshold)).sum() / pair["fine_mass"].sum()),
                     "area_fraction_gt": float((pair["fine_mass"] * pair["fine_gt"]).sum() / pair["fine_mass"].sum()),
                     "inference_s": dt})
    return rows


def per_class(rows: list[dict], key: str = "iou") -> dict:
    out = {}
    for r in rows:
        out.setdefault(r["cls"], []).append(r[key])
    return {c: float(np.mean(v)) for c, v in sorted(out.items())}


def export_checkpoint(ckpt_path, out_path, extra: dict) -> int:
    """Write a small checkpoint (weights + hyper-parameters, no optimiser state); returns its bytes.

    Loadable with ``OverlapModule.load_from_checkpoint(out_path)``.
    """
    ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    small = {k: ck[k] for k in ("state_dict", "hyper_parameters", "pytorch-lightning_version", "epoch", "global_step")
             if k in ck}
    small["mmpartial"] = extra
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(small, out_path)
    return out_path.stat().st_size


def stamp_checkpoint(path, samples, recipe: str | None = None) -> None:
    """Add (or replace) the training-set hashes of ``samples`` in an exported checkpoint, atomically."""
    path = Path(path)
    ck = torch.load(path, map_location="cpu", weights_only=False)
    ck.setdefault("mmpartial", {})["training_set"] = training_set(samples)
    if recipe:
        ck["mmpartial"]["recipe"] = recipe
    tmp = path.with_name(path.name + ".part")
    torch.save(ck, tmp)
    os.replace(tmp, path)


def machine() -> dict:
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
            "torch_threads": torch.get_num_threads(), "loadavg_at_end": load, "torch": torch.__version__}


def _describe(cfg: TrainConfig, fold, dm: PairDataModule) -> dict:
    """What the fold report says its scores are and what chose its checkpoint."""
    same = dm.val is dm.test
    return {
        "iou_is": ("validation score (engine pairs of the training subjects, never trained on)"
                   if fold == "all" and same and cfg.data.dataset == "sources"
                   else "training score (fold 0 shapes are in the training set)" if fold == "all"
                   else "test-fold score"),
        "validation": ("engine cuts of the SHREC'16 null shapes (nested protocol)"
                       if validation_mode(cfg.data) == "engine"
                       else "engine pairs of the training subjects" if not same
                       else "the test fold (historical protocol)"),
        "validation_names": list(dm.val.names), "n_validation": len(dm.val),
        "holdout_subjects": cfg.data.holdout_subjects,
    }


def checkpoint_callbacks(dirpath: Path):
    """(best, latest): the best epoch by validation IoU (``best-<epoch>-<val_iou>.ckpt``, exported) and the
    newest epoch (``last.ckpt``, what ``--resume auto`` continues from). Two callbacks, because Lightning's
    ``save_last`` (2.x) writes ``last.ckpt`` only when the best checkpoint is saved, so after the last
    improvement it would stay at the best epoch and a resumed run would repeat the epochs after it."""
    from pytorch_lightning.callbacks import ModelCheckpoint

    best = ModelCheckpoint(dirpath=dirpath, filename="best-{epoch:03d}-{val_iou:.4f}", monitor="val_iou",
                           mode="max", save_top_k=1)
    latest = ModelCheckpoint(dirpath=dirpath, filename="last", save_top_k=1, every_n_epochs=1,
                             enable_version_counter=False)
    return best, latest


def _trainer(cfg: TrainConfig, out_dir: Path, fold, progress: bool):
    import pytorch_lightning as pl
    from pytorch_lightning.callbacks import TQDMProgressBar
    from pytorch_lightning.loggers import CSVLogger

    fold_dir = out_dir / f"fold{fold}"
    ck, latest = checkpoint_callbacks(fold_dir / "checkpoints")
    kwargs = cfg.trainer.kwargs()
    if reloads(cfg.data):  # new engine pairs every epoch
        kwargs["reload_dataloaders_every_n_epochs"] = 1
    trainer = pl.Trainer(**kwargs, logger=CSVLogger(out_dir, name=f"fold{fold}", version=0),
                         callbacks=[ck, latest] + ([TQDMProgressBar(refresh_rate=10)] if progress else []),
                         enable_progress_bar=progress, default_root_dir=fold_dir)
    return trainer, ck


def run_fold(cfg: TrainConfig, fold, resume: str | None = None, progress: bool = True) -> dict:
    """Train on the other folds, validate (:func:`split_roles`), evaluate the best checkpoint on the
    test fold; returns the report (also written to ``output.dir/fold<k>/report.json``) and exports
    the best weights to ``checkpoint.export_dir``.

    ``fold="all"`` trains on all shapes (see :func:`fold_split`); the report marks its IoU as a
    training score.
    """
    import pytorch_lightning as pl

    from .lightning import OverlapModule

    pl.seed_everything(int(cfg.seed), workers=True)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    out_dir = repo_path(cfg.output.dir)
    fold_dir = out_dir / f"fold{fold}"
    commit = git_commit()
    t0 = time.perf_counter()
    dm = PairDataModule(cfg.data, fold, seed=cfg.seed, progress=progress)
    dm.setup("fit")  # the samples and their operators, timed apart from the fit
    t_pre = time.perf_counter() - t0

    module = OverlapModule(cfg.model, cfg.loss, cfg.optim, cfg.augment)
    trainer, ck = _trainer(cfg, out_dir, fold, progress)
    if resume == "auto":
        last = fold_dir / "checkpoints" / "last.ckpt"
        resume = str(last) if last.is_file() else None
    t1 = time.perf_counter()
    trainer.fit(module, datamodule=dm, ckpt_path=resume)
    t_fit = time.perf_counter() - t1
    report = {"fold": fold, "resumed_from": resume, "precompute_s": t_pre, "fit_s": t_fit, **_describe(cfg, fold, dm),
              "epochs": trainer.current_epoch, "global_step": trainer.global_step,
              "n_train": len(dm.train), "n_test": len(dm.test), "best_checkpoint": ck.best_model_path,
              "best_val_iou": float(ck.best_model_score) if ck.best_model_score is not None else None}
    if trainer.global_rank != 0:
        return report
    rows_last = evaluate(module, dm.test)
    best = OverlapModule.load_from_checkpoint(ck.best_model_path, map_location="cpu") if ck.best_model_path else module
    rows = evaluate(best, dm.test)
    report.update({
        "mean_iou": float(np.mean([r["iou"] for r in rows])), "per_class_iou": per_class(rows),
        "mean_iou_last_epoch": float(np.mean([r["iou"] for r in rows_last])),
        "per_shape": rows, "machine": machine(), "config": to_dict(cfg), "commit": commit,
    })
    if cfg.checkpoint.export_dir and ck.best_model_path:
        dest = repo_path(cfg.checkpoint.export_dir) / cfg.checkpoint.filename(fold)
        size = export_checkpoint(ck.best_model_path, dest,
                                 {"fold": fold, "mean_iou": report["mean_iou"], "commit": report["commit"],
                                  "data": to_dict(cfg.data), "training_set": dm.training_set(trainer.current_epoch),
                                  "recipe": cfg.recipe})
        report["exported_checkpoint"] = str(dest)
        report["exported_checkpoint_bytes"] = size
    fold_dir.mkdir(parents=True, exist_ok=True)
    (fold_dir / "report.json").write_text(json.dumps(report, indent=1))
    return report


def summarize(cfg: TrainConfig, folds=(0, 1, 2), out_path=None, baseline_draws: int = 10) -> dict:
    """Collect the fold reports under ``output.dir`` into one summary beside the trivial baselines.

    The baselines (all-ones mask; random connected region of the ground truth's area, mean of
    ``baseline_draws`` draws) come from :func:`mmpartial.scores.trivial_baselines` on the same test
    shapes at their original resolution. Writes ``out_path`` (JSON) when given.
    """
    from ..scores import trivial_baselines

    from .lightning import OverlapModule

    out_dir = repo_path(cfg.output.dir)
    loaded = load_samples(cfg.data, progress=False)
    samples = {s.name: s for s in loaded}
    cache, settings = operator_cache(cfg.data), cfg.data.working()
    summary = {"folds": {}, "config": to_dict(cfg), "commit": git_commit(),
               "command": "python train.py --config CONFIG --fold K (K = 0, 1, 2), then python train.py "
                          "--config CONFIG --summarize"}
    all_rows = []
    for k in folds:
        path = out_dir / f"fold{k}" / "report.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no report for fold {k} (train it first)")
        rep = json.loads(path.read_text())
        at_training = {r["name"]: r["iou"] for r in rep["per_shape"]}
        rows = rep["per_shape"]
        if rep.get("exported_checkpoint"):  # re-score the shipped checkpoint on freshly loaded shapes
            _, test_s = fold_split(loaded, k)
            module = OverlapModule.load_from_checkpoint(rep["exported_checkpoint"], map_location="cpu")
            rows = evaluate(module, PairDataset(test_s, settings, cache))
            for r in rows:
                r["iou_at_training"] = at_training.get(r["name"])
        for r in rows:
            b = trivial_baselines(samples[r["name"]], n_draws=baseline_draws)
            r["all_ones_iou"], r["random_region_iou"] = b["all_ones_iou"], b["random_region_iou"]
        all_rows += rows
        summary["folds"][str(k)] = {
            "mean_iou": float(np.mean([r["iou"] for r in rows])), "mean_iou_at_training": rep["mean_iou"],
            "mean_iou_last_epoch": rep["mean_iou_last_epoch"],
            "per_class_iou": per_class(rows),
            "mean_iou_best_of_sym": float(np.mean([r.get("iou_best_of_sym", r["iou"]) for r in rows])),
            "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in rows])),
            "random_region_iou": float(np.mean([r["random_region_iou"] for r in rows])),
            "per_class_all_ones_iou": per_class(rows, "all_ones_iou"),
            "per_class_random_region_iou": per_class(rows, "random_region_iou"),
            "fit_s": rep["fit_s"], "precompute_s": rep["precompute_s"], "epochs": rep["epochs"],
            "global_step": rep["global_step"], "best_val_iou": rep["best_val_iou"],
            "resumed_from": rep["resumed_from"], "commit": rep["commit"], "machine": rep["machine"],
            "checkpoint": os.path.relpath(rep["exported_checkpoint"], REPO) if rep.get("exported_checkpoint") else None,
            "checkpoint_bytes": rep.get("exported_checkpoint_bytes"),
            "inference_s_per_pair_median": float(np.median([r["inference_s"] for r in rows])),
            "per_shape": rows,
        }
    f = summary["folds"]
    summary["mean_over_folds"] = {
        key: float(np.mean([f[str(k)][key] for k in folds]))
        for key in ("mean_iou", "mean_iou_best_of_sym", "mean_iou_at_training", "mean_iou_last_epoch",
                    "all_ones_iou", "random_region_iou", "fit_s", "precompute_s")
    }
    summary["per_class_iou_all_folds"] = per_class(all_rows)
    summary["per_class_all_ones_iou_all_folds"] = per_class(all_rows, "all_ones_iou")
    summary["per_class_random_region_iou_all_folds"] = per_class(all_rows, "random_region_iou")
    summary["checkpoints_total_bytes"] = int(sum(f[str(k)]["checkpoint_bytes"] or 0 for k in folds))
    selection = ("best by validation IoU on engine cuts of the SHREC'16 null shapes (nested protocol; no CUTS "
                 "partial of any fold)" if validation_mode(cfg.data) == "engine" else
                 "best by validation IoU on the test fold; SHREC'16 has no separate validation split, so this "
                 "selection is optimistic")
    summary["note"] = (f"mean_iou: the shipped checkpoint ({selection}) re-scored by this summary on "
                       "freshly loaded shapes; mean_iou_at_training: the same scored at the end of training; "
                       "mean_iou_last_epoch: the final weights, no selection; mean_iou_best_of_sym: per shape the better "
                       "of the ground truth and its left-right symmetric version (SHREC'16 accepts either). IoU: area-weighted on the original full shape, network mask thresholded "
                       "at 0.5, no refinement.")
    if out_path is not None:
        Path(out_path).parent.mkdir(parents=True, exist_ok=True)
        Path(out_path).write_text(json.dumps(summary, indent=1))
    return summary
