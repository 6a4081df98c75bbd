"""Per-mesh operators for the overlap network, computed once and cached.

Everything here is numpy on the *raw* mesh (its own units); :mod:`mmpartial.models.dataset` rescales
to the pair's normalised units analytically (see :func:`rescale`), so one cache entry serves every
normalisation.

* tangent frames: ``normals`` (n, 3), ``basis_x`` / ``basis_y`` (n, 3) orthonormal in the tangent plane
  (the choice of frame does not matter: DiffusionNet's gradient features are invariant to a per-vertex
  rotation of the frame, because the learned map is complex-linear);
* gradient operator: for vertex ``i`` a least-squares fit of the 1-ring differences ``f_j - f_i`` in the
  tangent plane gives ``grad f(i) = sum_j G_ij f_j`` (two real components); stored as COO
  ``grad_rows, grad_cols`` (nnz,) int64 and ``grad_x, grad_y`` (nnz,) values, units 1/L;
* eigenbasis: ``evals`` (k,) (1/L^2), ``evecs`` (n, k) mass-orthonormal (1/L), ``mass`` (n,) (L^2),
  Neumann (free) boundary, the regular LBO;
* a farthest-point subsample ``samples`` (S,) and, for each vertex, its 3 nearest samples ``knn``
  (n, 3) with inverse-distance weights ``knn_w`` (n, 3) (rows sum to 1) to interpolate back.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..graph import adjacency, farthest_points
from ..mesh import Mesh
from ..operators import lumped_mass, stiffness, vertex_normals
from ..spectra import generalized_eigs

OPERATOR_KIND = "models.operators"
OPERATOR_VERSION = 1


def tangent_frames(V: np.ndarray, F: np.ndarray):
    """(normals, basis_x, basis_y), each (n, 3): unit normal and an orthonormal tangent basis."""
    N = vertex_normals(V, F)
    bad = np.linalg.norm(N, axis=1) < 0.5
    N[bad] = [0.0, 0.0, 1.0]  # unreferenced vertex: any frame
    # project the world axis least aligned with the normal onto the tangent plane
    axis = np.eye(3)[np.argmin(np.abs(N), axis=1)]
    bx = axis - np.einsum("ij,ij->i", axis, N)[:, None] * N
    bx /= np.linalg.norm(bx, axis=1, keepdims=True)
    by = np.cross(N, bx)
    return N, bx, by


def gradient_operator(V: np.ndarray, F: np.ndarray, basis_x: np.ndarray, basis_y: np.ndarray, reg: float = 1e-5):
    """COO tangent gradient: (rows, cols, gx, gy), each (nnz,); ``grad f(i) = sum G_ij f_j`` per axis.

    Per vertex, a ridge-regularised least-squares fit ``D g ~= f_N - f_i`` with ``D`` (deg, 2) the
    1-ring edge vectors in the tangent basis; ``reg`` is relative to the mean squared edge length.
    """
    n = V.shape[0]
    A = adjacency(F, n)
    A.sort_indices()
    rows = np.repeat(np.arange(n), np.diff(A.indptr))
    cols = A.indices.astype(np.int64)
    e = V[cols] - V[rows]
    d = np.stack([np.einsum("ij,ij->i", e, basis_x[rows]), np.einsum("ij,ij->i", e, basis_y[rows])], axis=1)
    lam = reg * float(np.mean(np.sum(e**2, axis=1)))
    # normal matrix per vertex: sum over neighbours of d d^T (+ lam I)
    M = np.zeros((n, 2, 2))
    np.add.at(M, rows, d[:, :, None] * d[:, None, :])
    M += lam * np.eye(2)
    Minv = np.linalg.inv(M)
    w = np.einsum("eab,eb->ea", Minv[rows], d)  # (nnz, 2): coefficient of f_j
    diag = np.zeros((n, 2))
    np.add.at(diag, rows, -w)
    all_rows = np.concatenate([rows, np.arange(n)])
    all_cols = np.concatenate([cols, np.arange(n)])
    vals = np.concatenate([w, diag])
    return all_rows.astype(np.int64), all_cols.astype(np.int64), vals[:, 0].copy(), vals[:, 1].copy()


def farthest_point_sample(V: np.ndarray, n_samples: int, seed: int = 0) -> np.ndarray:
    """(S,) int64 indices of a Euclidean farthest-point subsample, S = min(n_samples, n), from a
    random first vertex (``seed``): :func:`mmpartial.graph.farthest_points` on Euclidean distances."""
    n = V.shape[0]
    first = np.random.default_rng(seed).integers(n)
    return farthest_points(lambda i: np.linalg.norm(V - V[i], axis=1), min(int(n_samples), n), first)


def sample_interpolation(V: np.ndarray, samples: np.ndarray, k: int = 3):
    """(knn (n, k) int64 indices into ``samples``, knn_w (n, k) inverse-distance weights summing to 1)."""
    k = min(k, len(samples))
    dist, nn = cKDTree(V[samples]).query(V, k=k)
    dist = dist.reshape(len(V), k)
    nn = nn.reshape(len(V), k)
    w = 1.0 / (dist + 1e-6 * (np.median(dist) + 1e-12))
    w /= w.sum(axis=1, keepdims=True)
    return nn.astype(np.int64), w


def compute_operators(V: np.ndarray, F: np.ndarray, k: int, n_samples: int) -> dict:
    """All arrays the network needs for one raw mesh (see the module docstring)."""
    W = stiffness(V, F)
    mass = lumped_mass(V, F)
    k_eff = min(k, V.shape[0] - 2)
    evals, evecs = generalized_eigs(W, mass, k_eff, pinned=None)
    if k_eff < k:  # tiny meshes: pad with zero modes (never diffuse through them)
        evals = np.concatenate([evals, np.full(k - k_eff, evals[-1])])
        evecs = np.concatenate([evecs, np.zeros((V.shape[0], k - k_eff))], axis=1)
    evals = np.maximum(evals, 0.0)
    N, bx, by = tangent_frames(V, F)
    rows, cols, gx, gy = gradient_operator(V, F, bx, by)
    samples = farthest_point_sample(V, n_samples)
    knn, knn_w = sample_interpolation(V, samples)
    return dict(
        mass=mass, evals=evals, evecs=evecs, normals=N, basis_x=bx, basis_y=by,
        grad_rows=rows, grad_cols=cols, grad_x=gx, grad_y=gy, samples=samples, knn=knn, knn_w=knn_w,
    )


def _valid(arrays: dict, n: int, k: int) -> bool:
    need = ("mass", "evals", "evecs", "grad_rows", "grad_cols", "grad_x", "grad_y", "samples", "knn", "knn_w")
    if any(name not in arrays for name in need):
        return False
    return (
        arrays["evecs"].shape == (n, k)
        and arrays["mass"].shape == (n,)
        and all(np.isfinite(arrays[a]).all() for a in ("evals", "evecs", "grad_x", "grad_y", "knn_w"))
    )


def mesh_operators(mesh: Mesh, k: int, n_samples: int, cache=None) -> dict:
    """Cached :func:`compute_operators` of a validated mesh (``cache`` an OperatorCache or None)."""
    compute = lambda: compute_operators(mesh.V, mesh.F, k, n_samples)  # noqa: E731
    if cache is None:
        return compute()
    params = {"k": int(k), "n_samples": int(n_samples), "v": OPERATOR_VERSION}
    return cache.get(mesh.V, mesh.F, OPERATOR_KIND, params, compute, lambda a: _valid(a, mesh.n_vertices, k))


def rescale(ops: dict, c: float) -> dict:
    """Operators of the mesh scaled by ``c`` (V -> c V), from those of the raw mesh."""
    out = dict(ops)
    out["mass"] = ops["mass"] * c**2
    out["evals"] = ops["evals"] / c**2
    out["evecs"] = ops["evecs"] / c
    out["grad_x"] = ops["grad_x"] / c
    out["grad_y"] = ops["grad_y"] / c
    return out


def heat_kernel_signature(evals: np.ndarray, evecs: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(n, T) HKS ``sum_k exp(-lambda_k t) phi_k^2`` (numpy reference for the torch version)."""
    return (evecs**2) @ np.exp(-np.outer(evals, times))
