"""Fold evaluation behind ``eval.py``: initial masks (network, ONNX, multi-start, corrupted ground
truth, none), refinement, scores per shape, summaries, per-class tables, cumulative-IoU plots.

Settings (:class:`EvalSettings`, which holds the defaults; a YAML file such as ``configs/eval/*.yaml`` and
``--key value`` / ``--a.b value`` flags change them through :func:`mmpartial.settings.load`):

* ``dataset``: ``shrec16`` (``root``), ``pairs`` (``root`` with ``shapes/`` + ``maps/``) or
  ``synthetic`` (``synthetic``: keyword arguments of :func:`mmpartial.data.synthetic.make_benchmark`);
  ``decimate``: optional vertex fraction (the density study), ``classes`` / ``names`` /
  ``limit_per_class``: subsets (per test fold);
* ``fold``: 0, 1, 2 or ``all`` (each fold's shapes with that fold's model); ``all`` is the only
  choice for data without folds (zero-shot);
* ``init``: ``learned`` (torch checkpoint ``checkpoint``), ``onnx`` (``onnx``), ``multistart`` (the
  axiomatic 41-start refinement, no initial mask), ``gt-corrupt`` (ground truth corrupted as
  ``gt_corrupt`` says: ``dilate`` / ``erode`` by ``rings`` rings or ``blob``: ``fraction`` of its area
  moved to a random wrong blob) or ``none`` (the whole shape); ``checkpoint`` / ``onnx`` are path
  templates with ``{fold}``;
* ``union``: the final region is the refined one together with the initial mask
  (:class:`mmpartial.pipeline.PipelineConfig`);
* ``views``: ``single`` places a single-view partial (a range scan) by the rigid view fit of
  :mod:`mmpartial.views` before anything else, ``gated`` also a partial whose rigid fit is tight,
  ``rigid`` every partial (:class:`mmpartial.pipeline.PipelineConfig`; records say ``views_region``;
  ``view``: overrides of :class:`mmpartial.views.ViewConfig`, e.g. ``{articulated_score: null}`` for
  the gate before session 12),
  ``off``: never;
* ``second_opinion``: ``proposals`` lets the axiomatic search's region replace the network's where the
  partial fits it tightly and better (the pipeline's step 7, :class:`mmpartial.pipeline.PipelineConfig`;
  records say ``second_opinion_taken``); ``image`` the same choice with the fitted partial's image as the
  region; ``off`` (the evaluation's default, the historical records');
* ``mask_rule``: how the network's probability becomes the initial mask: ``threshold`` (``>=
  threshold``) or ``expected_iou`` (:func:`mmpartial.graph.expected_iou_cut`);
* ``refine``: ``dual``, ``lbo``, ``si`` (:class:`mmpartial.align.RefineConfig` mode;
  ``refine_settings``: its fields, on top of the YAML file ``refine_config`` when given), ``zoomout``
  (``zoomout``: :class:`mmpartial.fmaps.ZoomOutConfig`), ``zoomout-dual`` (ZoomOut, then the dual
  refinement from its region; ``refine_settings`` on top of :data:`mmpartial.pipeline.AFTER_ZOOMOUT`) or ``off``;
* ``normalize``: ``area`` (the only value since the one pipeline, :mod:`mmpartial.pipeline`) scales both
  shapes by ``1 / sqrt(area(full))`` before the refinement (see
  :func:`mmpartial.pipeline.normalize_pair`); the network always
  gets the pair as given and normalises it itself (by the area of its decimated full shape, as in
  training); scores are computed on the original full shape (IoU is scale-free);
* ``out``: output folder (template with ``{name}``, ``{init}``, ``{refine}``, ``{fold}``, ``{dec}``).

Output folder: ``per_shape/<name>.json`` (scores of the initial and final masks, baselines, times),
``settings.json`` (resolved settings, the expected shape list, a settings key), ``summary.json``
(means over shapes, per fold, mean over folds, per class), ``per_class.md`` and
``cumulative_iou.png``. A shape whose JSON exists with the same settings key is skipped (resume);
``force`` recomputes. ``shard = (i, n)`` evaluates every n-th shape from the i-th; :func:`merge`
joins shard folders (or summarises one shared folder).
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import logging
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .align_settings import RefineConfig
from .cache import OperatorCache
from .data.corrupt import corrupt_gt
from .data.decimated import decimated_samples
from .data.folds import fold_of
from .data.pairs import PairFormatError, load_pairs
from .data.shrec16 import list_cuts, load_shrec16, parse_name
from .data.synthetic import make_benchmark
from .fmaps import ZoomOutConfig
from .pipeline import (MASK_RULES, SECOND_OPINIONS, SPECTRAL, VIEWS, ZOOMOUT, PipelineConfig, PipelineError,
                       localize_pair, refine_defaults)
from .scores import full_mass, plot_cumulative_iou, score_sample, trivial_baselines
from .settings import build, gather, load

log = logging.getLogger(__name__)
REPO = Path(__file__).resolve().parents[1]
INITS = ("learned", "onnx", "multistart", "gt-corrupt", "none")
REFINES = ("dual", "lbo", "si", "zoomout", "zoomout-dual", "off")
DATASETS = ("shrec16", "pairs", "synthetic")
BACKENDS = ("loky", "dask")
CORRUPTIONS = ("dilate", "erode", "blob")


# RefineConfig fields added after records were first written; absent from the settings key at their default
LATER_REFINE_DEFAULTS = {"start": "mask", "prior_weight": 0.0, "curvature_smoothing": 0.0, "k_schedule": None}
# settings added after refine "zoomout-dual" (session 23), at their default: its keys unchanged
LATER_THAN_ZOOMOUT_DUAL = {"k_schedule": None}
# the proposal search's choice (session 15; "fit-refined" the default): "cost", the session-10 search, given
# explicitly or not, keeps the key its records had before the settings existed
PROPOSAL_SELECT_BEFORE = {"proposal_select": "cost", "proposal_shortlist": 10}
# the axiomatic search's settings (session 10): they change only init "multistart", whose records before
# them ran the paper's search ("balls"), so the key keeps them only for a multistart that is not that one
SEARCH_FIELDS = ("search", "proposal_dims", "proposal_directions", "proposal_balls", "proposal_refined",
                 "proposal_select", "proposal_shortlist")


class EvalError(ValueError):
    """A setting or input the evaluation cannot use (says which and why)."""


# ----------------------------------------------------------------------------- settings

@dataclass
class GtCorrupt:
    """init ``gt-corrupt``: the ground truth dilated / eroded by ``rings`` rings, or (``blob``)
    ``fraction`` of its area moved to a random wrong blob (:func:`mmpartial.data.corrupt.corrupt_gt`);
    the seed is ``seed`` plus the sum of the shape name's character codes."""

    kind: str = "dilate"
    rings: int = 3
    fraction: float = 0.2
    seed: int = 0

    def __post_init__(self):
        if self.kind not in CORRUPTIONS:
            raise EvalError(f"gt_corrupt.kind must be dilate, erode or blob, got {self.kind!r}")


