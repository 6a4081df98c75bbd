"""One pipeline from a pair of meshes to a region: the call behind ``mmpartial localize`` and ``eval.py``.

    check -> normalise -> initial mask -> (fallback) -> refinement -> mask

:func:`localize_pair` ``(partial, full, config, initializer=None, init_mask=None) -> PairResult``:

1. **check**: ``area(partial) / area(full)`` (:func:`area_ratio`); above ``max_area_ratio`` a
   :class:`PipelineError` names both files (a part cannot be larger than the whole: swapped files
   or other units);
2. **normalise**: both shapes scaled by the same ``c = 1 / sqrt(area(full))`` for the refinement
   (:func:`normalize_pair`: unit full area, the partial keeps its relative size; eigenvalues scale as
   ``1 / c^2`` for both alike, so the alignment sees the same problem in any unit). The network gets
   the meshes as given and normalises them itself after decimation, as in training;
3. **initial mask** (``config.init``): ``network``: the overlap network's probability per full vertex
   (:mod:`mmpartial.inference`), turned into a mask by ``config.mask_rule``: ``threshold``
   (``prob >= config.threshold``, the accuracy-optimal rule) or ``expected_iou`` (the most probable
   vertices maximising the expected IoU, :func:`mmpartial.graph.expected_iou_cut`); ``given``: ``init_mask``;
   ``multistart``: none (the axiomatic search of :func:`mmpartial.multistart.multistart` is the refinement);
   2b. **rigid views** (``config.views``): the partial is fitted rigidly to the full shape by its
   camera views (:func:`mmpartial.views.match_view`). Where the fit is tight (``gated``, the default:
   score <= ``view.gate(n_full)``: ``rigid_score``, or ``rigid_score_densified`` where a coarse full
   shape is fitted on a densified copy) the region is the fitted partial's image
   (:func:`mmpartial.views.fit_region`); else a partial that one camera sees (almost) whole
   (:func:`mmpartial.views.single_view`) gets the full shape's view from the fitted camera (with init
   ``network``, the camera of the fit's continued hypotheses that the fit score and the network's
   feature agreement rank best together, :mod:`mmpartial.view_choice`, ``view.loose_choice``); else
   (``gated``, init ``network``) the fitted partial's image where the network's features agree along
   the fit's map (cosine >= ``view.rigid_agreement``; placed "rigid_features"); the steps below are
   skipped for a pair placed here;
4. **fallback**: an empty network mask before a spectral refinement becomes the highest-probability
   ``area_ratio`` of the full shape (:func:`mmpartial.graph.area_cut`), with a note;
5. **refinement** (``config.refine``): ``dual`` / ``lbo`` / ``si`` (:func:`mmpartial.align.refine`,
   settings :class:`mmpartial.align.RefineConfig`), ``zoomout`` (the network's features + ZoomOut,
   :mod:`mmpartial.fmaps`; an empty ZoomOut region keeps the initial mask, with a note),
   ``zoomout-dual`` (ZoomOut, then the dual refinement from ZoomOut's region with :data:`AFTER_ZOOMOUT`'s
   settings unless ``config.refinement`` is given; its safeguard keeps ZoomOut's region unless the refined
   one's binary cost is lower) or ``off``;
6. **union** (``config.union``): the final region is the refined region together with the initial
   mask: a hedge where the two disagree (a missed part of the true region costs IoU more than an
   extra margin; measured in ``reports/generalisation/mask_rules.json``);
7. **second opinion** (``config.second_opinion``, init ``network`` only, a pair the view step did not
   place): ``proposals`` also runs the axiomatic search (:func:`mmpartial.multistart.multistart`, the
   dual refinement's settings) and keeps its region where the partial fits it rigidly
   (:class:`mmpartial.region_fit.RegionFitter`) better than the network's region **and** with a score
   of at most ``second_opinion_fit`` (a tight fit: where partial and full shape differ in pose, no
   region fits closely and the comparison is a coin toss). Chosen on 100 fresh training-side pairs and
   confirmed on 100 more (``reports/eval/nested/default_or_proposals{,_gated}.json``). ``image``: the
   same choice, but a taken region is the image of the partial moved by the fit that scored the
   search's region (:func:`mmpartial.views.fit_region`, the view step's rule), which keeps the
   partial's holes and its exact boundary where the search's region is one smooth blob
   (``experiments/second_opinion_image.py``).

No ground truth enters any step; scores are computed by the caller (:mod:`mmpartial.scores`).
"""
from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field

