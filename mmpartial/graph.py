"""The edge graph of a triangle mesh and the region operations built on it (the ground floor).

Every function takes plain arrays: ``F`` (m, 3) int faces, ``V`` (n, 3) float vertices where edge
lengths matter, ``mass`` (n,) vertex areas (lumped mass, any unit of area), masks (n,) bool. Areas
given as arguments are in the unit of ``mass``; fractions are of ``mass.sum()``.
"""
from __future__ import annotations

import heapq

import numpy as np
import scipy.sparse as sp


def adjacency(F: np.ndarray, n: int) -> sp.csr_matrix:
    """(n, n) symmetric 0/1 adjacency of the edge graph (no self loops)."""
    F = np.asarray(F, dtype=np.int64)
    I = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    J = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    A = sp.coo_matrix((np.ones(I.size), (I, J)), shape=(n, n)).tocsr()
    A = ((A + A.T) > 0).astype(np.float64)
    A.setdiag(0)
    A.eliminate_zeros()
    return A.tocsr()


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
