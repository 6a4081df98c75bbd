"""The settings of the refinement (:mod:`mmpartial.align`), in a module of their own so that reading
and checking them (evaluation settings, the command line) does not import torch."""
from __future__ import annotations

from dataclasses import dataclass

MODES = ("dual", "lbo", "si")
OPTIMIZERS = ("trust-krylov", "trust-ncg", "lbfgs", "adam")
STARTS = ("mask", "probability")
SEARCHES = ("proposals", "balls")
PROPOSAL_SELECTS = ("cost", "fit", "fit-refined")


@dataclass
class RefineConfig:
    """Every hyper-parameter of the refinement, with its default (the only place defaults live;
    ``configs/refine/default.yaml`` is a copy for users, checked by ``tests/test_settings.py``). Load
    a YAML file and ``key=value`` overrides with :func:`mmpartial.settings.load`.

    mode: "dual" (k LBO + k SI), "lbo" (2k LBO) or "si" (2k SI).
    k: eigenvalues per metric in dual mode (2k in a single-metric mode).
    c: potential height factor, ``v = c mu_k (tanh x + 1)``.
    n_work: vertices of the decimated full shape the optimisation runs on (None: full resolution).
    partial_work: "density" decimates the partial to the working density of the full shape before
        computing its targets (so both spectra carry the same discretisation error); "full" keeps it.
    eig_tol: ARPACK tolerance.
    optimizer: one of OPTIMIZERS; max_iter / max_seconds: caps; gtol: gradient tolerance.
    stall_window, stall_rtol: the stopping rule: stop once the best cost has fallen by less than
        ``stall_rtol`` (relative) over the last ``stall_window`` iterations (None: only the caps).
    adam_lr: Adam's step on x.
    x_in / x_out: initial x inside / outside the initial mask; start_x_in: inside value of the
        multi-start potentials (lower, so that screening starts from a meaningful cost).
    threshold: the region is ``u < threshold`` with ``u = (tanh x + 1) / 2`` in [0, 1]
        (u = 1 / (2c) is where the LBO potential equals mu_k).
    min_component: mask components smaller than this fraction of the largest are removed; holes
        (components of the complement) smaller than this fraction of the largest are filled.
    rings: ring grow (> 0) or shrink (< 0) applied last.
    n_centres, widths, screen_iter, n_keep, ms_max_iter: multi-start (n_centres farthest-point
        centres x len(widths) area multiples x {bump, negative} + 1 descriptor start); every start
        runs screen_iter iterations, the n_keep lowest-cost ones continue for ms_max_iter.
    search: the axiomatic search (no initial mask): "proposals" (:mod:`mmpartial.proposals`: binary
        candidate regions of the partial's area ranked by their dual-spectra cost, the
        ``proposal_refined`` cheapest refined, the lowest final cost kept; chosen on the nested
        validation pairs, ``experiments/proposals.py``) or "balls" (the paper's multi-start below).
    proposal_dims, proposal_directions, proposal_balls: ``proposal_directions`` spectral half-spaces
        in each embedding of the first m in ``proposal_dims`` eigenfunctions, and ``proposal_balls``
        geodesic balls.
    proposal_select: how the proposal search chooses: "fit-refined" (of the ``proposal_shortlist``
        cheapest, the one the partial fits best rigidly, :mod:`mmpartial.region_fit`, then refined;
        the default since session 15: 0.763 against 0.708 for "cost" on 64 training-side validation
        pairs, ``experiments/proposals_fit_refine.py``), "fit" (that one, not refined: 0.760) or
        "cost" (the ``proposal_refined`` cheapest refined, the lowest final cost; session 10).
    proposal_shortlist: the cheapest proposals the rigid fit chooses among ("fit", "fit-refined").
    shot_radius: SHOT support radius as a fraction of sqrt(full area).
    select: "shot" (paper: SHOT projected on eigenfunctions) or "cost" for the final choice.
    area_weight: weight of the optional area term ``w (area(region) / area(partial) - 1)^2``, with
        ``area(region) = sum_j A_j (1 - u_j)`` (not in the paper; 0 disables it).
    safeguard: keep the initial mask when the refined mask does not lower the cost of the binary
        masks (both as step potentials; :meth:`Refiner.mask_cost`). No ground truth is
        used; the comparison is recorded either way (``RefineResult.init_mask_cost`` / ``mask_cost``).
    band: when set, only the potential within ``band * sqrt(partial area)`` (edge-path length) of
        the initial mask's boundary moves; the rest keeps its initial value (a trust region around a
        learned mask; None: everything moves).
    start: "mask" (x at ``x_in`` / ``x_out`` on / off the initial mask) or "probability" (a blend by
        the network's probability, :func:`mmpartial.align.x_from_mask` with ``soft``; needs one).
    prior_weight: weight of the optional prior ``w * mean_A (u - (1 - p))^2`` that keeps the
        saturated potential near the network's probability ``p`` (0 disables it; needs ``p``).
    alpha, eps: SI metric.
    curvature_smoothing: K is diffused over about sqrt(this) vertex spacings before the SI factor, on
        both shapes (:func:`mmpartial.operators.smoothed_curvature`; 0: the paper's K).
    k_schedule: a spectral continuation: increasing eigenvalue counts below ``k`` (per metric, as ``k``)
        optimised first, each stage from the one before, the last stage with all ``k`` (e.g. ``(5, 10)``:
        the first 5, then 10, then 20 eigenvalues; each stage has the caps and stopping rule of one run);
        None: one stage with ``k``. Fewer eigenvalues see only the region's coarse shape, a smoother cost.
    """

    mode: str = "dual"
    k: int = 20
    c: float = 10.0
    n_work: int | None = 1500
    partial_work: str = "density"
    eig_tol: float = 1e-6
    optimizer: str = "lbfgs"
    max_iter: int = 150
    max_seconds: float = 60.0
    gtol: float = 1e-7
    stall_window: int | None = 10
    stall_rtol: float = 1e-3
    adam_lr: float = 0.1
    x_in: float = -2.0
    x_out: float = 1.0
    start_x_in: float = -3.0
    threshold: float = 0.65
    min_component: float = 0.6
    rings: int = 0
    n_centres: int = 10
    widths: tuple = (0.6, 1.2)
    screen_iter: int = 5
    n_keep: int = 2
    ms_max_iter: int = 80
    select: str = "shot"
    search: str = "proposals"
    proposal_dims: tuple = (2, 3, 5, 8)
    proposal_directions: int = 40
    proposal_balls: int = 40
    proposal_refined: int = 8
    proposal_select: str = "fit-refined"
    proposal_shortlist: int = 10
    shot_radius: float = 0.08
    area_weight: float = 1.0
    safeguard: bool = False
    band: float | None = None
    start: str = "mask"
    prior_weight: float = 0.0
    alpha: float = 0.33
    eps: float = 1e-8
    curvature_smoothing: float = 0.0
    k_schedule: tuple | None = None
    n_jobs: int = 1

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")
        if self.partial_work not in ("density", "full"):
            raise ValueError(f"partial_work must be 'density' or 'full', got {self.partial_work!r}")
        if self.select not in ("shot", "cost"):
            raise ValueError(f"select must be 'shot' or 'cost', got {self.select!r}")
        if self.k < 1 or self.c <= 0:
            raise ValueError(f"need k >= 1 and c > 0, got k={self.k}, c={self.c}")
        if self.stall_window is not None and (int(self.stall_window) < 1 or not self.stall_rtol >= 0):
            raise ValueError(f"need stall_window >= 1 (or None) and stall_rtol >= 0, got {self.stall_window}, "
                             f"{self.stall_rtol}")
        if self.start not in STARTS:
            raise ValueError(f"start must be one of {STARTS}, got {self.start!r}")
        if not self.prior_weight >= 0:
            raise ValueError(f"prior_weight must be >= 0, got {self.prior_weight!r}")
        if not self.curvature_smoothing >= 0:
            raise ValueError(f"curvature_smoothing must be >= 0, got {self.curvature_smoothing!r}")
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {SEARCHES}, got {self.search!r}")
        self.proposal_dims = tuple(int(m) for m in self.proposal_dims)
        if any(m < 1 for m in self.proposal_dims) or min(self.proposal_directions, self.proposal_balls) < 0 \
                or self.proposal_refined < 1:
            raise ValueError("need proposal_dims >= 1, proposal_directions and proposal_balls >= 0 and "
                             f"proposal_refined >= 1, got {self.proposal_dims}, {self.proposal_directions}, "
                             f"{self.proposal_balls}, {self.proposal_refined}")
        if self.proposal_select not in PROPOSAL_SELECTS:
            raise ValueError(f"proposal_select must be one of {PROPOSAL_SELECTS}, got {self.proposal_select!r}")
        if self.proposal_shortlist < 1:
            raise ValueError(f"proposal_shortlist must be >= 1, got {self.proposal_shortlist!r}")
        if self.search == "proposals" and self.proposal_directions * len(self.proposal_dims) + self.proposal_balls < 1:
            raise ValueError("search 'proposals' needs at least one proposal (directions or balls)")
        self.widths = tuple(self.widths)
        if self.k_schedule is not None:
            ks = tuple(int(k) for k in self.k_schedule)
            if not ks or any(b <= a for a, b in zip(ks, ks[1:])) or ks[0] < 1 or ks[-1] >= self.k:
                raise ValueError(f"k_schedule must be increasing eigenvalue counts in [1, k={self.k}), "
                                 f"got {self.k_schedule!r}")
            self.k_schedule = ks

    def metric_counts(self) -> dict:
        """{metric: number of eigenvalues} for the mode."""
        if self.mode == "dual":
            return {"lbo": self.k, "si": self.k}
        return {self.mode: 2 * self.k}
