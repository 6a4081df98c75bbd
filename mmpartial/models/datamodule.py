"""The training data: which samples train, validate and test a fold, and the Lightning data module.

:func:`split_roles` gives the (train, validation, test) samples of a fold from a typed
:class:`~mmpartial.models.train_settings.DataConfig`; :class:`PairDataModule` wraps them in
:class:`~mmpartial.models.dataset.PairDataset` (operators precomputed and cached) and the loaders
``train.py`` fits with.

LightningCLI is not used. ``train.py`` keeps one config system (:mod:`mmpartial.settings`, the
same loader, dotted overrides and unknown-key errors as evaluation and refinement) and one flag
syntax (``--section.key value``) for every command of the repository. LightningCLI would bring a
second (jsonargparse, its own ``--config``, ``fit`` subcommand and ``--model.init_args...`` form)
and would still need subclassing for what ``train.py`` does around ``fit``: ``--resume auto``
(the fold's ``last.ckpt``), fold folder and checkpoint-name templates (``nested_fold{fold}.ckpt``),
evaluation of the best checkpoint, the fold report, the exported weights-only checkpoint with its
training-set stamp, ``--stamp`` and ``--summarize``.
"""
from __future__ import annotations

from pathlib import Path

import pytorch_lightning as pl
import torch

from .dataset import PairDataset
from .train_settings import ConfigError, DataConfig

REPO = Path(__file__).resolve().parents[2]


def repo_path(p) -> Path:
    """``p`` as given if absolute, else relative to the repository root."""
    p = Path(p)
    return p if p.is_absolute() else REPO / p


def operator_cache(data: DataConfig):
    from ..cache import OperatorCache

    return OperatorCache(data.cache)


def load_samples(data: DataConfig, progress: bool = True):
    """Samples of the configured data set: ``shrec16`` (``root``), ``synthetic`` or ``sources`` (training pairs)."""
    if data.dataset == "shrec16":
        from ..data.shrec16 import list_cuts, load_shrec16

        root = repo_path(data.root)
        names = list_cuts(root)
        if data.classes:
            names = [n for n in names if n.split("_")[1] in set(data.classes)]
        return load_shrec16(root, names, progress=progress)
    if data.dataset == "synthetic":
        from ..data.synthetic import make_benchmark

        return make_benchmark(**data.synthetic)
    train, _ = load_sources(data, progress)
    return train


def load_sources(data: DataConfig, progress: bool = True):
    """(training samples, validation samples) of ``dataset: sources`` (see ``configs/train/engine.yaml``
    and :class:`~mmpartial.models.train_settings.SourcesSettings`). ``data.holdout_subjects``: subjects
    left out of *both* sets (every source of theirs). CUTS samples keep their fold; engine samples have none.
    """
    from ..data.sources import SUBJECTS, engine_pairs, load_subjects, synthetic_subjects

    src = data.sources
    keep = [s for s in SUBJECTS if s not in set(data.holdout_subjects)]
    train = []
    if src.shrec16:
        from ..data.shrec16 import list_cuts, load_shrec16

        root = repo_path(src.shrec16)
        names = [n for n in list_cuts(root) if n.split("_")[1] in keep]
        train += load_shrec16(root, names, progress=progress)
    subjects = load_subjects(repo_path(src.tosca) if src.tosca else None, repo_path(src.null) if src.null else None,
                             int(src.template_vertices), operator_cache(data), keep)
    seed = int(src.seed)
    train += engine_pairs(subjects, int(src.pairs_per_subject), seed, settings=src.partiality,
                          stretch=float(src.stretch))
    for s in src.synthetic_train_seeds:  # procedural training subjects: more shapes to match, none real
        train += engine_pairs(synthetic_subjects(int(s)), int(src.synthetic_pairs_per_subject), seed,
                              settings=src.partiality, stretch=float(src.stretch))
    n_val = int(src.validation_pairs_per_subject)
    if src.validation == "synthetic":  # procedural subjects: no real subject is touched
        val = engine_pairs(synthetic_subjects(int(src.synthetic_seed)), n_val, seed + 1000, settings=src.partiality)
    else:
        val = engine_pairs(subjects, n_val, seed + 1000, settings=src.partiality)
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