import numpy as np

from .graph import area_cut, expected_iou_cut
from .mesh import Mesh
from .operators import face_areas, lumped_mass

log = logging.getLogger(__name__)
INITS = ("network", "multistart", "given")
REFINES = ("dual", "lbo", "si", "zoomout", "zoomout-dual", "off")
SPECTRAL = ("dual", "lbo", "si")
ZOOMOUT = ("zoomout", "zoomout-dual")  # the refinements that run ZoomOut on the network's features
# The dual refinement's settings behind ZoomOut (refine "zoomout-dual"): k = 40 per metric on 4000
# working vertices, ZoomOut's region kept unless the refined one costs less. Chosen on 48 validation pairs
# (nested validation cuts of index 2-3 and 32 fresh engine cuts of the SHREC'16 null shapes, seed 8200;
# no CUTS partial): 0.651 against ZoomOut's 0.636, the default settings behind the same safeguard 0.640
# (``experiments/dual_after_zoomout_fresh.py``, ``reports/eval/nested/dual_after_zoomout_fresh.json``).
AFTER_ZOOMOUT = {"k": 40, "n_work": 4000, "safeguard": True}
MASK_RULES = ("threshold", "expected_iou")
VIEWS = ("off", "single", "gated", "rigid")
SECOND_OPINIONS = ("off", "proposals", "image")


def refine_defaults(refine: str) -> dict | None:
    """The RefineConfig settings refinement ``refine`` starts from before any file or override:
    :data:`AFTER_ZOOMOUT` for ``zoomout-dual``, else None (RefineConfig's own defaults)."""
    return dict(AFTER_ZOOMOUT) if refine == "zoomout-dual" else None


class PipelineError(ValueError):
    """A pair or a setting the pipeline cannot run on (names the file and the fault)."""


