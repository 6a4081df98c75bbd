"""The edge graph of a triangle mesh and the region operations built on it (the ground floor).

Every function takes plain arrays: ``F`` (m, 3) int faces, ``V`` (n, 3) float vertices where edge
lengths matter (mesh units, L), ``mass`` (n,) vertex areas (lumped mass, any unit of area, L^2),
masks (n,) bool. Areas given as arguments are in the unit of ``mass``; fractions are of
``mass.sum()``. Graphs are scipy sparse matrices: ``A`` (n, n) symmetric 0/1 adjacency
(:func:`adjacency`), ``G`` (n, n) edge lengths in L (:func:`edge_graph`). Functions that take
"``A`` or ``F``" accept either an adjacency matrix or the faces (the adjacency is then built).

* graphs: :func:`adjacency`, :func:`face_adjacency`, :func:`edge_graph`;
* pieces: :func:`components`;
* rings: :func:`touching`, :func:`dilate`, :func:`erode`, :func:`boundary_band`;
* regions by area: :func:`area_cut`, :func:`grow_by_score`, :func:`grow_ball` (on
  :func:`ball_graph` or :func:`half_edge_graph`, with :func:`random_vertex` to draw its start);
* sampling: :func:`farthest_points`.

Nothing here imports the rest of the package.
"""
from __future__ import annotations

import heapq
from typing import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

BALL_EDGE_FLOOR = 1e-12  # L, added to every edge length of ball_graph (zero-length edges stay edges)


# ----------------------------------------------------------------------------- graphs

def _half_edges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3m,) int64 tails and heads of the faces' half-edges (0->1, 1->2, 2->0 of every face)."""
    F = np.asarray(F, dtype=np.int64)
    return np.concatenate([F[:, 0], F[:, 1], F[:, 2]]), np.concatenate([F[:, 1], F[:, 2], F[:, 0]])


def adjacency(F: np.ndarray, n: int) -> sp.csr_matrix:
    """(n, n) symmetric 0/1 adjacency of the edge graph (no self loops)."""
    I, J = _half_edges(F)
    A = sp.coo_matrix((np.ones(I.size), (I, J)), shape=(n, n)).tocsr()
    A = ((A + A.T) > 0).astype(np.float64)
    A.setdiag(0)
    A.eliminate_zeros()
    return A.tocsr()


def face_adjacency(F: np.ndarray) -> sp.csr_matrix:
    """(m, m) symmetric 0/1 adjacency of the dual graph: faces sharing an edge (no self loops).

    A different graph from :func:`adjacency` (faces, not vertices, are its nodes): two faces that
    only share a vertex are not neighbours.
    """
    F = np.asarray(F, dtype=np.int64)
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    face = np.tile(np.arange(F.shape[0]), 3)
    _, edge = np.unique(E, axis=0, return_inverse=True)
    incidence = sp.csr_matrix((np.ones(face.size), (face, edge.ravel())), shape=(F.shape[0], max(E.shape[0], 1)))
    A = ((incidence @ incidence.T) > 0).astype(np.float64)
    A.setdiag(0)
    A.eliminate_zeros()
    return A.tocsr()


