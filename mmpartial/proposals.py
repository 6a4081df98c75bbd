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
from scipy.sparse.csgraph import connected_components, dijkstra

from .graph import adjacency, edge_graph, farthest_points


@dataclass
class Proposal:
    """One candidate region: ``name``, ``work_mask`` (n_work,) bool, ``cost`` (binary-mask cost)."""

    name: str
    work_mask: np.ndarray
    cost: float


def area_region(f: np.ndarray, mass: np.ndarray, area: float, A) -> np.ndarray:
    """(n,) bool: the vertices of largest ``f`` (n,) whose areas ``mass`` (n,) sum to ``area``, cut to
    the largest connected component of the adjacency ``A`` (n, n)."""
    order = np.argsort(-f, kind="stable")
    j = min(int(np.searchsorted(np.cumsum(mass[order]), area)), f.size - 1)
    mask = np.zeros(f.size, dtype=bool)
    mask[order[: j + 1]] = True
    _, lab = connected_components(A[mask][:, mask], directed=False)
    keep = np.zeros_like(mask)
    keep[np.flatnonzero(mask)[lab == np.bincount(lab).argmax()]] = True
    return keep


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
    """[(name, -d (n_v,))]: negated edge-path distances from ``n`` farthest-point centres."""
    G = edge_graph(V, F)

    def dist(i):
        d = dijkstra(G, directed=False, indices=i)
        d[~np.isfinite(d)] = d[np.isfinite(d)].max()
        return d

    return [(f"ball{c}", -dist(c)) for c in farthest_points(dist, n, first=int(np.argmax(V[:, 2])))]


def proposals(refiner, dims=(2, 3, 5, 8), n_directions: int = 40, n_balls: int = 40, seed: int = 0):
    """Candidate regions of ``refiner``'s pair (:class:`mmpartial.align.Refiner`), cheapest first.

    Every region has the partial's area (capped at 95 % of the full shape's); its cost is the
    refiner's binary-mask cost on the working shape. ``dims`` / ``n_directions``: spectral
    half-spaces (module docstring); ``n_balls``: geodesic balls. Returns a list of :class:`Proposal`.
    """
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


def proposal_search(refiner, n_refine: int = 5, select: str = "mask_cost", gt_mask=None, **kwargs):
    """The cheapest ``n_refine`` proposals refined by ``refiner`` (its config's stopping rule), then the
    one of least ``select`` cost: "mask_cost" (the refined binary mask's cost; each proposal's own
    region stays a candidate, so refinement can only be kept where it lowers the cost) or "cost" (the
    optimisation's final cost). ``kwargs`` go to :func:`proposals`. Returns a
    :class:`mmpartial.align.RefineResult` whose ``starts`` lists every refined proposal.
    """
    from .align import RefineResult, x_from_mask

    if select not in ("mask_cost", "cost"):
        raise ValueError(f"select must be 'mask_cost' or 'cost', got {select!r}")
    t0 = time.perf_counter()
    cfg = refiner.cfg
    props = proposals(refiner, **kwargs)
    info = []
    for p in props[:n_refine]:
        res = refiner.optimise(x_from_mask(p.work_mask, cfg.x_in, cfg.x_out))
        mask, _ = refiner.to_mask(res.x)
        info.append({"start": p.name, "proposal_cost": p.cost, "cost": res.cost, "x": res.x, "mask": mask,
                     "mask_cost": refiner.mask_cost(mask), "n_iter": res.n_iter, "n_eval": res.n_eval})
    if select == "cost":
        best = min(info, key=lambda d: d["cost"])
        mask = best["mask"]
    else:
        best = min(info, key=lambda d: min(d["mask_cost"], d["proposal_cost"]))
        mask = best["mask"]
        if best["proposal_cost"] <= best["mask_cost"]:
            mask = refiner.work.values_to_full(
                np.where(props[[p.name for p in props].index(best["start"])].work_mask, 1.0, 0.0)) >= 0.5
    for d in info:
        d["chosen"] = d is best
    out = RefineResult(mask=mask, x=best["x"], u_full=refiner.to_mask(best["x"])[1], cost=best["cost"],
                       seconds=time.perf_counter() - t0 + refiner.setup_seconds, eigen_seconds=0.0,
                       n_iter=sum(d["n_iter"] for d in info), n_eval=sum(d["n_eval"] for d in info),
                       starts=info, config=dataclasses.asdict(cfg), mask_cost=refiner.mask_cost(mask))
    if gt_mask is not None:
        out.gt_mask_cost = refiner.mask_cost(gt_mask)
    return out