@dataclass(frozen=True)
class PipelineConfig:
    """Settings of :func:`localize_pair` (one settings group; unknown keys refused by :meth:`from_dict`).

    The defaults are the default pipeline of ``mmpartial localize``: network probability -> expected-IoU
    mask, ZoomOut on the network's features, union of the two; before them, a partial that one camera
    sees whole, or whose rigid fit is tight, is placed by the rigid view fit (``views: gated``, chosen on
    the procedural and noisy validation pairs, ``reports/eval/nested/scan_views.json``, and fresh ones,
    ``rigid_gate.json``). Chosen on training-side validation
    only (``reports/generalisation/mask_rules.json``, ``refine_choice.json``: leave-one-subject-out
    models on engine pairs of their training subjects and on procedural subjects); the spectral
    refinements (``dual`` / ``lbo`` / ``si``) and ``threshold`` stay available.

    init: "network" | "multistart" | "given"; refine: "dual" | "lbo" | "si" | "zoomout" | "zoomout-dual" | "off";
    mask_rule: "threshold" | "expected_iou" (how the network's probability becomes the initial mask);
    union: the final region is the refined one together with the initial mask (step 6);
    threshold: network probability of the ``threshold`` rule; max_area_ratio: largest accepted
    ``area(partial) / area(full)``; views: ``single``: a partial that one camera sees whole is
    placed by the rigid view fit of :mod:`mmpartial.views` (step 2b); ``gated`` (the default): also
    a partial whose rigid fit is tight (score <= ``view.gate(n_full)``) is placed, by its fitted image;
    ``rigid``: every partial is (single views by their view, the others by their fitted image);
    ``off``: never; view: its
    :class:`mmpartial.views.ViewConfig` (None: the defaults); refinement: :class:`mmpartial.align.RefineConfig` (None: its
    defaults; ``mode`` is set from ``refine``); zoomout: :class:`mmpartial.fmaps.ZoomOutConfig`
    (None: its defaults with the basis sizes capped at the network's; explicit settings are used as
    given, and a basis larger than the network's is an error); second_opinion: "proposals" (the
    default), "image" or "off" (step 7); second_opinion_fit: the largest rigid fit score (in units of the
    normalised full shape, unit area) at which the search's region may replace the network's.
    """

    init: str = "network"
    refine: str = "zoomout"
    mask_rule: str = "expected_iou"
    union: bool = True
    threshold: float = 0.5
    max_area_ratio: float = 1.1
    views: str = "gated"
    view: object = None
    refinement: object = None
    zoomout: object = None
    second_opinion: str = "proposals"
    second_opinion_fit: float = 0.10

    def __post_init__(self):
        if self.init not in INITS:
            raise PipelineError(f"init must be one of {INITS}, got {self.init!r}")
        if self.refine not in REFINES:
            raise PipelineError(f"refine must be one of {REFINES}, got {self.refine!r}")
        if self.init == "multistart" and self.refine not in SPECTRAL:
            raise PipelineError(f"init 'multistart' is a spectral refinement: it needs refine in {SPECTRAL}")
        if self.mask_rule not in MASK_RULES:
            raise PipelineError(f"mask_rule must be one of {MASK_RULES}, got {self.mask_rule!r}")
        if not 0.0 <= float(self.threshold) <= 1.0:
            raise PipelineError(f"threshold must be in [0, 1], got {self.threshold!r}")
        if self.views not in VIEWS:
            raise PipelineError(f"views must be one of {VIEWS}, got {self.views!r}")
        if not float(self.max_area_ratio) > 0:
            raise PipelineError(f"max_area_ratio must be positive, got {self.max_area_ratio!r}")
        if self.second_opinion not in SECOND_OPINIONS:
            raise PipelineError(f"second_opinion must be one of {SECOND_OPINIONS}, got {self.second_opinion!r}")
        if not float(self.second_opinion_fit) > 0:
            raise PipelineError(f"second_opinion_fit must be positive, got {self.second_opinion_fit!r}")

    @classmethod
    def from_dict(cls, d: dict) -> "PipelineConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise PipelineError(f"unknown pipeline settings {sorted(unknown)} (known: {sorted(names)})")
        return cls(**d)

    @classmethod
    def default_refine(cls, init: str) -> str:
        """The refinement when none is named: the default's, or ``dual`` for the multi-start search."""
        return "dual" if init == "multistart" else cls.refine

    def refine_config(self):
        """The :class:`RefineConfig` of a spectral refinement, its mode set from ``refine`` (``dual`` for
        ``zoomout-dual``, whose defaults are :data:`AFTER_ZOOMOUT`'s)."""
        from .align import RefineConfig

        if self.refine == "zoomout-dual":
            base = self.refinement if self.refinement is not None else RefineConfig(**AFTER_ZOOMOUT)
            return dataclasses.replace(base, mode="dual")
        base = self.refinement if self.refinement is not None else RefineConfig()
        return dataclasses.replace(base, mode=self.refine)


@dataclass
class PairResult:
    """What the pipeline found for one pair (arrays on the original full vertices).

    mask (n_full,) bool: the region; init_mask (n_full,) bool: the initial mask as made (network
    threshold or given; None for multistart); start: the mask the refinement started from (the
    fallback when init_mask was empty); prob (n_full,)
    network probability or None; quality (n_full,) in [0, 1]: ``1 - u`` of the refined potential,
    else the network probability (None without either); area_ratio: area(partial)/area(full);
    scale: the normalisation factor c; init: the network's InitResult or None; refined: the
    RefineResult (also of ``zoomout-dual``) or ZoomOutResult or :class:`mmpartial.views.ViewMatch` or
    :class:`mmpartial.articulate.Articulation` or None; notes: repairs made
    (fallback, empty ZoomOut) and the single-view step's decision; seconds: {"init", "refine"} wall
    times ({"views"} when that step ran); view_share: the partial's largest single-view share (None when
    the step is off); single_view: the region is the fitted camera's view; views_region: what the
    step placed the pair by ("view", "rigid", "rigid_features", "articulated") or None; view_fit_score: the rigid fit's
    score when the fit ran (None when it did not); view_agreement: the network's feature agreement along
    the best fit's map when ``view.rigid_agreement`` asked it (None otherwise); second_opinion: step 7's record when it ran
    ({"fit_network", "fit_proposals", "taken"}; None otherwise).
    """

    mask: np.ndarray
    init_mask: np.ndarray | None
    start: np.ndarray | None
    prob: np.ndarray | None
    quality: np.ndarray | None
    area_ratio: float
    scale: float
    init: object = None
    refined: object = None
    notes: list = field(default_factory=list)
    seconds: dict = field(default_factory=dict)
    view_share: float | None = None
    views_region: str | None = None
    view_fit_score: float | None = None
    view_agreement: float | None = None
    second_opinion: dict | None = None

    @property
    def single_view(self) -> bool:
        """The region is a single view's fitted camera view."""
        return self.views_region == "view"

    @property
    def spectral(self):
        """The spectral refinement's :class:`mmpartial.align.RefineResult`, or None where none ran
        (another refinement, or the view step placed the pair)."""
        from .align import RefineResult

        return self.refined if self.views_region is None and isinstance(self.refined, RefineResult) else None


