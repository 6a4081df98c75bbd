"""The axiomatic search: the dual alignment without an initial mask.

:func:`multistart` runs ``RefineConfig.search``: "proposals" (:mod:`mmpartial.proposals`, the
default) or "balls", the paper's multi-start described here.

Starts (:func:`multistart_inits`): soft geodesic balls at farthest-point centres of the working
shape, in two area multiples of the partial's area, their complements, and one start from SHOT
descriptor similarity (:func:`descriptor_start`). Every start is optimised by the same
:class:`mmpartial.align.Refiner` (screened, the lowest-cost ones continued), and the final region is
chosen by comparing SHOT descriptors projected on eigenfunctions (:func:`spectral_shot`), as in the
paper, or by the lowest cost.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse as sp

from .align import RefineConfig, RefineResult, Refiner, WorkShape, total_area, x_from_mask
from .graph import adjacency, geodesic_centres
from .mesh import Mesh
from .shot import mesh_shot


def ball_membership(d: np.ndarray, mass: np.ndarray, area: float) -> tuple[np.ndarray, float]:
    """Soft membership (n,) in [0,1] of a geodesic ball of the given area around a centre.

    ``d`` (n,) distances from the centre; r is the radius at which the ball's mass reaches
    ``area``; membership is the Gaussian ``exp(-ln 2 (d / r)^2)``, equal to 1/2 at radius r.
    Returns (membership, r).
    """
    order = np.argsort(d)
    cum = np.cumsum(mass[order])
    j = min(int(np.searchsorted(cum, area)), d.size - 1)
    r = max(float(d[order[j]]), 1e-12)
    return np.exp(-np.log(2.0) * (d / r) ** 2), r


def multistart_inits(work: WorkShape, partial_area: float, cfg: RefineConfig, descriptor_soft=None):
    """List of (name, x0) starts: bumps at farthest-point centres (two widths, area multiples of the
    partial's area), their negatives, and an optional descriptor-based start (soft (n,) in [0, 1])."""
    b = work.bundle
    total = total_area(b)
    starts = []
    for ci, d in zip(*geodesic_centres(b.V, b.F, cfg.n_centres)):
        for w in cfg.widths:
            soft, _ = ball_membership(d, b.mass, min(w * partial_area, 0.95 * total))
            starts.append((f"bump{ci}_w{w}", x_from_mask(None, cfg.start_x_in, cfg.x_out, soft=soft)))
            # negative: everything but a ball whose area leaves the partial's area outside it
            rest = max(total - w * partial_area, 0.05 * total)
            soft_n, _ = ball_membership(d, b.mass, rest)
            starts.append((f"neg{ci}_w{w}", x_from_mask(None, cfg.start_x_in, cfg.x_out, soft=1 - soft_n)))
    if descriptor_soft is not None:
        starts.append(("descriptor", x_from_mask(None, cfg.start_x_in, cfg.x_out, soft=descriptor_soft)))
    return starts


def descriptor_start(work_mesh: Mesh, partial_mesh: Mesh, desc_full: np.ndarray, desc_partial: np.ndarray,
                     area_fraction: float, mass: np.ndarray) -> np.ndarray:
    """Soft (n_work,) membership from descriptor similarity: the area fraction of full vertices
    whose nearest partial descriptor is closest (then smoothed by one ring average)."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(desc_partial).query(desc_full, k=1)
    order = np.argsort(d)
    cum = np.cumsum(mass[order]) / mass.sum()
    sel = order[: max(1, int(np.searchsorted(cum, area_fraction)))]
    soft = np.zeros(work_mesh.n_vertices)
    soft[sel] = 1.0
    ring = adjacency(work_mesh.F, work_mesh.n_vertices) + sp.identity(work_mesh.n_vertices)
    deg = np.asarray(ring.sum(axis=1)).ravel()
    return (ring @ soft) / deg


def spectral_shot(desc: np.ndarray, evecs: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """(k, d) |projection| of descriptors (n, d) on M-orthonormal eigenfunctions (n, k), rows unit norm."""
    P = np.abs(evecs.T @ (mass[:, None] * desc))
    return P / (np.linalg.norm(P, axis=1, keepdims=True) + 1e-30)


def n_starts(cfg: RefineConfig) -> int:
    """Starts of :func:`multistart_inits` with the descriptor start: bumps and their negatives at
    ``n_centres`` centres in ``len(widths)`` sizes, plus one."""
    return cfg.n_centres * len(cfg.widths) * 2 + 1


def full_search(cfg: RefineConfig | None = None) -> RefineConfig:
    """``cfg`` (default: the defaults) with the paper's full search: every start optimised until the
    stopping rule or ``max_iter`` ends it (``screen_iter = max_iter``), all kept, none continued."""
    cfg = cfg or RefineConfig()
    return dataclasses.replace(cfg, search="balls", screen_iter=cfg.max_iter, n_keep=n_starts(cfg), ms_max_iter=1)


def _run_start(refiner: Refiner, x0, iters):
    return refiner.optimise(x0, max_iter=iters)


def multistart(partial: Mesh, full: Mesh, config: RefineConfig | None = None, refiner: Refiner | None = None,
               progress=None, gt_mask: np.ndarray | None = None) -> RefineResult:
    """Axiomatic refinement without an initial mask, by ``cfg.search``: "proposals" (the default,
    :func:`mmpartial.proposals.proposal_search`) or "balls", the paper's multi-start with screening
    (:func:`ball_search`):

    All starts run ``screen_iter`` iterations; the ``n_keep`` lowest-cost ones continue for
    ``max_iter``; the final one is chosen by ``cfg.select``: "shot" compares SHOT descriptors of the
    partial projected on its own first eigenfunctions with SHOT of the full (working) shape projected
    on the Hamiltonian eigenfunctions of each candidate (both metrics of the mode); "cost" takes the
    lowest cost. Starts run in ``cfg.n_jobs`` processes (joblib) when n_jobs > 1. ``gt_mask``
    (n_full,) bool, for evaluation only: its binary-mask cost is reported (``gt_mask_cost``).
    """

    r = refiner or Refiner(partial, full, config)
    if r.cfg.search == "proposals":
        from .proposals import proposal_search

        return proposal_search(r, gt_mask=gt_mask)
    return ball_search(r, gt_mask=gt_mask)


def ball_search(r: Refiner, gt_mask: np.ndarray | None = None) -> RefineResult:
    """The paper's multi-start (``search="balls"``) on refiner ``r``'s pair; see :func:`multistart`."""
    t0 = time.perf_counter()
    cfg = r.cfg
    b, pb = r.work.bundle, r.partial_bundle
    e0 = r.module.eigen_seconds()
    full_area = total_area(b)
    p_area = r.partial_area
    radius = cfg.shot_radius * np.sqrt(full_area)
    desc_full = mesh_shot(b.V, b.F, radius=radius)
    desc_part = mesh_shot(pb.V, pb.F, radius=radius)
    soft = descriptor_start(r.work.mesh, r.partial_work, desc_full, desc_part, min(p_area / full_area, 1.0), b.mass)
    starts = multistart_inits(r.work, p_area, cfg, soft)

    if cfg.n_jobs > 1:
        from joblib import Parallel, delayed

        # each worker gets a pickled copy of the refiner (its own solvers); eigen timings stay there
        screened = Parallel(n_jobs=cfg.n_jobs)(delayed(_run_start)(r, x0, cfg.screen_iter) for _, x0 in starts)
    else:
        screened = [_run_start(r, x0, cfg.screen_iter) for _, x0 in starts]
    order = np.argsort([s.cost for s in screened])[: cfg.n_keep]
    finals = []
    for i in order:
        res = r.optimise(screened[i].x, max_iter=cfg.ms_max_iter)
        finals.append((int(i), res))
    # SHOT-based selection
    P = {m: spectral_shot(desc_part, pb.spectrum(len(r.targets[m]), m, "dirichlet")[1], pb.metric_mass(m))
         for m in r.module.metrics}
    info = []
    for i, res in finals:
        r.module.value_and_grad(res.x)  # leaves the Hamiltonian eigenvectors on the solvers
        dist = 0.0
        for m in r.module.metrics:
            Q = spectral_shot(desc_full, r.module.solvers[m].last_evecs, b.metric_mass(m))
            dist += float(np.linalg.norm(P[m] - Q) ** 2)
        info.append({"start": starts[i][0], "screen_cost": screened[i].cost, "cost": res.cost, "shot": dist,
                     "x": res.x})
    key = "shot" if cfg.select == "shot" else "cost"
    best = min(info, key=lambda d: d[key])
    mask, u_full = r.to_mask(best["x"])
    for d in info:
        d["chosen"] = d is best
    out = RefineResult(mask=mask, x=best["x"], u_full=u_full, cost=best["cost"],
                       seconds=time.perf_counter() - t0 + r.setup_seconds,
                       eigen_seconds=r.module.eigen_seconds() - e0,
                       n_iter=sum(res.n_iter for _, res in finals) + sum(s.n_iter for s in screened),
                       n_eval=sum(res.n_eval for _, res in finals) + sum(s.n_eval for s in screened),
                       starts=info, config=dataclasses.asdict(cfg), mask_cost=r.mask_cost(mask))
    if gt_mask is not None:
        out.gt_mask_cost = r.mask_cost(gt_mask)
    return out