@dataclass
class Baselines:
    """The all-ones and random-region baselines of each shape (``n_draws`` 0: off)."""

    n_draws: int = 10
    seed: int = 0


@dataclass
class EvalSettings:
    """Every evaluation setting with its default (the keys of the module docstring; the YAML files in
    ``configs/eval/`` and ``--key value`` / ``--a.b value`` flags change them, :func:`load_settings`).

    ``refine_settings``: the :class:`RefineConfig` of a spectral refinement (its ``mode`` is
    ``refine``), on top of the YAML file ``refine_config`` when given; ``zoomout``: the
    :class:`mmpartial.fmaps.ZoomOutConfig` of ``refine zoomout``.
    """

    name: str = "default"
    dataset: str = "shrec16"
    root: str | None = "../shared/data/shrec16"
    synthetic: dict = field(default_factory=dict)
    decimate: float | None = None
    classes: list | None = None
    names: list | None = None
    limit_per_class: int | None = None
    fold: object = "all"
    init: str = "learned"
    refine: object = "dual"
    checkpoint: str = "checkpoints/fold{fold}.ckpt"
    onnx: str = "checkpoints/fold{fold}.onnx"
    threshold: float = 0.5
    mask_rule: str = "threshold"
    union: bool = False
    views: str = "off"
    view: dict = field(default_factory=dict)
    second_opinion: str = "off"
    adapt: bool = False
    normalize: str = "area"
    gt_corrupt: GtCorrupt = field(default_factory=GtCorrupt)
    refine_config: str | None = None
    refine_settings: RefineConfig = field(default_factory=RefineConfig)
    zoomout: ZoomOutConfig = field(default_factory=ZoomOutConfig)
    baselines: Baselines = field(default_factory=Baselines)
    cache: str | None = None
    threads: int | None = 1
    jobs: int = 1
    shard: object = None
    progress: bool = True
    backend: str = "loky"
    scheduler: str | None = None
    out: str = "runs/eval/{name}/{init}-{refine}{dec}"

    def __post_init__(self):
        for key in ("refine", "views", "second_opinion"):
            if getattr(self, key) is False:  # YAML 1.1 reads a bare `off` as false
                setattr(self, key, "off")
        for key, allowed in (("dataset", DATASETS), ("init", INITS), ("refine", REFINES), ("mask_rule", MASK_RULES),
                             ("views", VIEWS), ("second_opinion", SECOND_OPINIONS), ("normalize", ("area",))):
            if getattr(self, key) not in allowed:
                raise EvalError(f"{key} must be one of {allowed}, got {getattr(self, key)!r}")
        if self.fold != "all":
            try:
                self.fold = int(self.fold)
            except (TypeError, ValueError) as exc:
                raise EvalError(f"fold must be 0, 1, 2 or 'all', got {self.fold!r}") from exc
            if self.fold not in (0, 1, 2):
                raise EvalError(f"fold must be 0, 1, 2 or 'all', got {self.fold!r}")
        if self.refine in ZOOMOUT and self.init not in ("learned", "onnx"):
            raise EvalError(f"refine {self.refine} refines the network's features: it needs init learned (a checkpoint) "
                            "or onnx (an ONNX file exported with features)")
        if self.adapt and self.init != "learned":
            raise EvalError("adapt fine-tunes the network in torch (mmpartial.adapt): it needs init learned "
                            f"(a checkpoint), not init {self.init!r}")
        if self.init == "multistart" and self.refine == "off":
            raise EvalError("init multistart is a refinement: it needs refine dual, lbo or si")
        try:
            view_config(self)
        except ValueError as exc:
            raise EvalError(f"view: {exc}") from exc
        if self.decimate is not None and not 0 < float(self.decimate) <= 1:
            raise EvalError(f"decimate must be a fraction in (0, 1], got {self.decimate!r}")
        self.shard = parse_shard(self.shard)
        self.jobs = int(self.jobs)
        if self.backend not in BACKENDS:
            raise EvalError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.scheduler is not None and self.backend != "dask":
            raise EvalError("scheduler is an address for backend dask (e.g. tcp://head:8786 or local:4)")