def mesh_area(mesh: Mesh) -> float:
    """Total surface area (mesh units squared)."""
    return float(face_areas(mesh.V, mesh.F).sum())


def area_ratio(partial: Mesh, full: Mesh, max_ratio: float | None = None) -> float:
    """``area(partial) / area(full)``; PipelineError when above ``max_ratio``."""
    ratio = mesh_area(partial) / mesh_area(full)
    if max_ratio is not None and ratio > max_ratio:
        raise PipelineError(
            f"{partial.path or partial.name}: the partial shape's area is {ratio:.3g} times the full shape's "
            f"({full.path or full.name}); a part cannot be larger than the whole (limit {max_ratio}; "
            "are the two files swapped, or in different units?)")
    return float(ratio)


def normalize_pair(partial: Mesh, full: Mesh):
    """(partial, full, c): both meshes scaled by ``c = 1 / sqrt(area(full))`` (full: unit area)."""
    area = mesh_area(full)
    if not area > 0:
        raise PipelineError(f"{full.path or full.name}: the full shape has zero area")
    c = 1.0 / np.sqrt(area)
    return dataclasses.replace(partial, V=partial.V * c), dataclasses.replace(full, V=full.V * c), float(c)


def _initial(partial, full, config, initializer, init_mask, mass, shared=None):
    """(InitResult or None, initial mask or None, (prepared pair, features) for ZoomOut or None);
    ``shared``: the :class:`_NetworkPass` of the view step, whose pass is reused where it ran."""
    if config.init == "given":
        if init_mask is None:
            raise PipelineError("init 'given' needs init_mask")
        m = np.asarray(init_mask, bool)
        if m.shape != (full.n_vertices,):
            raise PipelineError(f"init_mask has shape {m.shape}, expected ({full.n_vertices},) for "
                                f"{full.path or full.name}")
        return None, m.copy(), None
    if config.init == "multistart":
        return None, None, None
    if initializer is None:
        raise PipelineError("init 'network' needs an initializer (mmpartial.inference.make_initializer)")
    reuse = shared is not None and shared.result is not None and shared.initializer is initializer
    if config.refine in ZOOMOUT:  # one network pass gives the probabilities and ZoomOut's features
        pair, feats = shared.result if reuse else (initializer.prepare(partial, full), None)
        res, feats = initializer.predict_with_features(pair, feats)
        return res, network_mask(res.prob_full, mass, config), (pair, feats)
    # an initializer may offer ``predict`` alone; one that made the view step's pass reuses its prepared pair
    res = initializer.predict_prepared(shared.result[0]) if reuse and hasattr(initializer, "predict_prepared") \
        else initializer.predict(partial, full)
    return res, network_mask(res.prob_full, mass, config), None


def network_mask(prob: np.ndarray, mass: np.ndarray, config: PipelineConfig) -> np.ndarray:
    """(n_full,) bool: the network's probability (n_full,) as a mask by ``config.mask_rule``."""
    if config.mask_rule == "expected_iou":
        return expected_iou_cut(prob, mass)
    return np.asarray(prob >= config.threshold)


