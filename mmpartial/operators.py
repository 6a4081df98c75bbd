"""Discrete differential operators on triangle meshes.

Conventions (units for a mesh measured in length units L):

* ``W`` (n, n) scipy CSR: cotangent stiffness, symmetric positive semi-definite, dimensionless;
  ``W_ij = -(cot a_ij + cot b_ij) / 2`` off the diagonal, rows sum to zero.
* ``mass`` (n,) float64: lumped *barycentric* mass, a third of the area of each incident triangle
  (L^2). Always positive on referenced vertices, unlike the mixed Voronoi mass's obtuse special
  cases; it is also what robust_laplacian and potpourri3d's ``vertex_areas`` use.
* ``K`` (n,): Gaussian curvature (1/L^2) by angle defect over the vertex mass, then averaged over
  the closed 1-ring (total angle defect of the ring divided by the ring's mass).
  With ``curvature_smoothing`` (the SI metric of noisy scans) it is then diffused by one heat step
  (:func:`smoothed_curvature`).
* ``s`` (n,): conformal factor of the scale-invariant metric ``g~ = s g``,
  ``s = (sqrt(eps + K^2))^alpha``. A conformal change of the metric leaves the 2D Dirichlet energy
  (hence ``W``) unchanged and scales areas: the SI mass is ``s * mass``. Discretely: scaling each
  face's edge lengths by the square root of a per-face factor keeps the face similar to itself,
  so its cotangents are unchanged and its area scales by the factor
  (:func:`stiffness_from_lengths`, :func:`mass_from_lengths`; tests/test_operators.py).

``laplacian="intrinsic"`` in :func:`mmpartial.cache.operator_bundle` swaps ``W`` and ``mass`` for
those of the intrinsic Delaunay triangulation (:func:`intrinsic_laplacian`), which is accurate on
meshes whose cotangent weights are badly negative (border slivers).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .graph import adjacency
from .mesh import edge_face_counts, face_areas

DEFAULT_ALPHA = 0.33
DEFAULT_EPS = 1e-8


def _corner_cotangents(V: np.ndarray, F: np.ndarray, zero_area_tol: float = 1e-12) -> np.ndarray:
    """(m, 3) cotangent of the angle at each corner; zero for (near) zero-area faces."""
    cots = np.zeros(F.shape, dtype=np.float64)
    double_area = np.linalg.norm(
        np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1
    )
    ok = double_area > zero_area_tol * max(double_area.mean(), np.finfo(float).tiny)
    for c in range(3):
        i, j, k = F[:, c], F[:, (c + 1) % 3], F[:, (c + 2) % 3]
        u, w = V[j] - V[i], V[k] - V[i]
        dot = np.einsum("ij,ij->i", u, w)
        cots[ok, c] = dot[ok] / double_area[ok]
    return cots


def stiffness(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """(n, n) cotangent stiffness matrix ``W`` (positive semi-definite)."""
    n = V.shape[0]
    cots = _corner_cotangents(V, F)
    # the cotangent at corner c weighs the opposite edge (c+1, c+2)
    I = np.concatenate([F[:, (c + 1) % 3] for c in range(3)])
    J = np.concatenate([F[:, (c + 2) % 3] for c in range(3)])
    w = 0.5 * np.concatenate([cots[:, c] for c in range(3)])
    off = sp.coo_matrix((-w, (I, J)), shape=(n, n))
    off = off + off.T
    diag = -np.asarray(off.sum(axis=1)).ravel()
    return (off + sp.diags(diag)).tocsr()


def lumped_mass(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n,) barycentric lumped mass: a third of the incident triangles' areas."""
    a = face_areas(V, F) / 3.0
    return np.bincount(F.ravel(), weights=np.repeat(a, 3), minlength=V.shape[0])


