"""Region proposals for the axiomatic search: many candidate regions, ranked by the dual-spectra cost.

The paper's multi-start (:mod:`mmpartial.multistart`) optimises 41 soft geodesic balls and chooses
among the converged potentials; most of its time goes to optimising starts that end in the wrong
basin. Here the candidates are *binary* regions of the partial's area, scored by the cost of their
step potential (:meth:`mmpartial.align.Refiner.mask_cost`: the region's Dirichlet spectra against
the partial's, two eigen-solves each, no optimisation), and only the cheapest few are refined.

Candidates on the working shape (n vertices, vertex areas ``mass``):

* **spectral half-spaces**: superlevel sets ``{f >= t}`` of ``f = E d``, with ``E`` (n, m) the first
  m non-constant Neumann LBO eigenfunctions scaled by ``1 / sqrt(lambda)`` (the commute-time
  embedding, which a plane cut of an articulated shape resembles: low-frequency functions follow
  the limbs), ``d`` a random direction, ``t`` such that the area equals the partial's;
* **geodesic balls** of the partial's area at farthest-point centres.

Each is cut to its largest edge-connected component. Units: the pair's normalised units (the
caller's; :func:`mmpartial.pipeline.normalize_pair` gives the full shape unit area).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .align import RefineResult, x_from_mask
from .graph import adjacency, area_cut, components, geodesic_centres


@dataclass
class Proposal:
    """One candidate region: ``name``, ``work_mask`` (n_work,) bool, ``cost`` (binary-mask cost)."""

    name: str
    work_mask: np.ndarray
    cost: float


def area_region(f: np.ndarray, mass: np.ndarray, area: float, A) -> np.ndarray:
    """(n,) bool: the vertices of largest ``f`` (n,) whose areas ``mass`` (n,) sum to ``area``, cut to
    the largest connected component of the adjacency ``A`` (n, n)."""
    mask = area_cut(f, mass, area / float(mass.sum()))
    labels = components(A, mask)
    return labels == np.bincount(labels[mask]).argmax()


def spectral_functions(evals: np.ndarray, evecs: np.ndarray, dims, n_per: int, seed: int = 0):
    """[(name, f (n,))]: ``n_per`` random directions in each of the embeddings of the first ``m`` in
    ``dims`` non-constant eigenfunctions (``evecs`` (n, >= max(dims) + 1), ``evals`` ascending)."""
    emb = evecs[:, 1:] / np.sqrt(np.maximum(evals[1:], 1e-12))[None, :]
    rng = np.random.default_rng(seed)
    out = []
    for m in dims:
        for t in range(n_per):
            out.append((f"spec{m}_{t}", emb[:, :m] @ rng.standard_normal(m)))
    return out


def ball_functions(V: np.ndarray, F: np.ndarray, n: int):
    """[(name, -d (n_v,))]: negated edge-path distances from ``n`` farthest-point centres
    (:func:`mmpartial.graph.geodesic_centres`, the multi-start's centres)."""
    return [(f"ball{c}", -d) for c, d in zip(*geodesic_centres(V, F, n))]


def proposals(refiner, seed: int = 0):
    """Candidate regions of ``refiner``'s pair (:class:`mmpartial.align.Refiner`), cheapest first.

    Every region has the partial's area (capped at 95 % of the full shape's); its cost is the
    refiner's binary-mask cost on the working shape. The refiner's config says how many:
    ``proposal_directions`` spectral half-spaces in each embedding of ``proposal_dims`` (module
    docstring) and ``proposal_balls`` geodesic balls. Returns a list of :class:`Proposal`.
    """
    cfg = refiner.cfg
    dims, n_directions, n_balls = cfg.proposal_dims, cfg.proposal_directions, cfg.proposal_balls
    b, mesh = refiner.work.bundle, refiner.work.mesh
    area = min(refiner.partial_area, 0.95 * float(b.mass.sum()))
    A = adjacency(mesh.F, mesh.n_vertices).tocsr()
    funcs = []
    if n_directions > 0 and dims:
        evals, evecs = b.spectrum(max(dims) + 1, "lbo", "neumann")
        funcs += spectral_functions(evals, evecs, dims, n_directions, seed)
    if n_balls > 0:
        funcs += ball_functions(mesh.V, mesh.F, n_balls)
    out = []
    for name, f in funcs:
        m = area_region(f, b.mass, area, A)
        out.append(Proposal(name, m, refiner.work_mask_cost(m)))
    return sorted(out, key=lambda p: p.cost)


def refine_proposal(refiner, work_mask: np.ndarray):
    """One proposal (n_work,) bool refined from the binary start, with the solvers' warm starts
    dropped first, so that the result depends neither on the solves before it nor on the process it
    runs in. Returns :class:`mmpartial.align.OptResult`."""
    cfg = refiner.cfg
    refiner.module.forget()
    return refiner.optimise(x_from_mask(work_mask, cfg.x_in, cfg.x_out))


def fit_choice(refiner, props: list) -> tuple[int, list]:
    """(index, scores): the proposal of ``props`` (cheapest first) that the partial fits best rigidly
    (:class:`mmpartial.region_fit.RegionFitter` on the refiner's working meshes; scores equal to 1e-12,
    as when two regions contain the partial's very vertices, go to the cheaper) and every score."""
    from .region_fit import RegionFitter

    fitter = RegionFitter(refiner.partial_work, refiner.work.mesh)
    scores = [fitter.score(p.work_mask) for p in props]
    return min(range(len(props)), key=lambda i: (round(scores[i], 12), i)), scores


def proposal_search(refiner, gt_mask=None):
    """The axiomatic search by proposals, as ``cfg.proposal_select`` says (:class:`~mmpartial.align.RefineConfig`):

    * "cost": the ``cfg.proposal_refined`` cheapest of :func:`proposals` refined by ``refiner`` (its
      config's stopping rule; in ``cfg.n_jobs`` processes when > 1), then the one of lowest final cost
      (session 10, chosen on the nested validation pairs, ``experiments/proposals.py``);
    * "fit" / "fit-refined": of the ``cfg.proposal_shortlist`` cheapest, the one the partial fits best
      rigidly (:func:`fit_choice`), as it is or refined (``experiments/proposals_fit.py`` and
      ``proposals_fit_refine.py``).

    ``gt_mask`` (n_full,) bool, for evaluation only: its binary-mask cost is reported. Returns a
    :class:`mmpartial.align.RefineResult` whose ``starts`` lists every refined or scored proposal
    (name, proposal cost, final cost, x, and the fit score where there is one).
    """
    t0 = time.perf_counter()
    cfg = refiner.cfg
    e0 = refiner.module.eigen_seconds()
    if cfg.proposal_select == "cost":
        props = proposals(refiner)[: cfg.proposal_refined]
        results = _refine_all(refiner, [p.work_mask for p in props])
        info = [{"start": p.name, "proposal_cost": p.cost, "cost": res.cost, "x": res.x} for p, res in zip(props, results)]
        best = min(range(len(info)), key=lambda i: info[i]["cost"])
    else:
        props = proposals(refiner)[: cfg.proposal_shortlist]
        best, scores = fit_choice(refiner, props)
        results = _refine_all(refiner, [props[best].work_mask]) if cfg.proposal_select == "fit-refined" else []
        info = [{"start": p.name, "proposal_cost": p.cost, "cost": p.cost, "fit": s,
                 "x": x_from_mask(p.work_mask, cfg.x_in, cfg.x_out)} for p, s in zip(props, scores)]
        if results:
            info[best].update(cost=results[0].cost, x=results[0].x)
    for i, d in enumerate(info):
        d["chosen"] = i == best
    mask, u_full = refiner.to_mask(info[best]["x"])
    out = RefineResult(mask=mask, x=info[best]["x"], u_full=u_full, cost=info[best]["cost"],
                       seconds=time.perf_counter() - t0 + refiner.setup_seconds,
                       eigen_seconds=refiner.module.eigen_seconds() - e0,
                       n_iter=sum(r.n_iter for r in results), n_eval=sum(r.n_eval for r in results),
                       starts=info, config=dataclasses.asdict(cfg), mask_cost=refiner.mask_cost(mask))
    if gt_mask is not None:
        out.gt_mask_cost = refiner.mask_cost(gt_mask)
    return out


def _refine_all(refiner, masks: list) -> list:
    """:func:`refine_proposal` of each work mask, in ``cfg.n_jobs`` processes when > 1 and there are several."""
    if refiner.cfg.n_jobs > 1 and len(masks) > 1:
        from joblib import Parallel, delayed

        return Parallel(n_jobs=refiner.cfg.n_jobs)(delayed(refine_proposal)(refiner, m) for m in masks)
    return [refine_proposal(refiner, m) for m in masks]
