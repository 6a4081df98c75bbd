"""Config handling, data assembly, fitting and fold evaluation behind ``train.py``.

A config is a YAML file with sections ``seed``, ``data``, ``model``, ``loss``, ``optim``, ``augment``,
``trainer`` (passed to :class:`pytorch_lightning.Trainer` as is), ``checkpoint`` and ``output``;
any key can be overridden on the command line as ``--section.key value`` (value parsed as YAML).
"""
from __future__ import annotations

import copy
import os
import json
import platform
import subprocess
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from ..config import parse_overrides
from .dataset import DataSettings, PairDataset

REPO = Path(__file__).resolve().parents[2]
SECTIONS = ("seed", "threads", "data", "model", "loss", "optim", "augment", "trainer", "checkpoint", "output",
            "recipe")  # recipe: the train.py command line, set by train.py, stored in exported checkpoints


class ConfigError(ValueError):
    """A config file or override that cannot be used (says which key and why)."""


def load_config(path, overrides=()) -> dict:
    """The YAML config at ``path`` with ``overrides`` (``["--a.b", "v", ...]`` or ``["--a.b=v"]``) applied."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such config file")
    cfg = yaml.safe_load(path.read_text()) or {}
    unknown = set(cfg) - set(SECTIONS)
    if unknown:
        raise ConfigError(f"{path}: unknown sections {sorted(unknown)}; expected {SECTIONS}")
    for key, val in parse_overrides(overrides, ConfigError, "overrides look like --section.key value"):
        set_key(cfg, key, val, source=str(path))
    return cfg


def set_key(cfg: dict, dotted: str, value, source: str = "config") -> None:
    parts = dotted.split(".")
    if parts[0] not in SECTIONS:
        raise ConfigError(f"{source}: override --{dotted}: unknown section {parts[0]!r}; expected {SECTIONS}")
    node = cfg
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{source}: override --{dotted}: {p!r} is not a section")
    node[parts[-1]] = value


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        return out.stdout.strip() or None
    except Exception:
        return None


def load_samples(data_cfg: dict, progress: bool = True):
    """Samples of the configured data set: ``shrec16`` (``root``) or ``synthetic`` (``synthetic`` kwargs)."""
    kind = data_cfg.get("dataset", "shrec16")
    if kind == "shrec16":
        from ..data.shrec16 import load_shrec16

        root = Path(data_cfg["root"])
        if not root.is_absolute():
            root = REPO / root
        from ..data.shrec16 import list_cuts

        names = list_cuts(root)
        classes = data_cfg.get("classes")
        if classes:
            names = [n for n in names if n.split("_")[1] in set(classes)]
        return load_shrec16(root, names, progress=progress)
    if kind == "synthetic":
        from ..data.synthetic import make_benchmark

        return make_benchmark(**data_cfg.get("synthetic", {}))
    if kind == "sources":
        train, _ = load_sources(data_cfg, progress)
        return train
    raise ConfigError(f"data.dataset must be 'shrec16', 'synthetic' or 'sources', got {kind!r}")


def _path(p) -> Path:
    p = Path(p)
    return p if p.is_absolute() else REPO / p


def load_sources(data_cfg: dict, progress: bool = True):
    """(training samples, validation samples) of ``dataset: sources`` (see ``configs/train/engine.yaml``).

    ``data.sources``: ``shrec16`` (SHREC'16 CUTS root), ``tosca`` (archive), ``null`` (SHREC'16 null
    shapes folder), ``template_vertices``, ``pairs_per_subject`` and ``validation_pairs_per_subject``
    (engine pairs; validation drawn with ``seed + 1000``, so never the training draws; with
    ``validation: synthetic`` from procedural subjects of ``synthetic_seed`` instead of the real ones),
    ``partiality`` (:class:`~mmpartial.data.partiality.PartialitySettings`), ``seed``.
    ``data.holdout_subjects``: subjects left out of *both* sets (every source of theirs).
    CUTS samples keep their fold; engine samples have none.
    """
    from ..data.partiality import PartialitySettings
    from ..data.sources import SUBJECTS, engine_pairs, load_subjects

    src = data_cfg.get("sources") or {}
    hold = set(data_cfg.get("holdout_subjects") or [])
    unknown = hold - set(SUBJECTS)
    if unknown:
        raise ConfigError(f"data.holdout_subjects: unknown subjects {sorted(unknown)}; known: {SUBJECTS}")
    keep = [s for s in SUBJECTS if s not in hold]
    train = []
    if src.get("shrec16"):
        from ..data.shrec16 import list_cuts, load_shrec16

        root = _path(src["shrec16"])
        names = [n for n in list_cuts(root) if n.split("_")[1] in keep]
        train += load_shrec16(root, names, progress=progress)
    subjects = load_subjects(_path(src["tosca"]) if src.get("tosca") else None,
                             _path(src["null"]) if src.get("null") else None,
                             int(src.get("template_vertices", 6000)), operator_cache(data_cfg), keep)
    settings = PartialitySettings.from_dict(src.get("partiality"))
    seed = int(src.get("seed", 0))
    train += engine_pairs(subjects, int(src.get("pairs_per_subject", 0)), seed, settings=settings)
    n_val = int(src.get("validation_pairs_per_subject", 0))
    if src.get("validation", "engine") == "synthetic":  # procedural subjects: no real subject is touched
        from ..data.sources import synthetic_subjects

        val = engine_pairs(synthetic_subjects(int(src.get("synthetic_seed", 1))), n_val, seed + 1000,
                           settings=settings)
    else:
        val = engine_pairs(subjects, n_val, seed + 1000, settings=settings)
    return train, val


def fold_split(samples, fold):
    """(train, test) samples: test = fold ``fold`` of the SHREC'16 protocol (``Sample.fold``).

    ``fold="all"`` trains on every sample (the zero-shot model for other data); its "test" set is
    then fold 0, which is *in* the training set, so its IoU is a training score, not a test score.
    """
    if any(s.fold is None for s in samples):
        raise ConfigError("samples without a fold: the data set does not follow the 3-fold protocol")
    if fold == "all":
        return list(samples), [s for s in samples if s.fold == 0]
    return [s for s in samples if s.fold != fold], [s for s in samples if s.fold == fold]


def settings_of(data_cfg: dict) -> DataSettings:
    return DataSettings(n_full=int(data_cfg["n_full"]), n_partial=int(data_cfg["n_partial"]),
                        k=int(data_cfg["k"]), n_samples=int(data_cfg["n_samples"]),
                        prescale=bool(data_cfg.get("prescale", False)))


def split_roles(cfg_data: dict, fold, progress: bool = True):
    """(train, validation, test) samples for ``fold``.

    ``shrec16``: train = the other folds, test = fold ``fold``; validation per ``data.validation``:
    ``engine`` (the nested protocol, :func:`nested_validation`: engine cuts of the SHREC'16 null
    shapes, never a CUTS partial) or ``test_fold`` (validation = test = fold ``fold``, the historical
    protocol of ``configs/train/default.yaml``; its checkpoint choice is optimistic). ``synthetic``:
    validation = test = fold ``fold`` always. ``sources``: train = engine pairs +
    CUTS of the other folds (all folds for ``"all"``); validation = engine validation pairs of the
    training subjects (never a test shape); test = CUTS fold ``fold`` (for ``"all"``: the validation
    pairs again, labelled so).
    """
    kind = cfg_data.get("dataset", "shrec16")
    if kind != "sources":
        train, test = fold_split(load_samples(cfg_data, progress=progress), fold)
        if validation_mode(cfg_data) == "engine":
            return train, nested_validation(cfg_data, progress), test
        return train, test, test
    train, val = load_sources(cfg_data, progress)
    if fold == "all":
        return train, val, val
    test = [s for s in train if s.fold == fold]
    return [s for s in train if s.fold is None or s.fold != fold], val, test


VALIDATION_MODES = ("engine", "test_fold")
NESTED_DEFAULTS = {"per_class": 4, "seed": 2000, "kinds": ["cut"],
                   "partiality": {"n_vertices": [400, 3000], "rotate": False, "translate": 0.0}}


def validation_mode(data_cfg: dict) -> str:
    """``data.validation`` of a ``shrec16`` config: ``engine`` (the default when the key is absent) or
    ``test_fold`` (historical). ``synthetic`` data has no engine subjects: always ``test_fold``."""
    if data_cfg.get("dataset", "shrec16") != "shrec16":
        return "test_fold"
    mode = data_cfg.get("validation", "engine")
    if mode not in VALIDATION_MODES:
        raise ConfigError(f"data.validation must be one of {VALIDATION_MODES}, got {mode!r}")
    return mode


def nested_validation(data_cfg: dict, progress: bool = True):
    """Validation samples of the nested protocol for a ``shrec16`` config (the same for every fold).

    Engine partials (:func:`mmpartial.data.sources.engine_pairs`) of the SHREC'16 *null* shapes
    (``<root>/null``: the full shapes, in every fold's training set anyway), each against itself;
    ``data.nested`` sets ``per_class`` (4), ``seed`` (2000: no other draw of the repository uses it),
    ``kinds`` (``[cut]``: CUTS test partials are plane cuts) and ``partiality`` (in the full shape's
    frame, like CUTS). No CUTS partial of any fold is ever a validation sample.
    """
    from ..data.partiality import PartialitySettings
    from ..data.sources import SUBJECTS, engine_pairs, load_subjects

    nested = {**NESTED_DEFAULTS, **(data_cfg.get("nested") or {})}
    null_root = _path(nested["null"]) if nested.get("null") else _path(data_cfg["root"]) / "null"
    if not null_root.is_dir():
        raise ConfigError(f"data.validation engine: no null-shape folder {null_root}")
    classes = data_cfg.get("classes") or SUBJECTS
    subjects = load_subjects(None, null_root, subjects=classes)
    missing = sorted(set(classes) - set(subjects))
    if missing:
        raise ConfigError(f"data.validation engine: no null shape for {missing} in {null_root}")
    settings = PartialitySettings.from_dict(nested["partiality"])
    return engine_pairs(subjects, int(nested["per_class"]), int(nested["seed"]), kinds=tuple(nested["kinds"]),
                        settings=settings)


def operator_cache(data_cfg: dict):
    from ..cache import OperatorCache

    return OperatorCache(data_cfg.get("cache"))


def unwrap(batch):
    """collate_fn for one pair per batch."""
    return batch[0]


def make_loader(dataset, shuffle: bool, num_workers: int = 0, seed: int = 0):
    g = torch.Generator()
    g.manual_seed(seed)
    return torch.utils.data.DataLoader(dataset, batch_size=1, shuffle=shuffle, collate_fn=unwrap,
                                       num_workers=num_workers, generator=g)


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


def training_set(samples) -> list[str]:
    """Sorted short hashes (16 hex digits of :func:`mmpartial.cache.mesh_hash`) of every partial and
    full mesh a model trained on: stored in its checkpoint and ONNX metadata, so that inference can
    warn when it is given a training shape."""
    from ..cache import mesh_hash

    hashes = set()
    for s in samples:
        hashes.add(mesh_hash(s.partial.V, s.partial.F)[:16])
        hashes.add(mesh_hash(s.full.V, s.full.F)[:16])
    return sorted(hashes)


def stamp_checkpoint(path, samples, recipe: str | None = None) -> None:
    """Add (or replace) the training-set hashes of ``samples`` in an exported checkpoint, atomically."""
    import os

    path = Path(path)
    ck = torch.load(path, map_location="cpu", weights_only=False)
    ck.setdefault("mmpartial", {})["training_set"] = training_set(samples)
    if recipe:
        ck["mmpartial"]["recipe"] = recipe
    tmp = path.with_name(path.name + ".part")
    torch.save(ck, tmp)
    os.replace(tmp, path)


def machine() -> dict:
    import os

    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
            "torch_threads": torch.get_num_threads(), "loadavg_at_end": load, "torch": torch.__version__}


def run_fold(cfg: dict, fold, resume: str | None = None, progress: bool = True) -> dict:
    """Train on the other folds, validate on ``fold``, evaluate the best checkpoint; returns the report.

    ``fold="all"`` trains on all shapes (see :func:`fold_split`); the report marks its IoU as a
    training score.
    """
    import pytorch_lightning as pl
    from pytorch_lightning.callbacks import ModelCheckpoint, TQDMProgressBar
    from pytorch_lightning.loggers import CSVLogger

    from .lightning import OverlapModule

    cfg = copy.deepcopy(cfg)
    pl.seed_everything(int(cfg.get("seed", 0)), workers=True)
    if cfg.get("threads"):
        torch.set_num_threads(int(cfg["threads"]))
    out_dir = Path(cfg["output"]["dir"])
    if not out_dir.is_absolute():
        out_dir = REPO / out_dir
    fold_dir = out_dir / f"fold{fold}"
    commit = git_commit()
    t0 = time.perf_counter()
    train_s, val_s, test_s = split_roles(cfg["data"], fold, progress)
    cache = operator_cache(cfg["data"])
    settings = settings_of(cfg["data"])
    train_ds = PairDataset(train_s, settings, cache, progress=progress, desc=f"fold {fold} train operators")
    val_ds = PairDataset(val_s, settings, cache, progress=progress, desc=f"fold {fold} validation operators") \
        if val_s is not test_s else None
    test_ds = PairDataset(test_s, settings, cache, progress=progress, desc=f"fold {fold} test operators")
    val_ds = test_ds if val_ds is None else val_ds
    t_pre = time.perf_counter() - t0

    module = OverlapModule(cfg["model"], cfg["loss"], cfg["optim"], cfg["augment"])
    ck = ModelCheckpoint(dirpath=fold_dir / "checkpoints", filename="best-{epoch:03d}-{val_iou:.4f}",
                         monitor="val_iou", mode="max", save_last=True, save_top_k=1)
    trainer = pl.Trainer(**cfg["trainer"], logger=CSVLogger(out_dir, name=f"fold{fold}", version=0),
                         callbacks=[ck] + ([TQDMProgressBar(refresh_rate=10)] if progress else []),
                         enable_progress_bar=progress,
                         default_root_dir=fold_dir)
    if resume == "auto":
        last = fold_dir / "checkpoints" / "last.ckpt"
        resume = str(last) if last.is_file() else None
    nw = int(cfg["data"].get("num_workers", 0))
    t1 = time.perf_counter()
    trainer.fit(module, make_loader(train_ds, True, nw, int(cfg.get("seed", 0))), make_loader(val_ds, False, nw),
                ckpt_path=resume)
    t_fit = time.perf_counter() - t1
    report = {"fold": fold, "resumed_from": resume, "precompute_s": t_pre, "fit_s": t_fit,
              "iou_is": ("validation score (engine pairs of the training subjects, never trained on)"
                         if fold == "all" and val_ds is test_ds and cfg["data"].get("dataset") == "sources"
                         else "training score (fold 0 shapes are in the training set)" if fold == "all"
                         else "test-fold score"),
              "validation": ("engine cuts of the SHREC'16 null shapes (nested protocol)"
                             if validation_mode(cfg["data"]) == "engine"
                             else "engine pairs of the training subjects" if val_ds is not test_ds
                             else "the test fold (historical protocol)"),
              "validation_names": list(val_ds.names),
              "n_validation": len(val_ds), "holdout_subjects": cfg["data"].get("holdout_subjects"),
              "epochs": trainer.current_epoch, "global_step": trainer.global_step,
              "n_train": len(train_ds), "n_test": len(test_ds), "best_checkpoint": ck.best_model_path,
              "best_val_iou": float(ck.best_model_score) if ck.best_model_score is not None else None}
    if trainer.global_rank != 0:
        return report
    rows_last = evaluate(module, test_ds)
    best = OverlapModule.load_from_checkpoint(ck.best_model_path, map_location="cpu") if ck.best_model_path else module
    rows = evaluate(best, test_ds)
    report.update({
        "mean_iou": float(np.mean([r["iou"] for r in rows])), "per_class_iou": per_class(rows),
        "mean_iou_last_epoch": float(np.mean([r["iou"] for r in rows_last])),
        "per_shape": rows, "machine": machine(), "config": cfg, "commit": commit,
    })
    export_dir = cfg["checkpoint"].get("export_dir")
    if export_dir and ck.best_model_path:
        dest = Path(export_dir)
        dest = dest if dest.is_absolute() else REPO / dest
        name = cfg["checkpoint"].get("name") or ("all.ckpt" if fold == "all" else "fold{fold}.ckpt")
        name = name.format(fold=fold)
        size = export_checkpoint(ck.best_model_path, dest / name,
                                 {"fold": fold, "mean_iou": report["mean_iou"], "commit": report["commit"],
                                  "data": cfg["data"], "training_set": training_set(train_s),
                                  "recipe": cfg.get("recipe")})
        report["exported_checkpoint"] = str(dest / name)
        report["exported_checkpoint_bytes"] = size
    fold_dir.mkdir(parents=True, exist_ok=True)
    (fold_dir / "report.json").write_text(json.dumps(report, indent=1))
    return report


def summarize(cfg: dict, folds=(0, 1, 2), out_path=None, baseline_draws: int = 10) -> dict:
    """Collect the fold reports under ``output.dir`` into one summary beside the trivial baselines.

    The baselines (all-ones mask; random connected region of the ground truth's area, mean of
    ``baseline_draws`` draws) come from :func:`mmpartial.scores.trivial_baselines` on the same test
    shapes at their original resolution. Writes ``out_path`` (JSON) when given.
    """
    from ..scores import trivial_baselines

    out_dir = Path(cfg["output"]["dir"])
    out_dir = out_dir if out_dir.is_absolute() else REPO / out_dir
    from .lightning import OverlapModule

    loaded = load_samples(cfg["data"], progress=False)
    samples = {s.name: s for s in loaded}
    cache, settings = operator_cache(cfg["data"]), settings_of(cfg["data"])
    summary = {"folds": {}, "config": cfg, "commit": git_commit(),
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
                 "partial of any fold)" if validation_mode(cfg["data"]) == "engine" else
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