def validation_mode(data: DataConfig) -> str:
    """``data.validation`` of a ``shrec16`` config: ``engine`` (the default) or ``test_fold``
    (historical). ``synthetic`` data has no engine subjects: always ``test_fold`` (as is ``sources``,
    whose validation pairs are its own, :func:`split_roles`)."""
    return data.validation if data.dataset == "shrec16" else "test_fold"


def split_roles(data: DataConfig, fold, progress: bool = True):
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
    if data.dataset != "sources":
        train, test = fold_split(load_samples(data, progress=progress), fold)
        if validation_mode(data) == "engine":
            return train, nested_validation(data, progress), test
        return train, test, test
    train, val = load_sources(data, progress)
    if fold == "all":
        return train, val, val
    test = [s for s in train if s.fold == fold]
    return [s for s in train if s.fold is None or s.fold != fold], val, test


def nested_validation(data: DataConfig, progress: bool = True):
    """Validation samples of the nested protocol for a ``shrec16`` config (the same for every fold).

    Engine partials (:func:`mmpartial.data.sources.engine_pairs`) of the SHREC'16 *null* shapes
    (``<root>/null``: the full shapes, in every fold's training set anyway), each against itself, as
    ``data.nested`` says (:class:`~mmpartial.models.train_settings.NestedSettings`). No CUTS partial
    of any fold is ever a validation sample.
    """
    from ..data.sources import SUBJECTS, engine_pairs, load_subjects

    nested = data.nested
    null_root = repo_path(nested.null) if nested.null else repo_path(data.root) / "null"
    if not null_root.is_dir():
        raise ConfigError(f"data.validation engine: no null-shape folder {null_root}")
    classes = data.classes or SUBJECTS
    subjects = load_subjects(None, null_root, subjects=classes)
    missing = sorted(set(classes) - set(subjects))
    if missing:
        raise ConfigError(f"data.validation engine: no null shape for {missing} in {null_root}")
    return engine_pairs(subjects, int(nested.per_class), int(nested.seed), kinds=tuple(nested.kinds),
                        settings=nested.partiality)


def unwrap(batch):
    """collate_fn for one pair per batch."""
    return batch[0]


def make_loader(dataset, shuffle: bool, num_workers: int = 0, seed: int = 0):
    g = torch.Generator()
    g.manual_seed(seed)
    return torch.utils.data.DataLoader(dataset, batch_size=1, shuffle=shuffle, collate_fn=unwrap,
                                       num_workers=num_workers, generator=g)


class PairDataModule(pl.LightningDataModule):
    """The train / validation / test pairs of one fold (:func:`split_roles`) as
    :class:`PairDataset`\\ s, one pair per batch; the training loader shuffles with a generator seeded
    by ``seed``.

    :meth:`setup` builds the datasets once (the samples and their operators; later calls do nothing),
    so a caller may build them before ``Trainer.fit`` (to time it, or to evaluate afterwards).
    Where the validation samples are the test samples (``test_fold``, ``synthetic``, ``sources`` with
    ``--fold all``), ``val`` *is* ``test``. Under DDP every process builds its own (Lightning's
    distributed sampler splits the loaders).
    """

    def __init__(self, data: DataConfig, fold, seed: int = 0, progress: bool = True):
        super().__init__()
        self.data, self.fold, self.seed, self.progress = data, fold, int(seed), progress
        self.train_samples = self.val_samples = self.test_samples = None
        self.train = self.val = self.test = None

    def setup(self, stage: str | None = None) -> None:
        if self.train is not None:
            return
        data, fold, progress = self.data, self.fold, self.progress
        self.train_samples, self.val_samples, self.test_samples = split_roles(data, fold, progress)
        cache, settings = operator_cache(data), data.working()
        self.train = PairDataset(self.train_samples, settings, cache, progress=progress,
                                 desc=f"fold {fold} train operators")
        val = PairDataset(self.val_samples, settings, cache, progress=progress,
                          desc=f"fold {fold} validation operators") if self.val_samples is not self.test_samples else None
        self.test = PairDataset(self.test_samples, settings, cache, progress=progress, desc=f"fold {fold} test operators")
        self.val = self.test if val is None else val

    def train_dataloader(self):
        return make_loader(self.train, True, int(self.data.num_workers), self.seed)

    def val_dataloader(self):
        return make_loader(self.val, False, int(self.data.num_workers))

    def test_dataloader(self):
        return make_loader(self.test, False, int(self.data.num_workers))