def load_settings(path=None, overrides=()) -> EvalSettings:
    """The defaults <- YAML at ``path`` (its ``name`` defaults to the file's stem) <- ``overrides``
    (``["--a.b", "v", "--c=v", ...]``, values as YAML); EvalError names an unknown key's file or flag."""
    first = {"name": Path(path).stem} if path is not None else None
    given = gather(EvalSettings, path, overrides, error=EvalError, first=first)
    cfg = build(EvalSettings, given, error=EvalError)
    cfg._given = {k: copy.deepcopy(given.get(k, {})) for k in GIVEN_SECTIONS}
    return cfg


def _changed(obj, default) -> dict:
    """The fields of ``obj`` that differ from ``default`` (a section given as overrides)."""
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
            if getattr(obj, f.name) != getattr(default, f.name)}


GIVEN_SECTIONS = ("refine_settings", "zoomout")  # recorded as given (overrides of their defaults)


def settings_dict(s: EvalSettings) -> dict:
    """The settings as the dict that ``settings.json`` holds and :func:`settings_key` hashes (as before
    the typed settings): ``refine_settings`` and ``zoomout`` as the overrides given (in their order;
    for settings not made by :func:`load_settings`, the fields that differ from the defaults)."""
    d = {f.name: getattr(s, f.name) for f in dataclasses.fields(s)}
    d.update(gt_corrupt=dataclasses.asdict(s.gt_corrupt), baselines=dataclasses.asdict(s.baselines))
    given = getattr(s, "_given", None)
    for k, default in (("refine_settings", RefineConfig()), ("zoomout", ZoomOutConfig())):
        d[k] = given[k] if given is not None else _changed(getattr(s, k), default)
    return copy.deepcopy(d)


def parse_shard(value):
    """``"i/n"`` or (i, n) -> (i, n) with 0 <= i < n, or None."""
    if value in (None, "", "none"):
        return None
    if isinstance(value, str):
        try:
            i, n = (int(x) for x in value.split("/"))
        except ValueError as exc:
            raise EvalError(f"shard {value!r}: expected i/n, e.g. 0/4") from exc
    else:
        i, n = (int(x) for x in value)
    if not 0 <= i < n:
        raise EvalError(f"shard {i}/{n}: need 0 <= i < n")
    return i, n


def _repo_path(p) -> Path:
    p = Path(p)
    return p if p.is_absolute() else REPO / p


def out_dir(cfg: EvalSettings) -> Path:
    dec = "" if cfg.decimate in (None, 1, 1.0) else f"-dec{int(round(100 * float(cfg.decimate)))}"
    init = cfg.init + (f"-{cfg.gt_corrupt.kind}" if cfg.init == "gt-corrupt" else "")
    return _repo_path(str(cfg.out).format(name=cfg.name, init=init, refine=cfg.refine, fold=cfg.fold, dec=dec))


def model_path(cfg: EvalSettings, fold) -> Path | None:
    """The checkpoint / ONNX file the init uses for a shape of ``fold`` (None for non-learned inits)."""
    if cfg.init not in ("learned", "onnx"):
        return None
    template = str(cfg.checkpoint if cfg.init == "learned" else cfg.onnx)
    if "{fold}" in template and fold is None:
        raise EvalError(f"{template}: the model path needs a fold, but the data have none (zero-shot: "
                        "give --checkpoint / --onnx without {fold}, e.g. checkpoints/all.ckpt)")
    p = _repo_path(template.format(fold=fold))
    if not p.is_file():
        raise EvalError(f"{p}: no such model file (init {cfg.init}, fold {fold})")
    return p


def _file_sha(path) -> str:
    from .inference import sha256

    return sha256(path)


