"""Typed training settings: one dataclass per section of a ``configs/train/*.yaml`` file.

    cfg = load_settings("configs/train/engine.yaml", ["--data.sources.pairs_per_subject", "48"])
    cfg.data.sources.partiality.noise, cfg.trainer.kwargs(), cfg.model   # typed, checked

The defaults live here and only here: a training YAML file holds what differs from them (see the
comment at the top of each file), and ``python train.py --config FILE --print-config`` shows every
value in effect. Loading is :func:`mmpartial.settings.load` (dotted ``--section.key value`` flags,
values parsed as YAML; an unknown key is refused naming the file or the flag and listing the known
keys). The defaults are the values the three shipped configs shared before the typed settings, and,
where the old code read a key with a fallback (``data.validation``, ``data.prescale``, everything
under ``data.sources`` and ``data.nested``), that fallback, so a file that leaves a key out means
what it meant before (``tests/test_train_settings.py`` checks both against the resolved configs of
commit af4304a).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..data.partiality import PartialitySettings
from ..settings import SettingsError, load, parse_overrides, to_dict

DATASETS = ("shrec16", "synthetic", "sources")
VALIDATION_MODES = ("engine", "test_fold")
SOURCE_VALIDATION = ("engine", "synthetic")
SCHEDULERS = ("cosine", "none")
ROTATIONS = ("so3", "z", "none")


class ConfigError(SettingsError):
    """A config file or override that cannot be used (says which file or flag, which key and why)."""


def _one_of(name, value, allowed):
    if value not in allowed:  # a ValueError: the loader re-raises it as ConfigError naming the section
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


@dataclass
class SourcesSettings:
    """``data.sources`` of ``dataset: sources`` (:func:`mmpartial.models.datamodule.load_sources`).

    ``shrec16``: SHREC'16 CUTS root (None: no CUTS pairs); ``tosca``: TOSCA archive; ``null``: the
    SHREC'16 null-shape folder (None: none; in YAML write the key quoted, ``"null": PATH``, since a
    bare ``null:`` is YAML's null); ``template_vertices``: re-meshed template size;
    ``pairs_per_subject`` / ``validation_pairs_per_subject``: engine pairs per subject (validation drawn
    with ``seed + 1000``); ``validation``: ``engine`` (pairs of the training subjects) or ``synthetic``
    (procedural subjects of ``synthetic_seed``, no real subject touched); ``partiality``: how the
    engine draws its partial shapes; ``stretch``: training draws only, each shape of a pair stretched
    independently by up to ``exp(+-stretch)`` per random axis (:func:`mmpartial.data.sources.stretched`;
    0: off), so partial and full differ in proportions as two subjects do; ``warp``: training draws only,
    each shape of a pair moved independently by a smooth random warp of space whose local length changes
    reach about ``warp`` (:func:`mmpartial.data.sources.warped`; 0: off; below 1), so the proportions
    differ part by part; ``synthetic_train_seeds``:
    procedural subjects (:func:`mmpartial.data.sources.synthetic_subjects`, six per seed) added to the
    training subjects, ``synthetic_pairs_per_subject`` engine pairs each (a validation seed
    ``synthetic_seed`` is refused); ``redraw``: each epoch trains on new engine draws, epoch ``e`` on
    draws ``e * pairs_per_subject`` to ``(e + 1) * pairs_per_subject - 1`` of the same seeded streams
    (epoch 0's are those of ``redraw: false``; the CUTS pairs stay; validation pairs never change), so
    that no engine pair is seen twice; the trainer then reloads its training loader every epoch;
    ``redraw_cycle`` (with ``redraw``; 0: never): epoch ``e`` trains on block ``e mod redraw_cycle``, so
    ``redraw_cycle`` blocks of draws are seen in turn (each ``max_epochs / redraw_cycle`` times).
    Paths are relative to the repository root.
    """

    shrec16: str | None = None
    tosca: str | None = None
    null: str | None = None
    template_vertices: int = 6000
    pairs_per_subject: int = 0
    validation_pairs_per_subject: int = 0
    seed: int = 0
    validation: str = "engine"
    synthetic_seed: int = 1
    partiality: PartialitySettings = field(default_factory=PartialitySettings)
    stretch: float = 0.0
    warp: float = 0.0
    synthetic_train_seeds: list = field(default_factory=list)
    synthetic_pairs_per_subject: int = 0
    redraw: bool = False
    redraw_cycle: int = 0

    def __post_init__(self):
        _one_of("validation", self.validation, SOURCE_VALIDATION)
        if not isinstance(self.redraw, bool):
            raise ConfigError(f"data.sources.redraw must be true or false, got {self.redraw!r}")
        if int(self.redraw_cycle) < 0 or (int(self.redraw_cycle) and not self.redraw):
            raise ConfigError(f"data.sources.redraw_cycle {self.redraw_cycle!r}: >= 0, and > 0 only with redraw: true")
        seeds = [int(x) for x in self.synthetic_train_seeds]
        if int(self.synthetic_seed) in seeds:
            raise ConfigError(f"data.sources.synthetic_train_seeds {seeds} contains the validation seed "
                              f"synthetic_seed={self.synthetic_seed}")
        if seeds and int(self.synthetic_pairs_per_subject) < 1:
            raise ConfigError("data.sources.synthetic_train_seeds needs synthetic_pairs_per_subject >= 1")
        if not 0.0 <= float(self.stretch) <= 1.0:
            raise ConfigError(f"data.sources.stretch must be in [0, 1] (a log-scale per axis), got {self.stretch!r}")
        if not 0.0 <= float(self.warp) < 1.0:
            raise ConfigError(f"data.sources.warp must be in [0, 1) (the warp's largest strain), got {self.warp!r}")

    def draw_block(self, epoch: int) -> int:
        """Which block of engine draws epoch ``epoch`` trains on (0 without ``redraw``)."""
        if not self.redraw:
            return 0
        return int(epoch) % int(self.redraw_cycle) if int(self.redraw_cycle) else int(epoch)


@dataclass
class NestedSettings:
    """``data.nested``: the validation set of the nested protocol (``data.validation: engine``,
    :func:`mmpartial.models.datamodule.nested_validation`): ``per_class`` engine partials of each
    SHREC'16 null shape against itself, drawn with ``seed`` (2000: no other draw of the repository uses
    it), of the ``kinds`` given (CUTS test partials are plane cuts), in the full shape's frame like
    CUTS (``partiality``: no rotation, no translation). ``null``: the null-shape folder (None:
    ``<data.root>/null``)."""

    per_class: int = 4
    seed: int = 2000
    kinds: tuple = ("cut",)
    null: str | None = None
    partiality: PartialitySettings = field(
        default_factory=lambda: PartialitySettings(n_vertices=(400, 3000), rotate=False, translate=0.0))

    def __post_init__(self):
        self.kinds = (self.kinds,) if isinstance(self.kinds, str) else tuple(self.kinds)


@dataclass
class DataConfig:
    """``data``: which samples, and the network's working resolution.

    ``dataset``: ``shrec16`` (``root``, optional ``classes`` subset), ``synthetic``
    (:func:`mmpartial.data.synthetic.make_benchmark` keyword arguments in ``synthetic``) or
    ``sources`` (CUTS + partiality-engine pairs, :class:`SourcesSettings`). ``validation`` (shrec16):
    ``engine`` (nested protocol, :class:`NestedSettings`) or ``test_fold`` (historical: validation =
    test fold, optimistic). ``holdout_subjects`` (sources): subjects left out of training and
    validation alike. ``cache``: OperatorCache folder (None: ``$MMPARTIAL_CACHE`` or
    ``~/.cache/mmpartial``). ``n_full`` / ``n_partial``: working resolution (decimated); ``k``:
    eigenbasis size; ``n_samples``: farthest-point samples per shape for cross-attention;
    ``prescale``: unit full area before decimation (decimation is not scale-equivariant);
    ``num_workers``: the loaders' worker processes; ``precompute_jobs``: processes that build the pairs'
    operators before training (and, with ``sources.redraw``, before each epoch).
    """

    dataset: str = "shrec16"
    root: str | None = "../shared/data/shrec16"
    cache: str | None = None
    prescale: bool = False
    n_full: int = 2000
    n_partial: int = 1000
    k: int = 64
    n_samples: int = 256
    num_workers: int = 0
    precompute_jobs: int = 1
    classes: list | None = None
    validation: str = "engine"
    nested: NestedSettings = field(default_factory=NestedSettings)
    holdout_subjects: list = field(default_factory=list)
    synthetic: dict = field(default_factory=dict)
    sources: SourcesSettings = field(default_factory=SourcesSettings)

    def __post_init__(self):
        from ..data.sources import SUBJECTS

        _one_of("dataset", self.dataset, DATASETS)
        _one_of("validation", self.validation, VALIDATION_MODES)
        self.holdout_subjects = list(self.holdout_subjects or [])
        if int(self.precompute_jobs) < 1:
            raise ConfigError(f"data.precompute_jobs must be >= 1, got {self.precompute_jobs!r}")
        unknown = set(self.holdout_subjects) - set(SUBJECTS)
        if unknown:
            raise ValueError(f"holdout_subjects: unknown subjects {sorted(unknown)}; known: {SUBJECTS}")

    def working(self):
        """The :class:`~mmpartial.models.dataset.DataSettings` of the working resolution."""
        from .dataset import DataSettings

        return DataSettings(n_full=int(self.n_full), n_partial=int(self.n_partial), k=int(self.k),
                            n_samples=int(self.n_samples), prescale=bool(self.prescale))


@dataclass
class ModelSettings:
    """``model``: the keyword arguments of :class:`~mmpartial.models.overlap.OverlapNet` (see there),
    stored as a dict in a checkpoint's ``hyper_parameters["model"]``. The defaults are the training
    recipe; OverlapNet's own signature defaults (``match_score=False``) are what a key absent from an
    old checkpoint means."""

    features: str = "hks"            # hks | wks | xyz | hks+xyz
    n_hks: int = 16
    hks_t_min: float = 0.001         # HKS times, in units of the full shape's area (normalised to 1)
    hks_t_max: float = 1.0
    width: int = 64
    n_blocks: int = 4
    head_blocks: int = 2
    n_attention: int = 2
    heads: int = 4
    dropout: float = 0.0
    diffusion_t_min: float = 0.001   # initial learned diffusion times, log-spaced over channels
    diffusion_t_max: float = 0.1
    match_score: bool = True         # add the best cross-attention logit per head as a feature
    input_norm: bool = False         # per-shape standardised inputs + log area channel (session 9)

    def __post_init__(self):
        from .overlap import FEATURES

        _one_of("features", self.features, FEATURES)


@dataclass
class LossSettings:
    """``loss``: ``bce`` (class-balanced, area-weighted) and ``dice`` (soft, area-weighted) weights,
    ``partial_weight`` (of the partial shape's mask loss), ``correspondence`` (InfoNCE on the extractor
    features with the ground-truth map; 0 = off) and its ``temperature``."""

    bce: float = 1.0
    dice: float = 1.0
    partial_weight: float = 0.5
    correspondence: float = 1.0
    temperature: float = 0.07


@dataclass
class OptimSettings:
    """``optim``: AdamW ``lr`` and ``weight_decay``; ``scheduler`` ``cosine`` (per epoch, after
    ``warmup_epochs`` of linear warm-up, down to ``min_lr_ratio * lr``) or ``none``."""

    lr: float = 0.001
    weight_decay: float = 0.0001
    scheduler: str = "cosine"
    warmup_epochs: int = 2
    min_lr_ratio: float = 0.05

    def __post_init__(self):
        _one_of("scheduler", self.scheduler, SCHEDULERS)


@dataclass
class AugmentSettings:
    """``augment``: ``rotation`` (``so3``, ``z`` or ``none``; acts on xyz features only) and
    ``independent`` (rotate the partial and the full shape independently)."""

    rotation: str = "so3"
    independent: bool = True

    def __post_init__(self):
        _one_of("rotation", self.rotation, ROTATIONS)


@dataclass
class TrainerSettings:
    """``trainer``: arguments of :class:`pytorch_lightning.Trainer`, passed on unchanged
    (:meth:`kwargs`). Those set to None are left to Lightning's default; a Lightning argument not
    listed here is one line to add (an unknown key is refused, not silently ignored)."""

    max_epochs: int | None = 18
    accelerator: str = "cpu"
    devices: object = 1
    strategy: str = "auto"
    deterministic: object = True
    check_val_every_n_epoch: int | None = 2
    log_every_n_steps: int | None = 10
    gradient_clip_val: float | None = 1.0
    num_sanity_val_steps: int | None = 0
    num_nodes: int | None = None
    precision: object = None
    max_steps: int | None = None
    max_time: object = None
    accumulate_grad_batches: int | None = None
    limit_train_batches: object = None
    limit_val_batches: object = None
    val_check_interval: object = None
    gradient_clip_algorithm: str | None = None
    benchmark: bool | None = None

    def kwargs(self) -> dict:
        """The ``pl.Trainer`` keyword arguments: every field that is not None."""
        return {k: v for k, v in to_dict(self).items() if v is not None}


@dataclass
class CheckpointSettings:
    """``checkpoint``: the best checkpoint (weights only) goes to ``export_dir/name`` (None: not
    exported); ``name`` may hold ``{fold}`` (None: ``fold{fold}.ckpt``, or ``all.ckpt`` for ``--fold all``)."""

    export_dir: str | None = "checkpoints"
    name: str | None = None

    def filename(self, fold) -> str:
        return (self.name or ("all.ckpt" if fold == "all" else "fold{fold}.ckpt")).format(fold=fold)


@dataclass
class OutputSettings:
    """``output``: logs, full checkpoints and ``fold<k>/report.json`` under ``dir`` (git-ignored)."""

    dir: str = "runs/train"


@dataclass
class TrainConfig:
    """A whole training config. ``threads``: torch intra-op threads (None: torch's default);
    ``recipe``: the ``train.py`` command line (set by train.py, stored in exported checkpoints)."""

    seed: int = 0
    threads: int | None = 1
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelSettings = field(default_factory=ModelSettings)
    loss: LossSettings = field(default_factory=LossSettings)
    optim: OptimSettings = field(default_factory=OptimSettings)
    augment: AugmentSettings = field(default_factory=AugmentSettings)
    trainer: TrainerSettings = field(default_factory=TrainerSettings)
    checkpoint: CheckpointSettings = field(default_factory=CheckpointSettings)
    output: OutputSettings = field(default_factory=OutputSettings)
    recipe: str | None = None


def load_settings(path=None, overrides=()) -> TrainConfig:
    """The :class:`TrainConfig` of the YAML file ``path`` (optional) with ``overrides`` applied:
    ``["--a.b", "v", "--c=v"]`` flags (no bare ``key=value``: train.py's syntax) or a ``{dotted key:
    value}`` mapping. Raises :class:`ConfigError` naming the file or flag."""
    if not isinstance(overrides, dict):
        overrides = list(overrides)
        parse_overrides(overrides, ConfigError, "overrides look like --section.key value", bare=False)
    return load(TrainConfig, path, overrides, error=ConfigError)


def section(cls, value):
    """``value`` as the settings dataclass ``cls``: an instance as is, a mapping through the loader
    (unknown keys refused, absent keys the defaults), None the defaults."""
    if isinstance(value, cls):
        return value
    return load(cls, None, dict(value or {}), error=ConfigError)