def _zoomout(partial, full, config, initializer, prepared=None):
    from .fmaps import ZoomOutConfig, ZoomOutRefiner
    from .inference import ModelError

    if initializer is None:
        raise PipelineError("refine 'zoomout' needs the network (an initializer with features)")
    # the defaults are capped at the network's eigenbasis; explicit settings are used as given
    zc = config.zoomout if config.zoomout is not None else ZoomOutConfig().fitted(initializer.settings.k)
    try:
        pair, feats = prepared if prepared is not None else (None, None)
        return ZoomOutRefiner(config=zc, initializer=initializer).run(partial, full, pair, feats)
    except ModelError:
        raise
    except ValueError as exc:
        raise PipelineError(str(exc)) from exc


def _view_step(partial_n: Mesh, full_n: Mesh, config: PipelineConfig, seconds: dict, features=None):
    """Step 2b: (the partial's single-view share, its :class:`mmpartial.views.ViewMatch` or None, the
    region or None, what placed it: "view", "rigid", "rigid_features", "articulated" or None, the fit that made the
    region: the ViewMatch or an :class:`mmpartial.articulate.Articulation`, the feature agreement of the
    best fit or None); the fit runs on
    :func:`mmpartial.views.working_copies`, the region is made on ``full_n``. ``single``: a single view gets the fitted
    camera's view; ``gated``: a partial whose fit scores at most ``rigid_score`` gets the fitted
    partial's image, else a single view its view; ``rigid``: every partial is placed, single views by
    their view, the others by their image. None: the network's steps decide. ``features``: None or a
    function of no arguments giving the network's vertex features of the pair
    (:func:`mmpartial.view_choice.vertex_features`); with ``view.loose_choice`` "features" a loose single
    view's camera is the hypothesis :func:`mmpartial.view_choice.choose` picks, else the best fit's; with
    ``view.rigid_agreement`` a loose fit of a partial that is not a single view gives its image where the
    features agree along its map at least that much, and by chance less ("rigid_features")."""
    from .views import ViewConfig, ViewError, fit_region, fit_views, single_view, view_region, working_copies

    t0 = time.perf_counter()
    vc = config.view if config.view is not None else ViewConfig()
    p_w, f_w = working_copies(partial_n, full_n, vc)
    share, camera = single_view(p_w.V, p_w.F, vc)
    single = share >= vc.detect_fraction
    found = region = placed = art = agreement = None
    if single or config.views in ("gated", "rigid"):
        try:
            fits = fit_views(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=(share, camera))   # lowest score first
        except ViewError as exc:
            raise PipelineError(f"{full_n.path or full_n.name}: {exc}") from exc
        found = fits[0]
        tight = config.views == "gated" and found.score <= vc.gate(full_n.n_vertices)
        art = _articulated(p_w, f_w, found, vc, tight) if config.views == "gated" else None
        if art is not None:
            region, placed = fit_region(partial_n.V, partial_n.F, full_n, art, vc), "articulated"
        elif tight or (config.views == "rigid" and not single):
            region, placed = fit_region(partial_n.V, partial_n.F, full_n, found, vc), "rigid"
        elif single:
            if vc.loose_choice == "features" and features is not None and len(fits) > 1:
                found = _loose_choice(fits, partial_n, full_n, features, vc)
            region = found.region if f_w is full_n else view_region(full_n.V, full_n.F, found.camera)
            placed = "view"
        elif config.views == "gated" and vc.rigid_agreement is not None and features is not None:
            agreement, agrees = _agreement(found, partial_n, full_n, features, vc)
            if agrees:
                region, placed = fit_region(partial_n.V, partial_n.F, full_n, found, vc), "rigid_features"
    seconds["views"] = time.perf_counter() - t0
    return share, found, region, placed, art if art is not None else found, agreement


def _loose_choice(fits: list, partial_n: Mesh, full_n: Mesh, features, vc):
    """The hypothesis of ``fits`` (lowest score first) that the fit score and the network's feature
    agreement choose together (:mod:`mmpartial.view_choice`)."""
    from .view_choice import choose, feature_agreement

    feat_p, feat_f = features()
    agreement = feature_agreement(fits, partial_n, full_n, feat_p, feat_f, vc.normal_weight)
    i = choose([m.score for m in fits], agreement)
    log.info("loose single view: hypothesis %d of %d by fit and feature agreement (fit score %.4f, best %.4f)",
             i, len(fits), fits[i].score, fits[0].score)
    return fits[i]