def view_key(vc, features: bool = True) -> dict:
    """The resolved view settings ``vc`` as the settings key holds them: fields added later are left
    out where they act as before them, so that earlier records keep their key
    (``articulated_rigid_score`` None; ``rigid_agreement`` None, or any value without network features;
    ``rigid_score_densified`` equal to ``rigid_score``, or never used
    because nothing is densified, ``min_full_vertices`` 0; ``loose_choice`` "fit", or any value where the
    run has no network features to choose by, ``features`` False: the pipeline then chooses by the fit)."""
    d = dataclasses.asdict(vc)
    if d.get("loose_choice") == "fit" or not features:
        d.pop("loose_choice", None)
    if d.get("articulated_rigid_score") is None:
        d.pop("articulated_rigid_score", None)
    if d.get("rigid_agreement") is None or not features:
        d.pop("rigid_agreement", None)
    if d["rigid_score_densified"] == d["rigid_score"] or d["min_full_vertices"] == 0:
        d.pop("rigid_score_densified")
    return d


def settings_key(cfg: EvalSettings) -> str:
    """Hash of every setting that changes a per-shape result (not the fold, jobs, shard, progress,
    out; the model file is checked per shape by its sha256, so folds can be added to a folder).
    Computed from :func:`settings_dict`, the dict the key was always computed from."""
    d = settings_dict(cfg)
    keep = {k: d[k] for k in ("dataset", "root", "synthetic", "decimate", "init", "refine", "threshold",
                              "normalize", "refine_settings", "baselines")}
    if cfg.init == "gt-corrupt":
        keep["gt_corrupt"] = d["gt_corrupt"]
    if cfg.mask_rule != "threshold":  # absent for the historical rule: earlier records keep their key
        keep["mask_rule"] = cfg.mask_rule
    if cfg.union:  # likewise
        keep["union"] = True
    if cfg.views != "off":  # likewise; with the resolved view settings, so that a new default is a new key
        keep["views"] = cfg.views
        keep["view"] = view_key(view_config(cfg), features=cfg.init in ("learned", "onnx") and not cfg.adapt)
    if cfg.second_opinion != "off":  # likewise; with the fit bound of the pipeline's default
        keep["second_opinion"] = {"kind": cfg.second_opinion, "fit": PipelineConfig.second_opinion_fit}
    if cfg.adapt:  # likewise; with the adaptation's settings
        from .adapt import AdaptConfig

        keep["adapt"] = AdaptConfig().key()
    if cfg.refine in ZOOMOUT:
        keep["zoomout"] = dataclasses.asdict(cfg.zoomout)
        if keep["zoomout"]["init"] == "features":  # the initial map before session 21: earlier records' key
            keep["zoomout"].pop("init")
    if cfg.refine == "zoomout-dual":
        resolved = dataclasses.asdict(refine_config(cfg))  # resolved: AFTER_ZOOMOUT + overrides
        keep["refine_settings"] = {k: v for k, v in resolved.items()
                                   if not (k in LATER_THAN_ZOOMOUT_DUAL and LATER_THAN_ZOOMOUT_DUAL[k] == v)}
    elif cfg.refine not in ("off", "zoomout"):
        # the resolved settings, so that an edited refine_config file is not taken for the old one
        resolved = dataclasses.asdict(refine_config(cfg))
        for k, v in LATER_REFINE_DEFAULTS.items():  # settings added later, at their default: keys unchanged
            if resolved.get(k) == v:
                resolved.pop(k)
        if cfg.init != "multistart" or resolved.get("search") == "balls":
            for k in SEARCH_FIELDS:  # in both the resolved settings and the overrides as given
                resolved.pop(k, None)
                keep["refine_settings"].pop(k, None)
        for k, v in PROPOSAL_SELECT_BEFORE.items():  # the session-10 choice, given or not: its records' key
            if resolved.get(k, v) == v:
                resolved.pop(k, None)
                keep["refine_settings"].pop(k, None)
        keep["refine_resolved"] = resolved
    return hashlib.sha256(json.dumps(keep, sort_keys=True, default=str).encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------- data

def load_samples(cfg: EvalSettings):
    """The test samples of the configured data set, fold and subset, sorted by name."""
    kind = cfg.dataset
    dec = None if cfg.decimate in (None, 1, 1.0) else float(cfg.decimate)
    if kind == "shrec16":

        root = _repo_path(cfg.root)
        names = list_cuts(root)
        names = _subset(names, cfg, lambda n: parse_name(n)[0], fold_of)
        samples = load_shrec16(root, names, progress=bool(cfg.progress), decimate=dec)
    else:
        if kind == "synthetic":

            samples = make_benchmark(**(cfg.synthetic or {}))
        else:

            if not cfg.root:
                raise EvalError("dataset pairs needs root: the folder holding shapes/ and maps/ (--root PATH)")
            try:
                samples = load_pairs(_repo_path(cfg.root))
            except PairFormatError as exc:  # a bad map or folder: one clear line, as for a bad mesh file
                raise EvalError(str(exc)) from exc
        by_name = {s.name: s for s in samples}
        names = _subset(sorted(by_name), cfg, lambda n: by_name[n].cls, lambda n: by_name[n].fold)
        samples = [by_name[n] for n in names]
        if dec is not None:

            samples = decimated_samples(samples, dec)
    return sorted(samples, key=lambda s: s.name)


def _subset(names, cfg, cls_of, fold_of):
    fold = cfg.fold
    if fold != "all":
        folds = [fold_of(n) for n in names]
        if any(f is None for f in folds):
            raise EvalError(f"the {cfg.dataset} data have no folds; use fold all (zero-shot)")
        names = [n for n, f in zip(names, folds) if f == fold]
    if cfg.classes:
        names = [n for n in names if cls_of(n) in set(cfg.classes)]
    if cfg.names:
        wanted = set(cfg.names)
        names = [n for n in names if n in wanted]
    if cfg.limit_per_class:
        seen: dict = {}
        kept = []
        for n in names:
            key = (cls_of(n), fold_of(n))
            seen[key] = seen.get(key, 0) + 1
            if seen[key] <= int(cfg.limit_per_class):
                kept.append(n)
        names = kept
    if not names:
        raise EvalError("no shapes to evaluate with these settings (fold / classes / names)")
    return names


# ----------------------------------------------------------------------------- initial masks

_INITIALIZERS: dict = {}


def initializer_for(path, cfg: EvalSettings):
    """One initializer per model file and initializer setting (cache, threshold, threads) per process."""
    from .inference import make_initializer

    key = (str(path), cfg.cache, float(cfg.threshold), cfg.threads, cfg.adapt)
    if key not in _INITIALIZERS:
        cache = OperatorCache(cfg.cache) if cfg.cache != "none" else None
        if cfg.adapt:  # the network adapted to each full shape (mmpartial.adapt), once per shape and process
            from .adapt import TemplateAdapter

            _INITIALIZERS[key] = TemplateAdapter(path, cache=cache, threshold=float(cfg.threshold))
        else:
            _INITIALIZERS[key] = make_initializer(path, cache=cache, threshold=float(cfg.threshold),
                                                  threads=cfg.threads)
    return _INITIALIZERS[key]


# ----------------------------------------------------------------------------- one shape

def refine_config(cfg: EvalSettings) -> RefineConfig:
    """The refinement's settings: ``refine_settings`` (on top of the YAML file ``refine_config`` when
    given, itself on top of :data:`mmpartial.pipeline.AFTER_ZOOMOUT` for ``zoomout-dual``), with mode
    ``refine`` (``dual`` for ``zoomout-dual``)."""
    after = refine_defaults(cfg.refine)
    over = {**_changed(cfg.refine_settings, RefineConfig()), "mode": "dual" if after else cfg.refine}
    path = _repo_path(cfg.refine_config) if cfg.refine_config else None
    return load(RefineConfig, path, over, error=EvalError, first=after)


def _prefixed(scores: dict, prefix: str) -> dict:
    return {f"{prefix}{k}": v for k, v in scores.items() if k != "best"}


PIPELINE_INITS = {"learned": "network", "onnx": "network", "multistart": "multistart", "gt-corrupt": "given",
                  "none": "given"}


def initial_mask(sample, cfg: EvalSettings, mass) -> np.ndarray | None:
    """The given initial mask of init ``gt-corrupt`` / ``none`` (None for the network and multistart)."""
    if cfg.init == "gt-corrupt":
        g = cfg.gt_corrupt
        return corrupt_gt(sample.gt_full, sample.full.V, sample.full.F, mass, g.kind, g.rings, g.fraction,
                          int(g.seed) + sum(map(ord, sample.name)))
    if cfg.init == "none":
        return np.ones(sample.full.n_vertices, bool)
    return None


def view_config(cfg: EvalSettings):
    """The :class:`mmpartial.views.ViewConfig` of ``cfg.view`` (overrides of its defaults)."""
    from .views import ViewConfig

    return ViewConfig.from_dict(cfg.view)


def pipeline_config(cfg: EvalSettings) -> PipelineConfig:
    """The :class:`mmpartial.pipeline.PipelineConfig` of evaluation settings."""
    try:
        return PipelineConfig(init=PIPELINE_INITS[cfg.init], refine=cfg.refine, mask_rule=cfg.mask_rule,
                              union=bool(cfg.union), threshold=float(cfg.threshold), views=cfg.views,
                              view=view_config(cfg),
                              refinement=refine_config(cfg) if cfg.refine in (*SPECTRAL, "zoomout-dual") else None,
                              zoomout=cfg.zoomout, second_opinion=cfg.second_opinion)
    except PipelineError as exc:
        raise EvalError(str(exc)) from exc


def _refine_record(r, start, sample, mass) -> dict:

    rec = {"refine_cost": r.cost, "refine_iterations": r.n_iter, "refine_eigen_s": r.eigen_seconds,
           # gt_mask_cost is a diagnostic only: does the cost prefer the true region?
           "mask_cost": r.mask_cost, "gt_mask_cost": r.gt_mask_cost}
    if r.init_mask_cost is not None:
        # the safeguard's choice, recorded whether or not it is on, so one run gives both rows
        rec.update({"init_mask_cost": r.init_mask_cost, "kept_init": r.kept_init})
        guarded = start if not r.mask_cost < r.init_mask_cost else r.mask
        rec["guarded_iou"] = score_sample(guarded, sample, mass)["iou"]
    return rec


def evaluate_sample(sample, cfg: EvalSettings, model=None) -> dict:
    """Initial mask, refinement (:func:`mmpartial.pipeline.localize_pair`) and scores of one sample;
    returns its record (JSON-ready)."""
    import torch

    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    t_all = time.perf_counter()
    mass = full_mass(sample)
    pc = pipeline_config(cfg)
    needs_net = cfg.init in ("learned", "onnx") or cfg.refine in ZOOMOUT
    if needs_net and model is None:
        raise EvalError(f"{sample.name}: init {cfg.init!r} / refine {cfg.refine!r} need a model file")
    init = initializer_for(model, cfg) if needs_net else None
    try:
        r = localize_pair(sample.partial, sample.full, pc, initializer=init,
                          init_mask=initial_mask(sample, cfg, mass), gt_mask=sample.gt_full)
    except PipelineError as exc:
        raise EvalError(f"{sample.name}: {exc}") from exc
    rec = {"name": sample.name, "cls": sample.cls, "fold": sample.fold, "n_partial": sample.partial.n_vertices,
           "n_full": sample.full.n_vertices, "scale": r.scale, "init": cfg.init, "refine": cfg.refine,
           "model": None if model is None else os.path.relpath(model, REPO)}
    if r.init is not None:
        rec["init_operator_s"], rec["init_network_s"] = r.init.operator_seconds, r.init.network_seconds
    rec["init_s"] = r.seconds.get("init", 0.0)  # absent when the single-view step placed the pair
    if r.init_mask is not None:
        rec.update(_prefixed(score_sample(r.init_mask, sample, mass), "init_"))
        rec["init_area_fraction"] = float(mass[r.init_mask].sum() / mass.sum())
    if r.spectral is not None:
        rec.update(_refine_record(r.spectral, r.start, sample, mass))
    rec["refine_s"] = r.seconds.get("refine", 0.0)
    rec.update(_prefixed(score_sample(r.mask, sample, mass), ""))
    rec["area_fraction"] = float(mass[r.mask].sum() / mass.sum())
    rec["gt_area_fraction"] = float(mass[sample.gt_full].sum() / mass.sum())
    b = cfg.baselines
    if int(b.n_draws) > 0:
        tb = trivial_baselines(sample, mass=mass, seed=int(b.seed), n_draws=int(b.n_draws))
        rec["all_ones_iou"], rec["random_region_iou"] = tb["all_ones_iou"], tb["random_region_iou"]
    if r.view_share is not None:
        rec["view_share"], rec["single_view"], rec["views_region"] = r.view_share, r.single_view, r.views_region
        if r.view_fit_score is not None:
            rec["view_fit_score"] = r.view_fit_score
        if r.view_agreement is not None:
            rec["view_agreement"] = r.view_agreement
        rec["views_s"] = r.seconds["views"]
    if r.second_opinion is not None:
        rec.update({f"second_opinion_{k}": v for k, v in r.second_opinion.items()})
        rec["second_opinion_s"] = r.seconds["second_opinion"]
    if "adapt" in r.seconds:  # the network adapted to this full shape here (not memoised or cached)
        rec["adapt_s"] = r.seconds["adapt"]
    rec["notes"] = r.notes
    rec["total_s"] = time.perf_counter() - t_all
    return rec


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    tmp.write_text(json.dumps(obj, indent=1, default=_json_default))
    os.replace(tmp, path)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def _job(sample, cfg, model, key, path, model_sha=None):
    rec = evaluate_sample(sample, cfg, model)
    rec["settings_key"] = key
    rec["model_sha256"] = model_sha
    _write_json(path, rec)
    return rec


def _record_ok(rec: dict, key: str, models: dict) -> bool:
    """A record made with these settings and with the model this folder now holds for its fold."""
    if rec.get("settings_key") != key:
        return False
    m = models.get(str(rec.get("fold")))
    return m is None or rec.get("model_sha256") == m["sha256"]


# ----------------------------------------------------------------------------- a run

def run(cfg: EvalSettings, force: bool = False) -> dict:
    """Evaluate (this shard of) the configured shapes; returns the summary (None for a shard)."""
    out = out_dir(cfg)
    samples = load_samples(cfg)
    models = {}
    for s in samples:
        m = model_path(cfg, s.fold)
        if m is not None:
            models[s.fold] = m
    key = settings_key(cfg)
    shas = {f: _file_sha(m) for f, m in models.items()}
    per_shape = out / "per_shape"
    per_shape.mkdir(parents=True, exist_ok=True)
    old = out / "settings.json"
    prev_models = {}
    if old.is_file() and not force:
        prev = json.loads(old.read_text())
        if prev.get("settings_key") != key:
            raise EvalError(f"{out}: holds results of other settings (key {prev.get('settings_key')} != {key}); "
                            "use --force to recompute or another --out")
        prev_models = prev.get("models") or {}
    cur = {str(f): {"path": os.path.relpath(m, REPO), "sha256": shas[f]} for f, m in models.items()}
    settings = {"settings": settings_dict(cfg), "settings_key": key, "expected": [s.name for s in samples],
                "models": {**prev_models, **cur}}
    _write_json(old, settings)
    shard = cfg.shard
    mine = [s for i, s in enumerate(samples) if shard is None or i % shard[1] == shard[0]]
    todo = []
    for s in mine:
        path = per_shape / f"{s.name}.json"
        if path.is_file() and not force:
            try:
                if _record_ok(json.loads(path.read_text()), key, settings["models"]):
                    continue
            except ValueError:
                pass  # a corrupt record: recompute it
        todo.append((s, path))
    log.info(f"eval: {len(mine)} shapes{'' if shard is None else f' in shard {shard[0]}/{shard[1]}'}, "
        f"{len(mine) - len(todo)} already done, {len(todo)} to do -> {out}")
    _run_jobs(todo, cfg, models, key, shas)
    if shard is not None and shard[1] > 1:
        _write_json(out / f"shard-{shard[0]}-of-{shard[1]}.json",
                    {"settings_key": key, "names": [s.name for s in mine]})
        return None
    return summarize(out)


def _dask_client(scheduler, jobs: int):
    """A dask.distributed Client: ``local:N`` (or None) starts a LocalCluster of N (``jobs``) single-
    threaded worker processes on this machine; anything else is a scheduler address (``tcp://...``)."""
    from dask.distributed import Client, LocalCluster

    if scheduler is None or str(scheduler).startswith("local"):
        n = int(str(scheduler).split(":", 1)[1]) if scheduler and ":" in str(scheduler) else max(1, jobs)
        return Client(LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None))
    return Client(str(scheduler))


