"""Geodesically consistent anchors: an initial point map that survives unreliable features (issue 12).

ZoomOut (:mod:`mmpartial.fmaps`) starts from each partial vertex's nearest full vertex in the network's
feature space. On a subject the network never saw most of those matches are wrong, and ZoomOut refines
a wrong map into a wrong region. A partial shape is (nearly) an isometric piece of the full shape: the
geodesic distance between two of its points is that of their images (longer where a cut or a hole
blocks the shortest path, never much shorter). This module keeps the feature matches that agree with
each other on that, and maps every partial vertex from them:

1. ``samples`` partial points (farthest points in geodesic distance), each with its ``candidates`` best
   full vertices by feature cosine, at least ``separation`` apart (Euclidean, in units of the full
   shape's square-root area) so that they are several places, not one place's neighbours;
2. spectral matching (Leordeanu and Hebert, ICCV 2005): the candidate matches are the nodes of a graph
   whose edge weight says how well two matches preserve geodesic distance,
   ``exp(-((d_p - d_f) / (tol_abs + tol_rel min(d_p, d_f)))^2 / 2)`` (0 between matches that share a
   partial sample or a full vertex); the principal eigenvector scores every match, and matches are
   taken by score, each consistent (weight > ``consistent``) with at least ``agree`` of those taken;
3. every partial vertex goes to the full vertex whose distances to the anchors' images best match its
   own distances to its ``n_near`` nearest anchors (least squares weighted by ``1 / (0.05 + d)``: near
   anchors distort less).

Distances are edge-path lengths (Dijkstra on the mesh graph), both shapes in units where the full shape
has unit area. Mirror images are not told apart (intrinsic symmetry preserves every geodesic distance);
the spectral matching's eigenvector takes one side. The result is a point map at the meshes' own
resolution, for :func:`mmpartial.fmaps.zoomout`. No ground truth is used.

Cost: Dijkstra from ``samples`` partial and at most ``samples * candidates`` full vertices, and a
``(samples * candidates)^2`` consistency matrix; about 0.5-1 s at the network's working resolution.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from .graph import edge_graph, farthest_points
from .mesh import Mesh, face_areas


@dataclass(frozen=True)
class AnchorConfig:
    """The settings of :func:`anchor_map` (module docstring, steps 1-3)."""

    samples: int = 48
    candidates: int = 5
    separation: float = 0.1
    tol_abs: float = 0.04
    tol_rel: float = 0.15
    consistent: float = 0.3
    agree: float = 0.8
    n_near: int = 8

    def __post_init__(self):
        if self.samples < 3 or self.candidates < 1 or self.n_near < 1:
            raise ValueError(f"need samples >= 3, candidates >= 1 and n_near >= 1, got {self}")
        if min(self.separation, self.tol_rel) < 0 or self.tol_abs <= 0:
            raise ValueError(f"need separation, tol_rel >= 0 and tol_abs > 0, got {self}")
        if not (0 <= self.consistent < 1 and 0 <= self.agree <= 1):
            raise ValueError(f"need 0 <= consistent < 1 and 0 <= agree <= 1, got {self}")


@dataclass
class AnchorMap:
    """corr (n_p,) full vertex of each partial vertex; anchors_p / anchors_f (a,) the anchor matches
    (partial vertex, full vertex); residual (n_p,) each vertex's weighted RMS distance mismatch (units
    of the full shape's square-root area)."""

    corr: np.ndarray
    anchors_p: np.ndarray
    anchors_f: np.ndarray
    residual: np.ndarray


def _distances(G, sources: np.ndarray) -> np.ndarray:
    """(len(sources), n) edge-path distances; unreachable vertices at 10x the largest finite distance."""
    D = np.atleast_2d(dijkstra(G, directed=False, indices=sources))
    finite = np.isfinite(D)
    D[~finite] = 10.0 * (D[finite].max() if finite.any() else 1.0)
    return D


def _candidates(feat_p: np.ndarray, feat_f: np.ndarray, V_f: np.ndarray, k: int, separation: float) -> np.ndarray:
    """(m, k) full vertices per partial feature row: best cosine first, each at least ``separation``
    from those taken (repeating the last where fewer qualify among the best 200)."""
    a = feat_p / np.maximum(np.linalg.norm(feat_p, axis=1, keepdims=True), 1e-12)
    b = feat_f / np.maximum(np.linalg.norm(feat_f, axis=1, keepdims=True), 1e-12)
    S = a @ b.T
    out = np.empty((len(a), k), dtype=np.int64)
    for i, row in enumerate(S):
        pick: list[int] = []
        for j in np.argsort(-row)[:200]:
            if all(np.linalg.norm(V_f[j] - V_f[q]) > separation for q in pick):
                pick.append(int(j))
                if len(pick) == k:
                    break
        out[i] = pick + [pick[-1]] * (k - len(pick))
    return out


