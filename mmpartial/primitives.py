"""Small analytic test shapes: sphere, flat disk, torus, square grid.

Used by the tests (truths from outside the code: known spectra, Euler characteristics) and by the
synthetic benchmark. Each returns ``(V, F)`` with V (n, 3) float64 and F (m, 3) int64.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay


def icosphere(subdivisions: int = 4, radius: float = 1.0):
    """Geodesic sphere (trimesh's icosphere): 10 * 4^s + 2 vertices."""
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def disk(n_rings: int = 30, radius: float = 1.0):
    """Flat disk in the z = 0 plane: concentric rings of points, Delaunay-triangulated.

    Ring r (1..n_rings) has ``6 r`` points, so triangles are near-equilateral.
    """
    pts = [np.zeros((1, 2))]
    for r in range(1, n_rings + 1):
        t = 2 * np.pi * (np.arange(6 * r) + 0.5 * (r % 2)) / (6 * r)
        pts.append(radius * r / n_rings * np.stack([np.cos(t), np.sin(t)], axis=1))
    P = np.concatenate(pts)
    F = Delaunay(P).simplices.astype(np.int64)
    V = np.concatenate([P, np.zeros((P.shape[0], 1))], axis=1)
    return _orient_up(V, F)


def _orient_up(V, F):
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    flip = n[:, 2] < 0
    F = F.copy()
    F[flip] = F[flip][:, [0, 2, 1]]
    return V, F


def torus(n_major: int = 48, n_minor: int = 24, R: float = 1.0, r: float = 0.35):
    """Torus of radii R > r, a regular (n_major x n_minor) quad grid split into triangles."""
    u = 2 * np.pi * np.arange(n_major) / n_major
    v = 2 * np.pi * np.arange(n_minor) / n_minor
    uu, vv = np.meshgrid(u, v, indexing="ij")
    V = np.stack(
        [(R + r * np.cos(vv)) * np.cos(uu), (R + r * np.cos(vv)) * np.sin(uu), r * np.sin(vv)], axis=-1
    ).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, F.astype(np.int64)


def grid(nx: int = 10, ny: int = 10, size: float = 1.0):
    """Flat square [0, size]^2 triangulated as an (nx x ny) grid of split quads."""
    x = np.linspace(0, size, nx + 1)
    y = np.linspace(0, size, ny + 1)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    V = np.stack([xx, yy, np.zeros_like(xx)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    a = i * (ny + 1) + j
    b = (i + 1) * (ny + 1) + j
    c = (i + 1) * (ny + 1) + j + 1
    d = i * (ny + 1) + j + 1
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, F.astype(np.int64)