def _run_jobs(todo, cfg, models, key, shas) -> None:
    """Evaluate ``todo`` (sample, record path) serially, with joblib processes on this machine
    (``jobs > 1``), or on a Dask cluster through joblib's Dask backend (``backend: dask``; the
    workers write the records, so ``out`` must be on storage they share, e.g. NFS on a cluster)."""
    from tqdm import tqdm

    if not todo:
        return
    bar = tqdm(total=len(todo), desc="shapes", disable=not cfg.progress, dynamic_ncols=True)

    def done(rec):
        bar.set_postfix_str(f"{rec['name']} IoU {rec['iou']:.3f}")
        bar.update()

    calls = [(s, cfg, models.get(s.fold), key, p, shas.get(s.fold)) for s, p in todo]
    if cfg.backend == "dask":
        import joblib

        with _dask_client(cfg.scheduler, cfg.jobs) as client, joblib.parallel_config(backend="dask"):
            for rec in joblib.Parallel(n_jobs=-1)(joblib.delayed(_job)(*c) for c in calls):
                done(rec)
            client.close()
    elif cfg.jobs > 1:
        from joblib import Parallel, delayed

        for rec in Parallel(n_jobs=cfg.jobs, return_as="generator_unordered")(delayed(_job)(*c) for c in calls):
            done(rec)
    else:
        for c in calls:
            done(_job(*c))
    bar.close()