def boundary_vertices(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: vertices on an edge that belongs to exactly one face.

    Non-manifold edges (three or more faces) are not boundary; a non-manifold vertex on a
    boundary edge is boundary.
    """
    edges, counts = edge_face_counts(F)
    mask = np.zeros(n, dtype=bool)
    mask[edges[counts == 1].ravel()] = True
    return mask


def corner_angles(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) interior angle (radians) at each corner of each face."""
    ang = np.zeros(F.shape, dtype=np.float64)
    for c in range(3):
        i, j, k = F[:, c], F[:, (c + 1) % 3], F[:, (c + 2) % 3]
        u, w = V[j] - V[i], V[k] - V[i]
        ang[:, c] = np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))
    return ang


def angle_defect(V: np.ndarray, F: np.ndarray, boundary: np.ndarray | None = None) -> np.ndarray:
    """(n,) angle defect: ``2 pi - sum of angles`` inside, ``pi - sum`` on boundary vertices.

    Unreferenced vertices get 0. On a closed mesh the sum is ``2 pi chi`` (Gauss-Bonnet).
    """
    n = V.shape[0]
    total = np.bincount(F.ravel(), weights=corner_angles(V, F).ravel(), minlength=n)
    if boundary is None:
        boundary = boundary_vertices(F, n)
    full = np.where(boundary, np.pi, 2 * np.pi)
    referenced = np.bincount(F.ravel(), minlength=n) > 0
    return np.where(referenced, full - total, 0.0)




def gaussian_curvature(
    V: np.ndarray,
    F: np.ndarray,
    mass: np.ndarray | None = None,
    boundary: np.ndarray | None = None,
    smooth: bool = True,
) -> np.ndarray:
    """(n,) Gaussian curvature (1/L^2).

    Interior vertices: angle defect / mass. Boundary vertices of a cut surface carry the geodesic
    curvature of the cut in their ``pi - sum`` defect, not Gaussian curvature, so their defect is
    replaced by the mass-weighted mean curvature of their interior neighbours times their own mass
    (zero when they have none). With ``smooth`` the result is averaged over the closed 1-ring:
    ``K_i = sum_{j in ring(i)} defect_j / sum_{j in ring(i)} mass_j``.
    """
    n = V.shape[0]
    if mass is None:
        mass = lumped_mass(V, F)
    if boundary is None:
        boundary = boundary_vertices(F, n)
    defect = angle_defect(V, F, boundary)
    if boundary.any():
        adj = adjacency(F, n)
        interior = (~boundary).astype(np.float64)
        num = adj @ (defect * interior)
        den = adj @ (mass * interior)
        k_nb = np.divide(num, den, out=np.zeros(n), where=den > 0)
        defect = np.where(boundary, k_nb * mass, defect)
    if smooth:
        ring = adjacency(F, n) + sp.identity(n, format="csr")
        num, den = ring @ defect, ring @ mass
    else:
        num, den = defect, mass
    return np.divide(num, den, out=np.zeros(n), where=den > 0)


def diffused(values: np.ndarray, W: sp.csr_matrix, mass: np.ndarray, t: float) -> np.ndarray:
    """(n,) ``values`` after one implicit heat step of time ``t`` (L^2):
    ``(M + t W) y = M values`` (natural boundary). Keeps the area-weighted mean; damps features
    shorter than about ``sqrt(t)``."""
    from scipy.sparse.linalg import spsolve

    if t <= 0:
        return np.asarray(values, float).copy()
    A = (sp.diags(mass) + t * W).tocsc()
    return spsolve(A, mass * values)


def smoothed_curvature(K: np.ndarray, W: sp.csr_matrix, mass: np.ndarray, smoothing: float) -> np.ndarray:
    """(n,) Gaussian curvature ``K`` diffused over about ``sqrt(smoothing)`` vertex spacings: one heat
    step (:func:`diffused`) of time ``smoothing * mean(mass)``. The angle defect of a noisy mesh
    (a scan) is dominated by the noise, which moves the SI metric's conformal factor ``|K|^alpha``
    far more than lengths and areas (``experiments/si_noise.py``); a time in units of the mean vertex
    area makes the same ``smoothing`` act alike on two meshes of the same vertex density."""
    return diffused(K, W, mass, float(smoothing) * float(np.mean(mass))) if smoothing > 0 else K