def edge_graph(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """(n, n) sparse graph with Euclidean edge lengths (L); Dijkstra on it gives edge-path distances."""
    A = adjacency(F, V.shape[0]).tocoo()
    w = np.linalg.norm(V[A.row] - V[A.col], axis=1)
    return sp.csr_matrix((w, (A.row, A.col)), shape=A.shape)


def edge_distances(V: np.ndarray, F: np.ndarray) -> Callable[[int], np.ndarray]:
    """``dist(i)`` -> (n,) edge-path distances (mesh units) from vertex i; vertices it cannot reach
    get the largest finite distance (so farthest-point sampling stays on i's piece)."""
    G = edge_graph(V, F)

    def dist(i: int) -> np.ndarray:
        d = dijkstra(G, directed=False, indices=i)
        d[~np.isfinite(d)] = d[np.isfinite(d)].max()
        return d

    return dist


def _as_graph(A_or_F, n: int) -> sp.spmatrix:
    return A_or_F if sp.issparse(A_or_F) else adjacency(A_or_F, n)


# ----------------------------------------------------------------------------- pieces

def components(A: sp.spmatrix, keep: np.ndarray | None = None) -> np.ndarray:
    """(n,) int labels 0..c-1 of the connected components of graph ``A`` (n, n) restricted to
    ``keep`` (n,) bool (default: every node); -1 outside ``keep``. The number of pieces is
    ``labels.max() + 1``. Labels are numbered in the order of each piece's lowest node."""
    if keep is None:
        return connected_components(A, directed=False)[1]
    keep = np.asarray(keep, bool)
    idx = np.flatnonzero(keep)
    labels = np.full(keep.shape[0], -1)
    if idx.size:
        labels[idx] = connected_components(A[idx][:, idx], directed=False)[1]
    return labels


# ----------------------------------------------------------------------------- rings

def touching(mask: np.ndarray, A_or_F) -> np.ndarray:
    """(n,) bool: vertices with at least one neighbour in ``mask`` (n,) bool."""
    mask = np.asarray(mask, bool)
    return (_as_graph(A_or_F, mask.size) @ mask.astype(np.float64)) > 0


def dilate(mask: np.ndarray, A_or_F, rings: int = 1) -> np.ndarray:
    """(n,) bool: ``mask`` grown by ``rings`` vertex rings (each ring adds every neighbour)."""
    mask = np.asarray(mask, bool)
    A = _as_graph(A_or_F, mask.size)
    for _ in range(int(rings)):
        mask = mask | touching(mask, A)
    return mask


def erode(mask: np.ndarray, A_or_F, rings: int = 1) -> np.ndarray:
    """(n,) bool: ``mask`` shrunk by ``rings`` vertex rings (each ring drops the vertices with a
    neighbour outside). Never empties the mask: a ring that would remove every vertex is not
    taken (and the erosion stops there)."""
    mask = np.asarray(mask, bool)
    A = _as_graph(A_or_F, mask.size)
    for _ in range(int(rings)):
        shrunk = mask & ~touching(~mask, A)
        if not shrunk.any():
            break
        mask = shrunk
    return mask


def boundary_band(V: np.ndarray, F: np.ndarray, mask: np.ndarray, width: float) -> np.ndarray:
    """(n,) bool: vertices within ``width`` (edge-path length, L) of the boundary of ``mask``
    (n,) bool, i.e. of the vertices with a neighbour on the other side."""
    mask = np.asarray(mask, dtype=bool)
    G = edge_graph(V, F)
    A = G.tocoo()
    seeds = np.unique(A.row[mask[A.row] != mask[A.col]])
    if seeds.size == 0:
        return np.zeros(mask.size, bool)
    d = dijkstra(G, directed=False, indices=seeds, min_only=True, limit=width * (1 + 1e-9))  # slack: summed edges
    return np.isfinite(d)


# ----------------------------------------------------------------------------- regions by area

def area_cut(score: np.ndarray, mass: np.ndarray, fraction: float) -> np.ndarray:
    """(n,) bool: the highest-``score`` vertices holding ``fraction`` of the total mass (at least one
    vertex; ties broken by index)."""
    score, mass = np.asarray(score, float), np.asarray(mass, float)
    order = np.argsort(-score, kind="stable")
    cum = np.cumsum(mass[order]) / mass.sum()
    mask = np.zeros(score.size, bool)
    mask[order[: min(score.size, max(1, int(np.searchsorted(cum, fraction)) + 1))]] = True
    return mask


def grow_by_score(F: np.ndarray, score: np.ndarray, mass: np.ndarray, fraction: float,
                  start: int | None = None) -> np.ndarray:
    """(n,) bool: a connected region holding ``fraction`` of the total mass, grown best-first.

    From ``start`` (default: the highest-``score`` vertex) the region repeatedly takes the
    highest-scoring vertex on its border until its mass reaches ``fraction * mass.sum()`` (or the
    start's component is exhausted). With a smooth score it is a superlevel set that stays in one
    piece: the area-matched region around the score's peak.
    """
    score, mass = np.asarray(score, float), np.asarray(mass, float)
    n = score.size
    A = adjacency(F, n)
    indptr, indices = A.indptr, A.indices
    target = fraction * mass.sum()
    start = int(np.argmax(score)) if start is None else int(start)
    inside = np.zeros(n, bool)
    queued = np.zeros(n, bool)
    heap = [(-score[start], start)]
    queued[start] = True
    total = 0.0
    while heap and total < target:
        _, i = heapq.heappop(heap)
        inside[i] = True
        total += mass[i]
        for j in indices[indptr[i]:indptr[i + 1]]:
            if not queued[j]:
                queued[j] = True
                heapq.heappush(heap, (-score[j], j))
    return inside


def random_vertex(mass: np.ndarray, rng: np.random.Generator, allowed: np.ndarray | None = None) -> int:
    """A vertex drawn with probability proportional to its mass (among ``allowed`` (n,) bool)."""
    mass = np.asarray(mass, dtype=np.float64)
    if allowed is None:
        return int(rng.choice(mass.size, p=mass / mass.sum()))
    idx = np.flatnonzero(allowed)
    return int(rng.choice(idx, p=mass[idx] / mass[idx].sum()))


def _ball_weights(V: np.ndarray | None, I: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Weights of the edges I[k]-J[k]: length + ``BALL_EDGE_FLOOR`` (L), or 1 without ``V``."""
    if V is None:
        return np.ones(I.size)
    V = np.asarray(V)
    return np.linalg.norm(V[I] - V[J], axis=1) + BALL_EDGE_FLOOR


def ball_graph(F: np.ndarray, n: int, V: np.ndarray | None = None) -> sp.csr_matrix:
    """(n, n) edge weights of :func:`grow_ball`: length + ``BALL_EDGE_FLOOR`` (L) per edge of the
    edge graph when ``V`` (n, 3) is given, 1 (hop counts) otherwise."""
    A = adjacency(F, n).tocoo()
    return sp.csr_matrix((_ball_weights(V, A.row, A.col), (A.row, A.col)), shape=(n, n))


def half_edge_graph(F: np.ndarray, n: int, V: np.ndarray | None = None) -> sp.csr_matrix:
    """(n, n) edge weights summed over the faces' half-edges: edge {i, j} weighs what it weighs in
    :func:`ball_graph` times the larger number of faces that run along it in one direction.

    Equal to :func:`ball_graph` on a consistently oriented mesh without non-manifold edges; an edge
    whose two faces disagree in orientation counts twice. The random-region baseline
    (:func:`mmpartial.scores.random_connected_region`) is drawn on this graph, so that its committed
    numbers reproduce (SHREC'16 cat, michael and david have such edges).
    """
    I, J = _half_edges(F)
    G = sp.coo_matrix((_ball_weights(V, I, J), (I, J)), shape=(n, n)).tocsr()
    return G.maximum(G.T)


def grow_ball(F: np.ndarray, mass: np.ndarray, area: float, start: int, V: np.ndarray | None = None,
              allowed: np.ndarray | None = None, graph: sp.spmatrix | None = None) -> np.ndarray:
    """(n,) bool: a geodesic-like ball around ``start`` whose mass first reaches ``area``.

    Vertices are taken in order of graph distance from ``start`` (Dijkstra on ``graph``, default
    :func:`ball_graph`: edge lengths when ``V`` (n, 3) is given, hop counts otherwise; ties by
    index) until the taken mass reaches ``area`` (the vertex that crosses it included). With
    ``allowed`` (n,) bool only paths inside ``allowed`` count, so the ball stays in the start's
    piece of ``allowed``. Connected; smaller than ``area`` only when that piece is.
    """
    mass = np.asarray(mass, dtype=np.float64)
    n = mass.size
    G = (ball_graph(F, n, V) if graph is None else graph).tocoo()
    row, col, w = G.row, G.col, G.data
    if allowed is not None:
        allowed = np.asarray(allowed, bool)
        keep = allowed[row] & allowed[col]
        row, col, w = row[keep], col[keep], w[keep]
    d = dijkstra(sp.csr_matrix((w, (row, col)), shape=(n, n)), directed=False, indices=int(start))
    order = np.argsort(d, kind="stable")
    order = order[np.isfinite(d[order])]
    k = int(np.searchsorted(np.cumsum(mass[order]), area)) + 1
    ball = np.zeros(n, bool)
    ball[order[:k]] = True
    return ball


# ----------------------------------------------------------------------------- sampling

def farthest_points(distance: Callable[[int], np.ndarray], k: int, first: int = 0) -> np.ndarray:
    """(k,) int64 farthest-point samples: ``first``, then repeatedly the node farthest from those
    taken (first index on ties); ``distance(i)`` returns the (n,) distances from node i (any metric:
    Euclidean, Dijkstra on :func:`edge_graph`, ...)."""
    picks = [int(first)]
    dmin = distance(first)
    for _ in range(k - 1):
        nxt = int(np.argmax(dmin))
        picks.append(nxt)
        dmin = np.minimum(dmin, distance(nxt))
    return np.asarray(picks, dtype=np.int64)


def geodesic_centres(V: np.ndarray, F: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(centres (n,) int64, distances (n, n_v)): farthest-point centres on the edge graph, the first
    the highest vertex (largest z), and each centre's edge-path distances (:func:`edge_distances`,
    mesh units), every Dijkstra run once."""
    dist, rows = edge_distances(V, F), {}

    def memo(i: int) -> np.ndarray:
        if i not in rows:
            rows[i] = dist(i)
        return rows[i]

    centres = farthest_points(memo, n, first=int(np.argmax(V[:, 2])))
    return centres, np.stack([rows[int(c)] for c in centres])


def expected_iou_cut(prob: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """(n,) bool: the highest-probability set that maximises the expected area-weighted IoU.

    With ``p`` independent per-vertex probabilities, the mask of the ``j`` most probable vertices has
    expected intersection ``I_j = sum_{i<=j} m_i p_i`` and union ``U_j = sum_{i<=j} m_i + sum_{i>j} m_i p_i``;
    the mask maximising ``I_j / U_j`` (the ratio of expectations, Nowozin 2014's approximation of
    expected IoU) is returned. Unlike ``p >= 0.5`` (the accuracy-optimal rule) it widens the mask
    when the probabilities are spread, since a missed region costs IoU more than an extra margin.
    """
    p, m = np.clip(np.asarray(prob, float), 0.0, 1.0), np.asarray(mass, float)
    order = np.argsort(-p, kind="stable")
    mp = (m * p)[order]
    inter = np.cumsum(mp)
    union = np.cumsum(m[order]) + (mp.sum() - inter)
    j = int(np.argmax(inter / np.maximum(union, 1e-300)))
    mask = np.zeros(p.size, bool)
    if inter[j] > 0:  # all probabilities zero: nothing is expected anywhere, the mask is empty
        mask[order[: j + 1]] = True
    return mask