# ----------------------------------------------------------------------------- summaries

SCORE_KEYS = ("iou", "precision", "recall", "vertex_iou", "iou_best_of_sym", "guarded_iou", "init_iou", "init_precision",
              "init_recall", "init_iou_best_of_sym", "all_ones_iou", "random_region_iou")


def _means(rows) -> dict:
    out = {"n": len(rows)}
    for k in SCORE_KEYS:
        vals = [r[k] for r in rows if r.get(k) is not None]
        if vals:
            out[k] = float(np.mean(vals))
    for k in ("init_s", "refine_s", "total_s"):
        vals = [r[k] for r in rows if r.get(k) is not None]
        if vals:
            out[f"{k}_median"] = float(np.median(vals))
    return out


def read_records(out: Path, key: str | None = None) -> list[dict]:
    """Per-shape records of the folder's current settings: its key, its expected shapes, and the
    model it holds for each fold (all records when ``key`` is None)."""
    out = Path(out)
    st = json.loads((out / "settings.json").read_text()) if (out / "settings.json").is_file() else {}
    expected = set(st.get("expected") or [])
    rows = []
    for p in sorted((out / "per_shape").glob("*.json")):
        r = json.loads(p.read_text())
        if key is None or (_record_ok(r, key, st.get("models") or {}) and (not expected or r["name"] in expected)):
            rows.append(r)
    return rows