def scale_invariant_factor(K: np.ndarray, alpha: float = DEFAULT_ALPHA, eps: float = DEFAULT_EPS) -> np.ndarray:
    """(n,) conformal factor ``s = (sqrt(eps + K^2))^alpha`` of the scale-invariant metric."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must lie in [0, 1], got {alpha}")
    if eps <= 0:
        raise ValueError(f"eps must be positive, got {eps}")
    return np.power(np.sqrt(eps + np.asarray(K) ** 2), alpha)


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 3) unit area-weighted vertex normals (zero for unreferenced vertices)."""
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    N = np.zeros_like(V)
    for c in range(3):
        np.add.at(N, F[:, c], fn)
    norm = np.linalg.norm(N, axis=1, keepdims=True)
    return np.divide(N, norm, out=np.zeros_like(N), where=norm > 0)


def face_edge_lengths(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) length of the edge opposite each corner: column c is |V[F[:, c+1]] - V[F[:, c+2]]| (L)."""
    return np.stack(
        [np.linalg.norm(V[F[:, (c + 1) % 3]] - V[F[:, (c + 2) % 3]], axis=1) for c in range(3)], axis=1
    )


def _heron_areas(lengths: np.ndarray) -> np.ndarray:
    a, b, c = np.sort(lengths, axis=1)[:, ::-1].T  # a >= b >= c: Kahan's stable form of Heron
    q = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c))
    return 0.25 * np.sqrt(np.clip(q, 0.0, None))


def stiffness_from_lengths(lengths: np.ndarray, F: np.ndarray, n: int) -> sp.csr_matrix:
    """Cotangent stiffness from intrinsic edge lengths only (``lengths`` as :func:`face_edge_lengths`).

    ``cot`` of the angle at corner c is ``(l_{c+1}^2 + l_{c+2}^2 - l_c^2) / (4 area)`` (law of
    cosines over twice the area); faces of zero area get zero weights, as in :func:`stiffness`.
    """
    area = _heron_areas(lengths)
    ok = area > 1e-12 * max(area.mean(), np.finfo(float).tiny)
    l2 = lengths**2
    cots = np.zeros_like(lengths)
    for c in range(3):
        num = l2[:, (c + 1) % 3] + l2[:, (c + 2) % 3] - l2[:, c]
        cots[ok, c] = num[ok] / (4.0 * area[ok])
    I = np.concatenate([F[:, (c + 1) % 3] for c in range(3)])
    J = np.concatenate([F[:, (c + 2) % 3] for c in range(3)])
    w = 0.5 * cots.T.ravel()
    off = sp.coo_matrix((-w, (I, J)), shape=(n, n))
    off = off + off.T
    return (off + sp.diags(-np.asarray(off.sum(axis=1)).ravel())).tocsr()


def mass_from_lengths(lengths: np.ndarray, F: np.ndarray, n: int) -> np.ndarray:
    """(n,) barycentric lumped mass from intrinsic edge lengths (Heron areas)."""
    a = _heron_areas(lengths) / 3.0
    return np.bincount(F.ravel(), weights=np.repeat(a, 3), minlength=n)


LAPLACIANS = ("cotan", "intrinsic")


def intrinsic_laplacian(V: np.ndarray, F: np.ndarray, mollify_factor: float = 1e-5):
    """Stiffness and mass of the intrinsic Delaunay triangulation (robust_laplacian, Sharp & Crane 2020).

    The cotangent weights of a mesh with boundary slivers or badly obtuse triangles can be large and
    negative, and its spectrum then converges slowly or not at all; the intrinsic Delaunay
    Laplacian of the same surface has non-negative weights. Non-manifold input is handled through
    the tufted cover.

    Returns:
        W (n, n) CSR PSD stiffness (same convention as :func:`stiffness`), mass (n,) barycentric
        mass of the intrinsic triangulation (L^2).
    """
    import robust_laplacian

    L, M = robust_laplacian.mesh_laplacian(
        np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64),
        mollify_factor=mollify_factor,
    )
    return sp.csr_matrix(L), np.asarray(M.diagonal(), dtype=np.float64)