def _agreement(found, partial_n: Mesh, full_n: Mesh, features, vc) -> tuple[float, bool]:
    """(the network's feature agreement along the map of the fit ``found``, whether it places the pair:
    at least ``vc.rigid_agreement`` while the features' chance agreement is below it; :mod:`mmpartial.view_choice`)."""
    from .view_choice import chance_agreement, feature_agreement

    feat_p, feat_f = features()
    cos = float(feature_agreement([found], partial_n, full_n, feat_p, feat_f, vc.normal_weight)[0])
    chance = chance_agreement(partial_n, full_n, feat_p, feat_f)
    log.info("rigid fit (score %.4f): feature agreement %.3f, chance %.3f (the image is the region from %.3f)",
             found.score, cos, chance, vc.rigid_agreement)
    if chance >= vc.rigid_agreement:
        log.warning("the network's features agree by chance (%.3f) as much as the rigid image needs (%.3f): they cannot "
                    "judge the fit, so the view step leaves the pair to the network path (a model of another recipe "
                    "needs its own view.rigid_agreement)", chance, vc.rigid_agreement)
    return cos, cos >= vc.rigid_agreement > chance


class _NetworkPass:
    """The network's one pass over a pair (prepared pair, :meth:`features` output), made when first asked:
    the view step's feature agreement and step 3's probabilities and ZoomOut's features share it."""

    def __init__(self, initializer, partial: Mesh, full: Mesh):
        self.initializer, self.partial, self.full, self.result = initializer, partial, full, None

    def __call__(self):
        if self.result is None:
            pair = self.initializer.prepare(self.partial, self.full)
            self.result = pair, self.initializer.features(pair.tensors)
        return self.result


def _view_features(config: PipelineConfig, initializer, partial: Mesh, full: Mesh, shared: _NetworkPass | None = None):
    """None, or the function of no arguments giving the network's vertex features of the pair for the view
    step's loose choice: init "network", a plain initializer with features (not a template adapter);
    ``shared``: the pair's :class:`_NetworkPass`, filled when the features are first asked."""
    if config.init != "network" or initializer is None or getattr(initializer, "adapts", False) \
            or not getattr(initializer, "has_features", True) or not hasattr(initializer, "features"):
        return None
    from .view_choice import vertex_features

    shared = shared if shared is not None else _NetworkPass(initializer, partial, full)
    return lambda: vertex_features(initializer, partial, full, prepared=shared())


def _articulated(p_w: Mesh, f_w: Mesh, found, vc, tight: bool):
    """The piecewise-rigid refinement of the rigid fit ``found`` on the working copies, with its score
    as ``.score``, when it scores at most ``vc.articulated_score``; else None. With
    ``vc.articulated_rigid_score``, only a loose (not ``tight``) fit scoring at most it is refined."""
    from .articulate import articulate, moved_score

    if vc.articulated_score is None:
        return None
    if vc.articulated_rigid_score is not None and (tight or found.score > vc.articulated_rigid_score):
        return None
    art = articulate(p_w.V, p_w.F, f_w.V, f_w.F, found, levels=vc.articulate_levels, config=vc)
    score = moved_score(p_w.V, p_w.F, f_w.V, f_w.F, art, found.region, vc)
    return dataclasses.replace(art, score=score, rigid_score=found.score) if score <= vc.articulated_score else None


def search_and_fits(partial_n: Mesh, full_n: Mesh, mask: np.ndarray, config: PipelineConfig):
    """Step 7's measurements: ``(search region (n_full,) bool, fit score of mask, RigidFit onto the
    search region)``: the axiomatic search (:func:`mmpartial.multistart.multistart`, the dual refinement's
    settings of ``config``; RefineConfig's defaults under ``zoomout-dual``, whose settings are the refinement
    after ZoomOut's, not the search's) and the rigid fits (:class:`mmpartial.region_fit.RegionFitter`, 300 points,
    seed 0) of the partial onto ``mask`` and onto the search's region, on the normalised pair. Raises
    :class:`mmpartial.spectra.SpectralError`, ValueError or LinAlgError where the search cannot run."""
    from .align import RefineConfig
    from .multistart import multistart
    from .region_fit import RegionFitter

    own = config.refinement is not None and config.refine != "zoomout-dual"
    base = config.refinement if own else RefineConfig()
    found = multistart(partial_n, full_n, dataclasses.replace(base, mode="dual"))
    fitter = RegionFitter(partial_n, full_n, seed=0)
    fit_network = fitter.score(mask)
    return np.asarray(found.mask, bool), fit_network, fitter.fit(found.mask)