def summarize(out) -> dict:
    """Write ``summary.json``, ``per_class.md`` and ``cumulative_iou.png`` from ``out/per_shape``."""
    from .models.training import git_commit, machine

    out = Path(out)
    st = json.loads((out / "settings.json").read_text())
    rows = read_records(out, st["settings_key"])
    if not rows:
        raise EvalError(f"{out}: no per-shape results to summarise")
    done = {r["name"] for r in rows}
    folds = sorted({r["fold"] for r in rows if r["fold"] is not None})
    per_fold = {str(f): _means([r for r in rows if r["fold"] == f]) for f in folds}
    classes = sorted({r["cls"] for r in rows})
    per_class = {c: _means([r for r in rows if r["cls"] == c]) for c in classes}
    summary = {
        "settings": st["settings"], "settings_key": st["settings_key"], "models": st.get("models"),
        "n_shapes": len(rows), "missing": [n for n in st["expected"] if n not in done],
        "mean": _means(rows), "per_fold": per_fold,
        "mean_over_folds": ({k: float(np.mean([per_fold[str(f)][k] for f in folds])) for k in SCORE_KEYS
                             if all(k in per_fold[str(f)] for f in folds)} if folds else None),
        "per_class": per_class, "commit": git_commit(), "machine": machine(),
        "note": "IoU: area-weighted on the original full shape (final = after refinement, init_ = the initial "
                "mask alone); all_ones / random_region: trivial baselines on the same shapes.",
    }
    _write_json(out / "summary.json", summary)
    (out / "per_class.md").write_text(per_class_table(summary))

    curves = {f"{st['settings']['init']} + {st['settings']['refine']}": [r["iou"] for r in rows]}
    if st["settings"]["refine"] != "off" and all(r.get("init_iou") is not None for r in rows):
        curves["initial mask alone"] = [r["init_iou"] for r in rows]
    if all("all_ones_iou" in r for r in rows):
        curves["all-ones"] = [r["all_ones_iou"] for r in rows]
        curves["random region"] = [r["random_region_iou"] for r in rows]
    plot_cumulative_iou(out / "cumulative_iou.png", curves,
                        title=f"{st['settings']['name']}: {len(rows)} shapes")
    return summary


