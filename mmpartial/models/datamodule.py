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

import logging
from pathlib import Path

import pytorch_lightning as pl
import torch

from .dataset import PairDataset
from .train_settings import ConfigError, DataConfig

REPO = Path(__file__).resolve().parents[2]
log = logging.getLogger(__name__)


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


def load_sources(data: DataConfig, progress: bool = True, subjects: dict | None = None):
    """(training samples, validation samples) of ``dataset: sources`` (see ``configs/train/engine.yaml``
    and :class:`~mmpartial.models.train_settings.SourcesSettings`). ``data.holdout_subjects``: subjects
    left out of *both* sets (every source of theirs). CUTS samples keep their fold; engine samples have none.
    The engine training pairs are block 0's (:func:`engine_training_pairs` gives any block's). ``subjects``:
    :func:`source_subjects` when the caller already has them (else loaded here).
    """
    from ..data.sources import engine_pairs, synthetic_subjects

    src = data.sources
    train = []
    if src.shrec16:
        from ..data.shrec16 import list_cuts, load_shrec16

        root = repo_path(src.shrec16)
        names = [n for n in list_cuts(root) if n.split("_")[1] in training_subjects(data)]
        train += load_shrec16(root, names, progress=progress)
    subjects = source_subjects(data) if subjects is None else subjects
    train += engine_training_pairs(data, subjects, 0)
    n_val, seed = int(src.validation_pairs_per_subject), int(src.seed)
    if src.validation == "synthetic":  # procedural subjects: no real subject is touched
        val = engine_pairs(synthetic_subjects(int(src.synthetic_seed)), n_val, seed + 1000, settings=src.partiality)
    else:
        val = engine_pairs(subjects, n_val, seed + 1000, settings=src.partiality)
    return train, val


def training_subjects(data: DataConfig) -> list[str]:
    """The real subjects a ``sources`` training draws from: all but ``data.holdout_subjects``."""
    from ..data.sources import SUBJECTS

    return [s for s in SUBJECTS if s not in set(data.holdout_subjects)]


def source_subjects(data: DataConfig) -> dict:
    """The training subjects' shapes (:func:`mmpartial.data.sources.load_subjects`) of a ``sources`` config."""
    from ..data.sources import load_subjects

    src = data.sources
    return load_subjects(repo_path(src.tosca) if src.tosca else None, repo_path(src.null) if src.null else None,
                         int(src.template_vertices), operator_cache(data), training_subjects(data))


def engine_training_pairs(data: DataConfig, subjects: dict, block: int) -> list:
    """Block ``block`` of the engine training pairs: draws ``block * n`` to ``(block + 1) * n - 1`` of the
    seeded streams (``n`` pairs a subject) of ``subjects`` (:func:`source_subjects`) and of the
    procedural training subjects. Epoch ``e`` trains on block ``data.sources.draw_block(e)`` (0 unless
    ``data.sources.redraw``)."""
    from ..data.sources import engine_pairs, synthetic_subjects

    src = data.sources
    if block and not src.redraw:
        raise ConfigError(f"engine training pairs of block {block} without data.sources.redraw: every epoch trains on block 0")
    n, seed = int(src.pairs_per_subject), int(src.seed)
    shapes = dict(stretch=float(src.stretch), warp=float(src.warp))
    out = engine_pairs(subjects, n, seed, settings=src.partiality, first=block * n, **shapes)
    n_syn = int(src.synthetic_pairs_per_subject)
    for s in src.synthetic_train_seeds:  # procedural training subjects: more shapes to match, none real
        out += engine_pairs(synthetic_subjects(int(s)), n_syn, seed, settings=src.partiality, first=block * n_syn,
                            **shapes)
    return out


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


def split_roles(data: DataConfig, fold, progress: bool = True, subjects: dict | None = None):
    """(train, validation, test) samples for ``fold``.

    ``shrec16``: train = the other folds, test = fold ``fold``; validation per ``data.validation``:
    ``engine`` (the nested protocol, :func:`nested_validation`: engine cuts of the SHREC'16 null
    shapes, never a CUTS partial) or ``test_fold`` (validation = test = fold ``fold``, the historical
    protocol of ``configs/train/default.yaml``; its checkpoint choice is optimistic). ``synthetic``:
    validation = test = fold ``fold`` always. ``sources``: train = engine pairs +
    CUTS of the other folds (all folds for ``"all"``); validation = engine validation pairs of the
    training subjects (never a test shape); test = CUTS fold ``fold`` (for ``"all"``: the validation
    pairs again, labelled so). ``subjects`` (``sources``): passed on to :func:`load_sources`.
    """
    if data.dataset != "sources":
        train, test = fold_split(load_samples(data, progress=progress), fold)
        if validation_mode(data) == "engine":
            return train, nested_validation(data, progress), test
        return train, test, test
    train, val = load_sources(data, progress, subjects)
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