def opinion_region(partial_n: Mesh, full_n: Mesh, search: np.ndarray, fit, config: PipelineConfig) -> np.ndarray:
    """(n_full,) bool, the region step 7 takes: the search's region ``search`` ("proposals") or the image
    of the partial moved by ``fit`` (:func:`mmpartial.views.fit_region`; "image"; an empty image, which
    a tight fit should never give, keeps ``search``)."""
    if config.second_opinion != "image":
        return search
    from .views import ViewConfig, fit_region

    image = fit_region(partial_n.V, partial_n.F, full_n, fit, config.view if config.view is not None else ViewConfig())
    if not image.any():
        log.warning("step 7: the fitted partial's image is empty; the search's region is kept")
        return search
    return image


def second_opinion(partial_n: Mesh, full_n: Mesh, mask: np.ndarray, config: PipelineConfig, seconds: dict):
    """Step 7: ``(region, record)``. The axiomatic search's region (``config.second_opinion`` "proposals")
    or the image of the partial fitted onto it ("image") replaces ``mask`` (n_full,) bool where the
    partial fits that region rigidly better than ``mask`` and with a score <= ``config.second_opinion_fit``;
    ``partial_n``, ``full_n``: the normalised pair (:func:`normalize_pair`). ``seconds["second_opinion"]``:
    its wall time. record: {"fit_network", "fit_proposals", "taken"} (fit scores in normalised units; None
    for a region of fewer than 4 vertices, which fits nothing). Where the search cannot run on the pair
    (a partial too small for its eigenpairs, a failed solve) ``mask`` is kept and the record says why
    (``"skipped"``): a second opinion never makes a pair fail."""
    from .spectra import SpectralError

    t0 = time.perf_counter()
    try:
        search, fit_network, fit = search_and_fits(partial_n, full_n, mask, config)
    except (SpectralError, ValueError, np.linalg.LinAlgError) as exc:
        return mask, {"fit_network": None, "fit_proposals": None, "taken": False, "skipped": str(exc)}
    else:
        taken = bool(fit.score < fit_network and fit.score <= config.second_opinion_fit)
        finite = lambda x: float(x) if np.isfinite(x) else None  # noqa: E731 (JSON has no infinity)
        record = {"fit_network": finite(fit_network), "fit_proposals": finite(fit.score), "taken": taken}
        return (opinion_region(partial_n, full_n, search, fit, config) if taken else mask), record
    finally:
        seconds["second_opinion"] = time.perf_counter() - t0