def consistent_matches(dP: np.ndarray, dF: np.ndarray, same: np.ndarray, cfg: AnchorConfig) -> np.ndarray:
    """Indices of the matches kept by spectral matching (module docstring, step 2).

    dP, dF (c, c): geodesic distances between the matches' partial points and between their full
    vertices; same (c, c) bool: the two matches share a partial point or a full vertex."""
    tol = cfg.tol_abs + cfg.tol_rel * np.minimum(dP, dF)
    W = np.exp(-0.5 * ((dP - dF) / tol) ** 2)
    W[same] = 0.0
    x = np.full(len(W), 1.0 / np.sqrt(len(W)))
    for _ in range(200):
        y = W @ x
        y /= max(np.linalg.norm(y), 1e-12)
        done = np.abs(y - x).max() < 1e-9
        x = y
        if done:
            break
    chosen: list[int] = []
    alive = np.ones(len(W), bool)
    for a in np.argsort(-x):
        if not alive[a] or x[a] <= 1e-6:
            continue
        if chosen and np.mean(W[a, chosen] > cfg.consistent) < cfg.agree:
            continue
        chosen.append(int(a))
        alive &= ~same[a]
    # an early match was checked against few others, and far ones forgive more: drop the match least
    # consistent with its n_near nearest (on the partial) until every one agrees with those
    kept = np.asarray(chosen, dtype=np.int64)
    while kept.size > 2:
        C = W[np.ix_(kept, kept)] > cfg.consistent
        d = dP[np.ix_(kept, kept)] + np.diag(np.full(kept.size, np.inf))
        near = np.argsort(d, axis=1)[:, : min(cfg.n_near, kept.size - 1)]
        share = np.take_along_axis(C, near, axis=1).mean(axis=1)
        worst = int(np.argmin(share))
        if share[worst] >= cfg.agree:
            break
        kept = np.delete(kept, worst)
    return kept


def geodesic_point_map(DP_a: np.ndarray, DF_a: np.ndarray, n_near: int) -> tuple[np.ndarray, np.ndarray]:
    """(corr (n_p,), residual (n_p,)): each partial vertex's full vertex by its distances to the anchors
    (module docstring, step 3). DP_a (a, n_p), DF_a (a, n_f): distances from the anchors on each shape."""
    near = np.argsort(DP_a, axis=0)[: min(n_near, len(DP_a))]  # (K, n_p)
    corr = np.empty(DP_a.shape[1], dtype=np.int64)
    residual = np.empty(DP_a.shape[1])
    for x in range(DP_a.shape[1]):
        d = DP_a[near[:, x], x]
        w = 1.0 / (0.05 + d)
        cost = (w[:, None] * (DF_a[near[:, x]] - d[:, None]) ** 2).sum(axis=0) / w.sum()
        corr[x] = int(np.argmin(cost))
        residual[x] = float(np.sqrt(cost[corr[x]]))
    return corr, residual


def anchor_map(partial: Mesh, full: Mesh, feat_p: np.ndarray, feat_f: np.ndarray,
               config: AnchorConfig | None = None) -> AnchorMap:
    """The point map of ``partial`` onto ``full`` from geodesically consistent feature matches.

    partial, full: meshes in the same units (e.g. the network's working pair); feat_p (n_p, C), feat_f
    (n_f, C): per-vertex features (the network's extractor output). Module docstring for the steps."""
    cfg = config or AnchorConfig()
    if feat_p.shape[0] != partial.n_vertices or feat_f.shape[0] != full.n_vertices:
        raise ValueError(f"features {feat_p.shape} / {feat_f.shape} do not match the meshes' vertices "
                         f"({partial.n_vertices} / {full.n_vertices})")
    scale = 1.0 / np.sqrt(face_areas(full.V, full.F).sum())
    Gp, Gf = edge_graph(partial.V * scale, partial.F), edge_graph(full.V * scale, full.F)
    rows: dict[int, np.ndarray] = {}

    def dist_p(i: int) -> np.ndarray:
        if i not in rows:
            rows[i] = _distances(Gp, np.array([i]))[0]
        return rows[i]

    samples = farthest_points(dist_p, min(cfg.samples, partial.n_vertices))
    DP = np.stack([rows[int(s)] for s in samples])  # (m, n_p)
    cand = _candidates(feat_p[samples], feat_f, full.V * scale, min(cfg.candidates, full.n_vertices), cfg.separation)
    ii = np.repeat(np.arange(len(samples)), cand.shape[1])
    jj = cand.reshape(-1)
    uniq, inv = np.unique(jj, return_inverse=True)
    DF_u = _distances(Gf, uniq)  # (u, n_f)
    dP = DP[:, samples][np.ix_(ii, ii)]
    dF = DF_u[:, uniq][np.ix_(inv, inv)]
    same = (ii[:, None] == ii[None, :]) | (jj[:, None] == jj[None, :])
    kept = consistent_matches(dP, dF, same, cfg)
    corr, residual = geodesic_point_map(DP[ii[kept]], DF_u[inv[kept]], cfg.n_near)
    return AnchorMap(corr=corr, anchors_p=samples[ii[kept]], anchors_f=jj[kept], residual=residual)
