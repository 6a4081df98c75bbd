"""SHOT descriptors (Signature of Histograms of OrienTations; Tombari, Salti, Di Stefano, ECCV 2010).

Written from the paper's description. For a point p with support radius R:

1. Local reference frame (LRF): the weighted covariance of the neighbours within R,
   ``C = sum_i (R - d_i) (p_i - p)(p_i - p)^T / sum_i (R - d_i)``; its eigenvectors in decreasing
   eigenvalue order are x, y, z. Signs are disambiguated as in the paper: x (and z) point towards
   the side holding the majority of the neighbour offsets (ties: the sign of the weighted sum of
   projections), ``y = z x x``.
2. Spatial grid in the LRF: 8 azimuth sectors x 2 elevation halves (above / below the xy plane)
   x 2 radial shells (inside / outside R/2) = 32 volumes.
3. In each volume, a histogram of ``cos(theta_i) = n_i . z`` (n_i the neighbour's unit normal) in
   ``n_bins`` bins over [-1, 1] (paper: 11), each neighbour's unit vote split linearly between the
   two nearest bin centres (the paper's interpolation on the cosine; its spatial quadrilinear
   interpolation is not done here).
4. The 32 * n_bins vector is normalised to unit Euclidean length (zero when p has no neighbours).

Everything is in the LRF, so the descriptor is invariant to rigid motions (tested).
Shapes: V (n, 3), normals (n, 3) unit, result (n, 32 * n_bins) float64.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

N_AZIMUTH, N_ELEVATION, N_RADIAL = 8, 2, 2
N_VOLUMES = N_AZIMUTH * N_ELEVATION * N_RADIAL


def _disambiguate(axis: np.ndarray, d: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Orient ``axis`` towards the majority of the offsets ``d``; ties (even neighbour counts split
    evenly) are broken by the sign of the weighted sum of projections, so the frame is unique."""
    proj = d @ axis
    votes = int(np.sum(proj >= 0)) - int(np.sum(proj < 0))
    if votes < 0 or (votes == 0 and float(np.dot(w, proj)) < 0):
        return -axis
    return axis


def local_reference_frame(p: np.ndarray, nbrs: np.ndarray, R: float) -> np.ndarray:
    """(3, 3) LRF rows x, y, z at point ``p`` (3,) from its neighbours ``nbrs`` (m, 3) within R."""
    d = nbrs - p
    dist = np.linalg.norm(d, axis=1)
    w = np.clip(R - dist, 0.0, None)
    if nbrs.shape[0] < 3 or w.sum() <= 0:
        return np.eye(3)
    C = (d * w[:, None]).T @ d / w.sum()
    _, vecs = np.linalg.eigh(C)  # ascending
    x = _disambiguate(vecs[:, 2], d, w)
    z = _disambiguate(vecs[:, 0], d, w)
    y = np.cross(z, x)
    return np.stack([x, y, z])


def _histogram(local: np.ndarray, cosines: np.ndarray, R: float, n_bins: int) -> np.ndarray:
    """SHOT histogram (N_VOLUMES * n_bins,) from neighbour offsets in the LRF and their cosines."""
    az = np.arctan2(local[:, 1], local[:, 0]) % (2 * np.pi)
    a_bin = np.minimum((az / (2 * np.pi) * N_AZIMUTH).astype(int), N_AZIMUTH - 1)
    e_bin = (local[:, 2] < 0).astype(int)
    r_bin = (np.linalg.norm(local, axis=1) > 0.5 * R).astype(int)
    vol = (a_bin * N_ELEVATION + e_bin) * N_RADIAL + r_bin
    # linear vote between the two nearest cosine bin centres
    pos = (np.clip(cosines, -1, 1) + 1) / 2 * n_bins - 0.5
    lo = np.floor(pos).astype(int)
    frac = pos - lo
    hist = np.zeros(N_VOLUMES * n_bins)
    for b, wt in ((lo, 1 - frac), (lo + 1, frac)):
        # the half-bin beyond each end centre stays in the end bin
        np.add.at(hist, vol * n_bins + np.clip(b, 0, n_bins - 1), wt)
    return hist


def shot(V: np.ndarray, normals: np.ndarray, radius: float, n_bins: int = 11,
         points: np.ndarray | None = None) -> np.ndarray:
    """SHOT descriptors of the vertices ``points`` (default all) of a point set with normals.

    Args:
        V: (n, 3) positions; normals: (n, 3) unit normals; radius: support radius R (length units).
        n_bins: cosine bins per volume (paper: 11).
        points: optional (p,) int indices of the vertices to describe.

    Returns:
        (p, 32 * n_bins) float64, each row of unit norm (or zero without neighbours).
    """
    V = np.asarray(V, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3 or normals.shape != V.shape:
        raise ValueError(f"V and normals must both be (n, 3), got {V.shape} and {normals.shape}")
    if radius <= 0:
        raise ValueError(f"radius must be positive, got {radius}")
    idx = np.arange(V.shape[0]) if points is None else np.asarray(points, dtype=np.int64)
    tree = cKDTree(V)
    out = np.zeros((idx.size, N_VOLUMES * n_bins))
    for row, i in enumerate(idx):
        nb = np.asarray(tree.query_ball_point(V[i], radius), dtype=np.int64)
        nb = nb[nb != i]
        if nb.size == 0:
            continue
        lrf = local_reference_frame(V[i], V[nb], radius)
        local = (V[nb] - V[i]) @ lrf.T
        h = _histogram(local, normals[nb] @ lrf[2], radius, n_bins)
        norm = np.linalg.norm(h)
        out[row] = h / norm if norm > 0 else h
    return out


def mesh_shot(V: np.ndarray, F: np.ndarray, radius_fraction: float = 0.1, n_bins: int = 11,
              radius: float | None = None) -> np.ndarray:
    """SHOT on a mesh with area-weighted vertex normals; radius default ``radius_fraction * sqrt(area)``."""
    from .operators import face_areas, vertex_normals

    if radius is None:
        radius = radius_fraction * float(np.sqrt(face_areas(V, F).sum()))
    return shot(V, vertex_normals(V, F), radius, n_bins)