def per_class_table(summary: dict) -> str:
    """Markdown table: per class (and mean) of final IoU, initial IoU and the baselines."""
    cols = [("iou", "IoU"), ("init_iou", "initial IoU"), ("all_ones_iou", "all-ones"),
            ("random_region_iou", "random region")]
    lines = ["| class | n | " + " | ".join(c for _, c in cols) + " |", "|---|---|" + "---|" * len(cols)]

    def row(name, m):
        vals = [f"{m[k]:.3f}" if k in m else "-" for k, _ in cols]
        return f"| {name} | {m['n']} | " + " | ".join(vals) + " |"

    lines += [row(c, m) for c, m in summary["per_class"].items()]
    lines.append(row("**all**", summary["mean"]))
    return "\n".join(lines) + "\n"


def merge(sources, out) -> dict:
    """Join the per-shape results of several output folders (e.g. shards run on different machines)
    into ``out`` and summarise. All sources must share one settings key."""
    out = Path(out)
    sources = [Path(s) for s in sources]
    sts = []
    for s in sources:
        p = s / "settings.json"
        if not p.is_file():
            raise EvalError(f"{s}: not an evaluation folder (no settings.json)")
        sts.append(json.loads(p.read_text()))
    keys = {st["settings_key"] for st in sts}
    if len(keys) != 1:
        raise EvalError(f"cannot merge results of different settings (keys {sorted(keys)})")
    (out / "per_shape").mkdir(parents=True, exist_ok=True)
    merged = dict(sts[0])
    merged["expected"] = sorted({n for st in sts for n in st["expected"]})
    merged["models"] = {k: v for st in sts for k, v in (st.get("models") or {}).items()}
    for s in sources:
        if s.resolve() == out.resolve():
            continue
        for p in sorted((s / "per_shape").glob("*.json")):
            dest = out / "per_shape" / p.name
            tmp = dest.with_name(f".{p.name}.part")
            shutil.copyfile(p, tmp)
            os.replace(tmp, dest)
    _write_json(out / "settings.json", merged)
    return summarize(out)


def collect(sources, out, labels=None, panels=None) -> dict:
    """Gather evaluation folders (one setting each) into a report folder: ``out/summary.json`` (per
    setting: mean, per fold, mean over folds, per class, shape count, settings, models), one
    sub-folder per setting with its ``per_class.md`` and ``cumulative_iou.png``, and
    ``out/cumulative_iou.png`` with every setting's final IoU curve (plus the baselines once);
    ``panels``: lists of labels drawn in separate panels of that PNG."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report, curves, base = {"settings": {}}, {}, None
    for i, src in enumerate(Path(s) for s in sources):
        summ = summarize(src)  # from the folder's records, so summary and records agree
        label = labels[i] if labels else src.name
        rows = read_records(src, summ["settings_key"])
        report["settings"][label] = {k: summ[k] for k in ("n_shapes", "missing", "mean", "per_fold", "mean_over_folds",
                                                          "per_class", "settings", "models", "commit", "machine")}
        report["settings"][label]["names"] = sorted(r["name"] for r in rows)
        dest = out / label
        dest.mkdir(exist_ok=True)
        for name in ("per_class.md", "cumulative_iou.png"):
            shutil.copyfile(src / name, dest / name)
        curves[label] = [r["iou"] for r in rows]
        if base is None and all("all_ones_iou" in r for r in rows):
            base = {"all-ones": [r["all_ones_iou"] for r in rows],
                    "random region": [r["random_region_iou"] for r in rows]}
    if panels:
        unknown = sorted({x for g in panels for x in g} - set(curves))
        if unknown:
            raise EvalError(f"--panels names labels that are not collected: {unknown}")
    plot_cumulative_iou(out / "cumulative_iou.png", {**curves, **(base or {})}, panels=panels)
    _write_json(out / "summary.json", report)
    return report