def localize_pair(partial: Mesh, full: Mesh, config: PipelineConfig | None = None, initializer=None,
                  init_mask: np.ndarray | None = None, gt_mask: np.ndarray | None = None) -> PairResult:
    """The region of ``full`` that ``partial`` is (steps in the module docstring).

    Args:
        partial, full: meshes in the same units (any unit).
        initializer: an :class:`mmpartial.inference.Initializer` (init "network", refine "zoomout" /
            "zoomout-dual"), or
            a :class:`mmpartial.adapt.TemplateAdapter`: the network adapted to ``full`` (after the view
            step, so a pair the view step places costs no adaptation; ``seconds["adapt"]``).
        init_mask: (n_full,) bool, the initial mask of init "given".
        gt_mask: (n_full,) bool, for evaluation diagnostics only: a spectral refinement reports its
            cost (``refined.gt_mask_cost``); never used to choose anything.
    """
    config = config or PipelineConfig()
    ratio = area_ratio(partial, full, config.max_area_ratio)
    partial_n, full_n, c = normalize_pair(partial, full)
    mass = lumped_mass(full.V, full.F)  # vertex areas; every use is a fraction, so any unit
    notes, seconds, share, fit_score, agreement = [], {}, None, None, None
    shared = _NetworkPass(initializer, partial, full)   # one network pass for the view step and step 3
    if config.views != "off":
        share, found, region, placed, fitted, agreement = _view_step(partial_n, full_n, config, seconds,
                                                          _view_features(config, initializer, partial, full, shared))
        fit_score = None if found is None else found.score
        if region is not None:
            notes.append(f"single-view partial ({share:.3f} of its area seen from one direction): the region is "
                         f"the full shape's view from the rigidly fitted camera (fit score {fitted.score:.4f})"
                         if placed == "view" else
                         f"the region is the image of the {'piecewise-' * (placed == 'articulated')}rigidly "
                         f"fitted partial (fit score {fitted.score:.4f}, single-view share {share:.3f}"
                         + (", the network's features agree along the fit's map)" if placed == "rigid_features" else ")"))
            log.info(notes[-1])
            return PairResult(mask=region.copy(), init_mask=None, start=None, prob=None, quality=None,
                              area_ratio=ratio, scale=c, refined=fitted, notes=notes, seconds=seconds,
                              view_share=share, views_region=placed, view_fit_score=fit_score,
                              view_agreement=agreement)
    if getattr(initializer, "adapts", False) and (config.init == "network" or config.refine in ZOOMOUT):
        # a TemplateAdapter: the network adapted to this full shape
        t0 = time.perf_counter()
        initializer = initializer.initializer(full)
        seconds["adapt"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    res, first, prepared = _initial(partial, full, config, initializer, init_mask, mass, shared)
    seconds["init"] = time.perf_counter() - t0
    prob, start = (None if res is None else res.prob_full), first
    if start is not None and not start.any() and config.refine in SPECTRAL:
        if prob is None:
            raise PipelineError(f"the initial mask on {full.path or full.name} is empty")
        start = area_cut(prob, mass, min(ratio, 1.0))
        notes.append(f"network mask empty (mask rule {config.mask_rule}): the refinement starts from the "
                     "top-probability region of the partial's area")
        log.warning(notes[-1])
    t0 = time.perf_counter()
    mask, quality, refined = start, prob, None
    if config.refine in ZOOMOUT:
        refined = _zoomout(partial, full, config, initializer, prepared)
        if refined.mask.any():
            mask = refined.mask
        else:
            notes.append("ZoomOut gave an empty region: the network mask is kept")
            log.warning(notes[-1])
        if config.refine == "zoomout-dual" and mask.any():
            from .align import refine

            refined = refine(partial_n, full_n, mask, config.refine_config(), gt_mask=gt_mask, prob=prob)
            if refined.kept_init:
                notes.append("dual refinement after ZoomOut: ZoomOut's region kept (the refined region costs no less)")
            mask, quality = refined.mask, 1.0 - refined.u_full
    elif config.refine in SPECTRAL:
        from .align import refine
        from .multistart import multistart

        rc = config.refine_config()
        refined = multistart(partial_n, full_n, rc, gt_mask=gt_mask) if config.init == "multistart" else \
            refine(partial_n, full_n, start, rc, gt_mask=gt_mask, prob=prob)
        mask, quality = refined.mask, 1.0 - refined.u_full
    seconds["refine"] = time.perf_counter() - t0
    if config.union and start is not None:
        mask = np.asarray(mask, bool) | start
    mask, opinion = np.asarray(mask, bool), None
    if config.init == "network" and config.second_opinion != "off":
        mask, opinion = second_opinion(partial_n, full_n, mask, config, seconds)
        if "skipped" in opinion:
            notes.append(f"no second opinion (the axiomatic search cannot run on this pair: {opinion['skipped']}); "
                         "the network's region is kept")
            log.warning(notes[-1])
        elif opinion["taken"]:
            fn = "no fit" if opinion["fit_network"] is None else f"{opinion['fit_network']:.4f}"
            what = "the image of the partial fitted onto the axiomatic search's region" \
                if config.second_opinion == "image" else "the axiomatic search's"
            notes.append(f"the region is {what}: the partial fits it rigidly (score "
                         f"{opinion['fit_proposals']:.4f}) better than the network's region ({fn})")
            log.info(notes[-1])
    return PairResult(mask=mask, init_mask=first, start=start, prob=prob, quality=quality,
                      area_ratio=ratio, scale=c, init=res, refined=refined, notes=notes, seconds=seconds,
                      view_share=share, view_fit_score=fit_score, view_agreement=agreement, second_opinion=opinion)