def reloads(data: DataConfig) -> bool:
    """Whether a training's loader changes every epoch (``data.sources.redraw`` of a ``sources`` config):
    the trainer must then reload it (``reload_dataloaders_every_n_epochs=1``)."""
    return data.dataset == "sources" and bool(data.sources.redraw)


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

    With ``data.sources.redraw`` the training loader of epoch ``e`` (the trainer must reload it every
    epoch: :attr:`reloads`) holds the fold's CUTS pairs and the engine pairs of epoch ``e``'s block
    (:func:`engine_training_pairs`, ``data.sources.draw_block``); ``train`` / ``train_samples`` are the
    current block's, and :meth:`training_set` covers every epoch trained.
    """

    def __init__(self, data: DataConfig, fold, seed: int = 0, progress: bool = True):
        super().__init__()
        self.data, self.fold, self.seed, self.progress = data, fold, int(seed), progress
        self.train_samples = self.val_samples = self.test_samples = None
        self.train = self.val = self.test = None
        self.block = 0  # whose engine pairs ``train`` holds (:meth:`SourcesSettings.draw_block`)
        self._subjects = None
        self._hashes = {}  # block -> training-set hashes (redraw)

    @property
    def reloads(self) -> bool:
        """Whether the training loader changes every epoch (``data.sources.redraw``)."""
        return reloads(self.data)

    def setup(self, stage: str | None = None) -> None:
        if self.train is not None:
            return
        data, fold, progress = self.data, self.fold, self.progress
        if self.reloads:  # kept for the later blocks' draws (the TOSCA archive is read once)
            self._subjects = source_subjects(data)
        self.train_samples, self.val_samples, self.test_samples = split_roles(data, fold, progress, self._subjects)
        cache, settings, jobs = operator_cache(data), data.working(), int(data.precompute_jobs)
        self.train = PairDataset(self.train_samples, settings, cache, progress=progress,
                                 desc=f"fold {fold} train operators", jobs=jobs)
        val = PairDataset(self.val_samples, settings, cache, progress=progress, desc=f"fold {fold} validation operators",
                          jobs=jobs) if self.val_samples is not self.test_samples else None
        self.test = PairDataset(self.test_samples, settings, cache, progress=progress, desc=f"fold {fold} test operators",
                                jobs=jobs)
        self.val = self.test if val is None else val
        if self.reloads:
            self._hashes[0] = set(training_set(self.train_samples))

    def _block_samples(self, block: int) -> list:
        """The fold's CUTS training pairs and block ``block``'s engine pairs."""
        if self._subjects is None:
            self._subjects = source_subjects(self.data)
        cuts = [s for s in self.train_samples if s.fold is not None]
        return cuts + engine_training_pairs(self.data, self._subjects, block)

    def train_dataloader(self):
        epoch = int(self.trainer.current_epoch) if self.reloads and self.trainer is not None else 0
        block = self.data.sources.draw_block(epoch) if self.reloads else 0
        if block != self.block:
            log.info("fold %s epoch %d: engine training pairs of block %d", self.fold, epoch, block)
            self.train_samples = self._block_samples(block)
            self.train = None  # the previous block's operators go before the next are built
            self.train = PairDataset(self.train_samples, self.data.working(), operator_cache(self.data),
                                     progress=self.progress, desc=f"fold {self.fold} epoch {epoch} train operators",
                                     jobs=int(self.data.precompute_jobs))
            self.block = block
            self._hashes[block] = set(training_set(self.train_samples))
        return make_loader(self.train, True, int(self.data.num_workers), self.seed + epoch)

    def training_set(self, epochs: int | None = None) -> list[str]:
        """Sorted short hashes of every mesh trained on (:func:`training_set`): of ``train_samples``, or
        with ``redraw`` of the blocks of epochs ``0 .. epochs - 1`` (those not built in this process,
        after a resume, are drawn again without their operators)."""
        if not self.reloads:
            return training_set(self.train_samples)
        out = set()
        for block in sorted({self.data.sources.draw_block(e) for e in range(max(1, int(epochs or 1)))}):
            if block not in self._hashes:
                self._hashes[block] = set(training_set(self._block_samples(block)))
            out |= self._hashes[block]
        return sorted(out)

    def val_dataloader(self):
        return make_loader(self.val, False, int(self.data.num_workers))

    def test_dataloader(self):
        return make_loader(self.test, False, int(self.data.num_workers))
